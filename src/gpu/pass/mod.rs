//! The GPU path's host code, one type per WGSL pass: each owns its pipeline, the buffers it
//! writes, and its bind group (made by binding name, [`super::bindings`]), and records itself into
//! an encoder. Data flows one way, as on the CPU: map build → frame evidence → free minima → query →
//! reduce.

pub mod frame_evidence;
pub mod free_minima;
pub mod map_build;
pub mod query;
pub mod query_reduce;
pub mod robot_body;

pub use frame_evidence::FrameEvidencePass;
pub use free_minima::FreeMinimaPass;
pub use map_build::MapBuildPass;
pub use query::QueryPass;
pub use query_reduce::QueryReducePass;
pub use robot_body::{BodyInput, RobotBodyPass};

use super::bindings::Entry;
use super::error::GpuError;
use super::layout::shader_source;

pub(crate) const STORAGE: wgpu::BufferUsages =
    wgpu::BufferUsages::STORAGE.union(wgpu::BufferUsages::COPY_DST).union(wgpu::BufferUsages::COPY_SRC);
pub(crate) const UNIFORM: wgpu::BufferUsages = wgpu::BufferUsages::UNIFORM.union(wgpu::BufferUsages::COPY_DST);
pub(crate) const READBACK: wgpu::BufferUsages = wgpu::BufferUsages::MAP_READ.union(wgpu::BufferUsages::COPY_DST);

pub(crate) fn buffer(device: &wgpu::Device, label: &'static str, size: u64, usage: wgpu::BufferUsages) -> wgpu::Buffer {
    // wgpu refuses empty bindings; 16 bytes is the smallest any struct here takes.
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size.max(16),
        usage,
        mapped_at_creation: false,
    })
}

/// A compute pipeline of one entry point and the layout of its group 0 (wgpu derives it from the
/// shader, so no binding list is kept by hand).
#[derive(Debug)]
pub struct ComputePipeline {
    pub entry: &'static Entry,
    pub pipeline: wgpu::ComputePipeline,
    pub layout: wgpu::BindGroupLayout,
}

impl ComputePipeline {
    pub fn new(device: &wgpu::Device, entry: &'static Entry) -> Self {
        let source = shader_source(entry.shader.name).expect("every entry's shader is in bindings::SHADERS");
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(entry.shader.name),
            source: wgpu::ShaderSource::Wgsl(source.into()),
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(entry.name),
            layout: None,
            module: &module,
            entry_point: Some(entry.name),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            cache: None,
        });
        let layout = pipeline.get_bind_group_layout(0);
        ComputePipeline { entry, pipeline, layout }
    }

    /// A bind group of buffers named like the shader's variables.
    pub fn bind(&self, device: &wgpu::Device, buffers: &[(&str, &wgpu::Buffer)]) -> wgpu::BindGroup {
        self.entry.bind(device, &self.layout, buffers)
    }

    /// Records one dispatch of `groups` workgroups (see [`dispatch_grid`]).
    pub fn record(&self, encoder: &mut wgpu::CommandEncoder, bind: &wgpu::BindGroup, groups: (u32, u32)) {
        self.record_3d(encoder, bind, [groups.0, groups.1, 1]);
    }

    /// Records one dispatch of `x × y × z` workgroups.
    pub fn record_3d(&self, encoder: &mut wgpu::CommandEncoder, bind: &wgpu::BindGroup, [x, y, z]: [u32; 3]) {
        let mut pass = encoder
            .begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some(self.entry.name), timestamp_writes: None });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, bind, &[]);
        pass.dispatch_workgroups(x, y, z);
    }
}

/// `workgroups` laid out as `x × y` within the device's per-dimension limit (the shaders flatten
/// them back, `flat_workgroup`).
pub fn dispatch_grid(workgroups: u32, limits: &wgpu::Limits) -> Result<(u32, u32), GpuError> {
    let max = limits.max_compute_workgroups_per_dimension;
    let x = workgroups.min(max).max(1);
    let y = workgroups.div_ceil(x);
    if y > max {
        return Err(GpuError::Limit { what: "workgroups per dimension", needed: y as u64, limit: max as u64 });
    }
    Ok((x, y))
}

/// The largest one storage binding may be on this device (bytes).
pub fn binding_limit(limits: &wgpu::Limits) -> u64 {
    limits.max_storage_buffer_binding_size.min(limits.max_buffer_size)
}

/// `needed` bytes if one storage binding can hold them.
pub fn check_binding(limits: &wgpu::Limits, binding: &'static str, needed: u64) -> Result<u64, GpuError> {
    let limit = binding_limit(limits);
    if needed > limit { Err(GpuError::BindingTooLarge { binding, needed, limit }) } else { Ok(needed) }
}
