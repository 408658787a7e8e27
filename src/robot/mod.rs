//! The robot's own body, from its URDF: the model (links, joints, geometry as triangles), its
//! pose for given joint positions, and along every camera ray where the ray enters the robot and
//! leaves it again.

pub mod body;
pub mod joints;
pub mod kinematics;
pub mod mesh;
pub mod model;
pub mod posed;
#[cfg(feature = "scene")]
pub mod synthetic;

pub use body::{BodyImage, BodyRenderer, render_bodies, render_body, render_body_with_threads};
pub use joints::{JointPositions, load_joints_csv, parse_joints_csv};
pub use model::{GeometrySource, LoadOptions, RobotModel, RobotModelSpec};
pub use posed::PosedRobot;
