//! The GPU path (wgpu, WGSL): the depth grid map in storage buffers, every control point
//! evaluated in parallel. Each pass in `shaders/` has a CPU twin in [`cpu`]; [`CpuTwin`] runs them
//! all; [`GpuQuery`] runs them on a device;
//! [`crate::Engine`] chooses between them and the CPU query.

pub mod bindings;
pub mod context;
pub mod cpu;
pub mod error;
pub mod gpu_query;
pub mod gpu_robot_body;
pub mod layout;
pub mod pass;
pub mod plan;
pub mod principal_occupied;
pub mod twin;

pub use context::{AdapterPreference, GpuContext, describe_adapter};
pub use error::GpuError;
pub use gpu_query::{GpuEvidence, GpuMapTables, GpuQuery};
pub use gpu_robot_body::GpuRobotBody;
pub use plan::{FrameU16, Plan, PreparedPoint};
pub use twin::CpuTwin;
