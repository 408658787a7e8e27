//! `free_minima.wgsl` on the host: after the frame's evidence, each level of the secondary
//! cameras' square minima, one dispatch a level (twin: `gpu::cpu::free_minima`).

use super::super::bindings::FREE_MINIMA_ENTRY;
use super::super::error::GpuError;
use super::super::layout::{MINIMA_TILE, MinimaCamera, MinimaLevel};
use super::super::plan::Plan;
use super::{ComputePipeline, FrameEvidencePass, STORAGE, buffer};

pub struct FreeMinimaPass {
    pipeline: ComputePipeline,
    /// Per level: its parameters (written once: they depend on the rig only), its bind group and
    /// its workgroups.
    levels: Vec<(wgpu::Buffer, wgpu::BindGroup, [u32; 3])>,
}

impl FreeMinimaPass {
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        plan: &Plan,
        evidence: &FrameEvidencePass,
        limits: &wgpu::Limits,
    ) -> Result<Self, GpuError> {
        let pipeline = ComputePipeline::new(device, &FREE_MINIMA_ENTRY);
        let mut levels = Vec::with_capacity(plan.minima.len());
        for level in &plan.minima {
            let params = buffer(device, "minima level", size_of::<MinimaLevel>() as u64, STORAGE);
            queue.write_buffer(&params, 0, bytemuck::bytes_of(level));
            let bind = pipeline.bind(device, &[("level", &params), ("evidence_depth", &evidence.evidence_depth)]);
            // Workgroups over the widest and tallest camera, one layer a camera.
            let cameras = &level.cameras[..level.camera_count as usize];
            let side = |f: fn(&MinimaCamera) -> u32| cameras.iter().map(f).max().unwrap_or(0).div_ceil(MINIMA_TILE);
            let groups = [side(|c| c.width), side(|c| c.height), level.camera_count];
            let max = limits.max_compute_workgroups_per_dimension;
            if let Some(&needed) = groups.iter().find(|&&g| g > max) {
                return Err(GpuError::Limit {
                    what: "workgroups per dimension",
                    needed: needed as u64,
                    limit: max as u64,
                });
            }
            levels.push((params, bind, groups));
        }
        Ok(FreeMinimaPass { pipeline, levels })
    }

    /// Records every level in order: each reads the one before (a pass each, so wgpu orders them).
    pub fn record(&self, encoder: &mut wgpu::CommandEncoder) {
        for (_, bind, groups) in &self.levels {
            self.pipeline.record_3d(encoder, bind, *groups);
        }
    }
}
