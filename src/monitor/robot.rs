//! The robot's body as each camera sees it: a depth image per camera at a joint state, from a
//! robot model the monitor does not know.

use crate::camera::Camera;
use crate::error::Result;
use crate::frame::DepthImage;
use crate::rig::{Rig, RigRobot};
use crate::robot::render_body;

use super::joints::JointState;

/// Renders the robot's own depth (metres, camera `z`, `0` where no robot) as camera `camera`
/// (rig order) sees it at `joints`, on the rig camera's virtual pinhole image (its
/// intrinsics, after any remap of raw images). `Ok(None)`: the robot is not in view.
///
/// The monitor calls it from its worker thread, off the query path, once per camera image it
/// builds a frame from, at the joint state interpolated at that image's timestamp.
pub trait RobotRenderer: Send + Sync {
    fn render(&self, joints: &JointState, camera: usize) -> Result<Option<DepthImage>>;

    /// The robot's entry depth ([`RobotRenderer::render`]) and, when the renderer knows the
    /// robot's geometry, where each ray leaves it again (`CameraFrame::robot_exit`).
    fn render_body(&self, joints: &JointState, camera: usize) -> Result<Option<(DepthImage, Option<DepthImage>)>> {
        Ok(self.render(joints, camera)?.map(|entry| (entry, None)))
    }
}

/// The rig's robot from its URDF ([`crate::robot`]): its body along every ray of each camera.
pub struct UrdfRenderer {
    robot: RigRobot,
    cameras: Vec<Camera>,
}

impl UrdfRenderer {
    /// The renderer of `rig`'s robot; `None` when the rig names no URDF.
    pub fn new(rig: &Rig) -> Option<Self> {
        rig.robot.clone().map(|robot| UrdfRenderer { robot, cameras: rig.cameras.clone() })
    }
}

impl RobotRenderer for UrdfRenderer {
    fn render(&self, joints: &JointState, camera: usize) -> Result<Option<DepthImage>> {
        Ok(self.render_body(joints, camera)?.map(|(entry, _)| entry))
    }

    fn render_body(&self, joints: &JointState, camera: usize) -> Result<Option<(DepthImage, Option<DepthImage>)>> {
        let posed = self.robot.pose(joints)?;
        let (width, height, entry, exit) = render_body(&posed, &self.cameras[camera]).into_parts();
        let image = |metres| DepthImage { width, height, metres };
        Ok(Some((image(entry), Some(image(exit)))))
    }
}

impl<F> RobotRenderer for F
where
    F: Fn(&JointState, usize) -> Result<Option<DepthImage>> + Send + Sync,
{
    fn render(&self, joints: &JointState, camera: usize) -> Result<Option<DepthImage>> {
        self(joints, camera)
    }
}
