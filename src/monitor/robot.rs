//! The robot's body as each camera sees it: a depth image per camera at a joint state, from a
//! robot model the monitor does not know.

use crate::error::Result;
use crate::frame::DepthImage;

use super::joints::JointState;

/// Renders the robot's own depth (metres, camera `z`, `0` where no robot) as camera `camera`
/// (rig order) sees it at `joints`, on the rig camera's virtual pinhole image (its
/// intrinsics, after any remap of raw images). `Ok(None)`: the robot is not in view.
///
/// The monitor calls it from its worker thread, off the query path, once per camera image it
/// builds a frame from, at the joint state interpolated at that image's timestamp.
pub trait RobotRenderer: Send + Sync {
    fn render(&self, joints: &JointState, camera: usize) -> Result<Option<DepthImage>>;
}

impl<F> RobotRenderer for F
where
    F: Fn(&JointState, usize) -> Result<Option<DepthImage>> + Send + Sync,
{
    fn render(&self, joints: &JointState, camera: usize) -> Result<Option<DepthImage>> {
        self(joints, camera)
    }
}
