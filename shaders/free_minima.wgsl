// One level k of every secondary camera's square minima, an invocation per pixel: the minimum
// of its free_until over the 2^k x 2^k square whose first pixel it is (cut at the image's edge),
// from four squares of level k - 1. CPU twin: src/gpu/cpu/free_minima.rs. Level 0 is the
// evidence pass's free_until image; the levels follow the images in evidence_depth
// (Plan::minima), and the query's footprint tests read them (footprint_clears in query.wgsl).
// The evidence holds no NaN (frame_evidence.wgsl), so min is exact and order-free.

// A storage buffer per level, not a uniform: lavapipe recompiles a pass for each new uniform
// value (BENCHMARKS.md, ninth session).
@group(0) @binding(0) var<storage, read> level: MinimaLevel;
@group(0) @binding(1) var<storage, read_write> evidence_depth: array<f32>;

// A workgroup per MINIMA_TILE x MINIMA_TILE pixels of camera `id.z`: the pixel from the
// invocation's position, without an integer division (which a software adapter does lane by
// lane: the linear layout cost lavapipe about 60-90 ms a frame for the bundled rig's 5 levels).
@compute @workgroup_size(MINIMA_TILE, MINIMA_TILE)
fn free_minima(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.z >= level.camera_count {
        return;
    }
    let camera = level.cameras[id.z];
    // A camera without this level has width 0.
    if id.x >= camera.width || id.y >= camera.height {
        return;
    }
    let x2 = min(id.x + camera.half, camera.width - 1u);
    let r0 = camera.src_offset + id.y * camera.width;
    let r1 = camera.src_offset + min(id.y + camera.half, camera.height - 1u) * camera.width;
    let a = min(evidence_depth[r0 + id.x], evidence_depth[r0 + x2]);
    let b = min(evidence_depth[r1 + id.x], evidence_depth[r1 + x2]);
    evidence_depth[camera.dst_offset + id.y * camera.width + id.x] = min(a, b);
}
