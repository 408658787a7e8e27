//! What the GPU passes are given, computed on the host in f64 from the map's rig and rounded to
//! f32 once: the map build's per-camera parameters, the query's constants, the evidence layout,
//! the per-point jobs (window and status as [`crate::query::Query::evaluate_point`] decides
//! them) and the last step, [`Plan::finish`], which mirrors `Query::finish`.

use std::borrow::Cow;

use glam::DVec3;

use crate::camera::Intrinsics;
use crate::camera::Pose;
use crate::frame::{Frame, RobotShadow};
use crate::grid::{DepthGrid, Quantization};
use crate::map::DepthGridMap;
use crate::query::{
    Confirmation, ControlPoint, Mode, MonitoredVolume, PointResult, QueryOptions, Status, point_window,
    unmonitored_point,
};

use crate::frame::holes::{Fill, HoleRule, HoleScratch};

use super::error::GpuError;
use super::layout::*;
use super::principal_occupied::PrincipalOccupied;
use crate::query::min_pyramid::Rect;
use crate::query::tiles::block_depth_range;

/// The host's part of the GPU path for one map.
#[derive(Clone, Debug)]
pub struct Plan {
    pub principal: Intrinsics,
    pub grid: DepthGrid,
    pub world_from_principal: Pose,
    pub principal_from_world: Pose,
    /// Per secondary camera, its map build.
    pub map_params: Vec<MapParams>,
    pub secondaries: Vec<Secondary>,
    /// Cell boundaries, `cells + 1` (metres).
    pub boundaries: Vec<f32>,
    /// Per camera, its slice of the frame buffers.
    pub cameras: Vec<EvidenceCamera>,
    pub total_pixels: u32,
    /// Per level above the images, every secondary camera's square minima of its free depth
    /// (`free_minima.wgsl`), stored after the images in `evidence_depth`.
    pub minima: Vec<MinimaLevel>,
    /// Words of `evidence_depth`: the images, then the minima's levels.
    pub evidence_words: u32,
    /// Corners per secondary camera's table.
    pub corners: u32,
    pub query: QueryParams,
    volume: MonitoredVolume,
    tolerance: (f32, f32),
    /// The rig's hole rule, applied on the host before upload.
    holes: HoleRule,
}

/// 16-bit frames as drivers deliver them: per camera in rig order, units of its `depth_scale`
/// (0 = invalid), optionally the robot's own depth in the same units and, from the robot's
/// geometry, where each ray leaves the robot (metres, `CameraFrame::robot_exit`).
#[derive(Clone, Copy, Debug)]
pub struct FrameU16<'a> {
    pub depth: &'a [&'a [u16]],
    pub robot: Option<&'a [&'a [u16]]>,
    pub robot_exit: Option<&'a [&'a [f32]]>,
}

/// A frame packed for the evidence pass (`frame_evidence.wgsl`'s inputs); the vectors are reused
/// frame after frame.
#[derive(Clone, Debug, Default)]
pub struct FrameWords {
    pub depth: Vec<u32>,
    /// Two words a pixel: the robot's entry and exit depth (metres).
    pub robot: Vec<u32>,
    /// Per camera, [`ROBOT_NONE`], [`ROBOT_ENTRY`] or [`ROBOT_ENTRY_EXIT`].
    pub has_robot: Vec<u32>,
}

impl FrameWords {
    /// A frame in metres.
    pub fn pack(&mut self, plan: &Plan, frame: &Frame) -> Result<(), GpuError> {
        plan.pack_frame(frame, &mut self.depth, &mut self.robot, &mut self.has_robot)
    }

    /// 16-bit frames (units of each camera's `depth_scale`, 0 = invalid), one slice per camera in
    /// rig order, converted to metres here ([`Plan::pack_frame_u16`]).
    pub fn pack_u16(&mut self, plan: &Plan, frame: FrameU16) -> Result<(), GpuError> {
        plan.pack_frame_u16(frame, &mut self.depth, &mut self.robot, &mut self.has_robot)
    }

    pub fn params(&self, plan: &Plan, shadow: RobotShadow) -> EvidenceParams {
        plan.evidence_params(shadow, &self.has_robot)
    }

    /// The robot words, when some camera has a robot image.
    pub fn robot(&self) -> Option<&[u32]> {
        self.has_robot.iter().any(|&r| r != ROBOT_NONE).then_some(self.robot.as_slice())
    }
}

/// Where each point of a cycle stands before the GPU sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PreparedPoint {
    /// Principal frame (metres), f64.
    pub p: DVec3,
    /// Set when the point itself is not monitored; its job has no tiles.
    pub blind: Option<Status>,
}

impl Plan {
    pub fn new(map: &DepthGridMap) -> Result<Self, GpuError> {
        let rig = map.rig();
        if rig.cameras.len() > MAX_CAMERAS {
            return Err(GpuError::TooManyCameras { cameras: rig.cameras.len(), max: MAX_CAMERAS });
        }
        let principal = rig.principal();
        let i = principal.intrinsics;
        let grid = map.grid().clone();
        let world_from_principal = principal.world_from_camera;
        let principal_from_world = world_from_principal.inverse();
        let corners = (i.width + 1) * (i.height + 1);
        let (cameras, offset) = evidence_cameras(rig);
        let (map_params, mut secondaries) = secondary_tables(rig, &grid, &cameras);
        let (minima, evidence_words) = free_minima_levels(&mut secondaries, offset);
        let boundaries: Vec<f32> =
            (0..=grid.cells()).map(|g| if g < grid.cells() { grid.near(g) } else { grid.d_max() } as f32).collect();
        let volume = MonitoredVolume::new(map);
        let query = query_constants(&i, &grid, &world_from_principal, &volume, secondaries.len());
        let tolerance = (rig.robot_tolerance.absolute as f32, rig.robot_tolerance.per_metre2 as f32);
        Ok(Plan {
            principal: i,
            grid,
            world_from_principal,
            principal_from_world,
            map_params,
            secondaries,
            boundaries,
            cameras,
            total_pixels: offset,
            minima,
            evidence_words,
            corners,
            query,
            volume,
            tolerance,
            holes: HoleRule::new(rig),
        })
    }

    pub fn pixels(&self) -> u32 {
        self.principal.width * self.principal.height
    }

    /// The secondary cameras as `query.wgsl` reads them (uniform).
    pub fn query_secondaries(&self) -> QuerySecondaries {
        let mut q = QuerySecondaries::default();
        q.cameras[..self.secondaries.len()].copy_from_slice(&self.secondaries);
        q
    }

    /// The evidence pass's parameters for a frame with `has_robot[k]` per camera: the exit
    /// depths count under [`RobotShadow::Geometry`] only, so that the pass's robot end
    /// `max(exit, entry + thickness)` (or infinity for a secondary under `Free`) is
    /// [`RobotShadow::robot_end`].
    pub fn evidence_params(&self, shadow: RobotShadow, has_robot: &[u32]) -> EvidenceParams {
        let mut cameras = [EvidenceCamera::default(); MAX_CAMERAS];
        for (k, c) in self.cameras.iter().enumerate() {
            let mut robot = has_robot.get(k).copied().unwrap_or(ROBOT_NONE);
            if robot == ROBOT_ENTRY_EXIT && shadow != RobotShadow::Geometry {
                robot = ROBOT_ENTRY;
            }
            cameras[k] = EvidenceCamera { has_robot: robot, ..*c };
        }
        let (thickness, shadow_free) = match shadow {
            RobotShadow::Geometry | RobotShadow::Surface => (0.0, 0),
            RobotShadow::Free => (0.0, 1),
            RobotShadow::Thickness { metres } => (metres as f32, 0),
        };
        EvidenceParams {
            cameras,
            tolerance_abs: self.tolerance.0,
            tolerance_per_m2: self.tolerance.1,
            thickness,
            shadow_free,
            camera_count: self.cameras.len() as u32,
            total_pixels: self.total_pixels,
            pad0: 0,
            pad1: 0,
        }
    }

    /// Packs a frame (metres) into the evidence pass's input words; returns `has_robot` per camera.
    pub fn pack_frame(
        &self,
        frame: &Frame,
        depth: &mut Vec<u32>,
        robot: &mut Vec<u32>,
        has_robot: &mut Vec<u32>,
    ) -> Result<(), GpuError> {
        self.check_frame(
            frame.cameras.len(),
            |k| frame.cameras[k].depth.metres.len(),
            |k| frame.cameras[k].robot.as_ref().map(|r| r.metres.len()),
            |k| frame.cameras[k].robot_exit.as_ref().map(|r| r.metres.len()),
        )?;
        let cameras = frame.cameras.iter().map(|f| {
            fn borrow(r: &crate::frame::DepthImage) -> Cow<'_, [f32]> {
                Cow::Borrowed(r.metres.as_slice())
            }
            (borrow(&f.depth), f.robot.as_ref().map(borrow), f.robot_exit.as_ref().map(borrow))
        });
        self.pack_metres(cameras, depth, robot, has_robot);
        Ok(())
    }

    /// Packs 16-bit frames (units of each camera's `depth_scale`) as metres words, converted as
    /// the pass's `to_metres` converts 16-bit words (`f32(units) * depth_scale`): the hole rule
    /// needs the metres on the host, so the upload is in metres.
    pub fn pack_frame_u16(
        &self,
        FrameU16 { depth, robot, robot_exit }: FrameU16,
        depth_words: &mut Vec<u32>,
        robot_words: &mut Vec<u32>,
        has_robot: &mut Vec<u32>,
    ) -> Result<(), GpuError> {
        let exit = |k: usize| robot_exit.and_then(|r| r.get(k).copied());
        self.check_frame(
            depth.len(),
            |k| depth[k].len(),
            |k| robot.and_then(|r| r.get(k)).map(|r| r.len()),
            |k| exit(k).map(|r| r.len()),
        )?;
        let metres = |k: usize, units: &[u16]| -> Cow<'_, [f32]> {
            let scale = self.cameras[k].depth_scale;
            Cow::Owned(units.iter().map(|&v| v as f32 * scale).collect())
        };
        let cameras = (0..self.cameras.len()).map(|k| {
            (metres(k, depth[k]), robot.and_then(|r| r.get(k)).map(|r| metres(k, r)), exit(k).map(Cow::Borrowed))
        });
        self.pack_metres(cameras, depth_words, robot_words, has_robot);
        Ok(())
    }

    /// Packs each camera's depth, robot entry and robot exit images (metres, rig order) after
    /// the hole rule. An exit without an entry image is ignored, as on the CPU path.
    #[allow(clippy::type_complexity)]
    fn pack_metres<'a>(
        &self,
        cameras: impl Iterator<Item = (Cow<'a, [f32]>, Option<Cow<'a, [f32]>>, Option<Cow<'a, [f32]>>)>,
        depth_words: &mut Vec<u32>,
        robot_words: &mut Vec<u32>,
        has_robot: &mut Vec<u32>,
    ) {
        depth_words.clear();
        depth_words.resize(self.total_pixels as usize, 0);
        robot_words.clear();
        robot_words.resize(2 * self.total_pixels as usize, 0);
        has_robot.clear();
        let mut scratch = HoleScratch::default();
        for (k, (c, (metres, entry, exit))) in self.cameras.iter().zip(cameras).enumerate() {
            let at = c.pixel_offset as usize;
            self.put_depth(k, &metres, entry.as_deref(), &mut depth_words[at..], &mut scratch);
            let words = robot_words[2 * at..].chunks_exact_mut(2);
            match (&entry, &exit) {
                (Some(entry), Some(exit)) => {
                    for (w, (n, x)) in words.zip(entry.iter().zip(exit.iter())) {
                        w.copy_from_slice(&[n.to_bits(), x.to_bits()]);
                    }
                    has_robot.push(ROBOT_ENTRY_EXIT);
                }
                (Some(entry), None) => {
                    for (w, n) in words.zip(entry.iter()) {
                        w[0] = n.to_bits();
                    }
                    has_robot.push(ROBOT_ENTRY);
                }
                (None, _) => has_robot.push(ROBOT_NONE),
            }
        }
    }

    /// Camera `k`'s depth words after the hole rule, run here on the host
    /// ([`crate::frame::holes`]): a pixel filled with free depth `f` goes up as the metres word
    /// `-f`, one filled with the robot as the robot's depth, the rest as measured.
    fn put_depth(&self, k: usize, metres: &[f32], robot: Option<&[f32]>, words: &mut [u32], scratch: &mut HoleScratch) {
        for (w, m) in words.iter_mut().zip(metres) {
            // Any invalid value goes up as 0, so that no negative word reads as a fill.
            *w = if *m > 0.0 { m.to_bits() } else { 0 };
        }
        // The few filled pixels, as the CPU evidence applies them (no image of fills).
        for &(i, fill) in self.holes.fill_sparse(k, metres, robot, scratch) {
            let i = i as usize;
            words[i] = match fill {
                Fill::None => words[i],
                Fill::Free(f) => (-f).to_bits(),
                Fill::Robot => robot.map_or(0.0, |r| r[i]).to_bits(),
            };
        }
    }

    fn check_frame(
        &self,
        cameras: usize,
        depth_len: impl Fn(usize) -> usize,
        robot_len: impl Fn(usize) -> Option<usize>,
        exit_len: impl Fn(usize) -> Option<usize>,
    ) -> Result<(), GpuError> {
        if cameras != self.cameras.len() {
            return Err(GpuError::Frame {
                camera: 0,
                message: format!("{cameras} depth images given, the rig has {} cameras", self.cameras.len()),
            });
        }
        for (k, c) in self.cameras.iter().enumerate() {
            for (what, len) in
                [("depth", Some(depth_len(k))), ("robot depth", robot_len(k)), ("robot exit", exit_len(k))]
            {
                if let Some(len) = len
                    && len != c.pixel_count as usize
                {
                    return Err(GpuError::Frame {
                        camera: k,
                        message: format!("{what} image has {len} pixels, the rig says {}", c.pixel_count),
                    });
                }
            }
        }
        Ok(())
    }

    /// The query's constants for a cycle with `options`.
    pub fn query_params(&self, options: &QueryOptions, job_count: u32, point_count: u32) -> QueryParams {
        QueryParams {
            confirmation: match options.confirmation {
                Confirmation::Conservative => CONFIRMATION_CONSERVATIVE,
                Confirmation::Printed => CONFIRMATION_PRINTED,
            },
            principal_only: u32::from(options.principal_only),
            // The GPU path has at most MAX_CAMERAS - 1 secondaries.
            disabled_secondaries: (options.disabled_secondaries & u64::from(u32::MAX)) as u32,
            mode: options.mode as u32,
            job_count,
            point_count,
            ..self.query
        }
    }

    /// Each point's job, as `Query::evaluate_point` starts: principal frame, statuses of points
    /// the grid cannot answer for, the window (errata item 1), cut into `WIN × WIN` tiles; and in
    /// `tiles` the tiles a workgroup runs for (point, tile in its window), leaving out those the
    /// CPU scan leaves out: the tiles whose rays all pass farther than `rho` from the point
    /// ([`block_depth_range`]), and those whose pixels are all free (`occupied`) beyond every
    /// depth where their rays come within `rho`. A software
    /// adapter pays for every workgroup dispatched, two thirds of them such tiles on the bundled
    /// points (BENCHMARKS.md, thirteenth session). Returns the number of jobs (tiles run).
    pub fn prepare_points(
        &self,
        points: &[ControlPoint],
        mode: Mode,
        occupied: &PrincipalOccupied,
        jobs: &mut Vec<PointJob>,
        tiles: &mut Vec<[u32; 2]>,
        prepared: &mut Vec<PreparedPoint>,
    ) -> u32 {
        let i = self.principal;
        jobs.clear();
        tiles.clear();
        prepared.clear();
        let mut offset = 0u32;
        for point in points {
            let p = self.principal_from_world.transform_point(point.position);
            let q = i.depth_point_from_camera(p);
            let blind = unmonitored_point(&i, &self.grid, p);
            let window = point_window(&i, p, point.rho, mode);
            let tiles_x = (window.x1 - window.x0 + 1).div_ceil(WIN);
            let tiles_y = (window.y1 - window.y0 + 1).div_ceil(WIN);
            if blind.is_none() {
                // Grown past the f32 rounding of the pass's distances, so that no tile with a
                // pixel the pass would find within `rho` is left out.
                let reach = point.rho * (1.0 + 1e-5) + 1e-6;
                for tile in 0..tiles_x * tiles_y {
                    let (x0, y0) = (window.x0 + (tile % tiles_x) * WIN, window.y0 + (tile / tiles_x) * WIN);
                    let (x1, y1) = ((x0 + WIN - 1).min(window.x1), (y0 + WIN - 1).min(window.y1));
                    let (mx, my) = i.block_bounds((x0, x1), (y0, y1));
                    let Some((_, far)) = block_depth_range(p, reach, mx, my) else { continue };
                    if !occupied.free_beyond(Rect { x0, y0, x1, y1 }, far * (1.0 + 1e-5) + 1e-6) {
                        tiles.push([jobs.len() as u32, tile]);
                    }
                }
            }
            let n = tiles.len() as u32 - offset;
            jobs.push(PointJob {
                p: [p.x as f32, p.y as f32, p.z as f32],
                rho: point.rho as f32,
                px: q.px as f32,
                py: q.py as f32,
                job_offset: offset,
                jobs: n,
                x0: window.x0,
                y0: window.y0,
                x1: window.x1,
                y1: window.y1,
                tiles_x,
                ..Default::default()
            });
            prepared.push(PreparedPoint { p, blind });
            offset += n;
        }
        offset
    }

    /// [`Plan::finish`] for every point of a cycle, into `out` (cleared first).
    pub fn finish_all(
        &self,
        points: &[ControlPoint],
        prepared: &[PreparedPoint],
        accums: &[Accum],
        mode: Mode,
        out: &mut Vec<PointResult>,
    ) {
        out.clear();
        out.extend(points.iter().zip(prepared).zip(accums).map(|((p, prep), a)| self.finish(p, prep, a, mode)));
    }

    /// `Query::finish`: statuses, the unmonitored boundary planes, eq. (11)'s mean, in the world
    /// frame (f64 from here on).
    pub fn finish(&self, point: &ControlPoint, prepared: &PreparedPoint, accum: &Accum, mode: Mode) -> PointResult {
        if let Some(status) = prepared.blind {
            return PointResult {
                distance: 0.0,
                direction: DVec3::ZERO,
                count: 0,
                nearest: Some(point.position),
                status,
            };
        }
        let best = if accum.count > 0 { accum.best as f64 } else { f64::INFINITY };
        let nearest = DVec3::from(accum.nearest.map(f64::from));
        let sum = DVec3::from(accum.sum.map(f64::from));
        // The GPU path has no capability rule: no margin (an engine on it refuses the option).
        self.volume.finish(
            &self.world_from_principal,
            prepared.p,
            point.rho,
            (best, nearest, sum, accum.count),
            mode,
            0.0,
        )
    }
}

/// Per camera, its slice of the frame buffers and its sensor model; the total pixel count.
fn evidence_cameras(rig: &crate::rig::Rig) -> (Vec<EvidenceCamera>, u32) {
    let mut cameras = Vec::with_capacity(rig.cameras.len());
    let mut offset = 0u32;
    for (k, c) in rig.cameras.iter().enumerate() {
        let count = c.intrinsics.width * c.intrinsics.height;
        let noise = rig.noise_of(k);
        cameras.push(EvidenceCamera {
            pixel_offset: offset,
            pixel_count: count,
            depth_scale: c.depth_scale as f32,
            has_robot: 0,
            noise_a: noise.a as f32,
            noise_b: noise.b as f32,
            noise_k: noise.k as f32,
            width: c.intrinsics.width,
        });
        offset += count;
    }
    (cameras, offset)
}

/// Per secondary camera, its map build's parameters and what the query reads of it.
fn secondary_tables(
    rig: &crate::rig::Rig,
    grid: &DepthGrid,
    cameras: &[EvidenceCamera],
) -> (Vec<MapParams>, Vec<Secondary>) {
    let principal = rig.principal();
    let i = principal.intrinsics;
    let world_from_principal = principal.world_from_camera;
    let corners = (i.width + 1) * (i.height + 1);
    let pixels = i.width * i.height;
    let (mut map_params, mut secondaries) = (Vec::new(), Vec::new());
    for (s, camera) in rig.secondaries().iter().enumerate() {
        let k = camera.intrinsics;
        let k_from_p = camera.world_from_camera.inverse().compose(&world_from_principal);
        let homogeneous = |v: DVec3| DVec3::new(k.fx * v.x + k.cx * v.z, k.fy * v.y + k.cy * v.z, v.z);
        let m = [DVec3::X, DVec3::Y, DVec3::Z].map(|e| homogeneous(k_from_p.rotation * e));
        let origin = homogeneous(k_from_p.translation);
        let v4 = |v: DVec3| [v.x as f32, v.y as f32, v.z as f32, 0.0];
        map_params.push(MapParams {
            m0: v4(m[0]),
            m1: v4(m[1]),
            m2: v4(m[2]),
            origin: v4(origin),
            principal: Pinhole::from(&i),
            k_width: k.width,
            k_height: k.height,
            d_min: grid.d_min() as f32,
            d_max: grid.d_max() as f32,
            corner_offset: s as u32 * corners,
            visible_offset: s as u32 * pixels,
            ..Default::default()
        });
        secondaries.push(Secondary {
            origin: v4(origin),
            width: k.width,
            height: k.height,
            corner_offset: s as u32 * corners,
            visible_offset: s as u32 * pixels,
            free_offset: cameras[s + 1].pixel_offset,
            ..Default::default()
        });
    }
    (map_params, secondaries)
}

/// Every secondary camera's square minima, laid out level by level from word `start` of
/// `evidence_depth` (each level a whole image per camera): the levels' dispatch parameters, each
/// camera's `levels` and `level_offset` set, and the buffer's length in words. Levels stop at
/// [`MAX_MINIMA_LEVELS`], at the camera's shorter side, and where the buffer would pass
/// [`MINIMA_BUDGET_BYTES`].
fn free_minima_levels(secondaries: &mut [Secondary], start: u32) -> (Vec<MinimaLevel>, u32) {
    let per_level: u64 = secondaries.iter().map(|s| u64::from(s.width * s.height)).sum();
    let fits = |k: u32| (u64::from(start) + u64::from(k) * per_level) * 4 <= MINIMA_BUDGET_BYTES;
    let top = (0..=MAX_MINIMA_LEVELS).rev().find(|&k| fits(k)).unwrap_or(0);
    for s in secondaries.iter_mut() {
        // Squares no wider than the image's shorter side: a footprint's rectangle is within it.
        s.levels = top.min(s.width.min(s.height).max(1).ilog2());
        s.level_offset[0][0] = s.free_offset;
    }
    let mut at = start;
    let mut levels = Vec::new();
    for k in 1..=secondaries.iter().map(|s| s.levels).max().unwrap_or(0) {
        let mut level = MinimaLevel { camera_count: secondaries.len() as u32, ..Default::default() };
        for (c, s) in secondaries.iter_mut().enumerate() {
            if k > s.levels {
                continue;
            }
            level.cameras[c] = MinimaCamera {
                src_offset: s.level_offset(k - 1),
                dst_offset: at,
                width: s.width,
                height: s.height,
                half: 1 << (k - 1),
                ..Default::default()
            };
            s.level_offset[k as usize / 4][k as usize % 4] = at;
            at += s.width * s.height;
        }
        levels.push(level);
    }
    (levels, at)
}

/// The query's constants that do not change from cycle to cycle.
fn query_constants(
    i: &Intrinsics,
    grid: &DepthGrid,
    world_from_principal: &Pose,
    volume: &MonitoredVolume,
    secondary_count: usize,
) -> QueryParams {
    let r = world_from_principal.rotation;
    let t = world_from_principal.translation;
    let v4 = |v: DVec3| [v.x as f32, v.y as f32, v.z as f32, 0.0];
    let workspace_grown = volume.workspace_grown;
    let p = grid.params();
    QueryParams {
        rot0: v4(r.x_axis),
        rot1: v4(r.y_axis),
        rot2: v4(r.z_axis),
        trans: v4(t),
        ws_min: workspace_grown.map_or([0.0; 4], |w| v4(w.0)),
        ws_max: workspace_grown.map_or([0.0; 4], |w| v4(w.1)),
        principal: Pinhole::from(i),
        cells: grid.cells(),
        secondary_count: secondary_count as u32,
        d_min: p.d_min as f32,
        d_max: grid.d_max() as f32,
        delta_d: p.delta_d as f32,
        log_q: (1.0 + p.delta_d / p.d_min).ln() as f32,
        quantization: match p.quantization {
            Quantization::Uniform => QUANTIZATION_UNIFORM,
            Quantization::Proportional => QUANTIZATION_PROPORTIONAL,
        },
        workspace: u32::from(workspace_grown.is_some()),
        tiles_x: i.width.div_ceil(TILE),
        ..Default::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Secondaries of `width × height` whose images start at `start`, one after another.
    fn secondaries(n: u32, (width, height): (u32, u32), start: u32) -> Vec<Secondary> {
        let at = |s: u32| start + s * width * height;
        (0..n).map(|s| Secondary { width, height, free_offset: at(s), ..Default::default() }).collect()
    }

    /// Every level of every camera lies after the images, one after another, and the buffer
    /// stays within the budget: a rig too large for five levels gets fewer, the same for each.
    #[test]
    fn minima_levels_follow_the_images_and_fit_the_budget() {
        for (n, size, want) in [(1, (640, 480), 5), (3, (97, 33), 5), (7, (1280, 720), 4), (7, (4096, 4096), 0)] {
            let images = (n + 1) * size.0 * size.1;
            let mut cams = secondaries(n, size, size.0 * size.1);
            let (levels, words) = free_minima_levels(&mut cams, images);
            assert!(u64::from(words) * 4 <= MINIMA_BUDGET_BYTES || want == 0, "{n} x {size:?}");
            let top = want.min(size.0.min(size.1).ilog2());
            assert_eq!(levels.len() as u32, top, "{n} x {size:?}");
            let mut next = images;
            for k in 1..=top {
                for c in &cams {
                    assert_eq!(c.levels, top);
                    assert_eq!(c.level_offset(k), next, "{n} x {size:?}: level {k}");
                    next += c.width * c.height;
                }
            }
            assert_eq!(words, next);
            assert!(cams.iter().all(|c| c.level_offset(0) == c.free_offset));
        }
    }
}
