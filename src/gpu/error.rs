//! Errors of the GPU path: every wgpu failure becomes one of these, never a panic or a hang.

use std::time::Duration;

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GpuError {
    /// No adapter that the preference takes; `skipped` lists the software adapters passed over
    /// when only hardware was wanted.
    #[error("{}", no_adapter_message(backends, skipped))]
    NoAdapter { backends: String, skipped: Vec<String> },

    #[error("adapter `{adapter}`: cannot open a device: {message}")]
    RequestDevice { adapter: String, message: String },

    #[error("{during}: wgpu validation error: {description}")]
    Validation { during: &'static str, description: String },

    #[error("{during}: the GPU is out of memory")]
    OutOfMemory { during: &'static str },

    #[error("{during}: internal GPU error: {description}")]
    Internal { during: &'static str, description: String },

    #[error("the GPU device was lost: {reason}")]
    DeviceLost { reason: String },

    #[error("{during}: the GPU did not finish within {waited:?}")]
    ReadbackTimeout { during: &'static str, waited: Duration },

    #[error("{during}: mapping the readback buffer failed: {message}")]
    Readback { during: &'static str, message: String },

    /// A buffer larger than the device lets one storage binding be.
    #[error(
        "{binding} needs {needed} bytes in one storage binding, the device's max_storage_buffer_binding_size is {limit}"
    )]
    BindingTooLarge { binding: &'static str, needed: u64, limit: u64 },

    #[error("the device allows {limit} {what}, the GPU path needs {needed}")]
    Limit { what: &'static str, needed: u64, limit: u64 },

    #[error("the rig has {cameras} cameras, the GPU path takes at most {max}")]
    TooManyCameras { cameras: usize, max: usize },

    #[error("frame, camera {camera}: {message}")]
    Frame { camera: usize, message: String },

    #[error("no frame uploaded: call upload_frame before evaluate")]
    NoFrame,

    #[error(transparent)]
    Input(#[from] crate::Error),
}

fn no_adapter_message(backends: &str, skipped: &[String]) -> String {
    if skipped.is_empty() {
        format!(
            "no GPU adapter found ({backends}): install a Vulkan driver, e.g. `apt-get install mesa-vulkan-drivers` for lavapipe"
        )
    } else {
        format!(
            "no hardware GPU adapter ({backends}); found {}: software, slower than the CPU path on the same cores",
            skipped.join(", ")
        )
    }
}

impl GpuError {
    pub(crate) fn from_wgpu(during: &'static str, error: wgpu::Error) -> Self {
        match error {
            wgpu::Error::OutOfMemory { .. } => GpuError::OutOfMemory { during },
            wgpu::Error::Validation { description, .. } => GpuError::Validation { during, description },
            wgpu::Error::Internal { description, .. } => GpuError::Internal { during, description },
        }
    }
}
