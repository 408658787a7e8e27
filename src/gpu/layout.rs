//! The structs the GPU passes share, one Rust definition each (`#[repr(C)]`, [`bytemuck::Pod`]),
//! named like their WGSL twins in `shaders/layout.wgsl`; `tests/gpu.rs` checks sizes and member
//! offsets against naga's layout. The constants the shaders use go to WGSL through
//! [`prelude`], generated from the Rust values, never typed twice.

use bytemuck::{Pod, Zeroable};

use crate::query::frame_cache::TILE as SCAN_TILE;

/// Side of the window blocks a query workgroup covers (pixels); `WIN × WIN` invocations.
pub const WIN: u32 = 8;
/// Pixels (invocations) per query workgroup.
pub const WIN_PIXELS: u32 = WIN * WIN;
/// Invocations of the one-dimensional passes.
pub const WG_LINEAR: u32 = 64;
/// Side of the CPU scan's tiles (pixels): the order nearest-cell ties are broken in.
pub const TILE: u32 = SCAN_TILE as u32;
/// Cameras a rig may have on the GPU path (the size of [`EvidenceParams::cameras`]).
pub const MAX_CAMERAS: usize = 8;
/// Secondary cameras of such a rig (the size of [`QuerySecondaries::cameras`]).
pub const MAX_SECONDARIES: usize = MAX_CAMERAS - 1;
/// Cells per word of the query's per-frame verdict memo: 2 bits each (0 not judged, 1 cleared,
/// 3 confirmed), written at once so that a reader sees both.
pub const MEMO_CELLS_PER_WORD: u32 = 16;
pub const MEMO_CLEARED: u32 = 1;
pub const MEMO_CONFIRMED: u32 = 3;
/// Fixed-point scale of the direction sums, so that they do not depend on the order of the
/// terms: a block holds at most `WIN² = 64` unit terms, `64 × 2²² = 2²⁸` fits an `i32`.
pub const SUM_SCALE: f32 = (1u32 << 22) as f32;
/// Points closer than this to camera `k`'s plane (metres) are not seen by it (`src/map.rs`).
pub const MIN_DEPTH_K: f32 = crate::map::MIN_DEPTH_K as f32;
/// `SecondaryMap::may_see`'s margin, relative to the far depth (`src/map.rs`).
pub const VISIBLE_MARGIN: f32 = crate::map::VISIBLE_MARGIN as f32;
/// "No pixel" key and "no cell" index.
pub const NO_HIT: u32 = u32::MAX;
pub const NO_CELL: u32 = u32::MAX;
/// Bits of `+inf` in f32; distances compare as their bits (positive floats are ordered so).
pub const INF_BITS: u32 = 0x7f80_0000;
pub const KIND_INVALID: u32 = 0;
pub const KIND_SURFACE: u32 = 1;
pub const KIND_ROBOT: u32 = 2;
/// What a camera's robot words hold (`EvidenceCamera::has_robot`): nothing, the robot's entry
/// depth only, or its entry and exit depths.
pub const ROBOT_NONE: u32 = 0;
pub const ROBOT_ENTRY: u32 = 1;
pub const ROBOT_ENTRY_EXIT: u32 = 2;
pub const QUANTIZATION_UNIFORM: u32 = 0;
pub const QUANTIZATION_PROPORTIONAL: u32 = 1;
pub const CONFIRMATION_CONSERVATIVE: u32 = 0;
pub const CONFIRMATION_PRINTED: u32 = 1;
/// Side of the robot body pass's pixel tiles; `BODY_TILE × BODY_TILE` invocations.
pub const BODY_TILE: u32 = 16;
/// Hits a pixel keeps in the robot body pass; with more, its exit is its entry (safe).
pub const BODY_MAX_HITS: u32 = 16;
/// Growth of a run's footprint box (pixels) in `query.wgsl`'s `confirmed`: a cell's projected
/// corner, computed in f32 like the run's, strays from the run's box by a few roundings of
/// `2^-24` relative (about `1e-4` px in a 1000 px image); this is a hundred times that, and only
/// makes a run's test stricter.
pub const RUN_PAD_PX: f32 = 0.01;
/// Side of the square minima pass's workgroups (pixels); `MINIMA_TILE²` invocations.
pub const MINIMA_TILE: u32 = 8;
/// Most levels of square minima a secondary camera gets (squares up to 32 px a side): a
/// footprint test reads at most 4 squares when its rectangle's short side is within 64 px, and
/// each level costs a copy of the image in memory.
pub const MAX_MINIMA_LEVELS: u32 = 5;
/// Bytes the evidence buffer may take with its square minima: WebGPU's default
/// `max_storage_buffer_binding_size` (128 MiB), so that any device takes the rig; a rig with
/// more pixels gets fewer levels.
pub const MINIMA_BUDGET_BYTES: u64 = 128 << 20;

enum Value {
    U32(u32),
    F32(f32),
}

const CONSTANTS: &[(&str, Value)] = &[
    ("WIN", Value::U32(WIN)),
    ("WIN_PIXELS", Value::U32(WIN_PIXELS)),
    ("WG_LINEAR", Value::U32(WG_LINEAR)),
    ("TILE", Value::U32(TILE)),
    ("MAX_CAMERAS", Value::U32(MAX_CAMERAS as u32)),
    ("MAX_SECONDARIES", Value::U32(MAX_SECONDARIES as u32)),
    ("MEMO_CELLS_PER_WORD", Value::U32(MEMO_CELLS_PER_WORD)),
    ("MEMO_CLEARED", Value::U32(MEMO_CLEARED)),
    ("MEMO_CONFIRMED", Value::U32(MEMO_CONFIRMED)),
    ("SUM_SCALE", Value::F32(SUM_SCALE)),
    ("MIN_DEPTH_K", Value::F32(MIN_DEPTH_K)),
    ("VISIBLE_MARGIN", Value::F32(VISIBLE_MARGIN)),
    ("NO_HIT", Value::U32(NO_HIT)),
    ("NO_CELL", Value::U32(NO_CELL)),
    ("INF_BITS", Value::U32(INF_BITS)),
    ("KIND_INVALID", Value::U32(KIND_INVALID)),
    ("KIND_SURFACE", Value::U32(KIND_SURFACE)),
    ("KIND_ROBOT", Value::U32(KIND_ROBOT)),
    ("ROBOT_NONE", Value::U32(ROBOT_NONE)),
    ("ROBOT_ENTRY", Value::U32(ROBOT_ENTRY)),
    ("ROBOT_ENTRY_EXIT", Value::U32(ROBOT_ENTRY_EXIT)),
    ("QUANTIZATION_UNIFORM", Value::U32(QUANTIZATION_UNIFORM)),
    ("QUANTIZATION_PROPORTIONAL", Value::U32(QUANTIZATION_PROPORTIONAL)),
    ("CONFIRMATION_CONSERVATIVE", Value::U32(CONFIRMATION_CONSERVATIVE)),
    ("CONFIRMATION_PRINTED", Value::U32(CONFIRMATION_PRINTED)),
    ("BODY_TILE", Value::U32(BODY_TILE)),
    ("BODY_MAX_HITS", Value::U32(BODY_MAX_HITS)),
    ("RUN_PAD_PX", Value::F32(RUN_PAD_PX)),
    ("MINIMA_TILE", Value::U32(MINIMA_TILE)),
];

/// The shared structs, after the prelude in every pass.
pub const LAYOUT_WGSL: &str = include_str!("../../shaders/layout.wgsl");

/// `const` declarations of every constant the shaders use, from the Rust values.
pub fn prelude() -> String {
    let mut s = String::from("// Generated by src/gpu/layout.rs from the Rust constants.\n");
    for (name, value) in CONSTANTS {
        match value {
            Value::U32(v) => s.push_str(&format!("const {name}: u32 = {v}u;\n")),
            Value::F32(v) => s.push_str(&format!("const {name}: f32 = {v:?}f;\n")),
        }
    }
    s
}

/// The complete source of pass `name`: prelude, shared structs, the pass.
pub fn shader_source(name: &str) -> Option<String> {
    let shader = super::bindings::SHADERS.iter().find(|s| s.name == name)?;
    Some(format!("{}\n{LAYOUT_WGSL}\n{}", prelude(), shader.source))
}

/// WGSL `Pinhole`: the principal camera's intrinsics (pixels) and image size. Padded to 32
/// bytes: a struct member of a uniform is followed by a multiple of 16 bytes.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Pinhole {
    pub fx: f32,
    pub fy: f32,
    pub cx: f32,
    pub cy: f32,
    pub width: u32,
    pub height: u32,
    pub pad0: u32,
    pub pad1: u32,
}

impl From<&crate::camera::Intrinsics> for Pinhole {
    fn from(i: &crate::camera::Intrinsics) -> Self {
        Pinhole {
            fx: i.fx as f32,
            fy: i.fy as f32,
            cx: i.cx as f32,
            cy: i.cy as f32,
            width: i.width,
            height: i.height,
            pad0: 0,
            pad1: 0,
        }
    }
}

/// WGSL `MapParams`: one secondary camera's map build.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct MapParams {
    pub m0: [f32; 4],
    pub m1: [f32; 4],
    pub m2: [f32; 4],
    pub origin: [f32; 4],
    pub principal: Pinhole,
    pub k_width: u32,
    pub k_height: u32,
    pub d_min: f32,
    pub d_max: f32,
    pub corner_offset: u32,
    pub visible_offset: u32,
    pub pad0: u32,
    pub pad1: u32,
}

/// WGSL `Secondary`: a secondary camera as the query reads it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Secondary {
    pub origin: [f32; 4],
    pub width: u32,
    pub height: u32,
    pub corner_offset: u32,
    pub visible_offset: u32,
    pub free_offset: u32,
    /// Levels of the camera's square minima above the image (squares of side `2^k`,
    /// `k = 1..=levels`).
    pub levels: u32,
    pub pad0: u32,
    pub pad1: u32,
    /// Where level `k` starts in `evidence_depth`: `level_offset[k / 4][k % 4]` (level 0: the
    /// image, `free_offset`).
    pub level_offset: [[u32; 4]; 4],
}

impl Secondary {
    pub fn level_offset(&self, level: u32) -> u32 {
        self.level_offset[level as usize / 4][level as usize % 4]
    }
}

/// One secondary camera's part of one level of the square minima (`free_minima.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct MinimaCamera {
    pub src_offset: u32,
    pub dst_offset: u32,
    pub width: u32,
    pub height: u32,
    pub half: u32,
    pub pad0: u32,
    pub pad1: u32,
    pub pad2: u32,
}

/// One level of every secondary camera's square minima.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct MinimaLevel {
    pub cameras: [MinimaCamera; MAX_SECONDARIES],
    pub camera_count: u32,
    pub pad0: u32,
    pub pad1: u32,
    pub pad2: u32,
}

/// WGSL `QuerySecondaries`: every secondary camera of the rig, unused entries zero.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct QuerySecondaries {
    pub cameras: [Secondary; MAX_SECONDARIES],
}

/// The verdict memo's words per principal pixel for a grid of `cells` cells.
pub fn memo_words(cells: u32) -> u32 {
    cells.div_ceil(MEMO_CELLS_PER_WORD)
}

/// WGSL `EvidenceCamera`: a camera's slice of the frame buffers and its depth noise
/// `sigma(z) = noise_a + noise_b z^2` with `noise_k` sigmas allowed ([`crate::rig::DepthNoise`]).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct EvidenceCamera {
    pub pixel_offset: u32,
    pub pixel_count: u32,
    /// Metres per unit of a 16-bit frame: the host converts those before the upload.
    pub depth_scale: f32,
    pub has_robot: u32,
    pub noise_a: f32,
    pub noise_b: f32,
    pub noise_k: f32,
    /// Image width (pixels): the silhouette ring reads a pixel's neighbours.
    pub width: u32,
}

/// WGSL `EvidenceParams`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct EvidenceParams {
    pub cameras: [EvidenceCamera; MAX_CAMERAS],
    pub tolerance_abs: f32,
    pub tolerance_per_m2: f32,
    pub thickness: f32,
    pub shadow_free: u32,
    pub camera_count: u32,
    pub total_pixels: u32,
    pub pad0: u32,
    pub pad1: u32,
}

/// WGSL `QueryParams`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct QueryParams {
    pub rot0: [f32; 4],
    pub rot1: [f32; 4],
    pub rot2: [f32; 4],
    pub trans: [f32; 4],
    pub ws_min: [f32; 4],
    pub ws_max: [f32; 4],
    pub principal: Pinhole,
    pub cells: u32,
    pub secondary_count: u32,
    pub d_min: f32,
    pub d_max: f32,
    pub delta_d: f32,
    pub log_q: f32,
    pub quantization: u32,
    pub confirmation: u32,
    pub principal_only: u32,
    pub mode: u32,
    pub workspace: u32,
    pub job_count: u32,
    pub point_count: u32,
    pub tiles_x: u32,
    /// Bit `s`: ignore the `s`-th secondary camera.
    pub disabled_secondaries: u32,
    pub pad0: u32,
}

/// WGSL `PointJob`: a control point in the principal frame (metres), its projection (pixels)
/// and its window `x0..=x1`, `y0..=y1`, cut into `tiles_x` columns of `WIN × WIN` tiles.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct PointJob {
    pub p: [f32; 3],
    pub rho: f32,
    pub px: f32,
    pub py: f32,
    pub job_offset: u32,
    pub jobs: u32,
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
    pub tiles_x: u32,
    pub pad0: u32,
    pub pad1: u32,
    pub pad2: u32,
}

/// WGSL `Accum`: eq. (11)'s accumulators of a tile or a point (principal frame, metres).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Accum {
    pub nearest: [f32; 3],
    /// `+inf` when `count == 0`.
    pub best: f32,
    pub sum: [f32; 3],
    pub count: u32,
    pub key: u32,
    pub pad0: u32,
    pub pad1: u32,
    pub pad2: u32,
}

impl Accum {
    /// Poison: every bit set (NaN floats, `u32::MAX` counts), so an unwritten result fails.
    pub const POISON: Accum = Accum {
        nearest: [f32::from_bits(u32::MAX); 3],
        best: f32::from_bits(u32::MAX),
        sum: [f32::from_bits(u32::MAX); 3],
        count: u32::MAX,
        key: u32::MAX,
        pad0: u32::MAX,
        pad1: u32::MAX,
        pad2: u32::MAX,
    };
}

/// WGSL `BodyParams`: one camera's robot body pass. `near` and `touch` are
/// [`crate::robot::body::NEAR_M`] and [`crate::robot::body::TOUCH_M`] (metres).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct BodyParams {
    pub width: u32,
    pub height: u32,
    pub tiles_x: u32,
    pub tiles_y: u32,
    pub near: f32,
    pub touch: f32,
    pub pad0: u32,
    pub pad1: u32,
}

/// WGSL `BodyTriangle`: a triangle set up on the host (`robot::body`), in f32. Edge `i`'s function
/// in a tile is `e_i = a[i] x + (b[i] y + c_i)` at pixel `(x, y)` of the tile, positive inside,
/// `c_i` from the tile's [`BodyTileEntry`]; `a[3]` is `|det|` (`z = det / (e0 + e1 + e2)`);
/// facing +1 entry, -1 exit, 0 open surface; tie bit `i` for a top-left edge `i`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct BodyTriangle {
    pub a: [f32; 4],
    pub b: [f32; 4],
    pub facing: i32,
    pub ties: u32,
    pub pad0: u32,
    pub pad1: u32,
}

/// WGSL `BodyTileEntry`: a triangle in a tile and its edge functions at the tile's first pixel,
/// computed in f64 on the host (relative to the tile, f32 keeps them precise; from exactly
/// negated values for the two triangles of an edge, they stay exactly opposite).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct BodyTileEntry {
    pub c: [f32; 3],
    pub triangle: u32,
}
