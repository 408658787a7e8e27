// Every control point's surveillance window, one workgroup per WIN x WIN block of it that
// `tiles` lists (the host leaves out the blocks that cannot hold a hit, Plan::prepare_points), one
// invocation per principal pixel. CPU twin: src/gpu/cpu/query.rs; core: Query::evaluate_point,
// nearest_obstacle_depth and is_confirmed in src/query/evaluate.rs (module doc there for the
// semantics). With the conservative test and every secondary camera (the default options) a
// gray cell's verdict is kept in `verdicts` for the frame (cleared with each upload): judged
// once however many points and cycles ask, and cells judged cleared are skipped 16 at a time.
// A footprint is tested on the secondary's square minima (free_minima.wgsl): a few values
// instead of every pixel.
// Per block the hits are reduced into one Accum; query_reduce.wgsl reduces the blocks of each
// point.

@group(0) @binding(0) var<storage, read> params: QueryParams;
// `params`, read once per invocation: a storage buffer, not a uniform, because lavapipe
// recompiled the pass on every dispatch of a uniform whose values it inlines (about 8 ms a
// cycle, BENCHMARKS.md, ninth session), and a private copy so that the hot loops do not load
// it again after every atomic.
var<private> cfg: QueryParams;
@group(0) @binding(1) var<storage, read> boundaries: array<f32>;
@group(0) @binding(2) var<uniform> secondaries: QuerySecondaries;
@group(0) @binding(3) var<storage, read> rays: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> visible: array<vec2<f32>>;
@group(0) @binding(5) var<storage, read> evidence_depth: array<f32>;
@group(0) @binding(6) var<storage, read> observed: array<u32>;
@group(0) @binding(7) var<storage, read> points: array<PointJob>;
@group(0) @binding(8) var<storage, read_write> partials: array<Accum>;
// Per principal pixel, memo_words(cells) words of 2-bit verdicts (MEMO_CLEARED, MEMO_CONFIRMED).
@group(0) @binding(9) var<storage, read_write> verdicts: array<atomic<u32>>;
// Per job, the point it is of and its tile in the point's window.
@group(0) @binding(10) var<storage, read> tiles: array<vec2<u32>>;

// Eq. (5)'s ray for one column (see ColumnRay in src/query/point_cell_distance.rs). `h2` is
// taken as |p - t* u|^2, which keeps its precision in f32 where |p|^2 - |u|^2 t*^2 cancels.
struct ColumnRay {
    u: vec3<f32>,
    uu: f32,
    t_star: f32,
    h2: f32,
}

struct Found {
    found: bool,
    t: f32,
}

struct PixelHit {
    found: bool,
    d: f32,
    o: vec3<f32>,
}

fn near(g: u32) -> f32 {
    return boundaries[g];
}

fn far(g: u32) -> f32 {
    return boundaries[g + 1u];
}

// Eq. (4), checked against the stored boundaries; NO_CELL outside [d_min, d_max).
fn cell_of_depth(d: f32) -> u32 {
    let cells = cfg.cells;
    if !(d >= boundaries[0] && d < boundaries[cells]) {
        return NO_CELL;
    }
    var guess: f32;
    if cfg.quantization == QUANTIZATION_UNIFORM {
        guess = floor((d - cfg.d_min) / cfg.delta_d);
    } else {
        guess = floor(log(d / cfg.d_min) / cfg.log_q);
    }
    var k = min(u32(max(guess, 0.0)), cells - 1u);
    while k > 0u && d < near(k) {
        k -= 1u;
    }
    while k + 1u < cells && d >= far(k) {
        k += 1u;
    }
    return k;
}

fn cell_of_depth_clamped(d: f32) -> u32 {
    if d < boundaries[0] {
        return 0u;
    }
    let k = cell_of_depth(d);
    if k == NO_CELL {
        return cfg.cells - 1u;
    }
    return k;
}

fn column_ray(p: vec3<f32>, px: f32, py: f32, gx: u32, gy: u32) -> ColumnRay {
    let hx = clamp(px, f32(gx) - 0.5, f32(gx) + 0.5);
    let hy = clamp(py, f32(gy) - 0.5, f32(gy) + 0.5);
    let u = vec3<f32>((hx - cfg.principal.cx) / cfg.principal.fx, (hy - cfg.principal.cy) / cfg.principal.fy, 1.0);
    let uu = dot(u, u);
    let t_star = dot(p, u) / uu;
    let e = p - u * t_star;
    return ColumnRay(u, uu, t_star, dot(e, e));
}

// Eq. (7) at ray depth t.
fn distance_at(ray: ColumnRay, t: f32) -> f32 {
    let dt = t - ray.t_star;
    return sqrt(ray.uu * dt * dt + ray.h2);
}

fn in_workspace(o: vec3<f32>) -> bool {
    if cfg.workspace == 0u {
        return true;
    }
    let w = cfg.rot0.xyz * o.x + cfg.rot1.xyz * o.y + cfg.rot2.xyz * o.z + cfg.trans.xyz;
    return all(w >= cfg.ws_min.xyz) && all(w <= cfg.ws_max.xyz);
}

// Whether a free depth `v` of a secondary camera shows the cell (camera depths zmin..zmax) free:
// beyond all of it (the conservative test) or beyond its near side (the printed one).
fn beyond(v: f32, zmin: f32, zmax: f32) -> bool {
    if cfg.confirmation == CONFIRMATION_CONSERVATIVE {
        return v > zmax;
    }
    return v >= zmin;
}

// Whether every pixel of secondary s's `rect` (x0, y0, x1, y1, inclusive) is beyond: the same
// answer as testing each pixel, from the minima of squares of side 2^k (free_minima.wgsl), k
// the largest level within the rect's shorter side: one row of squares every 2^k pixels, the
// last moved back inside the rect (overlapping), so 4 squares for a rect within 2^(k+1) a side.
// Not the core's block pyramid (src/query/min_pyramid.rs), whose descent diverges across the
// lanes a software adapter runs together: there it was slower than testing every pixel
// (BENCHMARKS.md, tenth session).
fn footprint_clears(s: u32, rect: vec4<u32>, zmin: f32, zmax: f32) -> bool {
    let size = rect.zw - rect.xy + 1u;
    let k = min(firstLeadingBit(min(size.x, size.y)), secondaries.cameras[s].levels);
    let side = 1u << k;
    let base = secondaries.cameras[s].level_offset[k / 4u][k % 4u];
    let width = secondaries.cameras[s].width;
    let last = rect.zw + 1u - side;
    var clears = true;
    for (var y = rect.y; y <= rect.w && clears; y += side) {
        let row = base + min(y, last.y) * width;
        for (var x = rect.x; x <= rect.z && clears; x += side) {
            clears = beyond(evidence_depth[row + min(x, last.x)], zmin, zmax);
        }
    }
    return clears;
}

// Whether secondary camera s shows principal column (gx, gy) free from depth near_t to far_t:
// it sees all of that span (the column's visible interval, widened by `margin`; the 8 projected
// corners in front of it; their box, grown by `pad` pixels, inside its image) and every pixel
// of the box is beyond it (`beyond`).
fn camera_clears(s: u32, gx: u32, gy: u32, near_t: f32, far_t: f32, margin: f32, pad: f32) -> bool {
    let sec = secondaries.cameras[s];
    let cw = cfg.principal.width + 1u;
    // may_see: the column's visible interval, with its margin.
    let vis = visible[sec.visible_offset + gy * cfg.principal.width + gx];
    if !(near_t >= vis.x - margin && far_t <= vis.y + margin) {
        return false;
    }
    // slice(near) and slice(far), united: the 8 projected corners.
    let base = sec.corner_offset + gy * cw + gx;
    let b = sec.origin.xyz;
    var umin = infinity();
    var umax = -infinity();
    var vmin = infinity();
    var vmax = -infinity();
    var zmin = infinity();
    var zmax = -infinity();
    for (var n = 0u; n < 8u; n++) {
        let a = rays[base + (n & 1u) + ((n >> 1u) & 1u) * cw].xyz;
        let t = select(near_t, far_t, n >= 4u);
        let z = t * a.z + b.z;
        if !(z > MIN_DEPTH_K) {
            return false;
        }
        let u = (t * a.x + b.x) / z;
        let v = (t * a.y + b.y) / z;
        umin = min(umin, u);
        umax = max(umax, u);
        vmin = min(vmin, v);
        vmax = max(vmax, v);
        zmin = min(zmin, z);
        zmax = max(zmax, z);
    }
    umin -= pad;
    vmin -= pad;
    umax += pad;
    vmax += pad;
    // footprint_of: all of the span inside camera k's image.
    let w = f32(sec.width) - 0.5;
    let h = f32(sec.height) - 0.5;
    if !(umin >= -0.5 && vmin >= -0.5 && umin < w && vmin < h && umax >= -0.5 && vmax >= -0.5 && umax < w && vmax < h) {
        return false;
    }
    let rect = vec4<u32>(u32(floor(umin + 0.5)), u32(floor(vmin + 0.5)), u32(floor(umax + 0.5)), u32(floor(vmax + 0.5)));
    return footprint_clears(s, rect, zmin, zmax);
}

// Whether some enabled secondary camera shows column (gx, gy) free from near_t to far_t. A gray
// cell is an obstacle when none does: confirmed by every secondary camera that sees all of it
// (errata items 3, 4).
fn some_camera_clears(gx: u32, gy: u32, near_t: f32, far_t: f32, margin: f32, pad: f32) -> bool {
    var cleared = false;
    for (var s = 0u; s < cfg.secondary_count && !cleared; s++) {
        cleared = (cfg.disabled_secondaries & (1u << s)) == 0u && camera_clears(s, gx, gy, near_t, far_t, margin, pad);
    }
    return cleared;
}

// Whether the verdict memo serves this cycle's options: the conservative test, every camera.
fn memoized() -> bool {
    return cfg.confirmation == CONFIRMATION_CONSERVATIVE && cfg.principal_only == 0u && cfg.disabled_secondaries == 0u;
}

fn memo_word(pixel: u32, gd: u32) -> u32 {
    return pixel * ((cfg.cells + MEMO_CELLS_PER_WORD - 1u) / MEMO_CELLS_PER_WORD) + gd / MEMO_CELLS_PER_WORD;
}

// Records cells lo..=hi of the pixel's column cleared in the memo.
fn mark_cleared(pixel: u32, lo: u32, hi: u32) {
    var c = lo;
    while c <= hi {
        let field = c % MEMO_CELLS_PER_WORD;
        let n = min(hi - c + 1u, MEMO_CELLS_PER_WORD - field);
        let fields = select((1u << (2u * n)) - 1u, 0xffffffffu, n == MEMO_CELLS_PER_WORD);
        atomicOr(&verdicts[memo_word(pixel, c)], (fields << (2u * field)) & 0x55555555u);
        c += n;
    }
}

// Whether gray cell gd of column (gx, gy) is an obstacle (is_confirmed), through the memo when
// it serves the options. On a walk toward cell `to`, a cell judged cleared into the memo is
// followed by runs of the cells after it, all of them to `to` or halved toward the cell, until
// one that some camera clears at once (Judge::judge_toward), recorded cleared so that the walk
// passes over it; a run of one cell is left to its own test. A run's test is the cell's with
// the run's two ends (SecondaryMap::run_footprint): the span's 8 corners bound each cell's (the
// span is convex, and in f32 a cell's projected corner strays from their box by far less than
// RUN_PAD_PX), its far side is the farthest, and the visible interval's margin is the nearest
// cell's, so a camera that clears the run clears each cell: the verdicts are each cell's own
// test's. One loop holds every test, so that the shader holds one copy of it (a second copy
// made every cycle slower on lavapipe, BENCHMARKS.md, tenth session).
fn confirmed(gx: u32, gy: u32, gd: u32, to: u32) -> bool {
    if cfg.principal_only != 0u {
        return true;
    }
    let memo = memoized();
    let pixel = gy * cfg.principal.width + gx;
    let w = memo_word(pixel, gd);
    let shift = 2u * (gd % MEMO_CELLS_PER_WORD);
    if memo {
        let state = (atomicLoad(&verdicts[w]) >> shift) & 3u;
        if state != 0u {
            return state == MEMO_CONFIRMED;
        }
    }
    let up = to > gd;
    // Wraps when not used (gd = 0 has no cell below).
    let first = select(gd - 1u, gd + 1u, up);
    var lo = gd;
    var hi = gd;
    var end = to;
    var cell = true;
    var c = false;
    var judging = true;
    while judging {
        let cleared = some_camera_clears(gx, gy, near(lo), far(hi), VISIBLE_MARGIN * far(lo), select(RUN_PAD_PX, 0.0, cell));
        if cell {
            c = !cleared;
            if memo {
                atomicOr(&verdicts[w], select(MEMO_CLEARED, MEMO_CONFIRMED, c) << shift);
            }
            cell = false;
            judging = memo && cleared && to != gd;
        } else if cleared {
            mark_cleared(pixel, lo, hi);
            judging = false;
        } else if up {
            end = first + (end - first) / 2u;
        } else {
            end = first - (first - end) / 2u;
        }
        judging = judging && end != first;
        lo = min(first, end);
        hi = max(first, end);
    }
    return c;
}

// Of a memo word, one bit per cell (at its field's low bit) where the cell is not known cleared.
fn open_bits(word: u32) -> u32 {
    return (~word | (word >> 1u)) & 0x55555555u;
}

// The first cell of g..=to not known cleared (to + 1 when none); g itself if not memoized.
// Loops exit by their condition only, no break or return inside (the way software adapters
// compile divergent loops best).
fn next_open_up(pixel: u32, g: u32, to: u32) -> u32 {
    if !memoized() {
        return g;
    }
    var c = g;
    var found = to + 1u;
    while c <= to && found > to {
        let shift = 2u * (c % MEMO_CELLS_PER_WORD);
        let bits = open_bits(atomicLoad(&verdicts[memo_word(pixel, c)])) >> shift;
        if bits != 0u {
            found = min(c + countTrailingZeros(bits) / 2u, to + 1u);
        }
        c = c - c % MEMO_CELLS_PER_WORD + MEMO_CELLS_PER_WORD;
    }
    return found;
}

// The last cell of to..=g (g >= to) not known cleared (NO_CELL when none); g itself if not
// memoized.
fn next_open_down(pixel: u32, g: u32, to: u32) -> u32 {
    if !memoized() {
        return g;
    }
    var c = g;
    var found = NO_CELL;
    var searching = true;
    while searching {
        let shift = 2u * (MEMO_CELLS_PER_WORD - 1u - c % MEMO_CELLS_PER_WORD);
        let bits = open_bits(atomicLoad(&verdicts[memo_word(pixel, c)])) << shift;
        let first = c - c % MEMO_CELLS_PER_WORD;
        if bits != 0u {
            let open = c - countLeadingZeros(bits) / 2u;
            if open >= to {
                found = open;
            }
            searching = false;
        } else {
            searching = first > 0u && first - 1u >= to;
        }
        c = first - 1u;
    }
    return found;
}

// Cell g of a walk toward cell `to`: whether it holds an obstacle point, and the nearest.
fn candidate(ray: ColumnRay, a: f32, b: f32, g: u32, to: u32, surface: u32, gx: u32, gy: u32) -> Found {
    let t = clamp(ray.t_star, max(near(g), a), min(far(g), b));
    let obstacle = in_workspace(ray.u * t) && (surface == g || confirmed(gx, gy, g, to));
    return Found(obstacle, t);
}

// The depth of the nearest obstacle point on the ray within [lo, hi]: walking outward from t*.
fn nearest_obstacle_depth(gx: u32, gy: u32, pixel: u32, ray: ColumnRay, lo: f32, hi: f32, start: f32) -> Found {
    let d_min = boundaries[0];
    let a = max(max(lo, start), d_min);
    let b = min(hi, boundaries[cfg.cells]);
    if !(a < b) {
        return Found(false, 0.0);
    }
    var surface = NO_CELL;
    if observed[pixel] != 0u && start >= d_min {
        surface = cell_of_depth_clamped(start);
    }
    let g_lo = cell_of_depth_clamped(a);
    let g_hi = cell_of_depth_clamped(b);
    let g_c = cell_of_depth_clamped(clamp(ray.t_star, a, b));
    // Cells known cleared are passed over (the surface is an obstacle whatever its verdict).
    var up = Found(false, 0.0);
    var g = g_c;
    while g <= g_hi && !up.found {
        if g != surface {
            g = next_open_up(pixel, g, g_hi);
        }
        if g <= g_hi {
            up = candidate(ray, a, b, g, g_hi, surface, gx, gy);
        }
        g += 1u;
    }
    var limit_down = infinity();
    if up.found {
        limit_down = up.t - ray.t_star;
    }
    var down = Found(false, 0.0);
    g = g_c;
    var walking = g > g_lo;
    while walking {
        g -= 1u;
        if g != surface {
            var open = next_open_down(pixel, g, g_lo);
            // The surface below is an obstacle whatever a verdict says.
            if surface != NO_CELL && surface >= g_lo && surface <= g && (open == NO_CELL || surface > open) {
                open = surface;
            }
            g = open;
        }
        walking = g != NO_CELL && ray.t_star - min(far(g), b) < limit_down;
        if walking {
            down = candidate(ray, a, b, g, g_lo, surface, gx, gy);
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
    return down;
}

// One principal pixel of a point's window: its nearest obstacle point within rho, if any.
fn evaluate_pixel(point: PointJob, gx: u32, gy: u32) -> PixelHit {
    let miss = PixelHit(false, 0.0, vec3<f32>(0.0));
    let limit = point.rho;
    let pixel = gy * cfg.principal.width + gx;
    let start = evidence_depth[pixel];
    if start >= point.p.z + limit {
        return miss;
    }
    let ray = column_ray(point.p, point.px, point.py, gx, gy);
    if ray.h2 >= limit * limit {
        return miss;
    }
    let reach = sqrt((limit * limit - ray.h2) / ray.uu);
    let lo = ray.t_star - reach;
    let hi = ray.t_star + reach;
    // Case i: free as far as the range goes.
    if start >= hi {
        return miss;
    }
    let f = nearest_obstacle_depth(gx, gy, pixel, ray, lo, hi, start);
    if !f.found {
        return miss;
    }
    let d = distance_at(ray, f.t);
    if d >= limit {
        return miss;
    }
    return PixelHit(true, d, ray.u * f.t);
}

// The CPU scan's order: TILE x TILE tiles row-major, pixels row-major inside.
fn scan_key(gx: u32, gy: u32) -> u32 {
    return ((gy / TILE) * cfg.tiles_x + gx / TILE) * (TILE * TILE) + (gy % TILE) * TILE + gx % TILE;
}

// Eq. (10), quantized so that sums do not depend on their order: round(v * SUM_SCALE), ties to
// even.
fn direction_fixed(p: vec3<f32>, o: vec3<f32>) -> vec3<i32> {
    let v = o - p;
    let l = sqrt(dot(v, v));
    var dir = vec3<f32>(0.0);
    if l > 0.0 {
        dir = v / l;
    }
    return vec3<i32>(round(dir * SUM_SCALE));
}

// Per invocation its pixel's hit: the point and distance (inf: none), the quantized
// direction, the scan key.
var<workgroup> wg_hit: array<vec4<f32>, WIN_PIXELS>;
var<workgroup> wg_dir: array<vec3<i32>, WIN_PIXELS>;
var<workgroup> wg_key: array<u32, WIN_PIXELS>;

// One workgroup per WIN x WIN block of a point's window that `tiles` lists, one invocation per
// pixel; one barrier, then the first invocation reduces the block in invocation order (barriers
// are what software adapters run slowly, so there is only the one).
@compute @workgroup_size(WIN, WIN)
fn query(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>, @builtin(local_invocation_id) lid: vec3<u32>, @builtin(local_invocation_index) li: u32) {
    cfg = params;
    let job = flat_workgroup(wid, nwg);
    var hit = PixelHit(false, 0.0, vec3<f32>(0.0));
    var key = NO_HIT;
    var p = vec3<f32>(0.0);
    if job < cfg.job_count {
        let point = points[tiles[job].x];
        p = point.p;
        let tile = tiles[job].y;
        let x0 = point.x0 + (tile % point.tiles_x) * WIN;
        let y0 = point.y0 + (tile / point.tiles_x) * WIN;
        let gx = x0 + lid.x;
        let gy = y0 + lid.y;
        if gx <= point.x1 && gy <= point.y1 {
            hit = evaluate_pixel(point, gx, gy);
            key = scan_key(gx, gy);
        }
    }
    wg_hit[li] = select(vec4<f32>(0.0, 0.0, 0.0, infinity()), vec4<f32>(hit.o, hit.d), hit.found);
    wg_dir[li] = select(vec3<i32>(0), direction_fixed(p, hit.o), hit.found);
    wg_key[li] = select(NO_HIT, key, hit.found);
    workgroupBarrier();
    if li == 0u && job < cfg.job_count {
        var best = INF_BITS;
        var nearest_key = NO_HIT;
        var count = 0u;
        var sum = vec3<i32>(0);
        var nearest = vec3<f32>(0.0);
        for (var k = 0u; k < WIN_PIXELS; k++) {
            let kk = wg_key[k];
            if kk != NO_HIT {
                count += 1u;
                sum += wg_dir[k];
                // The nearest, ties to the lowest scan key.
                let bits = bitcast<u32>(wg_hit[k].w);
                if bits < best || (bits == best && kk < nearest_key) {
                    best = bits;
                    nearest_key = kk;
                    nearest = wg_hit[k].xyz;
                }
            }
        }
        partials[job] = Accum(nearest, bitcast<f32>(best), vec3<f32>(sum) / SUM_SCALE, count, nearest_key, 0u, 0u, 0u);
    }
}
