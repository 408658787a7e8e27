//! `depthgrid bench`: the on-line cycle of the depth grid against the baselines of
//! [`crate::baseline`] on the same frames, its scaling with cameras, control points, `rho` and
//! image size, and the offline map build's time and memory. Inputs are generated from a fixed
//! seed before any timing; every number is the median of several runs.

pub mod avoid_plot;
pub mod config;
pub mod inputs;
pub mod machine;
pub mod plot;
pub mod report;
pub mod robot_body;
pub mod run;
pub mod stream;
pub mod timing;

pub use config::BenchConfig;
pub use report::Report;
pub use run::{run, run_config};
