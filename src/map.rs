//! The depth grid map (Sec. V): for every cell and secondary camera `k`, the pixels of `k` that
//! see the cell and the cell's depth span there, from calibration alone.
//!
//! A dense per-cell table does not fit in memory at the paper's 640×480×343 (over a gigabyte per
//! camera). The map stores instead, per principal pixel corner, where that corner's ray falls in
//! camera `k`: the ray point at principal depth `t` (metres) lands at the homogeneous image point
//! `h(t) = t a + b` of camera `k`, with `a = K_k R_kp u` and `b = K_k t_kp`, `u` the corner's
//! direction with `z = 1` and `(R_kp, t_kp)` the principal-to-`k` transform. A cell is the
//! frustum between the 4 corner rays of its column and the depths `near`, `far`; it is convex,
//! so its footprint in `k` is bounded by its 8 projected corners and its depth span there,
//! `[d_start, d_end]`, is the range of their `h.z`. Per column the map also keeps the principal
//! depth interval in which the column lies inside camera `k`'s image, to skip cameras early.

use std::io::{Read, Write};
use std::path::Path;

use glam::DVec3;

use crate::camera::Intrinsics;
use crate::error::{Error, Result};
use crate::grid::DepthGrid;
use crate::rig::Rig;

/// Format version of saved maps; bump on any layout change.
pub const MAP_FORMAT_VERSION: u32 = 1;
const MAGIC: &[u8; 8] = b"DGRIDMAP";
/// Points closer than this to camera `k`'s plane (metres) are not seen by it.
pub const MIN_DEPTH_K: f64 = 1e-6;

/// [`SecondaryMap::may_see`]'s margin, relative to the far depth: the visible intervals are
/// stored in f32, and the shortcut must never overrule the exact test.
pub const VISIBLE_MARGIN: f64 = 1e-5;

/// [`SecondaryMap::run_footprint`]'s growth of the box (pixels): far more than the rounding by
/// which a cell's own projected corners can stray outside the run's.
pub const RUN_PAD_PX: f64 = 1e-6;

/// Where a cell falls in a secondary camera: pixel rectangle `x0..=x1`, `y0..=y1` (all inside
/// the image) and depth span `[d_start, d_end]` (metres, camera `k`'s `z`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footprint {
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
    pub d_start: f64,
    pub d_end: f64,
}

/// The map's part for one secondary camera.
#[derive(Clone, Debug, PartialEq)]
pub struct SecondaryMap {
    pub camera: usize,
    intrinsics: Intrinsics,
    /// The principal image's width (pixels); corner rows are one longer.
    principal_width: usize,
    /// `a` of each principal pixel corner, row-major over `(width + 1) × (height + 1)` corners.
    corner_rays: Vec<[f64; 3]>,
    /// `b`: the principal camera's centre in camera `k`'s homogeneous image coordinates.
    origin: [f64; 3],
    /// Per principal pixel, the principal depths `[lo, hi]` (metres) where the whole column
    /// cross-section is inside camera `k`'s image; `lo > hi` when never.
    visible: Vec<[f32; 2]>,
}

/// The depth grid map for a rig.
#[derive(Clone, Debug, PartialEq)]
pub struct DepthGridMap {
    rig: Rig,
    grid: DepthGrid,
    secondaries: Vec<SecondaryMap>,
    fingerprint: u64,
}

impl DepthGridMap {
    /// Builds the map from calibration. `progress` gets the fraction done, 0 to 1.
    pub fn build(rig: &Rig, progress: &mut dyn FnMut(f64)) -> Self {
        let grid = DepthGrid::new(rig.grid);
        let n = rig.secondaries().len().max(1) as f64;
        let secondaries = (1..rig.cameras.len())
            .map(|k| {
                let m = SecondaryMap::build(rig, &grid, k, &mut |f| progress(((k - 1) as f64 + f) / n));
                progress(k as f64 / n);
                m
            })
            .collect();
        progress(1.0);
        DepthGridMap { rig: rig.clone(), grid, secondaries, fingerprint: fingerprint(rig) }
    }

    pub fn rig(&self) -> &Rig {
        &self.rig
    }

    pub fn grid(&self) -> &DepthGrid {
        &self.grid
    }

    pub fn secondaries(&self) -> &[SecondaryMap] {
        &self.secondaries
    }

    /// Bytes held by the map's tables.
    pub fn memory_bytes(&self) -> usize {
        self.secondaries.iter().map(SecondaryMap::memory_bytes).sum()
    }

    /// Saves in the versioned binary format (little-endian).
    pub fn save(&self, path: &Path) -> Result<()> {
        let io = |source| Error::Io { path: path.into(), source };
        let mut w = std::io::BufWriter::new(std::fs::File::create(path).map_err(io)?);
        w.write_all(&self.to_bytes()).map_err(io)?;
        w.flush().map_err(io)
    }

    /// The versioned binary format (little-endian) that [`DepthGridMap::save`] writes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.memory_bytes() + 64);
        let mut put = |bytes: &[u8]| out.extend_from_slice(bytes);
        put(MAGIC);
        put(&MAP_FORMAT_VERSION.to_le_bytes());
        put(&self.fingerprint.to_le_bytes());
        put(&(self.secondaries.len() as u32).to_le_bytes());
        for s in &self.secondaries {
            put(&(s.camera as u32).to_le_bytes());
            put(&(s.corner_rays.len() as u64).to_le_bytes());
            for v in s.origin.iter().chain(s.corner_rays.iter().flatten()) {
                put(&v.to_le_bytes());
            }
            for v in s.visible.iter().flatten() {
                put(&v.to_le_bytes());
            }
        }
        out
    }

    /// Loads a saved map and checks that it was built for `rig`.
    pub fn load(path: &Path, rig: &Rig) -> Result<Self> {
        let mut bytes = Vec::new();
        std::fs::File::open(path)
            .and_then(|mut f| f.read_to_end(&mut bytes))
            .map_err(|source| Error::Io { path: path.into(), source })?;
        Self::from_bytes(&bytes, rig, path)
    }

    /// Reads a saved map from memory and checks that it was built for `rig`; `path` only names
    /// the input in errors.
    pub fn from_bytes(bytes: &[u8], rig: &Rig, path: &Path) -> Result<Self> {
        let bad = |message: String| Error::Map { path: path.into(), message };
        let mut r = Reader { bytes, at: 0 };
        let truncated = || bad("file is truncated".into());
        if r.take(8).ok_or_else(truncated)? != MAGIC {
            return Err(bad("not a depthgrid map (wrong magic bytes)".into()));
        }
        let version = r.u32().ok_or_else(truncated)?;
        if version != MAP_FORMAT_VERSION {
            return Err(bad(format!(
                "format version {version}, this build reads version {MAP_FORMAT_VERSION}: rebuild it with `depthgrid map build`"
            )));
        }
        if r.u64().ok_or_else(truncated)? != fingerprint(rig) {
            return Err(bad(
                "built for a different rig (cameras, poses or grid differ): rebuild it with `depthgrid map build`"
                    .into(),
            ));
        }
        let grid = DepthGrid::new(rig.grid);
        let p = rig.principal().intrinsics;
        let count = r.u32().ok_or_else(truncated)? as usize;
        if count != rig.secondaries().len() {
            return Err(bad(format!("holds {count} secondary cameras, the rig has {}", rig.secondaries().len())));
        }
        let corners = (p.width as usize + 1) * (p.height as usize + 1);
        let mut secondaries = Vec::with_capacity(count);
        for k in 1..=count {
            let name = &rig.cameras[k].name;
            if r.u32().ok_or_else(truncated)? as usize != k || r.u64().ok_or_else(truncated)? as usize != corners {
                return Err(bad(format!("camera `{name}`: table header does not match the rig")));
            }
            let mut f64s = (0..3 + 3 * corners).map(|_| r.f64());
            let origin: [f64; 3] = std::array::from_fn(|_| f64s.next().flatten().unwrap_or(f64::NAN));
            let mut corner_rays = Vec::with_capacity(corners);
            for _ in 0..corners {
                corner_rays.push(std::array::from_fn(|_| f64s.next().flatten().unwrap_or(f64::NAN)));
            }
            drop(f64s);
            let mut visible = Vec::with_capacity(p.pixel_count());
            for _ in 0..p.pixel_count() {
                visible.push([r.f32().ok_or_else(truncated)?, r.f32().ok_or_else(truncated)?]);
            }
            if !origin.iter().chain(corner_rays.iter().flatten()).all(|v| v.is_finite()) {
                return Err(bad(format!("camera `{name}`: truncated or non-finite corner-ray table")));
            }
            if !visible.iter().flatten().all(|v| v.is_finite()) {
                return Err(bad(format!("camera `{name}`: non-finite visibility table")));
            }
            secondaries.push(SecondaryMap {
                camera: k,
                intrinsics: rig.cameras[k].intrinsics,
                principal_width: p.width as usize,
                corner_rays,
                origin,
                visible,
            });
        }
        if r.at != bytes.len() {
            return Err(bad(format!("{} unexpected bytes after the tables", bytes.len() - r.at)));
        }
        Ok(DepthGridMap { rig: rig.clone(), grid, secondaries, fingerprint: fingerprint(rig) })
    }
}

impl SecondaryMap {
    fn build(rig: &Rig, grid: &DepthGrid, k: usize, progress: &mut dyn FnMut(f64)) -> Self {
        let principal = rig.principal();
        let camera = &rig.cameras[k];
        let p = principal.intrinsics;
        let ki = camera.intrinsics;
        let k_from_p = camera.world_from_camera.inverse().compose(&principal.world_from_camera);
        let homogeneous = |v: DVec3| [ki.fx * v.x + ki.cx * v.z, ki.fy * v.y + ki.cy * v.z, v.z];
        let origin = homogeneous(k_from_p.translation);
        let (cw, ch) = (p.width as usize + 1, p.height as usize + 1);
        let mut corner_rays = Vec::with_capacity(cw * ch);
        for j in 0..ch {
            for i in 0..cw {
                let u = p.ray_camera(i as f64 - 0.5, j as f64 - 0.5);
                corner_rays.push(homogeneous(k_from_p.rotation * u));
            }
            if j % 64 == 0 {
                progress(0.5 * j as f64 / ch as f64);
            }
        }
        let mut map = SecondaryMap {
            camera: k,
            intrinsics: ki,
            principal_width: p.width as usize,
            corner_rays,
            origin,
            visible: Vec::new(),
        };
        map.visible = (0..p.pixel_count())
            .map(|c| {
                if c % 65_536 == 0 {
                    progress(0.5 + 0.5 * c as f64 / p.pixel_count() as f64);
                }
                map.visible_interval(c % p.width as usize, c / p.width as usize, grid)
            })
            .collect();
        map
    }

    pub fn memory_bytes(&self) -> usize {
        self.corner_rays.len() * size_of::<[f64; 3]>() + self.visible.len() * size_of::<[f32; 2]>()
    }

    fn corners(&self, gx: u32, gy: u32) -> [[f64; 3]; 4] {
        self.region_corners(gx, gy, gx, gy)
    }

    /// The corner rays of the block of principal pixels `x0..=x1`, `y0..=y1`.
    fn region_corners(&self, x0: u32, y0: u32, x1: u32, y1: u32) -> [[f64; 3]; 4] {
        let cw = self.principal_width + 1;
        let at = |x: u32, y: u32| self.corner_rays[y as usize * cw + x as usize];
        [at(x0, y0), at(x1 + 1, y0), at(x0, y1 + 1), at(x1 + 1, y1 + 1)]
    }

    /// The principal depths `[lo, hi]` (metres) where column `(gx, gy)` is inside camera `k`'s
    /// image (`lo > hi`: never), as [`SecondaryMap::may_see`] reads them.
    pub fn visible(&self, gx: u32, gy: u32) -> [f32; 2] {
        self.visible[gy as usize * self.principal_width + gx as usize]
    }

    /// Principal depths where column `(gx, gy)`'s four corner rays are inside camera `k`'s image:
    /// each bound `h(t)` against an image edge is linear in `t`, so each is a half-line.
    fn visible_interval(&self, gx: usize, gy: usize, grid: &DepthGrid) -> [f32; 2] {
        let (mut lo, mut hi) = (grid.d_min(), grid.d_max());
        let (w, h) = (self.intrinsics.width as f64 - 0.5, self.intrinsics.height as f64 - 0.5);
        for a in self.corners(gx as u32, gy as u32) {
            let b = self.origin;
            // Each constraint: alpha t + beta > 0.
            for (alpha, beta) in [
                (a[2], b[2] - MIN_DEPTH_K),
                (a[0] + 0.5 * a[2], b[0] + 0.5 * b[2]),
                (w * a[2] - a[0], w * b[2] - b[0]),
                (a[1] + 0.5 * a[2], b[1] + 0.5 * b[2]),
                (h * a[2] - a[1], h * b[2] - b[1]),
            ] {
                if alpha > 0.0 {
                    lo = lo.max(-beta / alpha);
                } else if alpha < 0.0 {
                    hi = hi.min(-beta / alpha);
                } else if beta <= 0.0 {
                    return [1.0, 0.0];
                }
            }
        }
        if lo > hi { [1.0, 0.0] } else { [lo as f32, hi as f32] }
    }

    /// Whether column `(gx, gy)` may be seen whole by camera `k` between principal depths `near`
    /// and `far` (metres). A shortcut only: a margin keeps it from overruling the exact test.
    pub fn may_see(&self, gx: u32, gy: u32, near: f64, far: f64) -> bool {
        let [lo, hi] = self.visible[gy as usize * self.principal_width + gx as usize];
        let margin = VISIBLE_MARGIN * far;
        near >= lo as f64 - margin && far <= hi as f64 + margin
    }

    /// Where the cross-section of column `(gx, gy)` at principal depth `t` (metres) falls in
    /// camera `k`: the bounds of its 4 projected corners, or `None` if one is not in front of `k`.
    pub fn slice(&self, gx: u32, gy: u32, t: f64) -> Option<SliceBounds> {
        self.slice_of(self.corners(gx, gy), t)
    }

    /// [`SecondaryMap::slice`] of the block of principal pixels `x0..=x1`, `y0..=y1`: the
    /// bounds of its 4 outer corners at principal depth `t` (metres).
    pub fn region_slice(&self, (x0, y0, x1, y1): (u32, u32, u32, u32), t: f64) -> Option<SliceBounds> {
        self.slice_of(self.region_corners(x0, y0, x1, y1), t)
    }

    fn slice_of(&self, corners: [[f64; 3]; 4], t: f64) -> Option<SliceBounds> {
        let b = self.origin;
        let mut s = SliceBounds::EMPTY;
        for a in corners {
            let z = t * a[2] + b[2];
            if !(z > MIN_DEPTH_K) {
                return None;
            }
            let u = (t * a[0] + b[0]) / z;
            let v = (t * a[1] + b[1]) / z;
            s.umin = s.umin.min(u);
            s.umax = s.umax.max(u);
            s.vmin = s.vmin.min(v);
            s.vmax = s.vmax.max(v);
            s.zmin = s.zmin.min(z);
            s.zmax = s.zmax.max(z);
        }
        Some(s)
    }

    /// The footprint of a cell from its near and far slices, or `None` when camera `k` does not
    /// see all of it.
    pub fn footprint_of(&self, near: SliceBounds, far: SliceBounds) -> Option<Footprint> {
        let s = near.union(&far);
        let i = &self.intrinsics;
        if !(i.contains(s.umin, s.vmin) && i.contains(s.umax, s.vmax)) {
            return None;
        }
        // Inside the image `u + 0.5 >= 0`, where truncation is `pixel_index`'s floor, without
        // its libm call (this runs for every gray cell a query confirms).
        let pixel = |u: f64| (u + 0.5) as u32;
        Some(Footprint {
            x0: pixel(s.umin),
            y0: pixel(s.vmin),
            x1: pixel(s.umax),
            y1: pixel(s.vmax),
            d_start: s.zmin,
            d_end: s.zmax,
        })
    }

    /// A footprint that holds the footprint of every cell between the principal depths `near`
    /// and `far` (metres, cell boundaries) of the columns of a block of principal pixels (one
    /// column or more), with the largest depth span of them, or `None` when that is not sure:
    /// camera `k` sees all of each cell. `near_slice` and `far_slice` are the block's
    /// [`SecondaryMap::region_slice`]s and `visible` the intersection of its columns'
    /// [`SecondaryMap::visible`] intervals. The block between the two depths is convex, so every
    /// cell's corners lie in the box of its 8 corners; the box is grown by [`RUN_PAD_PX`] against
    /// rounding, and the visible interval is taken without [`SecondaryMap::may_see`]'s margin, so
    /// that each cell passes that test too.
    pub fn run_footprint(
        &self,
        [lo, hi]: [f32; 2],
        (near, far): (f64, f64),
        near_slice: SliceBounds,
        far_slice: SliceBounds,
    ) -> Option<Footprint> {
        if !(near >= lo as f64 && far <= hi as f64) {
            return None;
        }
        let mut s = near_slice.union(&far_slice);
        (s.umin, s.vmin) = (s.umin - RUN_PAD_PX, s.vmin - RUN_PAD_PX);
        (s.umax, s.vmax) = (s.umax + RUN_PAD_PX, s.vmax + RUN_PAD_PX);
        self.footprint_of(s, s)
    }

    /// The footprint of cell `(gx, gy)` between principal depths `near` and `far` (metres), or
    /// `None` when camera `k` does not see all of it.
    pub fn footprint(&self, gx: u32, gy: u32, near: f64, far: f64) -> Option<Footprint> {
        if !self.may_see(gx, gy, near, far) {
            return None;
        }
        self.footprint_of(self.slice(gx, gy, near)?, self.slice(gx, gy, far)?)
    }
}

/// Bounds of projected points in camera `k`: image coordinates (pixels) and depth (metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SliceBounds {
    pub umin: f64,
    pub umax: f64,
    pub vmin: f64,
    pub vmax: f64,
    pub zmin: f64,
    pub zmax: f64,
}

impl SliceBounds {
    const EMPTY: SliceBounds = SliceBounds {
        umin: f64::INFINITY,
        umax: f64::NEG_INFINITY,
        vmin: f64::INFINITY,
        vmax: f64::NEG_INFINITY,
        zmin: f64::INFINITY,
        zmax: f64::NEG_INFINITY,
    };

    pub fn union(&self, o: &SliceBounds) -> SliceBounds {
        SliceBounds {
            umin: self.umin.min(o.umin),
            umax: self.umax.max(o.umax),
            vmin: self.vmin.min(o.vmin),
            vmax: self.vmax.max(o.vmax),
            zmin: self.zmin.min(o.zmin),
            zmax: self.zmax.max(o.zmax),
        }
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Option<&[u8]> {
        let s = self.bytes.get(self.at..self.at + n)?;
        self.at += n;
        Some(s)
    }
    fn u32(&mut self) -> Option<u32> {
        Some(u32::from_le_bytes(self.take(4)?.try_into().ok()?))
    }
    fn u64(&mut self) -> Option<u64> {
        Some(u64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }
    fn f64(&mut self) -> Option<f64> {
        Some(f64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }
    fn f32(&mut self) -> Option<f32> {
        Some(f32::from_le_bytes(self.take(4)?.try_into().ok()?))
    }
}

/// FNV-1a over everything the map depends on: the cameras' calibration and the grid.
fn fingerprint(rig: &Rig) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h = (h ^ b as u64).wrapping_mul(0x0100_0000_01b3);
        }
    };
    let g = &rig.grid;
    for v in [g.d_min, g.delta_d] {
        eat(&v.to_le_bytes());
    }
    eat(&g.cells.to_le_bytes());
    eat(&[g.quantization as u8]);
    for c in &rig.cameras {
        eat(c.name.as_bytes());
        eat(&[0]);
        let i = &c.intrinsics;
        eat(&i.width.to_le_bytes());
        eat(&i.height.to_le_bytes());
        let p = &c.world_from_camera;
        for v in [i.fx, i.fy, i.cx, i.cy].into_iter().chain(p.rotation.to_cols_array()).chain(p.translation.to_array())
        {
            eat(&v.to_le_bytes());
        }
    }
    h
}
