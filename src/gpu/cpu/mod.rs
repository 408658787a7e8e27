//! CPU twins of the WGSL passes: for `shaders/<pass>.wgsl`, `<pass>.rs` with functions of the
//! entry points' names, following the shader line for line in f32.

pub mod frame_evidence;
pub mod free_minima;
pub mod map_build;
pub mod query;
pub mod query_reduce;
pub mod robot_body;

pub use frame_evidence::frame_evidence;
pub use free_minima::free_minima;
pub use map_build::{corner_rays, visible_intervals};
pub use query::{QueryBindings, query};
pub use query_reduce::query_reduce;
pub use robot_body::robot_body;
