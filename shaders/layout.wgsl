// Structs shared by the passes. Each has one Rust definition in src/gpu/layout.rs (same name, same
// members); tests/gpu.rs checks sizes and offsets with naga. Constants come from the prelude that
// src/gpu/layout.rs generates in front of this file.

// The principal camera's intrinsics (pixels) and image size.
struct Pinhole {
    fx: f32,
    fy: f32,
    cx: f32,
    cy: f32,
    width: u32,
    height: u32,
    pad0: u32,
    pad1: u32,
}

// One secondary camera's part of the map build (uniform).
struct MapParams {
    // Columns of K_k R_kp: a corner's ray `u` (z = 1, principal frame) lands at `a = M u`.
    m0: vec4<f32>,
    m1: vec4<f32>,
    m2: vec4<f32>,
    // `b = K_k t_kp`: the principal camera's centre in camera k's homogeneous image coordinates.
    origin: vec4<f32>,
    principal: Pinhole,
    k_width: u32,
    k_height: u32,
    d_min: f32,
    d_max: f32,
    corner_offset: u32,
    visible_offset: u32,
    pad0: u32,
    pad1: u32,
}

// What the query needs of one secondary camera.
struct Secondary {
    origin: vec4<f32>,
    width: u32,
    height: u32,
    corner_offset: u32,
    visible_offset: u32,
    free_offset: u32,
    // Levels of its square minima above the image (free_minima.wgsl): squares of side 2^k,
    // k = 1..=levels.
    levels: u32,
    pad0: u32,
    pad1: u32,
    // Where level k starts in evidence_depth: level_offset[k / 4][k % 4]; level 0 is the image
    // itself (free_offset).
    level_offset: array<vec4<u32>, 4>,
}

// One secondary camera's part of level k of the square minima: each pixel the minimum of 4
// values of level k - 1 (at src_offset) half = 2^(k-1) apart, written at dst_offset; width x
// height pixels at every level, width 0 for a camera without this level.
struct MinimaCamera {
    src_offset: u32,
    dst_offset: u32,
    width: u32,
    height: u32,
    half: u32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
}

// One level of every secondary camera's square minima (storage: a buffer per level).
struct MinimaLevel {
    cameras: array<MinimaCamera, MAX_SECONDARIES>,
    camera_count: u32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
}

// One camera's slice of the frame buffers (global pixel index space) and its depth noise
// sigma(z) = noise_a + noise_b z^2, noise_k sigmas allowed.
struct EvidenceCamera {
    pixel_offset: u32,
    pixel_count: u32,
    depth_scale: f32,
    has_robot: u32,
    noise_a: f32,
    noise_b: f32,
    noise_k: f32,
    width: u32,
}

struct EvidenceParams {
    cameras: array<EvidenceCamera, MAX_CAMERAS>,
    tolerance_abs: f32,
    tolerance_per_m2: f32,
    thickness: f32,
    shadow_free: u32,
    camera_count: u32,
    total_pixels: u32,
    pad0: u32,
    pad1: u32,
}

// The secondary cameras as the query reads them (uniform), rig order, principal excluded.
struct QuerySecondaries {
    cameras: array<Secondary, MAX_SECONDARIES>,
}

// The query's constants for one cycle (uniform). Principal camera frame, metres.
struct QueryParams {
    // world_from_principal: rotation columns and translation.
    rot0: vec4<f32>,
    rot1: vec4<f32>,
    rot2: vec4<f32>,
    trans: vec4<f32>,
    // The workspace grown by the largest cell's diameter (world frame).
    ws_min: vec4<f32>,
    ws_max: vec4<f32>,
    principal: Pinhole,
    cells: u32,
    secondary_count: u32,
    d_min: f32,
    d_max: f32,
    delta_d: f32,
    log_q: f32,
    quantization: u32,
    confirmation: u32,
    principal_only: u32,
    mode: u32,
    workspace: u32,
    job_count: u32,
    point_count: u32,
    tiles_x: u32,
    // Bit s: ignore the s-th secondary camera.
    disabled_secondaries: u32,
    pad0: u32,
}

// A control point as the query sees it: principal frame, its projection and its window, whose
// WIN x WIN tiles are the jobs `job_offset .. job_offset + jobs`.
struct PointJob {
    p: vec3<f32>,
    rho: f32,
    px: f32,
    py: f32,
    job_offset: u32,
    jobs: u32,
    x0: u32,
    y0: u32,
    x1: u32,
    y1: u32,
    tiles_x: u32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
}

// Eq. (11)'s accumulators over a tile (partials) or a point (after query_reduce): the nearest
// obstacle point, its distance (+inf when none), the sum of unit directions, the count, and the
// scan-order key of the nearest pixel (ties go to the lowest key, as the CPU scan's first).
struct Accum {
    nearest: vec3<f32>,
    best: f32,
    sum: vec3<f32>,
    count: u32,
    key: u32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
}

// Workgroups are laid out 2D when one dimension is not enough.
fn flat_workgroup(wid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return wid.x + wid.y * nwg.x;
}

fn infinity() -> f32 {
    return bitcast<f32>(INF_BITS);
}

// One camera's robot body pass (uniform).
struct BodyParams {
    width: u32,
    height: u32,
    tiles_x: u32,
    tiles_y: u32,
    near: f32,
    touch: f32,
    pad0: u32,
    pad1: u32,
}

// A triangle set up on the host: edge i's function in a tile is e_i = a[i] x + (b[i] y + c_i) at
// pixel (x, y) of the tile (c_i from the tile entry), positive inside; a.w = |det|
// (z = det / (e0 + e1 + e2)); facing +1 entry, -1 exit, 0 open surface; tie bit i: top-left edge.
struct BodyTriangle {
    a: vec4<f32>,
    b: vec4<f32>,
    facing: i32,
    ties: u32,
    pad0: u32,
    pad1: u32,
}

// A triangle in a tile: its edge functions at the tile's first pixel.
struct BodyTileEntry {
    c: vec3<f32>,
    triangle: u32,
}
