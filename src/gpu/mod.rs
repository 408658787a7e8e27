//! The GPU path (wgpu, WGSL): the depth grid map in storage buffers, every control point
//! evaluated in parallel. Each pass in `shaders/` has a CPU twin in [`cpu`]; [`CpuTwin`] runs them
//! all; [`GpuQuery`] is the engine.

pub mod context;
pub mod cpu;
pub mod engine;
pub mod error;
pub mod layout;
pub mod pipelines;
pub mod plan;
pub mod twin;

pub use context::{AdapterPreference, Backend, Chosen, GpuContext, choose_backend, describe_adapter};
pub use engine::{GpuEvidence, GpuMapTables, GpuQuery};
pub use error::GpuError;
pub use plan::{Plan, PreparedPoint};
pub use twin::CpuTwin;
