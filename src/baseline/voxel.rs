//! The voxel-grid baseline (paper Fig. 2a; OctoMap without the octree): a Cartesian grid of
//! cubic voxels over the rig's workspace box, filled from every camera's depth image by ray
//! casting, then searched around each control point.
//!
//! Insertion, per valid pixel of camera `k` (3D DDA, Amanatides & Woo 1987): every voxel the ray
//! from the camera centre crosses before the measured point becomes free, the voxel holding the
//! point becomes occupied. A robot pixel (same test as [`crate::frame::evidence::pixel_kind`])
//! carves free space and marks nothing occupied: up to `d_r + T` under
//! [`RobotShadow::Thickness`] (the robot's own volume is no obstacle), through the whole box under
//! [`RobotShadow::Free`]. Invalid pixels insert nothing. A voxel no ray reaches stays unknown.
//! Cameras are fused by `max(unknown < free < occupied)`, so the result does not depend on the
//! order of cameras or threads, and a hit of any camera beats a pass-through of another.
//!
//! Query: the nearest voxel that is occupied or unknown within `rho` of the point, by the exact
//! point-to-box distance (0 inside the voxel), searching only the voxels of the rho-cube, nearest
//! first per axis. Voxels outside the grid do not exist: like the depth grid's workspace filter,
//! space outside the workspace is not an obstacle.

use std::sync::atomic::{AtomicU8, Ordering};

use glam::DVec3;

use crate::frame::Frame;
use crate::frame::evidence::{PixelKind, RobotShadow, pixel_kind};
use crate::query::ControlPoint;
use crate::rig::{Aabb, Rig};

use super::nearest::Nearest;
use super::parallel::{map_indices, resolve_threads};

/// What the cameras say about a voxel; the order is the fusion order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
#[repr(u8)]
pub enum VoxelState {
    Unknown = 0,
    Free = 1,
    Occupied = 2,
}

/// Voxels of side `voxel` (metres) from `origin` (world, metres), `dims` per axis, stored
/// `(x * ny + y) * nz + z`.
#[derive(Debug)]
pub struct VoxelGrid {
    origin: DVec3,
    voxel: f64,
    dims: [usize; 3],
    states: Vec<AtomicU8>,
}

impl VoxelGrid {
    /// An all-unknown grid covering `bounds` (world, metres) with voxels of side `voxel` metres;
    /// the far faces round up to whole voxels.
    ///
    /// # Panics
    /// If `voxel` is not finite and positive or `bounds` is empty.
    pub fn new(bounds: Aabb, voxel: f64) -> Self {
        assert!(voxel.is_finite() && voxel > 0.0, "voxel side must be finite and > 0 m, got {voxel}");
        let size = bounds.max - bounds.min;
        assert!(size.cmpgt(DVec3::ZERO).all(), "empty voxel grid bounds {bounds:?}");
        let dims = size.to_array().map(|s| ((s / voxel).ceil() as usize).max(1));
        let states = (0..dims.iter().product::<usize>()).map(|_| AtomicU8::new(0)).collect();
        VoxelGrid { origin: bounds.min, voxel, dims, states }
    }

    /// A grid over `bounds` filled from one frame (see the module docs).
    pub fn from_frame(bounds: Aabb, voxel: f64, rig: &Rig, frame: &Frame, shadow: RobotShadow, threads: usize) -> Self {
        let grid = VoxelGrid::new(bounds, voxel);
        grid.insert_frame(rig, frame, shadow, threads);
        grid
    }

    pub fn voxel(&self) -> f64 {
        self.voxel
    }

    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    pub fn memory_bytes(&self) -> usize {
        self.states.len()
    }

    /// Every voxel back to unknown, keeping the allocation (what a monitor does per frame).
    pub fn clear(&mut self) {
        for s in &mut self.states {
            *s.get_mut() = 0;
        }
    }

    fn linear(&self, [x, y, z]: [usize; 3]) -> usize {
        (x * self.dims[1] + y) * self.dims[2] + z
    }

    pub fn state(&self, index: [usize; 3]) -> VoxelState {
        match self.states[self.linear(index)].load(Ordering::Relaxed) {
            0 => VoxelState::Unknown,
            1 => VoxelState::Free,
            _ => VoxelState::Occupied,
        }
    }

    /// The voxel holding the world point `p` (metres), if inside the grid.
    pub fn index_of(&self, p: DVec3) -> Option<[usize; 3]> {
        let g = (p - self.origin) / self.voxel;
        let mut index = [0; 3];
        for a in 0..3 {
            if !(g[a] >= 0.0 && g[a] < self.dims[a] as f64) {
                return None;
            }
            index[a] = g[a] as usize;
        }
        Some(index)
    }

    pub fn state_at(&self, p: DVec3) -> Option<VoxelState> {
        self.index_of(p).map(|i| self.state(i))
    }

    /// How many voxels are in `state`.
    pub fn count(&self, state: VoxelState) -> usize {
        self.states.iter().filter(|s| s.load(Ordering::Relaxed) == state as u8).count()
    }

    fn raise(&self, index: [i64; 3], state: VoxelState) {
        let cell = &self.states[self.linear(index.map(|i| i as usize))];
        if cell.load(Ordering::Relaxed) < state as u8 {
            cell.fetch_max(state as u8, Ordering::Relaxed);
        }
    }

    /// Inserts one frame (all cameras), rows of each image shared out over `threads` (0 = every
    /// core) in contiguous blocks.
    pub fn insert_frame(&self, rig: &Rig, frame: &Frame, shadow: RobotShadow, threads: usize) {
        let threads = resolve_threads(threads);
        for (camera, images) in rig.cameras.iter().zip(&frame.cameras) {
            let i = camera.intrinsics;
            let (width, height) = (i.width as usize, i.height as usize);
            let rotation = camera.world_from_camera.rotation;
            let origin_grid = (camera.world_from_camera.translation - self.origin) / self.voxel;
            let depth = &images.depth.metres;
            let robot = images.robot.as_ref().map(|r| r.metres.as_slice());
            let exit = images.robot_exit.as_ref().map(|r| r.metres.as_slice());
            // Past the grid from anywhere inside the room: used for a ray with no end.
            let beyond = self.dims.iter().map(|&n| n as f64).sum::<f64>() + origin_grid.length();
            let rows = |y0: usize, y1: usize| {
                for y in y0..y1 {
                    for x in 0..width {
                        let pixel = y * width + x;
                        let m = depth[pixel];
                        let r = robot.map_or(0.0, |r| r[pixel]);
                        let dir_grid = rotation * i.ray_camera(x as f64, y as f64) / self.voxel;
                        match pixel_kind(m, r, &rig.robot_tolerance) {
                            PixelKind::Invalid => {}
                            PixelKind::Surface => self.cast(origin_grid, origin_grid + dir_grid * m as f64, true),
                            PixelKind::Robot => {
                                let robot_end = shadow.robot_end(r, exit.map_or(0.0, |e| e[pixel]), false);
                                let end = if robot_end.is_finite() {
                                    robot_end as f64 * dir_grid
                                } else {
                                    dir_grid.normalize() * beyond
                                };
                                self.cast(origin_grid, origin_grid + end, false);
                            }
                        }
                    }
                }
            };
            let chunk = height.div_ceil(threads.max(1));
            std::thread::scope(|scope| {
                for t in 0..threads {
                    let rows = &rows;
                    let (y0, y1) = ((t * chunk).min(height), ((t + 1) * chunk).min(height));
                    if y0 < y1 {
                        scope.spawn(move || rows(y0, y1));
                    }
                }
            });
        }
    }

    /// Walks the segment `o -> e` (grid coordinates: voxels of side 1 from the origin): every
    /// voxel crossed before the one holding `e` becomes free; that one becomes occupied if `hit`.
    /// The walk counts down the voxel boundaries left on each axis, so it stays inside the grid
    /// and stops at the last voxel whatever the rounding.
    fn cast(&self, o: DVec3, e: DVec3, hit: bool) {
        let d = e - o;
        let n = self.dims.map(|n| n as f64);
        let (mut s0, mut s1) = (0.0f64, 1.0f64);
        for a in 0..3 {
            if d[a] == 0.0 {
                if !(o[a] >= 0.0 && o[a] < n[a]) {
                    return;
                }
            } else {
                let (ta, tb) = (-o[a] / d[a], (n[a] - o[a]) / d[a]);
                s0 = s0.max(ta.min(tb));
                s1 = s1.min(ta.max(tb));
            }
        }
        if !(s0 < s1) {
            return;
        }
        let end_inside = (0..3).all(|a| e[a] >= 0.0 && e[a] < n[a]);
        let cell_of = |p: DVec3| [0, 1, 2].map(|a| (p[a].floor() as i64).clamp(0, self.dims[a] as i64 - 1));
        let first = cell_of(o + d * s0);
        let last = if end_inside { cell_of(e) } else { cell_of(o + d * s1) };
        let stride = [(self.dims[1] * self.dims[2]) as i64, self.dims[2] as i64, 1];
        let mut left = [0i64; 3];
        let mut step = [0i64; 3];
        let mut t_max = [f64::INFINITY; 3];
        let mut t_delta = [0.0; 3];
        for a in 0..3 {
            left[a] = (last[a] - first[a]).abs();
            if left[a] > 0 {
                step[a] = (last[a] - first[a]).signum();
                let boundary = if step[a] > 0 { first[a] as f64 + 1.0 } else { first[a] as f64 };
                t_max[a] = (boundary - o[a]) / d[a];
                t_delta[a] = (1.0 / d[a]).abs();
            }
        }
        let mut index = first[0] * stride[0] + first[1] * stride[1] + first[2];
        let free = VoxelState::Free as u8;
        for _ in 0..left.iter().sum::<i64>() {
            let cell = &self.states[index as usize];
            // Most voxels are crossed by many rays: read first, write only on a change.
            if cell.load(Ordering::Relaxed) < free {
                cell.fetch_max(free, Ordering::Relaxed);
            }
            let a = if t_max[0] <= t_max[1] && t_max[0] <= t_max[2] {
                0
            } else if t_max[1] <= t_max[2] {
                1
            } else {
                2
            };
            index += step[a] * stride[a];
            left[a] -= 1;
            t_max[a] = if left[a] > 0 { t_max[a] + t_delta[a] } else { f64::INFINITY };
        }
        if end_inside {
            self.raise(last, if hit { VoxelState::Occupied } else { VoxelState::Unknown });
        } else {
            self.raise(last, VoxelState::Free);
        }
    }

    /// The nearest occupied-or-unknown voxel strictly within `rho` (metres) of the world point
    /// `p`, by exact point-to-box distance; `None` if every voxel of the rho-cube is free.
    pub fn nearest(&self, p: DVec3, rho: f64) -> Option<Nearest> {
        let g = (p - self.origin) / self.voxel;
        let reach = rho / self.voxel;
        // Per axis, the voxels of the rho-cube with their squared distance to `p`, nearest first.
        let axis = |a: usize| -> Vec<(usize, f64)> {
            let hi_limit = self.dims[a] as f64 - 1.0;
            let lo = (g[a] - reach).floor().max(0.0);
            let hi = (g[a] + reach).floor().min(hi_limit);
            if !(lo <= hi) {
                return Vec::new();
            }
            let mut v: Vec<(usize, f64)> = (lo as usize..=hi as usize)
                .map(|i| {
                    let gap = (i as f64 - g[a]).max(g[a] - (i as f64 + 1.0)).max(0.0) * self.voxel;
                    (i, gap * gap)
                })
                .collect();
            v.sort_by(|a, b| a.1.total_cmp(&b.1));
            v
        };
        let (xs, ys, zs) = (axis(0), axis(1), axis(2));
        let mut best2 = rho * rho;
        let mut best = None;
        for &(x, dx2) in &xs {
            if dx2 >= best2 {
                break;
            }
            for &(y, dy2) in &ys {
                let dxy2 = dx2 + dy2;
                if dxy2 >= best2 {
                    break;
                }
                let column = (x * self.dims[1] + y) * self.dims[2];
                for &(z, dz2) in &zs {
                    let d2 = dxy2 + dz2;
                    if d2 >= best2 {
                        break;
                    }
                    if self.states[column + z].load(Ordering::Relaxed) != VoxelState::Free as u8 {
                        best2 = d2;
                        best = Some([x, y, z]);
                        break;
                    }
                }
            }
        }
        best.map(|c| {
            let lo = self.origin + DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64) * self.voxel;
            Nearest { distance: best2.sqrt(), point: p.clamp(lo, lo + DVec3::splat(self.voxel)) }
        })
    }

    /// [`VoxelGrid::nearest`] for every control point (each with its own `rho`), points shared out
    /// over `threads` (0 = every core).
    pub fn nearest_all(&self, points: &[ControlPoint], threads: usize) -> Vec<Option<Nearest>> {
        map_indices(points.len(), threads, |n| self.nearest(points[n].position, points[n].rho))
    }
}
