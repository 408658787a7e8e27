//! CPU twin of `shaders/map_build.wgsl`, line for line in f32.

use crate::gpu::layout::{MIN_DEPTH_K, MapParams};

/// Twin of the `corner_rays` entry point: `a = K_k R_kp u` of every principal pixel corner.
pub fn corner_rays(params: &MapParams, rays: &mut [[f32; 4]]) {
    let cw = params.principal.width + 1;
    for c in 0..cw * (params.principal.height + 1) {
        let i = c % cw;
        let j = c / cw;
        let u = [
            (i as f32 - 0.5 - params.principal.cx) / params.principal.fx,
            (j as f32 - 0.5 - params.principal.cy) / params.principal.fy,
            1.0,
        ];
        let a: [f32; 3] = std::array::from_fn(|r| params.m0[r] * u[0] + params.m1[r] * u[1] + params.m2[r] * u[2]);
        rays[(params.corner_offset + c) as usize] = [a[0], a[1], a[2], 0.0];
    }
}

/// Twin of the `visible_intervals` entry point.
pub fn visible_intervals(params: &MapParams, rays: &[[f32; 4]], visible: &mut [[f32; 2]]) {
    for c in 0..params.principal.width * params.principal.height {
        let gx = c % params.principal.width;
        let gy = c / params.principal.width;
        let cw = params.principal.width + 1;
        let base = params.corner_offset + gy * cw + gx;
        let w = params.k_width as f32 - 0.5;
        let h = params.k_height as f32 - 0.5;
        let b = params.origin;
        let mut lo = params.d_min;
        let mut hi = params.d_max;
        let mut never = false;
        for n in 0..4u32 {
            let a = rays[(base + (n & 1) + (n >> 1) * cw) as usize];
            let alpha = [a[2], a[0] + 0.5 * a[2], w * a[2] - a[0], a[1] + 0.5 * a[2], h * a[2] - a[1]];
            let beta = [b[2] - MIN_DEPTH_K, b[0] + 0.5 * b[2], w * b[2] - b[0], b[1] + 0.5 * b[2], h * b[2] - b[1]];
            for m in 0..5 {
                if alpha[m] > 0.0 {
                    lo = lo.max(-beta[m] / alpha[m]);
                } else if alpha[m] < 0.0 {
                    hi = hi.min(-beta[m] / alpha[m]);
                } else if beta[m] <= 0.0 {
                    never = true;
                }
            }
        }
        visible[(params.visible_offset + c) as usize] = if never || lo > hi { [1.0, 0.0] } else { [lo, hi] };
    }
}
