//! CPU twin of `shaders/query.wgsl`, line for line in f32: the same functions, the same walk,
//! the same per-frame verdict memo, and the workgroup reduction done the way the atomics leave
//! it (order-independent: min of the distance bits, lowest key among the nearest, integer sums).

use std::sync::atomic::{AtomicU32, Ordering};

use glam::Vec3;

use crate::gpu::layout::*;

/// The buffers `query.wgsl` binds, in binding order.
pub struct QueryBindings<'a> {
    pub params: &'a QueryParams,
    pub boundaries: &'a [f32],
    pub secondaries: &'a QuerySecondaries,
    pub rays: &'a [[f32; 4]],
    pub visible: &'a [[f32; 2]],
    pub evidence_depth: &'a [f32],
    pub observed: &'a [u32],
    pub points: &'a [PointJob],
    /// Per job, its point and its tile in the point's window.
    pub tiles: &'a [[u32; 2]],
    /// Per principal pixel, [`memo_words`] words of 2-bit verdicts.
    pub verdicts: &'a [AtomicU32],
}

#[derive(Clone, Copy, Debug)]
struct ColumnRay {
    u: Vec3,
    uu: f32,
    t_star: f32,
    h2: f32,
}

#[derive(Clone, Copy, Debug)]
struct Found {
    found: bool,
    t: f32,
}

#[derive(Clone, Copy, Debug)]
struct PixelHit {
    found: bool,
    d: f32,
    o: Vec3,
}

fn clamp(e: f32, low: f32, high: f32) -> f32 {
    e.max(low).min(high)
}

fn xyz(v: [f32; 4]) -> Vec3 {
    Vec3::new(v[0], v[1], v[2])
}

impl QueryBindings<'_> {
    fn near(&self, g: u32) -> f32 {
        self.boundaries[g as usize]
    }

    fn far(&self, g: u32) -> f32 {
        self.boundaries[g as usize + 1]
    }

    fn cell_of_depth(&self, d: f32) -> u32 {
        let params = self.params;
        let cells = params.cells;
        if !(d >= self.boundaries[0] && d < self.boundaries[cells as usize]) {
            return NO_CELL;
        }
        let guess = if params.quantization == QUANTIZATION_UNIFORM {
            ((d - params.d_min) / params.delta_d).floor()
        } else {
            ((d / params.d_min).ln() / params.log_q).floor()
        };
        let mut k = (guess.max(0.0) as u32).min(cells - 1);
        while k > 0 && d < self.near(k) {
            k -= 1;
        }
        while k + 1 < cells && d >= self.far(k) {
            k += 1;
        }
        k
    }

    fn cell_of_depth_clamped(&self, d: f32) -> u32 {
        if d < self.boundaries[0] {
            return 0;
        }
        let k = self.cell_of_depth(d);
        if k == NO_CELL {
            return self.params.cells - 1;
        }
        k
    }

    fn column_ray(&self, p: Vec3, px: f32, py: f32, gx: u32, gy: u32) -> ColumnRay {
        let params = self.params;
        let hx = clamp(px, gx as f32 - 0.5, gx as f32 + 0.5);
        let hy = clamp(py, gy as f32 - 0.5, gy as f32 + 0.5);
        let u = Vec3::new(
            (hx - params.principal.cx) / params.principal.fx,
            (hy - params.principal.cy) / params.principal.fy,
            1.0,
        );
        let uu = u.dot(u);
        let t_star = p.dot(u) / uu;
        let e = p - u * t_star;
        ColumnRay { u, uu, t_star, h2: e.dot(e) }
    }

    fn in_workspace(&self, o: Vec3) -> bool {
        let params = self.params;
        if params.workspace == 0 {
            return true;
        }
        let w = xyz(params.rot0) * o.x + xyz(params.rot1) * o.y + xyz(params.rot2) * o.z + xyz(params.trans);
        w.cmpge(xyz(params.ws_min)).all() && w.cmple(xyz(params.ws_max)).all()
    }

    fn beyond(&self, v: f32, zmin: f32, zmax: f32) -> bool {
        if self.params.confirmation == CONFIRMATION_CONSERVATIVE { v > zmax } else { v >= zmin }
    }

    fn footprint_clears(&self, s: usize, rect: [u32; 4], zmin: f32, zmax: f32) -> bool {
        let sec = &self.secondaries.cameras[s];
        let size = [rect[2] - rect[0] + 1, rect[3] - rect[1] + 1];
        let k = size[0].min(size[1]).ilog2().min(sec.levels);
        let side = 1 << k;
        let base = sec.level_offset(k);
        let last = [rect[2] + 1 - side, rect[3] + 1 - side];
        let mut clears = true;
        let mut y = rect[1];
        while y <= rect[3] && clears {
            let row = base + y.min(last[1]) * sec.width;
            let mut x = rect[0];
            while x <= rect[2] && clears {
                clears = self.beyond(self.evidence_depth[(row + x.min(last[0])) as usize], zmin, zmax);
                x += side;
            }
            y += side;
        }
        clears
    }

    #[expect(clippy::too_many_arguments, reason = "the shader function's parameters, one by one")]
    fn camera_clears(&self, s: usize, gx: u32, gy: u32, near_t: f32, far_t: f32, margin: f32, pad: f32) -> bool {
        let params = self.params;
        let sec = self.secondaries.cameras[s];
        let cw = params.principal.width + 1;
        let vis = self.visible[(sec.visible_offset + gy * params.principal.width + gx) as usize];
        if !(near_t >= vis[0] - margin && far_t <= vis[1] + margin) {
            return false;
        }
        let base = sec.corner_offset + gy * cw + gx;
        let b = xyz(sec.origin);
        let (mut umin, mut umax) = (f32::INFINITY, f32::NEG_INFINITY);
        let (mut vmin, mut vmax) = (f32::INFINITY, f32::NEG_INFINITY);
        let (mut zmin, mut zmax) = (f32::INFINITY, f32::NEG_INFINITY);
        for n in 0..8u32 {
            let a = xyz(self.rays[(base + (n & 1) + ((n >> 1) & 1) * cw) as usize]);
            let t = if n >= 4 { far_t } else { near_t };
            let z = t * a.z + b.z;
            if !(z > MIN_DEPTH_K) {
                return false;
            }
            let u = (t * a.x + b.x) / z;
            let v = (t * a.y + b.y) / z;
            umin = umin.min(u);
            umax = umax.max(u);
            vmin = vmin.min(v);
            vmax = vmax.max(v);
            zmin = zmin.min(z);
            zmax = zmax.max(z);
        }
        umin -= pad;
        vmin -= pad;
        umax += pad;
        vmax += pad;
        let w = sec.width as f32 - 0.5;
        let h = sec.height as f32 - 0.5;
        if !(umin >= -0.5
            && vmin >= -0.5
            && umin < w
            && vmin < h
            && umax >= -0.5
            && vmax >= -0.5
            && umax < w
            && vmax < h)
        {
            return false;
        }
        let rect = [
            (umin + 0.5).floor() as u32,
            (vmin + 0.5).floor() as u32,
            (umax + 0.5).floor() as u32,
            (vmax + 0.5).floor() as u32,
        ];
        self.footprint_clears(s, rect, zmin, zmax)
    }

    fn some_camera_clears(&self, gx: u32, gy: u32, near_t: f32, far_t: f32, margin: f32, pad: f32) -> bool {
        let mut cleared = false;
        let mut s = 0;
        while s < self.params.secondary_count as usize && !cleared {
            cleared = (self.params.disabled_secondaries & (1 << s)) == 0
                && self.camera_clears(s, gx, gy, near_t, far_t, margin, pad);
            s += 1;
        }
        cleared
    }

    /// Whether gray cell `(gx, gy, gd)` is an obstacle by its own test: the first step of
    /// [`QueryBindings::confirmed`], without the memo and without runs (tests check the memo
    /// against it; the shader has no function of its own for it).
    pub fn is_confirmed(&self, gx: u32, gy: u32, gd: u32) -> bool {
        self.params.principal_only != 0
            || !self.some_camera_clears(gx, gy, self.near(gd), self.far(gd), VISIBLE_MARGIN * self.far(gd), 0.0)
    }

    fn memoized(&self) -> bool {
        let params = self.params;
        params.confirmation == CONFIRMATION_CONSERVATIVE
            && params.principal_only == 0
            && params.disabled_secondaries == 0
    }

    fn memo_word(&self, pixel: u32, gd: u32) -> usize {
        (pixel * self.params.cells.div_ceil(MEMO_CELLS_PER_WORD) + gd / MEMO_CELLS_PER_WORD) as usize
    }

    fn confirmed(&self, gx: u32, gy: u32, gd: u32, to: u32) -> bool {
        if self.params.principal_only != 0 {
            return true;
        }
        let memo = self.memoized();
        let pixel = gy * self.params.principal.width + gx;
        let w = self.memo_word(pixel, gd);
        let shift = 2 * (gd % MEMO_CELLS_PER_WORD);
        if memo {
            let state = (self.verdicts[w].load(Ordering::Relaxed) >> shift) & 3;
            if state != 0 {
                return state == MEMO_CONFIRMED;
            }
        }
        let up = to > gd;
        let first = if up { gd + 1 } else { gd.wrapping_sub(1) };
        let (mut lo, mut hi, mut end) = (gd, gd, to);
        let (mut cell, mut c, mut judging) = (true, false, true);
        while judging {
            let pad = if cell { 0.0 } else { RUN_PAD_PX };
            let cleared =
                self.some_camera_clears(gx, gy, self.near(lo), self.far(hi), VISIBLE_MARGIN * self.far(lo), pad);
            if cell {
                c = !cleared;
                if memo {
                    self.verdicts[w]
                        .fetch_or((if c { MEMO_CONFIRMED } else { MEMO_CLEARED }) << shift, Ordering::Relaxed);
                }
                cell = false;
                judging = memo && cleared && to != gd;
            } else if cleared {
                self.mark_cleared(pixel, lo, hi);
                judging = false;
            } else if up {
                end = first + (end - first) / 2;
            } else {
                end = first - (first - end) / 2;
            }
            judging = judging && end != first;
            lo = first.min(end);
            hi = first.max(end);
        }
        c
    }

    fn mark_cleared(&self, pixel: u32, lo: u32, hi: u32) {
        let mut c = lo;
        while c <= hi {
            let field = c % MEMO_CELLS_PER_WORD;
            let n = (hi - c + 1).min(MEMO_CELLS_PER_WORD - field);
            let fields = if n == MEMO_CELLS_PER_WORD { u32::MAX } else { (1 << (2 * n)) - 1 };
            self.verdicts[self.memo_word(pixel, c)].fetch_or((fields << (2 * field)) & 0x5555_5555, Ordering::Relaxed);
            c += n;
        }
    }

    fn next_open_up(&self, pixel: u32, g: u32, to: u32) -> u32 {
        if !self.memoized() {
            return g;
        }
        let mut c = g;
        let mut found = to + 1;
        while c <= to && found > to {
            let shift = 2 * (c % MEMO_CELLS_PER_WORD);
            let bits = open_bits(self.verdicts[self.memo_word(pixel, c)].load(Ordering::Relaxed)) >> shift;
            if bits != 0 {
                found = (c + bits.trailing_zeros() / 2).min(to + 1);
            }
            c = c - c % MEMO_CELLS_PER_WORD + MEMO_CELLS_PER_WORD;
        }
        found
    }

    fn next_open_down(&self, pixel: u32, g: u32, to: u32) -> u32 {
        if !self.memoized() {
            return g;
        }
        let mut c = g;
        let mut found = NO_CELL;
        let mut searching = true;
        while searching {
            let shift = 2 * (MEMO_CELLS_PER_WORD - 1 - c % MEMO_CELLS_PER_WORD);
            let bits = open_bits(self.verdicts[self.memo_word(pixel, c)].load(Ordering::Relaxed)) << shift;
            let first = c - c % MEMO_CELLS_PER_WORD;
            if bits != 0 {
                let open = c - bits.leading_zeros() / 2;
                if open >= to {
                    found = open;
                }
                searching = false;
            } else {
                // The WGSL's `first > 0u && first - 1u >= to`, the same on unsigned cells.
                searching = first > to;
            }
            c = first.wrapping_sub(1);
        }
        found
    }

    #[expect(clippy::too_many_arguments, reason = "the shader function's parameters, one by one")]
    fn candidate(&self, ray: ColumnRay, a: f32, b: f32, g: u32, to: u32, surface: u32, gx: u32, gy: u32) -> Found {
        let t = clamp(ray.t_star, self.near(g).max(a), self.far(g).min(b));
        let obstacle = self.in_workspace(ray.u * t) && (surface == g || self.confirmed(gx, gy, g, to));
        Found { found: obstacle, t }
    }

    #[expect(clippy::too_many_arguments, reason = "the shader function's parameters, one by one")]
    fn nearest_obstacle_depth(
        &self,
        gx: u32,
        gy: u32,
        pixel: u32,
        ray: ColumnRay,
        lo: f32,
        hi: f32,
        start: f32,
    ) -> Found {
        let d_min = self.boundaries[0];
        let a = lo.max(start).max(d_min);
        let b = hi.min(self.boundaries[self.params.cells as usize]);
        if !(a < b) {
            return Found { found: false, t: 0.0 };
        }
        let mut surface = NO_CELL;
        if self.observed[pixel as usize] != 0 && start >= d_min {
            surface = self.cell_of_depth_clamped(start);
        }
        let g_lo = self.cell_of_depth_clamped(a);
        let g_hi = self.cell_of_depth_clamped(b);
        let g_c = self.cell_of_depth_clamped(clamp(ray.t_star, a, b));
        let mut up = Found { found: false, t: 0.0 };
        let mut g = g_c;
        while g <= g_hi && !up.found {
            if g != surface {
                g = self.next_open_up(pixel, g, g_hi);
            }
            if g <= g_hi {
                up = self.candidate(ray, a, b, g, g_hi, surface, gx, gy);
            }
            g += 1;
        }
        let mut limit_down = f32::INFINITY;
        if up.found {
            limit_down = up.t - ray.t_star;
        }
        let mut down = Found { found: false, t: 0.0 };
        g = g_c;
        let mut walking = g > g_lo;
        while walking {
            g -= 1;
            if g != surface {
                let mut open = self.next_open_down(pixel, g, g_lo);
                if surface != NO_CELL && surface >= g_lo && surface <= g && (open == NO_CELL || surface > open) {
                    open = surface;
                }
                g = open;
            }
            walking = g != NO_CELL && ray.t_star - self.far(g).min(b) < limit_down;
            if walking {
                down = self.candidate(ray, a, b, g, g_lo, surface, gx, gy);
                walking = !down.found && g > g_lo;
            }
        }
        if up.found && down.found {
            if ray.t_star - down.t < up.t - ray.t_star {
                return down;
            }
            return up;
        }
        if up.found {
            return up;
        }
        down
    }

    fn evaluate_pixel(&self, point: &PointJob, gx: u32, gy: u32) -> PixelHit {
        let miss = PixelHit { found: false, d: 0.0, o: Vec3::ZERO };
        let limit = point.rho;
        let p = Vec3::from(point.p);
        let pixel = gy * self.params.principal.width + gx;
        let start = self.evidence_depth[pixel as usize];
        if start >= p.z + limit {
            return miss;
        }
        let ray = self.column_ray(p, point.px, point.py, gx, gy);
        if ray.h2 >= limit * limit {
            return miss;
        }
        let reach = ((limit * limit - ray.h2) / ray.uu).sqrt();
        let lo = ray.t_star - reach;
        let hi = ray.t_star + reach;
        if start >= hi {
            return miss;
        }
        let f = self.nearest_obstacle_depth(gx, gy, pixel, ray, lo, hi, start);
        if !f.found {
            return miss;
        }
        let dt = f.t - ray.t_star;
        let d = (ray.uu * dt * dt + ray.h2).sqrt();
        if d >= limit {
            return miss;
        }
        PixelHit { found: true, d, o: ray.u * f.t }
    }

    fn scan_key(&self, gx: u32, gy: u32) -> u32 {
        ((gy / TILE) * self.params.tiles_x + gx / TILE) * (TILE * TILE) + (gy % TILE) * TILE + gx % TILE
    }
}

fn open_bits(word: u32) -> u32 {
    (!word | (word >> 1)) & 0x5555_5555
}

fn direction_fixed(p: Vec3, o: Vec3) -> [i32; 3] {
    let v = o - p;
    let l = v.dot(v).sqrt();
    let mut dir = Vec3::ZERO;
    if l > 0.0 {
        dir = v / l;
    }
    (dir * SUM_SCALE).to_array().map(|c| c.round_ties_even() as i32)
}

/// Twin of the `query` entry point: one [`Accum`] per job (window block) into `partials`, the
/// block's pixels reduced in invocation order as the first invocation does after the barrier.
pub fn query(bindings: &QueryBindings, partials: &mut [Accum]) {
    let params = bindings.params;
    for job in 0..params.job_count {
        let [n, tile] = bindings.tiles[job as usize];
        let point = bindings.points[n as usize];
        let p = Vec3::from(point.p);
        let x0 = point.x0 + (tile % point.tiles_x) * WIN;
        let y0 = point.y0 + (tile / point.tiles_x) * WIN;
        let mut best = INF_BITS;
        let mut nearest_key = NO_HIT;
        let mut count = 0u32;
        let mut sum = [0i32; 3];
        let mut nearest = Vec3::ZERO;
        for li in 0..WIN_PIXELS {
            let (gx, gy) = (x0 + li % WIN, y0 + li / WIN);
            if gx > point.x1 || gy > point.y1 {
                continue;
            }
            let hit = bindings.evaluate_pixel(&point, gx, gy);
            if hit.found {
                count += 1;
                let q = direction_fixed(p, hit.o);
                for c in 0..3 {
                    sum[c] = sum[c].wrapping_add(q[c]);
                }
                let (bits, key) = (hit.d.to_bits(), bindings.scan_key(gx, gy));
                if bits < best || (bits == best && key < nearest_key) {
                    best = bits;
                    nearest_key = key;
                    nearest = hit.o;
                }
            }
        }
        partials[job as usize] = Accum {
            nearest: nearest.to_array(),
            best: f32::from_bits(best),
            sum: sum.map(|s| s as f32 / SUM_SCALE),
            count,
            key: nearest_key,
            pad0: 0,
            pad1: 0,
            pad2: 0,
        };
    }
}
