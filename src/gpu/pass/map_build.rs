//! `map_build.wgsl` on the host: per secondary camera, its corner rays and visible intervals
//! (twin: `gpu::cpu::map_build`).

use super::super::bindings::{CORNER_RAYS, VISIBLE_INTERVALS};
use super::super::error::GpuError;
use super::super::layout::{MapParams, WG_LINEAR};
use super::super::plan::Plan;
use super::{ComputePipeline, STORAGE, UNIFORM, buffer, check_binding, dispatch_grid};

/// One secondary camera's build: its parameters and bind groups.
struct CameraBuild {
    corners_bind: wgpu::BindGroup,
    visible_bind: wgpu::BindGroup,
    // Kept alive for the bind groups.
    _params: wgpu::Buffer,
}

/// The map's tables on the GPU and the pass that fills them.
pub struct MapBuildPass {
    corner_rays: ComputePipeline,
    visible_intervals: ComputePipeline,
    cameras: Vec<CameraBuild>,
    corner_groups: (u32, u32),
    pixel_groups: (u32, u32),
    /// `a` of every principal pixel corner, per secondary camera in turn (`vec4`, `w` unused).
    pub rays: wgpu::Buffer,
    /// Per secondary camera in turn, per principal pixel, `[lo, hi]` (metres).
    pub visible: wgpu::Buffer,
}

impl MapBuildPass {
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        plan: &Plan,
        limits: &wgpu::Limits,
    ) -> Result<Self, GpuError> {
        let s = plan.secondaries.len().max(1) as u64;
        let rays_size = check_binding(limits, "the map's corner rays", s * plan.corners as u64 * 16)?;
        let visible_size = check_binding(limits, "the map's visible intervals", s * plan.pixels() as u64 * 8)?;
        let corner_rays = ComputePipeline::new(device, &CORNER_RAYS);
        let visible_intervals = ComputePipeline::new(device, &VISIBLE_INTERVALS);
        let rays = buffer(device, "map corner rays", rays_size, STORAGE);
        let visible = buffer(device, "map visible intervals", visible_size, STORAGE);
        let cameras = plan
            .map_params
            .iter()
            .map(|params| {
                let u = buffer(device, "map build params", size_of::<MapParams>() as u64, UNIFORM);
                queue.write_buffer(&u, 0, bytemuck::bytes_of(params));
                CameraBuild {
                    corners_bind: corner_rays.bind(device, &[("params", &u), ("rays", &rays)]),
                    visible_bind: visible_intervals
                        .bind(device, &[("params", &u), ("rays", &rays), ("visible", &visible)]),
                    _params: u,
                }
            })
            .collect();
        Ok(MapBuildPass {
            corner_rays,
            visible_intervals,
            cameras,
            corner_groups: dispatch_grid(plan.corners.div_ceil(WG_LINEAR), limits)?,
            pixel_groups: dispatch_grid(plan.pixels().div_ceil(WG_LINEAR), limits)?,
            rays,
            visible,
        })
    }

    /// Records the whole build: per camera, its corner rays, then the intervals they bound.
    pub fn record(&self, encoder: &mut wgpu::CommandEncoder) {
        for c in &self.cameras {
            self.corner_rays.record(encoder, &c.corners_bind, self.corner_groups);
            self.visible_intervals.record(encoder, &c.visible_bind, self.pixel_groups);
        }
    }
}
