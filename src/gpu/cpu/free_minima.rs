//! Twin of `shaders/free_minima.wgsl`: one level of every secondary camera's square minima,
//! pixel by pixel as the invocations compute them.

use crate::gpu::layout::MinimaLevel;

/// Entry point `free_minima` over all of its invocations.
pub fn free_minima(level: &MinimaLevel, evidence_depth: &mut [f32]) {
    for camera in &level.cameras[..level.camera_count as usize] {
        for y in 0..camera.height {
            for x in 0..camera.width {
                let x2 = (x + camera.half).min(camera.width - 1);
                let r0 = camera.src_offset + y * camera.width;
                let r1 = camera.src_offset + (y + camera.half).min(camera.height - 1) * camera.width;
                let e = |at: u32| evidence_depth[at as usize];
                let a = e(r0 + x).min(e(r0 + x2));
                let b = e(r1 + x).min(e(r1 + x2));
                evidence_depth[(camera.dst_offset + y * camera.width + x) as usize] = a.min(b);
            }
        }
    }
}
