//! `frame_evidence.wgsl` on the host: a frame's depth words in, each camera's evidence out
//! (twin: `gpu::cpu::frame_evidence`).

use super::super::bindings::FRAME_EVIDENCE_ENTRY;
use super::super::error::GpuError;
use super::super::layout::{EvidenceParams, WG_LINEAR};
use super::super::plan::Plan;
use super::{ComputePipeline, STORAGE, UNIFORM, buffer, check_binding, dispatch_grid};

pub struct FrameEvidencePass {
    pipeline: ComputePipeline,
    params: wgpu::Buffer,
    depth_in: wgpu::Buffer,
    robot_in: wgpu::Buffer,
    bind: wgpu::BindGroup,
    groups: (u32, u32),
    /// Principal `occupied_from`, then each secondary's `free_until`, at [`Plan::cameras`]'s
    /// offsets (metres); after them the secondaries' square minima ([`Plan::minima`]).
    pub evidence_depth: wgpu::Buffer,
    /// Principal `observed` (1 or 0).
    pub observed: wgpu::Buffer,
}

impl FrameEvidencePass {
    pub fn new(device: &wgpu::Device, plan: &Plan, limits: &wgpu::Limits) -> Result<Self, GpuError> {
        let frame_size = check_binding(limits, "the frame's depth images", plan.total_pixels as u64 * 4)?;
        let pipeline = ComputePipeline::new(device, &FRAME_EVIDENCE_ENTRY);
        let params = buffer(device, "evidence params", size_of::<EvidenceParams>() as u64, UNIFORM);
        let depth_in = buffer(device, "depth images", frame_size, STORAGE);
        let robot_size = check_binding(limits, "the frame's robot entry and exit depths", 2 * frame_size)?;
        let robot_in = buffer(device, "robot depth images", robot_size, STORAGE);
        // The images' evidence, then the secondaries' square minima (`free_minima.wgsl`).
        let evidence_size =
            check_binding(limits, "the frame's evidence and square minima", plan.evidence_words as u64 * 4)?;
        let evidence_depth = buffer(device, "evidence depth", evidence_size, STORAGE);
        let observed = buffer(device, "principal observed", plan.pixels() as u64 * 4, STORAGE);
        let bind = pipeline.bind(
            device,
            &[
                ("params", &params),
                ("depth_in", &depth_in),
                ("robot_in", &robot_in),
                ("evidence_depth", &evidence_depth),
                ("observed", &observed),
            ],
        );
        let groups = dispatch_grid(plan.total_pixels.div_ceil(WG_LINEAR), limits)?;
        Ok(FrameEvidencePass { pipeline, params, depth_in, robot_in, bind, groups, evidence_depth, observed })
    }

    /// Queues a frame's words (`robot` only when some camera has a robot image).
    pub fn upload(&self, queue: &wgpu::Queue, params: &EvidenceParams, depth: &[u32], robot: Option<&[u32]>) {
        queue.write_buffer(&self.params, 0, bytemuck::bytes_of(params));
        queue.write_buffer(&self.depth_in, 0, bytemuck::cast_slice(depth));
        if let Some(robot) = robot {
            queue.write_buffer(&self.robot_in, 0, bytemuck::cast_slice(robot));
        }
    }

    pub fn record(&self, encoder: &mut wgpu::CommandEncoder) {
        self.pipeline.record(encoder, &self.bind, self.groups);
    }
}
