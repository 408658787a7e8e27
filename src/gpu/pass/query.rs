//! `query.wgsl` on the host: every point's window tiles against the map and the frame's evidence
//! (twin: `gpu::cpu::query`). Its job buffers grow to the largest cycle seen; its verdict memo
//! holds the frame's judged gray cells and is cleared with each frame ([`QueryPass::clear_memo`]).

use super::super::bindings::QUERY_ENTRY;
use super::super::error::GpuError;
use super::super::layout::{Accum, PointJob, QueryParams, QuerySecondaries, memo_words};
use super::super::plan::Plan;
use super::{
    ComputePipeline, FrameEvidencePass, MapBuildPass, STORAGE, UNIFORM, binding_limit, buffer, check_binding,
    dispatch_grid,
};

pub struct QueryPass {
    pipeline: ComputePipeline,
    /// The cycle's [`QueryParams`]; `query_reduce` reads it too.
    pub params: wgpu::Buffer,
    boundaries: wgpu::Buffer,
    secondaries: wgpu::Buffer,
    /// The points' jobs, up to `point_capacity`.
    pub points: wgpu::Buffer,
    /// Per window block, its accumulators, up to `job_capacity`.
    pub partials: wgpu::Buffer,
    /// Per window block run, its point and its tile in the point's window, up to `job_capacity`.
    tiles: wgpu::Buffer,
    /// Per principal pixel, [`memo_words`] words of the frame's gray-cell verdicts.
    pub verdicts: wgpu::Buffer,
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
        limits: &wgpu::Limits,
    ) -> Result<Self, GpuError> {
        let pipeline = ComputePipeline::new(device, &QUERY_ENTRY);
        let params = buffer(device, "query params", size_of::<QueryParams>() as u64, STORAGE);
        let boundaries = buffer(device, "grid boundaries", plan.boundaries.len() as u64 * 4, STORAGE);
        queue.write_buffer(&boundaries, 0, bytemuck::cast_slice(&plan.boundaries));
        let secondaries = buffer(device, "secondary cameras", size_of::<QuerySecondaries>() as u64, UNIFORM);
        queue.write_buffer(&secondaries, 0, bytemuck::bytes_of(&plan.query_secondaries()));
        let memo_size = plan.pixels() as u64 * memo_words(plan.grid.cells()) as u64 * 4;
        let verdicts =
            buffer(device, "gray-cell verdicts", check_binding(limits, "the verdict memo", memo_size)?, STORAGE);
        let (point_buffer, partials, tiles) = job_buffers(device, points, jobs);
        let bind = bind(
            &pipeline,
            device,
            [&params, &boundaries, &secondaries],
            (map, evidence),
            [&point_buffer, &partials, &verdicts, &tiles],
        );
        Ok(QueryPass {
            pipeline,
            params,
            boundaries,
            secondaries,
            points: point_buffer,
            partials,
            tiles,
            verdicts,
            bind,
            point_capacity: points,
            job_capacity: jobs,
        })
    }

    /// Records the clearing of the verdict memo: a new frame's cells are not judged yet.
    pub fn clear_memo(&self, encoder: &mut wgpu::CommandEncoder) {
        encoder.clear_buffer(&self.verdicts, 0, None);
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
        (self.points, self.partials, self.tiles) = job_buffers(device, self.point_capacity, self.job_capacity);
        self.bind = bind(
            &self.pipeline,
            device,
            [&self.params, &self.boundaries, &self.secondaries],
            inputs,
            [&self.points, &self.partials, &self.verdicts, &self.tiles],
        );
        Ok(true)
    }

    pub fn upload(&self, queue: &wgpu::Queue, params: &QueryParams, jobs: &[PointJob], tiles: &[[u32; 2]]) {
        queue.write_buffer(&self.params, 0, bytemuck::bytes_of(params));
        queue.write_buffer(&self.points, 0, bytemuck::cast_slice(jobs));
        if !tiles.is_empty() {
            queue.write_buffer(&self.tiles, 0, bytemuck::cast_slice(tiles));
        }
    }

    /// Records one workgroup per job (window block); nothing when there are none.
    pub fn record(&self, encoder: &mut wgpu::CommandEncoder, jobs: u32, limits: &wgpu::Limits) -> Result<(), GpuError> {
        if jobs > 0 {
            self.pipeline.record(encoder, &self.bind, dispatch_grid(jobs, limits)?);
        }
        Ok(())
    }
}

fn job_buffers(device: &wgpu::Device, points: u32, jobs: u32) -> (wgpu::Buffer, wgpu::Buffer, wgpu::Buffer) {
    (
        buffer(device, "control point jobs", points as u64 * size_of::<PointJob>() as u64, STORAGE),
        buffer(device, "query partials", jobs as u64 * size_of::<Accum>() as u64, STORAGE),
        buffer(device, "query tiles", jobs as u64 * size_of::<[u32; 2]>() as u64, STORAGE),
    )
}

fn bind(
    pipeline: &ComputePipeline,
    device: &wgpu::Device,
    [params, boundaries, secondaries]: [&wgpu::Buffer; 3],
    (map, evidence): (&MapBuildPass, &FrameEvidencePass),
    [points, partials, verdicts, tiles]: [&wgpu::Buffer; 4],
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
            ("verdicts", verdicts),
            ("tiles", tiles),
        ],
    )
}
