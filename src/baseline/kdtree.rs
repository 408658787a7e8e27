//! The point-cloud baseline (PCL-style): every camera's valid, non-robot pixels back-projected to
//! world points (eq. 3, then inverse eq. 1), cropped to the workspace, in a k-d tree ([`kiddo`]);
//! per control point the nearest point within `rho`.
//!
//! Blind to occlusion, as PCL-based monitors are: space hidden behind a surface, behind the
//! robot, or at an invalid pixel is taken as free. Robot pixels are removed with the rig's
//! [`crate::rig::RobotTolerance`], the same test as [`crate::frame::evidence::pixel_kind`]. The
//! tree is built on one thread (kiddo's parallel build needs its `rayon` feature); queries use
//! every core.

use glam::DVec3;
use kiddo::{ImmutableKdTree, SquaredEuclidean};

use crate::frame::Frame;
use crate::frame::evidence::{PixelKind, pixel_kind};
use crate::query::ControlPoint;
use crate::rig::{Aabb, Rig};

use super::nearest::Nearest;
use super::parallel::map_indices;

/// World points (metres) seen by the cameras, robot removed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PointCloud {
    pub points: Vec<[f32; 3]>,
}

impl PointCloud {
    /// Back-projects every surface pixel of every camera; points outside `crop` are dropped.
    pub fn from_frame(rig: &Rig, frame: &Frame, crop: Option<Aabb>) -> Self {
        let mut points = Vec::new();
        for (camera, images) in rig.cameras.iter().zip(&frame.cameras) {
            let i = camera.intrinsics;
            let pose = camera.world_from_camera;
            let robot = images.robot.as_ref().map(|r| r.metres.as_slice());
            for (pixel, &m) in images.depth.metres.iter().enumerate() {
                let r = robot.map_or(0.0, |r| r[pixel]);
                if pixel_kind(m, r, &rig.robot_tolerance) != PixelKind::Surface {
                    continue;
                }
                let (x, y) = ((pixel % i.width as usize) as f64, (pixel / i.width as usize) as f64);
                let world = pose.transform_point(i.ray_camera(x, y) * m as f64);
                if crop.is_none_or(|b| b.contains(world)) {
                    points.push(world.as_vec3().to_array());
                }
            }
        }
        PointCloud { points }
    }
}

/// A k-d tree over a [`PointCloud`].
pub struct PointCloudTree {
    points: Vec<[f32; 3]>,
    tree: Option<ImmutableKdTree<f32, 3>>,
}

impl PointCloudTree {
    pub fn build(cloud: PointCloud) -> Self {
        let tree = (!cloud.points.is_empty()).then(|| {
            ImmutableKdTree::new_from_slice(&cloud.points).expect("a non-empty cloud of finite points builds")
        });
        PointCloudTree { points: cloud.points, tree }
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The nearest cloud point strictly within `rho` (metres) of the world point `p`.
    pub fn nearest(&self, p: DVec3, rho: f64) -> Option<Nearest> {
        let tree = self.tree.as_ref()?;
        let found = tree.query(&p.as_vec3().to_array()).nearest_one::<SquaredEuclidean<f32>>().execute();
        let point = DVec3::from_array(self.points[found.item as usize].map(f64::from));
        let distance = (point - p).length();
        (distance < rho).then_some(Nearest { distance, point })
    }

    /// [`PointCloudTree::nearest`] for every control point, shared out over `threads` (0 = every
    /// core).
    pub fn nearest_all(&self, points: &[ControlPoint], threads: usize) -> Vec<Option<Nearest>> {
        map_indices(points.len(), threads, |n| self.nearest(points[n].position, points[n].rho))
    }
}
