//! Synthetic scenes and depth frames: solid primitives in the world frame, exact ray-cast depth
//! images, Kinect-like noise, and the paper's experimental setup bundled as assets.

pub mod avoid;
pub mod bundled;
pub mod depth_png;
pub mod noise;
pub mod primitive;
pub mod render;
pub mod rng;
pub mod robot;
pub mod run_csv;
pub mod world;

pub use noise::NoiseModel;
pub use primitive::{Capsule, Cuboid, Cylinder, Plane, Shape, Sphere};
pub use render::DepthRender;
pub use world::{Hit, Primitive, Scene};
