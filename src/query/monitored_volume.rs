//! The principal camera's monitored volume: where the grid's answers stop, the points it cannot
//! answer for, and eq. (11)'s answer finished from a scan's accumulators. One definition for the
//! CPU query and the GPU path's host side.

use glam::DVec3;

use crate::camera::{Intrinsics, Pose};
use crate::grid::DepthGrid;
use crate::map::DepthGridMap;
use crate::query::evaluate::Mode;
use crate::query::point_cell_distance::direction;
use crate::query::result::{PointResult, Status};
use crate::query::window::{PixelWindow, surveillance_window};

/// Why the grid cannot answer for a point at `p` (principal frame, metres), if it cannot:
/// behind the camera, outside the image, or outside the grid's depth range.
pub fn unmonitored_point(i: &Intrinsics, grid: &DepthGrid, p: DVec3) -> Option<Status> {
    if !(p.z > 0.0) {
        return Some(Status::BehindCamera);
    }
    let q = i.depth_point_from_camera(p);
    if !i.contains(q.px, q.py) {
        Some(Status::OutsideView)
    } else if !(p.z >= grid.d_min() && p.z < grid.d_max()) {
        Some(Status::OutsideGrid)
    } else {
        None
    }
}

/// The principal pixels a point at `p` with radius `rho` (metres) scans in `mode`: its
/// surveillance window (errata item 1), or the whole image.
pub fn point_window(i: &Intrinsics, p: DVec3, rho: f64, mode: Mode) -> PixelWindow {
    match mode {
        Mode::Image => PixelWindow::whole(i),
        Mode::All | Mode::Min => surveillance_window(i, p, rho).unwrap_or(PixelWindow::whole(i)),
    }
}

/// A plane of the principal camera's monitored volume: inside where `normal · p >= offset`
/// (principal frame, metres; `normal` unit length).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoundaryPlane {
    pub normal: DVec3,
    pub offset: f64,
}

/// Where the grid's answers stop: the boundaries of the principal camera's monitored volume
/// beyond which the workspace goes on, and the workspace in the world frame grown by the largest
/// cell's diameter (metres), so that a cell is dropped only when all of it is outside.
#[derive(Clone, Debug, PartialEq)]
pub struct MonitoredVolume {
    pub boundary: Vec<BoundaryPlane>,
    pub workspace_grown: Option<(DVec3, DVec3)>,
}

impl MonitoredVolume {
    pub fn new(map: &DepthGridMap) -> Self {
        let rig = map.rig();
        let principal = rig.principal();
        let principal_from_world = principal.world_from_camera.inverse();
        let i = principal.intrinsics;
        let grid = map.grid();
        let (w, h) = (i.width as f64 - 0.5, i.height as f64 - 0.5);
        let planes = [
            (DVec3::new(i.fx, 0.0, i.cx + 0.5), 0.0),
            (DVec3::new(-i.fx, 0.0, w - i.cx), 0.0),
            (DVec3::new(0.0, i.fy, i.cy + 0.5), 0.0),
            (DVec3::new(0.0, -i.fy, h - i.cy), 0.0),
            (DVec3::Z, grid.d_min()),
            (DVec3::NEG_Z, -grid.d_max()),
        ];
        let workspace_corners = rig.workspace.map(|ws| ws.corners().map(|c| principal_from_world.transform_point(c)));
        let boundary = planes
            .into_iter()
            .map(|(n, offset)| {
                let len = n.length();
                BoundaryPlane { normal: n / len, offset: offset / len }
            })
            .filter(|plane| match &workspace_corners {
                None => true,
                Some(corners) => corners.iter().any(|c| plane.normal.dot(*c) < plane.offset),
            })
            .collect();
        let workspace_grown = rig.workspace.map(|ws| {
            let d = grid.d_max();
            let corner_ray = [(-0.5, -0.5), (w, -0.5), (-0.5, h), (w, h)]
                .map(|(x, y)| i.ray_camera(x, y).length())
                .into_iter()
                .fold(0.0, f64::max);
            let last = grid.far(grid.cells() - 1) - grid.near(grid.cells() - 1);
            let diameter = ((d / i.fx).powi(2) + (d / i.fy).powi(2) + (last * corner_ray).powi(2)).sqrt();
            (ws.min - DVec3::splat(diameter), ws.max + DVec3::splat(diameter))
        });
        MonitoredVolume { boundary, workspace_grown }
    }

    /// Whether the workspace may cut a point within `reach` (metres) of `world` (world frame):
    /// false when that ball, padded for rounding, lies inside the grown workspace.
    pub fn may_cut(&self, world: DVec3, reach: f64) -> bool {
        self.workspace_grown.is_some_and(|(min, max)| {
            let r = DVec3::splat(reach * (1.0 + 1e-9) + 1e-6);
            !((world - r).cmpge(min).all() && (world + r).cmple(max).all())
        })
    }

    /// Eq. (11)'s answer from the scan's accumulators (principal frame: the point `p`, the nearest
    /// obstacle distance `best` and point `nearest`, the sum of unit vectors `sum` over `count`
    /// pixels), with the unmonitored space and the statuses, in the world frame. The unmonitored
    /// space reads `margin` (metres) nearer than its boundary: under the capability rule the
    /// centre of an unseen object may lie beyond it and its surface `c/2` nearer.
    pub fn finish(
        &self,
        world: &Pose,
        p: DVec3,
        rho: f64,
        (best, nearest, sum, count): (f64, DVec3, DVec3, u32),
        mode: Mode,
        margin: f64,
    ) -> PointResult {
        let (mut bound, mut bound_normal) = (f64::INFINITY, DVec3::ZERO);
        for plane in &self.boundary {
            let s = plane.normal.dot(p) - plane.offset;
            if s < bound {
                bound = s;
                bound_normal = plane.normal;
            }
        }
        let surface = bound;
        let bound = bound - margin;
        let cells_direction = match mode {
            Mode::Min => direction(p, nearest),
            Mode::All | Mode::Image => sum / count.max(1) as f64,
        };
        let count = if mode == Mode::Min { u32::from(count > 0) } else { count };
        if bound < rho && bound <= best {
            let dir = if count > 0 { cells_direction } else { -bound_normal };
            return PointResult {
                distance: bound.max(0.0),
                direction: world.rotation * dir,
                count,
                nearest: Some(world.transform_point(p - bound_normal * surface)),
                status: Status::Unmonitored,
            };
        }
        if count > 0 {
            return PointResult {
                distance: best,
                direction: world.rotation * cells_direction,
                count,
                nearest: Some(world.transform_point(nearest)),
                status: Status::Obstacle,
            };
        }
        PointResult { distance: f64::INFINITY, direction: DVec3::ZERO, count: 0, nearest: None, status: Status::Clear }
    }
}
