//! The robot's body along every pixel's ray: where the ray through the pixel centre enters the
//! robot and where it leaves the first contiguous stretch inside it, as camera-frame depths
//! (metres, the `z` of depth images).
//!
//! Rasterized, not ray-traced. Each triangle (camera frame, vertices `p0, p1, p2`) gets one edge
//! function per edge, `e_ij(r) = (p_i x p_j) . r`, linear in the pixel coordinates through the
//! pixel ray `r = ((u - cx) / fx, (v - cy) / fy, 1)` (homogeneous rasterization, Olano & Greer
//! 1997). The ray meets the triangle in front of the camera exactly where all three have the sign
//! of `det = p0 . (p1 x p2)`, at depth `z = det / (e01 + e12 + e20)`, so triangles crossing the
//! camera plane need no clipping and `z` is exact along the ray; hits at `z <= NEAR_M` are
//! dropped. Edge functions are computed from each edge's endpoints in one canonical order and
//! negated for the other, so two triangles sharing an edge evaluate exactly opposite values, and a
//! pixel centre on the edge (a value of exactly 0) counts for the triangle on the edge's
//! top-left side only: the rule is watertight on edges. (A pixel centre within rounding of a
//! shared *vertex* may be counted twice or not at all, the different edges' values being rounded
//! apart; both are safe: an unclosed count gives exit = entry, a missed front face a farther
//! entry.) A triangle facing the camera (`det < 0`, shells wound outward) is an entry into its
//! shell, one facing away an exit.
//!
//! Per pixel, the hits sorted by depth (at equal depths entries first), the inside count (+1 per
//! entry, -1 per exit of a closed shell) starts the stretch at the first hit and ends it where the
//! count returns to 0, unless another entry follows within [`TOUCH_M`] (touching links are one
//! stretch); a gap between links stays a gap. Safe where in doubt: when the first hit is not an
//! entry (an open shell, the camera inside the robot) or the count never returns to 0, the exit
//! is the entry, so nothing is assumed behind the surface. An open shell's triangles are surfaces
//! only: they can be the entry, never extend a stretch.

use std::sync::Mutex;

use glam::DVec3;

use super::posed::PosedRobot;
use crate::camera::{Camera, Intrinsics};

/// Hits this near the camera plane or behind it are dropped (metres).
pub const NEAR_M: f64 = 1e-3;
/// An entry this soon after an exit continues the stretch (metres): two links' surfaces that
/// touch, apart only by rounding. Nothing of a detection capability fits in such a gap.
pub const TOUCH_M: f64 = 1e-5;

const BAND_ROWS: usize = 16;

/// Per pixel (row-major), camera-frame depths (metres) where the pixel's ray enters the robot and
/// where it leaves the first stretch inside it; 0 where the ray misses the robot. `exit >= entry`.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyImage {
    pub width: u32,
    pub height: u32,
    pub entry: Vec<f32>,
    pub exit: Vec<f32>,
}

/// One ray-triangle crossing: depth (metres), +1 entry, -1 exit, 0 surface of an open shell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub z: f64,
    pub facing: i32,
}

/// The stretch a pixel's hits give, `(entry, exit)`, hits sorted by [`hit_order`].
pub fn resolve_stretch(hits: &[Hit]) -> (f64, f64) {
    let Some(first) = hits.first() else { return (0.0, 0.0) };
    let entry = first.z;
    if first.facing != 1 {
        return (entry, entry);
    }
    let mut inside = 0;
    for (k, h) in hits.iter().enumerate() {
        inside += h.facing;
        if inside == 0 && h.facing == -1 {
            let next = hits[k + 1..].iter().find(|n| n.facing != 0);
            if !next.is_some_and(|n| n.facing == 1 && n.z - h.z <= TOUCH_M) {
                return (entry, h.z);
            }
        }
    }
    (entry, entry)
}

/// Depth, then entries before surfaces before exits.
pub fn hit_order(a: &Hit, b: &Hit) -> std::cmp::Ordering {
    a.z.total_cmp(&b.z).then(b.facing.cmp(&a.facing))
}

/// [`render_body_with_threads`] on every available core (up to 8).
pub fn render_body(robot: &PosedRobot, camera: &Camera) -> BodyImage {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get()).min(8);
    render_body_with_threads(robot, camera, threads)
}

/// The robot's body as `camera` sees it, on `threads` threads; the result does not depend on
/// their number.
pub fn render_body_with_threads(robot: &PosedRobot, camera: &Camera, threads: usize) -> BodyImage {
    let k = &camera.intrinsics;
    let (width, height) = (k.width as usize, k.height as usize);
    let mut image = BodyImage {
        width: k.width,
        height: k.height,
        entry: vec![0.0; width * height],
        exit: vec![0.0; width * height],
    };
    let n = robot.triangle_count();
    if n == 0 || width == 0 || height == 0 {
        return image;
    }
    let threads = threads.clamp(1, 64);

    // Triangles set up in parallel, in triangle order.
    let chunk = n.div_ceil(threads);
    let setups: Vec<Setup> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..n)
            .step_by(chunk)
            .map(|start| s.spawn(move || setup_range(robot, camera, start..(start + chunk).min(n))))
            .collect();
        handles.into_iter().flat_map(|h| h.join().expect("a setup thread panicked")).collect()
    });

    // Each band of rows lists the triangles that reach it.
    let bands = height.div_ceil(BAND_ROWS);
    let mut band_start = vec![0u32; bands + 1];
    for t in &setups {
        for b in t.v0 as usize / BAND_ROWS..=t.v1 as usize / BAND_ROWS {
            band_start[b + 1] += 1;
        }
    }
    for b in 0..bands {
        band_start[b + 1] += band_start[b];
    }
    let mut band_triangles = vec![0u32; band_start[bands] as usize];
    let mut cursor = band_start.clone();
    for (i, t) in setups.iter().enumerate() {
        for b in t.v0 as usize / BAND_ROWS..=t.v1 as usize / BAND_ROWS {
            band_triangles[cursor[b] as usize] = i as u32;
            cursor[b] += 1;
        }
    }

    let work =
        Mutex::new(image.entry.chunks_mut(BAND_ROWS * width).zip(image.exit.chunks_mut(BAND_ROWS * width)).enumerate());
    std::thread::scope(|s| {
        for _ in 0..threads.min(bands) {
            s.spawn(|| {
                let mut scratch = BandScratch::default();
                loop {
                    let next = work.lock().expect("band queue").next();
                    let Some((band, (entry, exit))) = next else { break };
                    let list = &band_triangles[band_start[band] as usize..band_start[band + 1] as usize];
                    render_band(&setups, list, band * BAND_ROWS, width, entry, exit, &mut scratch);
                }
            });
        }
    });
    image
}

/// A triangle ready to rasterize: edge functions `a u + b v + c`, positive inside (multiplied by
/// the sign of `det`), the tie rule per edge, `|det|`, its facing and its pixel box (inclusive).
#[derive(Clone, Copy, Debug)]
struct Setup {
    edges: [[f64; 3]; 3],
    tie: [bool; 3],
    det: f64,
    facing: i32,
    u0: i32,
    u1: i32,
    v0: i32,
    v1: i32,
}

fn setup_range(robot: &PosedRobot, camera: &Camera, range: std::ops::Range<usize>) -> Vec<Setup> {
    let camera_from_world = camera.world_from_camera.inverse();
    let closed = robot.triangle_closed();
    range
        .filter_map(|i| {
            let p = robot.triangle(i).map(|v| camera_from_world.transform_point(v));
            setup_triangle(p, closed[i], &camera.intrinsics)
        })
        .collect()
}

/// `p x q` computed from the lexicographically smaller endpoint, so that the edge's two
/// triangles get exactly opposite values.
fn edge_normal(p: DVec3, q: DVec3) -> DVec3 {
    let less = (p.x, p.y, p.z) < (q.x, q.y, q.z);
    if less { p.cross(q) } else { -q.cross(p) }
}

fn setup_triangle(p: [DVec3; 3], closed: bool, k: &Intrinsics) -> Option<Setup> {
    let (u0, u1, v0, v1) = pixel_box(&p, k)?;
    let m = [edge_normal(p[0], p[1]), edge_normal(p[1], p[2]), edge_normal(p[2], p[0])];
    let det = p[0].dot(m[1]);
    if !(det != 0.0 && det.is_finite()) {
        return None;
    }
    let s = det.signum();
    let mut edges = [[0.0; 3]; 3];
    let mut tie = [false; 3];
    for i in 0..3 {
        let (a, b) = (m[i].x / k.fx, m[i].y / k.fy);
        let c = m[i].z - a * k.cx - b * k.cy;
        edges[i] = [s * a, s * b, s * c];
        // Top-left: the inside lies towards +u, or towards +v on an edge along u.
        tie[i] = edges[i][0] > 0.0 || (edges[i][0] == 0.0 && edges[i][1] > 0.0);
    }
    let facing = if !closed {
        0
    } else if det < 0.0 {
        1
    } else {
        -1
    };
    Some(Setup { edges, tie, det: det.abs(), facing, u0, u1, v0, v1 })
}

/// The pixel centres (inclusive, on the image) that the part of the triangle at `z >= NEAR_M`
/// can cover: its clipped polygon's projection, widened by a hair for rounding.
fn pixel_box(p: &[DVec3; 3], k: &Intrinsics) -> Option<(i32, i32, i32, i32)> {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    let mut add = |q: DVec3| {
        let uv = [k.fx * q.x / q.z + k.cx, k.fy * q.y / q.z + k.cy];
        for a in 0..2 {
            lo[a] = lo[a].min(uv[a]);
            hi[a] = hi[a].max(uv[a]);
        }
    };
    for i in 0..3 {
        let (a, b) = (p[i], p[(i + 1) % 3]);
        if a.z >= NEAR_M {
            add(a);
        }
        if (a.z >= NEAR_M) != (b.z >= NEAR_M) {
            let t = (NEAR_M - a.z) / (b.z - a.z);
            add(DVec3::new(a.x + t * (b.x - a.x), a.y + t * (b.y - a.y), NEAR_M));
        }
    }
    if !(lo[0] <= hi[0] && lo[1] <= hi[1]) {
        return None;
    }
    const MARGIN: f64 = 1e-6;
    let clamp = |v: f64, n: u32| v.clamp(-1.0, n as f64) as i32;
    let (u0, u1) = (clamp((lo[0] - MARGIN).ceil(), k.width), clamp((hi[0] + MARGIN).floor(), k.width));
    let (v0, v1) = (clamp((lo[1] - MARGIN).ceil(), k.height), clamp((hi[1] + MARGIN).floor(), k.height));
    let (u0, v0) = (u0.max(0), v0.max(0));
    let (u1, v1) = (u1.min(k.width as i32 - 1), v1.min(k.height as i32 - 1));
    (u0 <= u1 && v0 <= v1).then_some((u0, u1, v0, v1))
}

#[derive(Default)]
struct BandScratch {
    hits: Vec<(u32, Hit)>,
    sorted: Vec<Hit>,
    end: Vec<u32>,
}

/// Rasterizes the listed triangles into the band starting at `row0` and resolves its pixels.
fn render_band(
    setups: &[Setup],
    list: &[u32],
    row0: usize,
    width: usize,
    entry: &mut [f32],
    exit: &mut [f32],
    scratch: &mut BandScratch,
) {
    let rows = entry.len() / width;
    let hits = &mut scratch.hits;
    hits.clear();
    for &i in list {
        let t = &setups[i as usize];
        let (r0, r1) = ((t.v0 as usize).max(row0), (t.v1 as usize).min(row0 + rows - 1));
        for row in r0..=r1 {
            rasterize_row(t, row, |u, z| hits.push((((row - row0) * width + u) as u32, Hit { z, facing: t.facing })));
        }
    }
    if hits.is_empty() {
        return;
    }
    // Counting sort by pixel: `end[p]` becomes the end of pixel p's hits.
    let pixels = rows * width;
    let end = &mut scratch.end;
    end.clear();
    end.resize(pixels + 1, 0);
    for (p, _) in hits.iter() {
        end[*p as usize + 1] += 1;
    }
    for p in 0..pixels {
        end[p + 1] += end[p];
    }
    let sorted = &mut scratch.sorted;
    sorted.clear();
    sorted.resize(hits.len(), Hit { z: 0.0, facing: 0 });
    for (p, h) in hits.iter() {
        let slot = &mut end[*p as usize];
        sorted[*slot as usize] = *h;
        *slot += 1;
    }
    let mut start = 0;
    for p in 0..pixels {
        let stop = end[p] as usize;
        if stop > start {
            let pixel_hits = &mut sorted[start..stop];
            pixel_hits.sort_unstable_by(hit_order);
            let (z_in, z_out) = resolve_stretch(pixel_hits);
            entry[p] = z_in as f32;
            exit[p] = z_out as f32;
        }
        start = stop;
    }
}

/// Calls `hit(u, z)` for every pixel centre of `row` inside the triangle with `z > NEAR_M`.
fn rasterize_row(t: &Setup, row: usize, mut hit: impl FnMut(usize, f64)) {
    let v = row as f64;
    let rv = t.edges.map(|[_, b, c]| b * v + c);
    // The span where every edge function can be >= 0, widened for rounding; each pixel is then
    // tested exactly.
    let (mut lo, mut hi) = (t.u0 as f64, t.u1 as f64);
    for (edge, &r) in t.edges.iter().zip(&rv) {
        let a = edge[0];
        if a == 0.0 {
            if r < 0.0 {
                return;
            }
            continue;
        }
        let bound = -r / a;
        let slack = 1e-6 * (1.0 + bound.abs());
        if a > 0.0 {
            lo = lo.max(bound - slack);
        } else {
            hi = hi.min(bound + slack);
        }
    }
    if !(lo <= hi) {
        return;
    }
    for u in lo.ceil() as usize..=hi.floor() as usize {
        let uf = u as f64;
        let mut sum = 0.0;
        let mut inside = true;
        for ((edge, &r), &tie) in t.edges.iter().zip(&rv).zip(&t.tie) {
            let e = edge[0] * uf + r;
            inside &= e > 0.0 || (e == 0.0 && tie);
            sum += e;
        }
        if inside {
            let z = t.det / sum;
            if z > NEAR_M && z.is_finite() {
                hit(u, z);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// How many triangles cover each pixel centre.
    fn coverage(triangles: &[[DVec3; 3]], k: &Intrinsics) -> Vec<u32> {
        let mut count = vec![0; k.pixel_count()];
        for t in triangles {
            if let Some(s) = setup_triangle(*t, true, k) {
                for row in s.v0 as usize..=s.v1 as usize {
                    rasterize_row(&s, row, |u, _| count[row * k.width as usize + u] += 1);
                }
            }
        }
        count
    }

    fn intrinsics() -> Intrinsics {
        Intrinsics { fx: 8.0, fy: 8.0, cx: 16.0, cy: 16.0, width: 33, height: 33 }
    }

    /// The camera-frame point on pixel `(u, v)`'s ray at depth `z`.
    fn on_ray(k: &Intrinsics, u: f64, v: f64, z: f64) -> DVec3 {
        DVec3::new((u - k.cx) / k.fx * z, (v - k.cy) / k.fy * z, z)
    }

    #[test]
    fn pixel_centres_on_shared_edges_and_vertices_count_once() {
        // A square at depth 2 as a fan of 8 triangles around its centre: edges along rows,
        // columns and diagonals through pixel centres, vertices on pixel centres.
        let k = intrinsics();
        let ring = [(8, 8), (16, 8), (24, 8), (24, 16), (24, 24), (16, 24), (8, 24), (8, 16)];
        for flip in [false, true] {
            let triangles: Vec<[DVec3; 3]> = (0..8)
                .map(|i| {
                    let (a, b) = (ring[i], ring[(i + 1) % 8]);
                    let t = [(16, 16), a, b].map(|(u, v)| on_ray(&k, u as f64, v as f64, 2.0));
                    if flip { [t[0], t[2], t[1]] } else { t }
                })
                .collect();
            let count = coverage(&triangles, &k);
            for v in 0..33 {
                for u in 0..33 {
                    let c = count[v * 33 + u];
                    let strictly_inside = (9..24).contains(&u) && (9..24).contains(&v);
                    let boundary = (8..=24).contains(&u) && (8..=24).contains(&v);
                    assert!(c == strictly_inside as u32 || (boundary && !strictly_inside && c <= 1), "({u}, {v}): {c}");
                }
            }
        }
    }

    #[test]
    fn a_height_field_with_edges_through_pixel_centres_covers_every_inner_pixel_once() {
        // Vertices on the rays of a 4-pixel grid at random depths, random diagonals; the grid
        // offset by half a pixel puts pixel centres on the diagonals, on the rows or on the
        // columns of edges, never on a vertex. Each pixel ray inside the grid crosses the
        // surface once.
        let k = intrinsics();
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for (du, dv) in [(0.5, 0.5), (0.5, 0.0), (0.0, 0.5)] {
            for _ in 0..20 {
                let n = 8;
                let depth: Vec<f64> = (0..n * n).map(|_| 1.0 + 2.0 * next()).collect();
                let vertex =
                    |i: usize, j: usize| on_ray(&k, (4 * i) as f64 + du, (4 * j) as f64 + dv, depth[j * n + i]);
                let mut triangles = Vec::new();
                for j in 0..n - 1 {
                    for i in 0..n - 1 {
                        let (a, b, c, d) = (vertex(i, j), vertex(i + 1, j), vertex(i + 1, j + 1), vertex(i, j + 1));
                        if next() < 0.5 {
                            triangles.extend([[a, b, c], [a, c, d]]);
                        } else {
                            triangles.extend([[a, b, d], [b, c, d]]);
                        }
                    }
                }
                let count = coverage(&triangles, &k);
                for v in 1..28 {
                    for u in 1..28 {
                        assert_eq!(count[v * 33 + u], 1, "offset ({du}, {dv}): pixel ({u}, {v})");
                    }
                }
            }
        }
    }

    #[test]
    fn the_stretch_rule() {
        let h = |z: f64, facing: i32| Hit { z, facing };
        assert_eq!(resolve_stretch(&[]), (0.0, 0.0));
        assert_eq!(resolve_stretch(&[h(1.0, 1), h(2.0, -1), h(3.0, 1), h(4.0, -1)]), (1.0, 2.0));
        assert_eq!(resolve_stretch(&[h(1.0, 1), h(2.0, 1), h(3.0, -1), h(4.0, -1)]), (1.0, 4.0));
        assert_eq!(resolve_stretch(&[h(1.0, 1), h(2.0, -1), h(2.0 + TOUCH_M / 2.0, 1), h(4.0, -1)]), (1.0, 4.0));
        // An open surface inside the stretch changes nothing; one in front is the entry alone.
        assert_eq!(resolve_stretch(&[h(1.0, 1), h(1.5, 0), h(2.0, -1)]), (1.0, 2.0));
        assert_eq!(resolve_stretch(&[h(0.5, 0), h(1.0, 1), h(2.0, -1)]), (0.5, 0.5));
        // Never closed, or starting inside: nothing assumed behind the entry.
        assert_eq!(resolve_stretch(&[h(1.0, 1), h(2.0, 1), h(3.0, -1)]), (1.0, 1.0));
        assert_eq!(resolve_stretch(&[h(1.0, -1), h(2.0, 1), h(3.0, -1)]), (1.0, 1.0));
    }
}
