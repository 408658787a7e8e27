//! Depth frames: the images ([`image`]) and what each camera's pixels say about space
//! ([`evidence`]).

pub mod evidence;
pub mod image;

pub use evidence::{Evidence, PixelKind, RobotShadow};
pub use image::{CameraFrame, DepthImage, Frame, load_depth};
