//! Depth frames: the images ([`image`]) and what each camera's pixels say about space
//! ([`evidence`]), after the hole rule ([`holes`]).

pub mod evidence;
pub mod holes;
pub mod image;

pub use evidence::{Evidence, PixelKind, RobotShadow};
pub use image::{CameraFrame, DepthFormat, DepthImage, Frame, decode_depth, load_depth};
