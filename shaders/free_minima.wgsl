// One level k of every secondary camera's square minima, one invocation per pixel: the minimum
// of its free_until over the 2^k x 2^k square whose first pixel it is (cut at the image's edge),
// from four squares of level k - 1. CPU twin: src/gpu/cpu/free_minima.rs. Level 0 is the
// evidence pass's free_until image; the levels follow the images in evidence_depth
// (Plan::minima), and the query's footprint tests read them (footprint_clears in query.wgsl).
// The evidence holds no NaN (frame_evidence.wgsl), so min is exact and order-free.

// A storage buffer per level, not a uniform: lavapipe recompiles a pass for each new uniform
// value (BENCHMARKS.md, ninth session).
@group(0) @binding(0) var<storage, read> level: MinimaLevel;
@group(0) @binding(1) var<storage, read_write> evidence_depth: array<f32>;

@compute @workgroup_size(WG_LINEAR)
fn free_minima(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>, @builtin(local_invocation_index) li: u32) {
    let g = flat_workgroup(wid, nwg) * WG_LINEAR + li;
    if g >= level.pixels {
        return;
    }
    // The last camera whose pixels start at or before g (a camera without this level starts
    // where the next one does).
    var k = 0u;
    for (var c = 1u; c < level.camera_count; c++) {
        if g >= level.cameras[c].first_pixel {
            k = c;
        }
    }
    let camera = level.cameras[k];
    let i = g - camera.first_pixel;
    let x = i % camera.width;
    let y = i / camera.width;
    let x2 = min(x + camera.half, camera.width - 1u);
    let r0 = camera.src_offset + y * camera.width;
    let r1 = camera.src_offset + min(y + camera.half, camera.height - 1u) * camera.width;
    let a = min(evidence_depth[r0 + x], evidence_depth[r0 + x2]);
    let b = min(evidence_depth[r1 + x], evidence_depth[r1 + x2]);
    evidence_depth[camera.dst_offset + i] = min(a, b);
}
