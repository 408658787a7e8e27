//! `query_reduce.wgsl` on the host: each point's tiles into one accumulator, copied to a
//! readback buffer (twin: `gpu::cpu::query_reduce`).

use super::super::bindings::QUERY_REDUCE_ENTRY;
use super::super::error::GpuError;
use super::super::layout::{Accum, WG_LINEAR};
use super::{ComputePipeline, QueryPass, READBACK, STORAGE, buffer, dispatch_grid};

pub struct QueryReducePass {
    pipeline: ComputePipeline,
    /// Per point, its accumulators.
    pub accums: wgpu::Buffer,
    /// Where the accumulators are read back from.
    pub staging: wgpu::Buffer,
    bind: wgpu::BindGroup,
}

impl QueryReducePass {
    /// The pass for `query`'s buffers; made again whenever they grow.
    pub fn new(device: &wgpu::Device, query: &QueryPass) -> Self {
        let pipeline = ComputePipeline::new(device, &QUERY_REDUCE_ENTRY);
        let (accums, staging, bind) = Self::buffers(&pipeline, device, query);
        QueryReducePass { pipeline, accums, staging, bind }
    }

    /// Buffers for `query`'s capacity.
    pub fn resize(&mut self, device: &wgpu::Device, query: &QueryPass) {
        (self.accums, self.staging, self.bind) = Self::buffers(&self.pipeline, device, query);
    }

    fn buffers(
        pipeline: &ComputePipeline,
        device: &wgpu::Device,
        query: &QueryPass,
    ) -> (wgpu::Buffer, wgpu::Buffer, wgpu::BindGroup) {
        let bytes = query.point_capacity as u64 * size_of::<Accum>() as u64;
        let accums = buffer(device, "query results", bytes, STORAGE);
        let staging = buffer(device, "query readback", bytes, READBACK);
        let bind = pipeline.bind(
            device,
            &[("params", &query.params), ("points", &query.points), ("partials", &query.partials), ("accums", &accums)],
        );
        (accums, staging, bind)
    }

    /// Records the reduction of `points` points and the copy of their results to the staging
    /// buffer.
    pub fn record(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        points: u32,
        limits: &wgpu::Limits,
    ) -> Result<(), GpuError> {
        self.pipeline.record(encoder, &self.bind, dispatch_grid(points.div_ceil(WG_LINEAR), limits)?);
        encoder.copy_buffer_to_buffer(&self.accums, 0, &self.staging, 0, points as u64 * size_of::<Accum>() as u64);
        Ok(())
    }
}
