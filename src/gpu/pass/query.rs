//! `query.wgsl` on the host: every point's window tiles against the map and the frame's evidence
//! (twin: `gpu::cpu::query`). Its job buffers grow to the largest cycle seen.

use super::super::bindings::QUERY_ENTRY;
use super::super::error::GpuError;
use super::super::layout::{Accum, PointJob, QueryParams, Secondary};
use super::super::plan::Plan;
use super::{ComputePipeline, FrameEvidencePass, MapBuildPass, STORAGE, UNIFORM, binding_limit, buffer, dispatch_grid};

pub struct QueryPass {
    pipeline: ComputePipeline,
    /// The cycle's [`QueryParams`]; `query_reduce` reads it too.
    pub params: wgpu::Buffer,
    boundaries: wgpu::Buffer,
    secondaries: wgpu::Buffer,
    /// The points' jobs, up to `point_capacity`.
    pub points: wgpu::Buffer,
    /// Per tile, its accumulators, up to `job_capacity`.
    pub partials: wgpu::Buffer,
    bind: wgpu::BindGroup,
    pub point_capacity: u32,
    pub job_capacity: u32,
}

impl QueryPass {
    /// The pass with room for `points` points and `jobs` tiles, reading `map`'s and
    /// `evidence`'s outputs.
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        plan: &Plan,
        (map, evidence): (&MapBuildPass, &FrameEvidencePass),
        (points, jobs): (u32, u32),
    ) -> Self {
        let pipeline = ComputePipeline::new(device, &QUERY_ENTRY);
        let params = buffer(device, "query params", size_of::<QueryParams>() as u64, UNIFORM);
        let boundaries = buffer(device, "grid boundaries", plan.boundaries.len() as u64 * 4, STORAGE);
        queue.write_buffer(&boundaries, 0, bytemuck::cast_slice(&plan.boundaries));
        let secondaries = buffer(
            device,
            "secondary cameras",
            (plan.secondaries.len().max(1) * size_of::<Secondary>()) as u64,
            STORAGE,
        );
        queue.write_buffer(&secondaries, 0, bytemuck::cast_slice(&plan.secondaries));
        let (point_buffer, partials) = job_buffers(device, points, jobs);
        let bind =
            bind(&pipeline, device, [&params, &boundaries, &secondaries], (map, evidence), (&point_buffer, &partials));
        QueryPass {
            pipeline,
            params,
            boundaries,
            secondaries,
            points: point_buffer,
            partials,
            bind,
            point_capacity: points,
            job_capacity: jobs,
        }
    }

    /// Room for `points` and `jobs` at least (powers of two, so growing is rare); whether the
    /// buffers were made anew.
    pub fn reserve(
        &mut self,
        device: &wgpu::Device,
        limits: &wgpu::Limits,
        inputs: (&MapBuildPass, &FrameEvidencePass),
        points: u32,
        jobs: u32,
    ) -> Result<bool, GpuError> {
        if self.point_capacity >= points && self.job_capacity >= jobs {
            return Ok(false);
        }
        let limit = binding_limit(limits);
        let accum = size_of::<Accum>() as u64;
        let max_jobs = (limit / accum).min(u32::MAX as u64) as u32;
        if jobs > max_jobs {
            return Err(GpuError::BindingTooLarge {
                binding: "the query's per-tile partials",
                needed: jobs as u64 * accum,
                limit,
            });
        }
        self.point_capacity = points.max(self.point_capacity).next_power_of_two();
        self.job_capacity = jobs.max(self.job_capacity).next_power_of_two().min(max_jobs);
        (self.points, self.partials) = job_buffers(device, self.point_capacity, self.job_capacity);
        self.bind = bind(
            &self.pipeline,
            device,
            [&self.params, &self.boundaries, &self.secondaries],
            inputs,
            (&self.points, &self.partials),
        );
        Ok(true)
    }

    pub fn upload(&self, queue: &wgpu::Queue, params: &QueryParams, jobs: &[PointJob]) {
        queue.write_buffer(&self.params, 0, bytemuck::bytes_of(params));
        queue.write_buffer(&self.points, 0, bytemuck::cast_slice(jobs));
    }

    /// Records one workgroup per job (tile); nothing when there are none.
    pub fn record(&self, encoder: &mut wgpu::CommandEncoder, jobs: u32, limits: &wgpu::Limits) -> Result<(), GpuError> {
        if jobs > 0 {
            self.pipeline.record(encoder, &self.bind, dispatch_grid(jobs, limits)?);
        }
        Ok(())
    }
}

fn job_buffers(device: &wgpu::Device, points: u32, jobs: u32) -> (wgpu::Buffer, wgpu::Buffer) {
    (
        buffer(device, "control point jobs", points as u64 * size_of::<PointJob>() as u64, STORAGE),
        buffer(device, "query partials", jobs as u64 * size_of::<Accum>() as u64, STORAGE),
    )
}

fn bind(
    pipeline: &ComputePipeline,
    device: &wgpu::Device,
    [params, boundaries, secondaries]: [&wgpu::Buffer; 3],
    (map, evidence): (&MapBuildPass, &FrameEvidencePass),
    (points, partials): (&wgpu::Buffer, &wgpu::Buffer),
) -> wgpu::BindGroup {
    pipeline.bind(
        device,
        &[
            ("params", params),
            ("boundaries", boundaries),
            ("secondaries", secondaries),
            ("rays", &map.rays),
            ("visible", &map.visible),
            ("evidence_depth", &evidence.evidence_depth),
            ("observed", &evidence.observed),
            ("points", points),
            ("partials", partials),
        ],
    )
}
