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
/// Boxes narrower than this (pixels) are scanned without computing each row's span.
const NARROW_PX: i32 = 4;

/// Per pixel (row-major), camera-frame depths (metres) where the pixel's ray enters the robot and
/// where it leaves the first stretch inside it; 0 where the ray misses the robot. `exit >= entry`.
/// Read-only outside the renderers: a [`BodyRenderer`] rendering into an image it rendered before
/// clears only what it wrote then, which holds because nothing else writes the depths.
#[derive(Clone, Debug, Default)]
pub struct BodyImage {
    pub width: u32,
    pub height: u32,
    entry: Vec<f32>,
    exit: Vec<f32>,
    /// Per row, the columns `[lo, hi)` that may be non-zero; empty when not known (clear all).
    written: Vec<[u32; 2]>,
}

impl PartialEq for BodyImage {
    /// The same size and depths; what the renderer knows of them does not count.
    fn eq(&self, o: &Self) -> bool {
        (self.width, self.height) == (o.width, o.height) && self.entry == o.entry && self.exit == o.exit
    }
}

impl BodyImage {
    /// An image from its depths (row-major, `width * height` each).
    pub(crate) fn from_parts(width: u32, height: u32, entry: Vec<f32>, exit: Vec<f32>) -> BodyImage {
        debug_assert!(entry.len() == width as usize * height as usize && exit.len() == entry.len());
        BodyImage { width, height, entry, exit, written: Vec::new() }
    }

    /// Where each pixel's ray enters the robot (metres, 0: misses it).
    pub fn entry(&self) -> &[f32] {
        &self.entry
    }

    /// Where each pixel's ray leaves the first stretch inside the robot (metres, 0: misses it).
    pub fn exit(&self) -> &[f32] {
        &self.exit
    }

    /// `(width, height, entry, exit)`.
    pub fn into_parts(self) -> (u32, u32, Vec<f32>, Vec<f32>) {
        (self.width, self.height, self.entry, self.exit)
    }
}

/// One ray-triangle crossing: depth (metres), +1 entry, -1 exit, 0 surface of an open shell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub z: f64,
    pub facing: i32,
}

/// The stretch a pixel's hits give, `(entry, exit)`, hits sorted by [`hit_order`].
#[inline]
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

/// `hit_order(a, b) == Greater` for the renderer's hits, whose depths are finite and positive
/// (where `total_cmp` is `>`).
#[inline(always)]
fn after(a: &Hit, b: &Hit) -> bool {
    a.z > b.z || (a.z == b.z && b.facing > a.facing)
}

/// Sorts the renderer's hits by [`hit_order`]; a pixel has a few.
fn insertion_sort(hits: &mut [Hit]) {
    for i in 1..hits.len() {
        let h = hits[i];
        let mut j = i;
        while j > 0 && after(&hits[j - 1], &h) {
            hits[j] = hits[j - 1];
            j -= 1;
        }
        hits[j] = h;
    }
}

/// The robot's body as `camera` sees it, on every available core (up to 8), in a new image.
/// [`BodyRenderer`] keeps its buffers and the image from one frame to the next.
pub fn render_body(robot: &PosedRobot, camera: &Camera) -> BodyImage {
    let mut image = BodyImage::default();
    BodyRenderer::new().render(robot, camera, &mut image);
    image
}

/// The robot's body as each camera sees it, on every available core (up to 8): the cameras at
/// once, each on its share of the threads ([`BodyRenderer::render_cameras`]).
pub fn render_bodies(robot: &PosedRobot, cameras: &[Camera]) -> Vec<BodyImage> {
    let mut images = vec![BodyImage::default(); cameras.len()];
    BodyRenderer::new().render_cameras(robot, cameras, &mut images);
    images
}

/// [`render_body`] on `threads` threads; the result does not depend on their number.
pub fn render_body_with_threads(robot: &PosedRobot, camera: &Camera, threads: usize) -> BodyImage {
    let mut image = BodyImage::default();
    BodyRenderer::with_threads(threads).render(robot, camera, &mut image);
    image
}

/// Renders bodies, keeping its working buffers between calls (none grows per pixel of the image;
/// a band's scratch has one counter per pixel of the band).
#[derive(Debug)]
pub struct BodyRenderer {
    threads: usize,
    vertices: Vec<Vertex>,
    /// Per thread, per band of rows, the hits its triangles gave.
    buckets: Vec<Vec<Band>>,
    scratch: Vec<BandScratch>,
    /// One renderer per camera rendered at once by [`BodyRenderer::render_cameras`].
    per_camera: Vec<BodyRenderer>,
}

/// A hit in a band: depth, `row in band << ROW_SHIFT | column`, facing.
#[derive(Clone, Copy, Debug)]
struct BandHit {
    z: f64,
    key: u32,
    facing: i32,
}

const ROW_SHIFT: u32 = 28;

impl Default for BodyRenderer {
    fn default() -> Self {
        BodyRenderer::new()
    }
}

impl BodyRenderer {
    /// On every available core, up to 8.
    pub fn new() -> BodyRenderer {
        BodyRenderer::with_threads(std::thread::available_parallelism().map_or(1, |n| n.get()).min(8))
    }

    /// On `threads` threads (1 to 64).
    pub fn with_threads(threads: usize) -> BodyRenderer {
        let threads = threads.clamp(1, 64);
        BodyRenderer {
            threads,
            vertices: Vec::new(),
            buckets: vec![Vec::new(); threads],
            scratch: (0..threads).map(|_| BandScratch::default()).collect(),
            per_camera: Vec::new(),
        }
    }

    /// Writes the robot's body as each of `cameras` sees it into the matching `images` (one per
    /// camera). Cameras render at once, each on its share of the threads: a camera alone on a
    /// thread needs no hand-over between the phases, which costs more than it saves at 640x480.
    /// The images are those [`BodyRenderer::render`] gives, whatever the thread count.
    pub fn render_cameras(&mut self, robot: &PosedRobot, cameras: &[Camera], images: &mut [BodyImage]) {
        assert_eq!(cameras.len(), images.len(), "one image per camera");
        let at_once = cameras.len().min(self.threads);
        if at_once <= 1 {
            for (camera, image) in cameras.iter().zip(images) {
                self.render(robot, camera, image);
            }
            return;
        }
        let share = self.threads / at_once;
        if self.per_camera.len() != at_once || self.per_camera[0].threads != share {
            self.per_camera = (0..at_once).map(|_| BodyRenderer::with_threads(share)).collect();
        }
        let mut jobs: Vec<Vec<(&Camera, &mut BodyImage)>> = (0..at_once).map(|_| Vec::new()).collect();
        for (i, job) in cameras.iter().zip(images).enumerate() {
            jobs[i % at_once].push(job);
        }
        std::thread::scope(|s| {
            let mut work = self.per_camera.iter_mut().zip(jobs);
            let (mine, my_jobs) = work.next().expect("two renderers or more");
            for (renderer, jobs) in work {
                s.spawn(move || jobs.into_iter().for_each(|(camera, image)| renderer.render(robot, camera, image)));
            }
            my_jobs.into_iter().for_each(|(camera, image)| mine.render(robot, camera, image));
        });
    }

    /// Writes the robot's body as `camera` sees it into `image`, resized to the camera's.
    /// Images up to 2^28 pixels wide.
    pub fn render(&mut self, robot: &PosedRobot, camera: &Camera, image: &mut BodyImage) {
        let k = &camera.intrinsics;
        let (width, height) = (k.width as usize, k.height as usize);
        // What the last render wrote is known only in an image of this size that it made.
        let known = image.written.len() == height && (image.width, image.height) == (k.width, k.height);
        let mut written = std::mem::take(&mut image.written);
        if !known {
            written.clear();
        }
        written.resize(height, [0, width as u32]);
        image.width = k.width;
        image.height = k.height;
        image.entry.resize(width * height, 0.0);
        image.exit.resize(width * height, 0.0);
        if width == 0 || height == 0 {
            return;
        }
        assert!(width < 1 << ROW_SHIFT, "an image {width} pixels wide");
        let threads = self.threads;
        let bands = height.div_ceil(BAND_ROWS);

        // Every vertex in the camera frame and on the image, once.
        let camera_from_world = camera.world_from_camera.inverse();
        let (positions, indices) = robot.indexed();
        self.vertices.resize(positions.len(), Vertex { p: DVec3::ZERO, uv: [0.0; 2] });
        let parallel = threads > 1 && positions.len() >= PARALLEL_MIN;
        let chunk = positions.len().div_ceil(if parallel { threads } else { 1 }).max(1);
        let transform = |out: &mut [Vertex], input: &[[f32; 3]]| {
            for (v, p) in out.iter_mut().zip(input) {
                *v = Vertex::new(camera_from_world.transform_point(DVec3::from_array(p.map(f64::from))), k);
            }
        };
        std::thread::scope(|s| {
            let mut parts = self.vertices.chunks_mut(chunk).zip(positions.chunks(chunk));
            let first = parts.next();
            for (out, input) in parts {
                s.spawn(move || transform(out, input));
            }
            if let Some((out, input)) = first {
                transform(out, input);
            }
        });

        // Each chunk of triangles set up and rasterized, its hits bucketed by band.
        let closed = robot.triangle_closed();
        let vertices = &self.vertices;
        let parallel = threads > 1 && indices.len() >= PARALLEL_MIN;
        let chunk = indices.len().div_ceil(if parallel { threads } else { 1 }).max(1);
        let rasterize = |buckets: &mut Vec<Band>, start: usize| {
            buckets.resize(bands, Band::default());
            buckets.iter_mut().for_each(|b| b.len = 0);
            let range = start..(start + chunk).min(indices.len());
            raster_chunk(&indices[range.clone()], &closed[range], vertices, k, buckets);
        };
        std::thread::scope(|s| {
            let mut parts = self.buckets.iter_mut().enumerate();
            let (_, first) = parts.next().expect("one bucket list per thread");
            for (c, buckets) in parts {
                if c * chunk < indices.len() {
                    s.spawn(move || rasterize(buckets, c * chunk));
                } else {
                    buckets.iter_mut().for_each(|b| b.len = 0);
                }
            }
            rasterize(first, 0);
        });

        // Bands in parallel, each cleared and resolved by whichever thread takes it.
        let buckets = &self.buckets;
        let hits: usize = buckets.iter().flatten().map(|b| b.len).sum();
        let work = Mutex::new(
            image
                .entry
                .chunks_mut(BAND_ROWS * width)
                .zip(image.exit.chunks_mut(BAND_ROWS * width))
                .zip(written.chunks_mut(BAND_ROWS))
                .enumerate(),
        );
        let resolve = &|scratch: &mut BandScratch| loop {
            let next = work.lock().expect("band queue").next();
            let Some((band, ((entry, exit), written))) = next else { break };
            // Only the columns the last render may have written are cleared.
            for (r, span) in written.iter_mut().enumerate() {
                let row = r * width..(r + 1) * width;
                let (lo, hi) = (span[0] as usize, span[1] as usize);
                if lo < hi {
                    entry[row.clone()][lo..hi].fill(0.0);
                    exit[row][lo..hi].fill(0.0);
                }
                *span = [0, 0];
            }
            let mut lists = [&[][..]; 64];
            let mut n = 0;
            for list in buckets.iter().filter_map(|b| b.get(band)).map(Band::hits).filter(|l| !l.is_empty()) {
                lists[n] = list;
                n += 1;
            }
            resolve_band(&lists[..n], width, entry, exit, written, scratch);
        };
        let helpers = if hits >= PARALLEL_MIN { threads.min(bands) - 1 } else { 0 };
        std::thread::scope(|s| {
            let mut scratch = self.scratch.iter_mut();
            let mine = scratch.next().expect("one scratch per thread");
            for other in scratch.take(helpers) {
                s.spawn(move || resolve(other));
            }
            resolve(mine);
        });
        image.written = written;
    }
}

/// Sets up and rasterizes `indices`' triangles into `buckets` (one per band). Kept out of line:
/// everything it calls is inlined into one loop.
#[inline(never)]
fn raster_chunk(indices: &[[u32; 3]], closed: &[bool], vertices: &[Vertex], k: &Intrinsics, buckets: &mut [Band]) {
    for (tri, &closed) in indices.iter().zip(closed) {
        let Some(t) = setup_triangle(tri.map(|v| &vertices[v as usize]), closed, k) else {
            continue;
        };
        raster_triangle(&t, buckets);
    }
}

/// Appends the triangle's hits to the bands of its rows.
#[inline(always)]
fn raster_triangle(t: &Setup, buckets: &mut [Band]) {
    for row in t.v0 as usize..=t.v1 as usize {
        let Some((lo, hi)) = row_span(t, row) else { continue };
        let band = &mut buckets[row / BAND_ROWS];
        let high = ((row % BAND_ROWS) as u32) << ROW_SHIFT;
        // Room for every column tested (and the pair's spare one): each is written, and kept only
        // where it hit, without a branch per pixel.
        let need = band.len + hi - lo + 2;
        if band.hits.len() < need {
            band.hits.resize(need.max(2 * band.hits.len()).max(256), BandHit { z: 0.0, key: 0, facing: 0 });
        }
        let (hits, len) = (&mut band.hits, &mut band.len);
        scan(t, row, lo, hi, |u, z, ok| {
            hits[*len] = BandHit { z, key: high | u as u32, facing: t.facing };
            *len += ok as usize;
        });
    }
}

/// A band's hits: the first `len` of `hits` (the rest is room, written over).
#[derive(Clone, Debug, Default)]
struct Band {
    hits: Vec<BandHit>,
    len: usize,
}

impl Band {
    fn hits(&self) -> &[BandHit] {
        &self.hits[..self.len]
    }
}

/// Below this many items a phase runs on the calling thread alone: spawning costs more.
const PARALLEL_MIN: usize = 4096;

/// A vertex in the camera frame (metres) and, in front of the near plane, on the image (pixels).
#[derive(Clone, Copy, Debug)]
struct Vertex {
    p: DVec3,
    uv: [f64; 2],
}

impl Vertex {
    fn new(p: DVec3, k: &Intrinsics) -> Vertex {
        Vertex { p, uv: [k.fx * p.x / p.z + k.cx, k.fy * p.y / p.z + k.cy] }
    }

    fn in_front(&self) -> bool {
        self.p.z >= NEAR_M
    }
}

/// A triangle ready to rasterize: edge functions `a u + b v + c`, positive inside (multiplied by
/// the sign of `det`), the tie rule per edge, `|det|`, its facing and its pixel box (inclusive).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Setup {
    pub(crate) edges: [[f64; 3]; 3],
    /// Per edge with `a != 0`, where it crosses row `v`: `u = p v + q`.
    crossing: [[f64; 2]; 3],
    pub(crate) tie: [bool; 3],
    pub(crate) det: f64,
    pub(crate) facing: i32,
    pub(crate) u0: i32,
    pub(crate) u1: i32,
    pub(crate) v0: i32,
    pub(crate) v1: i32,
}

/// Every triangle of `robot` that can cover a pixel centre of `camera`, set up, in triangle
/// order (one thread): the GPU pass's host input.
pub(crate) fn camera_setups(robot: &PosedRobot, camera: &Camera) -> Vec<Setup> {
    let k = &camera.intrinsics;
    let camera_from_world = camera.world_from_camera.inverse();
    let (positions, indices) = robot.indexed();
    let vertices: Vec<Vertex> = positions
        .iter()
        .map(|p| Vertex::new(camera_from_world.transform_point(DVec3::from_array(p.map(f64::from))), k))
        .collect();
    let closed = robot.triangle_closed();
    (0..indices.len()).filter_map(|i| setup_triangle(indices[i].map(|v| &vertices[v as usize]), closed[i], k)).collect()
}

/// `p x q` computed from the lexicographically smaller endpoint, so that the edge's two
/// triangles get exactly opposite values.
fn edge_normal(p: DVec3, q: DVec3) -> DVec3 {
    let less = (p.x, p.y, p.z) < (q.x, q.y, q.z);
    if less { p.cross(q) } else { -q.cross(p) }
}

#[inline(always)]
fn setup_triangle(v: [&Vertex; 3], closed: bool, k: &Intrinsics) -> Option<Setup> {
    let (u0, u1, v0, v1) = pixel_box(v, k)?;
    let p = v.map(|v| v.p);
    let m = [edge_normal(p[0], p[1]), edge_normal(p[1], p[2]), edge_normal(p[2], p[0])];
    let det = p[0].dot(m[1]);
    if !(det != 0.0 && det.is_finite()) {
        return None;
    }
    let s = det.signum();
    let inv_f = [1.0 / k.fx, 1.0 / k.fy];
    let mut edges = [[0.0; 3]; 3];
    let mut tie = [false; 3];
    for i in 0..3 {
        let (a, b) = (m[i].x * inv_f[0], m[i].y * inv_f[1]);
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
    let crossing = if u1 - u0 >= NARROW_PX {
        edges.map(|[a, b, c]| if a == 0.0 { [0.0; 2] } else { [-b / a, -c / a] })
    } else {
        [[0.0; 2]; 3]
    };
    Some(Setup { edges, crossing, tie, det: det.abs(), facing, u0, u1, v0, v1 })
}

/// The pixel centres (inclusive, on the image) that the part of the triangle at `z >= NEAR_M`
/// can cover: its clipped polygon's projection, widened by a hair for rounding.
#[inline(always)]
fn pixel_box(v: [&Vertex; 3], k: &Intrinsics) -> Option<(i32, i32, i32, i32)> {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    let mut add = |uv: [f64; 2]| {
        for a in 0..2 {
            lo[a] = lo[a].min(uv[a]);
            hi[a] = hi[a].max(uv[a]);
        }
    };
    if v.iter().all(|v| v.in_front()) {
        v.iter().for_each(|v| add(v.uv));
    } else {
        for i in 0..3 {
            let (a, b) = (v[i], v[(i + 1) % 3]);
            if a.in_front() {
                add(a.uv);
            }
            if a.in_front() != b.in_front() {
                let (a, b) = (a.p, b.p);
                let t = (NEAR_M - a.z) / (b.z - a.z);
                let q = DVec3::new(a.x + t * (b.x - a.x), a.y + t * (b.y - a.y), NEAR_M);
                add(Vertex::new(q, k).uv);
            }
        }
    }
    if !(lo[0] <= hi[0] && lo[1] <= hi[1]) {
        return None; // no vertex in front, or a NaN
    }
    const MARGIN: f64 = 1e-6;
    let (w, h) = (k.width as f64, k.height as f64);
    let u0 = ceil((lo[0] - MARGIN).clamp(0.0, w));
    let v0 = ceil((lo[1] - MARGIN).clamp(0.0, h));
    let u1 = floor((hi[0] + MARGIN).clamp(-1.0, w - 1.0));
    let v1 = floor((hi[1] + MARGIN).clamp(-1.0, h - 1.0));
    (u0 <= u1 && v0 <= v1).then_some((u0, u1, v0, v1))
}

/// `x.floor()` and `x.ceil()` for `|x| < 2^31` without a library call (x86-64's baseline has no
/// rounding instruction).
fn floor(x: f64) -> i32 {
    let t = x as i32;
    if (t as f64) > x { t - 1 } else { t }
}

fn ceil(x: f64) -> i32 {
    let t = x as i32;
    if (t as f64) < x { t + 1 } else { t }
}

#[derive(Debug, Default)]
struct BandScratch {
    sorted: Vec<Hit>,
    /// One per pixel of a band (`BAND_ROWS` rows of the image), 0 between bands.
    slots: Vec<u32>,
}

/// Sorts a band's hits (from each thread's list) by pixel, counting sort over the columns each
/// row was hit in, and resolves each pixel's stretch; `written` gets each row's columns hit.
fn resolve_band(
    lists: &[&[BandHit]],
    width: usize,
    entry: &mut [f32],
    exit: &mut [f32],
    written: &mut [[u32; 2]],
    scratch: &mut BandScratch,
) {
    const COLUMN: u32 = (1 << ROW_SHIFT) - 1;
    let rows = entry.len() / width;
    // Per pixel of the band, its hit count, then where its hits start, then where they end; all
    // 0 again on return.
    let slots = &mut scratch.slots;
    if slots.len() < BAND_ROWS * width {
        slots.clear();
        slots.resize(BAND_ROWS * width, 0);
    }
    let mut row_lo = [usize::MAX; BAND_ROWS];
    let mut row_hi = [0; BAND_ROWS];
    let mut count = 0;
    for l in lists {
        for h in l.iter() {
            let (r, u) = ((h.key >> ROW_SHIFT) as usize, (h.key & COLUMN) as usize);
            row_lo[r] = row_lo[r].min(u);
            row_hi[r] = row_hi[r].max(u);
            slots[r * width + u] += 1;
        }
        count += l.len();
    }
    if count == 0 {
        return;
    }
    let mut total = 0;
    for r in 0..rows {
        if row_lo[r] <= row_hi[r] {
            written[r] = [row_lo[r] as u32, (row_hi[r] + 1) as u32];
            for slot in &mut slots[r * width + row_lo[r]..=r * width + row_hi[r]] {
                let n = *slot;
                *slot = total;
                total += n;
            }
        }
    }
    let sorted = &mut scratch.sorted;
    sorted.clear();
    sorted.resize(count, Hit { z: 0.0, facing: 0 });
    for l in lists {
        for h in l.iter() {
            let slot = &mut slots[(h.key >> ROW_SHIFT) as usize * width + (h.key & COLUMN) as usize];
            sorted[*slot as usize] = Hit { z: h.z, facing: h.facing };
            *slot += 1;
        }
    }
    let mut start = 0;
    for r in 0..rows {
        if row_lo[r] > row_hi[r] {
            continue;
        }
        let first = r * width + row_lo[r];
        for (i, slot) in slots[first..=r * width + row_hi[r]].iter_mut().enumerate() {
            let stop = *slot as usize;
            *slot = 0;
            if stop == start {
                continue;
            }
            let pixel_hits = &mut sorted[start..stop];
            insertion_sort(pixel_hits);
            let (z_in, z_out) = resolve_stretch(pixel_hits);
            start = stop;
            entry[first + i] = z_in as f32;
            exit[first + i] = z_out as f32;
        }
    }
}

/// Calls `hit(u, z)` for every pixel centre of `row` inside the triangle with `z > NEAR_M`, in
/// increasing `u`.
#[cfg(test)]
fn rasterize_row(t: &Setup, row: usize, mut hit: impl FnMut(usize, f64)) {
    if let Some((lo, hi)) = row_span(t, row) {
        scan(t, row, lo, hi, |u, z, ok| {
            if ok {
                hit(u, z)
            }
        });
    }
}

/// Row `row`'s edge functions at `u = 0`: `b v + c`.
#[inline(always)]
fn row_values(t: &Setup, row: usize) -> [f64; 3] {
    let v = row as f64;
    t.edges.map(|[_, b, c]| b * v + c)
}

/// The columns of `row` to test, `lo..=hi`.
#[inline(always)]
fn row_span(t: &Setup, row: usize) -> Option<(usize, usize)> {
    let v = row as f64;
    // The span where every edge function can be >= 0, widened for rounding; each pixel is then
    // tested exactly. A narrow box is scanned whole.
    let (mut lo, mut hi) = (t.u0, t.u1);
    if t.u1 - t.u0 >= NARROW_PX {
        let rv = row_values(t, row);
        let (mut lo_f, mut hi_f) = (t.u0 as f64, t.u1 as f64);
        for ((edge, &r), [p, q]) in t.edges.iter().zip(&rv).zip(t.crossing) {
            let a = edge[0];
            if a == 0.0 {
                if r < 0.0 {
                    return None;
                }
                continue;
            }
            let bound = p * v + q;
            let slack = 1e-6 * (1.0 + bound.abs());
            if a > 0.0 {
                lo_f = lo_f.max(bound - slack);
            } else {
                hi_f = hi_f.min(bound + slack);
            }
        }
        if !(lo_f <= hi_f) {
            return None;
        }
        (lo, hi) = (ceil(lo_f), floor(hi_f));
    }
    (lo <= hi).then_some((lo as usize, hi as usize))
}

/// Calls `hit(u, z, ok)` for every column `u` of `lo..=hi`, and for `hi + 1` where that makes a
/// pair, in increasing `u`: `ok` where the pixel centre is inside the triangle (every edge
/// function positive, or 0 on a tie edge) with `z > NEAR_M` (and finite), `z = det / sum`.
/// Two pixels at a time with SSE2 (in every x86-64), with the same operations in the same order
/// per pixel as [`scan_scalar`], so the same bits; a branch per pixel costs more than the
/// arithmetic here.
#[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
#[allow(unsafe_code, reason = "SSE2 arithmetic intrinsics; no memory is read or written")]
#[inline(always)]
fn scan(t: &Setup, row: usize, lo: usize, hi: usize, mut hit: impl FnMut(usize, f64, bool)) {
    use std::arch::x86_64::*;
    // SAFETY: these intrinsics need SSE2 alone, which the cfg above says the target has; none
    // reads or writes memory.
    unsafe {
        let zero = _mm_setzero_pd();
        let all = _mm_castsi128_pd(_mm_set1_epi32(-1));
        let a = t.edges.map(|e| _mm_set1_pd(e[0]));
        // Each edge's row value on its own (not through an array in memory: loading two of them
        // as one vector would wait on the stores).
        let v = row as f64;
        let r = [0, 1, 2].map(|i| _mm_set1_pd(t.edges[i][1] * v + t.edges[i][2]));
        let tie = t.tie.map(|tie| if tie { all } else { zero });
        let (det, near, inf) = (_mm_set1_pd(t.det), _mm_set1_pd(NEAR_M), _mm_set1_pd(f64::INFINITY));
        let mut u = lo;
        while u <= hi {
            let uf = _mm_set_pd((u + 1) as f64, u as f64);
            let mut sum = zero;
            let mut inside = all;
            for i in 0..3 {
                let e = _mm_add_pd(_mm_mul_pd(a[i], uf), r[i]);
                let ok = _mm_or_pd(_mm_cmpgt_pd(e, zero), _mm_and_pd(_mm_cmpeq_pd(e, zero), tie[i]));
                inside = _mm_and_pd(inside, ok);
                sum = _mm_add_pd(sum, e);
            }
            let z = _mm_div_pd(det, sum);
            let valid = _mm_and_pd(inside, _mm_and_pd(_mm_cmpgt_pd(z, near), _mm_cmplt_pd(z, inf)));
            let mask = _mm_movemask_pd(valid);
            hit(u, _mm_cvtsd_f64(z), mask & 1 != 0);
            hit(u + 1, _mm_cvtsd_f64(_mm_unpackhi_pd(z, z)), (mask & 2 != 0) & (u < hi));
            u += 2;
        }
    }
}

#[cfg(not(all(target_arch = "x86_64", target_feature = "sse2")))]
#[inline(always)]
fn scan(t: &Setup, row: usize, lo: usize, hi: usize, hit: impl FnMut(usize, f64, bool)) {
    scan_scalar(t, row, lo, hi, hit)
}

/// [`scan`] one pixel at a time (each column of `lo..=hi` once).
#[cfg_attr(all(target_arch = "x86_64", target_feature = "sse2", not(test)), allow(dead_code))]
#[inline(always)]
fn scan_scalar(t: &Setup, row: usize, lo: usize, hi: usize, mut hit: impl FnMut(usize, f64, bool)) {
    let rv = row_values(t, row);
    for u in lo..=hi {
        let uf = u as f64;
        let mut sum = 0.0;
        let mut inside = true;
        for ((edge, &r), &tie) in t.edges.iter().zip(&rv).zip(&t.tie) {
            let e = edge[0] * uf + r;
            inside &= e > 0.0 || (e == 0.0 && tie);
            sum += e;
        }
        let z = t.det / sum;
        hit(u, z, inside && z > NEAR_M && z.is_finite());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// How many triangles cover each pixel centre.
    fn coverage(triangles: &[[DVec3; 3]], k: &Intrinsics) -> Vec<u32> {
        let mut count = vec![0; k.pixel_count()];
        for t in triangles {
            let v = t.map(|p| Vertex::new(p, k));
            if let Some(s) = setup_triangle([&v[0], &v[1], &v[2]], true, k) {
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
    fn the_paired_scan_gives_the_scalar_scans_bits() {
        // Random triangles, some with edges through pixel centres (vertices on pixel rays at
        // whole pixels), some crossing the near plane; every row of each box, every column.
        let k = intrinsics();
        let mut rng = crate::scene::rng::SplitMix64::new(0x5ca9);
        let mut rows = 0;
        for trial in 0..3000 {
            let p = [0; 3].map(|_| {
                let (u, v) = if trial % 2 == 0 {
                    (rng.below(33) as f64, rng.below(33) as f64)
                } else {
                    (rng.range(-4.0, 37.0), rng.range(-4.0, 37.0))
                };
                let z = if trial % 5 == 0 { rng.range(-0.5, 2.0) } else { rng.range(0.5, 3.0) };
                on_ray(&k, u, v, z.abs().max(1e-4)) * if z < 0.0 { -1.0 } else { 1.0 }
            });
            let v = p.map(|p| Vertex::new(p, &k));
            let Some(t) = setup_triangle([&v[0], &v[1], &v[2]], true, &k) else { continue };
            for row in t.v0 as usize..=t.v1 as usize {
                let (lo, hi) = (t.u0 as usize, t.u1 as usize);
                let (mut paired, mut single) = (Vec::new(), Vec::new());
                scan(&t, row, lo, hi, |u, z, ok| paired.push((u, z.to_bits(), ok)));
                scan_scalar(&t, row, lo, hi, |u, z, ok| single.push((u, z.to_bits(), ok)));
                // The pair's spare column past `hi` is never kept.
                if paired.len() > single.len() {
                    assert!(!paired.pop().unwrap().2);
                }
                let keep = |l: Vec<(usize, u64, bool)>| l.into_iter().filter(|h| h.2).collect::<Vec<_>>();
                let (paired, single) = (keep(paired), keep(single));
                assert_eq!(paired, single, "trial {trial}, row {row}");
                rows += !single.is_empty() as usize;
            }
        }
        assert!(rows > 1000, "{rows} rows with hits");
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
