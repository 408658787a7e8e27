//! Depth frames: the images ([`image`]), the robot's body in them from its model
//! ([`robot_body`]), and what each camera's pixels say about space ([`evidence`]), after the
//! hole rule ([`holes`]).

pub mod evidence;
pub mod holes;
pub mod image;
pub mod robot_body;

pub use evidence::{Evidence, EvidenceBuffers, PixelKind, RobotShadow};
pub use image::{CameraFrame, DepthFormat, DepthImage, Frame, decode_depth, load_depth};
pub use robot_body::{JOINTS_FILE, load_robot_pose};
