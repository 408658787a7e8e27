//! CPU twin of `shaders/frame_evidence.wgsl`, line for line in f32.

use crate::gpu::layout::{
    EvidenceCamera, EvidenceParams, INF_BITS, KIND_INVALID, KIND_ROBOT, KIND_SURFACE, ROBOT_ENTRY_EXIT, ROBOT_NONE,
};

fn to_metres(word: u32) -> f32 {
    let v = f32::from_bits(word);
    if (word & INF_BITS) == INF_BITS || !(v > 0.0) {
        return 0.0;
    }
    v
}

/// Twin of `hole_fill`.
fn hole_fill(word: u32) -> f32 {
    let v = f32::from_bits(word);
    if (word & INF_BITS) == INF_BITS || !(v < 0.0) {
        return 0.0;
    }
    -v
}

/// Twin of `free_depth` (the core's is [`crate::rig::DepthNoise::free_depth`]).
fn free_depth(m: f32, camera: &EvidenceCamera) -> f32 {
    (m - camera.noise_k * (camera.noise_a + camera.noise_b * m * m)).max(0.0)
}

/// Twin of `pixel_kind` (the core's is [`crate::frame::evidence::pixel_kind`], in f64 tolerance).
pub fn pixel_kind(params: &EvidenceParams, m: f32, r: f32) -> u32 {
    if m <= 0.0 {
        return KIND_INVALID;
    } else if r > 0.0 && (m - r).abs() <= params.tolerance_abs + params.tolerance_per_m2 * r * r {
        return KIND_ROBOT;
    }
    KIND_SURFACE
}

/// Twin of `in_silhouette_ring` (the core's is [`crate::frame::evidence::in_silhouette_ring`]).
fn in_silhouette_ring(params: &EvidenceParams, robot_in: &[u32], camera: &EvidenceCamera, i: u32, m: f32) -> bool {
    let width = camera.width;
    let height = camera.pixel_count / width;
    let (x, y) = (i % width, i / width);
    for ny in y.max(1) - 1..=(y + 1).min(height - 1) {
        for nx in x.max(1) - 1..=(x + 1).min(width - 1) {
            let r = to_metres(robot_in[2 * (camera.pixel_offset + ny * width + nx) as usize]);
            if r > 0.0 && (m - r).abs() <= params.tolerance_abs + params.tolerance_per_m2 * r * r {
                return true;
            }
        }
    }
    false
}

/// Twin of the `frame_evidence` entry point.
pub fn frame_evidence(
    params: &EvidenceParams,
    depth_in: &[u32],
    robot_in: &[u32],
    evidence_depth: &mut [f32],
    observed: &mut [u32],
) {
    for g in 0..params.total_pixels {
        let mut k = 0;
        for c in 1..params.camera_count {
            if g >= params.cameras[c as usize].pixel_offset {
                k = c;
            }
        }
        let camera = params.cameras[k as usize];
        if g - camera.pixel_offset >= camera.pixel_count {
            continue;
        }
        let word = depth_in[g as usize];
        let m = to_metres(word);
        let mut r = 0.0;
        let mut exit = 0.0;
        if camera.has_robot != ROBOT_NONE {
            r = to_metres(robot_in[2 * g as usize]);
        }
        if camera.has_robot == ROBOT_ENTRY_EXIT {
            exit = to_metres(robot_in[2 * g as usize + 1]);
        }
        let mut kind = pixel_kind(params, m, r);
        if kind == KIND_SURFACE
            && r == 0.0
            && camera.has_robot != ROBOT_NONE
            && in_silhouette_ring(params, robot_in, &camera, g - camera.pixel_offset, m)
        {
            kind = KIND_ROBOT;
            r = m;
            exit = m;
        }
        let robot_end = exit.max(r + params.thickness);
        if k == 0 {
            let mut occupied = 0.0;
            let mut seen = 0;
            if kind == KIND_INVALID {
                occupied = hole_fill(word);
            } else if kind == KIND_SURFACE {
                occupied = free_depth(m, &camera);
                seen = 1;
            } else if kind == KIND_ROBOT {
                occupied = robot_end;
            }
            evidence_depth[g as usize] = occupied;
            observed[g as usize] = seen;
        } else {
            let mut free = 0.0;
            if kind == KIND_INVALID {
                free = hole_fill(word);
            } else if kind == KIND_SURFACE {
                free = free_depth(m, &camera);
            } else if kind == KIND_ROBOT {
                if params.shadow_free != 0 {
                    free = f32::INFINITY;
                } else {
                    free = robot_end;
                }
            }
            evidence_depth[g as usize] = free;
        }
    }
}
