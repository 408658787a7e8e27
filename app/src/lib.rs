//! depthgrid-inspector: an egui window onto the depthgrid library. It shows what the cameras see
//! and what they cannot (gray area, cell by cell), the distances the library reports, and whether
//! the rig is calibrated. It holds no algorithm: every number on screen comes from `depthgrid`.
//!
//! The state ([`Inspector`]) is plain data; [`ui::show`] draws it and applies what the user does.
//! [`InspectorApp`] runs it in eframe; [`screenshot`] renders one view to a PNG without a window.

#![allow(clippy::neg_cmp_op_on_partial_ord, reason = "`!(a < b)` is how a NaN is turned away")]

pub mod analysis;
pub mod app;
pub mod args;
pub mod clock;
pub mod colormap;
pub mod inputs;
pub mod live;
pub mod playback;
pub mod screenshot;
pub mod state;
pub mod textures;
pub mod ui;

pub use app::InspectorApp;
pub use depthgrid::engine::GpuDevice;
pub use inputs::{InputPaths, Inputs};
pub use state::{Inspector, View};
