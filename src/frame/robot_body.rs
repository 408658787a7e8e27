//! The robot's body in a frame, from its model: per camera, where each pixel's ray enters the
//! robot and where it leaves it again ([`crate::robot::render_bodies`]), at the frame's joint
//! positions. Measured depths within the robot tolerance of the entry are the robot; the space
//! between entry and exit is the robot in every camera, never an obstacle.

use std::path::Path;

use crate::error::{Error, Result};
use crate::frame::{DepthImage, Frame};
use crate::rig::Rig;
use crate::robot::{JointPositions, PosedRobot, load_joints_csv, render_bodies};

/// The joint positions file of a frames folder.
pub const JOINTS_FILE: &str = "joints.csv";

impl Frame {
    /// The frame with each camera's robot entry and exit depths rendered from `robot` (the
    /// rig's robot posed at this frame's joint positions), in place of any robot images.
    pub fn with_robot_body(mut self, rig: &Rig, robot: &PosedRobot) -> Frame {
        for (body, f) in render_bodies(robot, &rig.cameras).into_iter().zip(&mut self.cameras) {
            let (width, height, entry, exit) = body.into_parts();
            f.robot = DepthImage::from_metres(width, height, entry);
            f.robot_exit = DepthImage::from_metres(width, height, exit);
        }
        self
    }
}

/// The rig's robot posed at the joint positions of `<dir>/joints.csv`; `None` when the rig has
/// no robot URDF. A rig with one and no joints file is an error: without the joints the robot's
/// pixels would read as obstacles, or its body be guessed.
pub fn load_robot_pose(rig: &Rig, dir: &Path) -> Result<Option<PosedRobot>> {
    let Some(robot) = &rig.robot else { return Ok(None) };
    let path = dir.join(JOINTS_FILE);
    if !path.is_file() {
        return Err(Error::Frame {
            path: path.clone(),
            camera: rig.principal().name.clone(),
            message: format!(
                "missing: the rig's robot ({}) needs the frame's joint positions (`joint,position` lines)",
                robot.urdf.display()
            ),
        });
    }
    let joints: JointPositions = load_joints_csv(&path)?;
    robot.pose(&joints).map(Some)
}
