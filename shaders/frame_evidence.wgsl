// What each pixel says about space along its ray, for one frame. CPU twin:
// src/gpu/cpu/frame_evidence.rs; core: Evidence::new, pixel_kind and in_silhouette_ring in
// src/frame/evidence.rs.
// Output `evidence_depth`: the principal's occupied_from, then each secondary's free_until, in the
// global pixel index space of EvidenceParams.cameras. The host has applied the hole rule
// (src/frame/holes.rs): an invalid pixel of a filled region arrives as the metres word -f, its
// fill depth negated. `robot_in` holds two words a pixel: the robot's entry and exit depths.

@group(0) @binding(0) var<uniform> params: EvidenceParams;
@group(0) @binding(1) var<storage, read> depth_in: array<u32>;
@group(0) @binding(2) var<storage, read> robot_in: array<u32>;
@group(0) @binding(3) var<storage, read_write> evidence_depth: array<f32>;
@group(0) @binding(4) var<storage, read_write> observed: array<u32>;

// Metres of a depth word; 0 for invalid (0, NaN, inf, negative). The host converts 16-bit frames
// (src/gpu/plan.rs, pack_frame_u16): the hole rule needs the metres there.
fn to_metres(word: u32) -> f32 {
    let v = bitcast<f32>(word);
    if (word & INF_BITS) == INF_BITS || !(v > 0.0) {
        return 0.0;
    }
    return v;
}

// The fill depth of pixel `g`'s word: f > 0 for a filled hole (a finite negative metres word),
// else 0.
fn hole_fill(word: u32) -> f32 {
    let v = bitcast<f32>(word);
    if (word & INF_BITS) == INF_BITS || !(v < 0.0) {
        return 0.0;
    }
    return -v;
}

// m - k sigma(m), at least 0: the depth up to which a measurement shows free space.
fn free_depth(m: f32, camera: EvidenceCamera) -> f32 {
    return max(m - camera.noise_k * (camera.noise_a + camera.noise_b * m * m), 0.0);
}

fn pixel_kind(m: f32, r: f32) -> u32 {
    if m <= 0.0 {
        return KIND_INVALID;
    } else if r > 0.0 && abs(m - r) <= params.tolerance_abs + params.tolerance_per_m2 * r * r {
        return KIND_ROBOT;
    }
    return KIND_SURFACE;
}

// Whether camera pixel `i` (global index g = pixel_offset + i), with measured depth m and no robot
// depth of its own, has an 8-neighbour whose robot depth r_n is within tolerance of m: the
// robot's silhouette ring (in_silhouette_ring).
fn in_silhouette_ring(camera: EvidenceCamera, i: u32, m: f32) -> bool {
    let width = camera.width;
    let height = camera.pixel_count / width;
    let x = i % width;
    let y = i / width;
    for (var ny = max(y, 1u) - 1u; ny <= min(y + 1u, height - 1u); ny++) {
        for (var nx = max(x, 1u) - 1u; nx <= min(x + 1u, width - 1u); nx++) {
            let r = to_metres(robot_in[2u * (camera.pixel_offset + ny * width + nx)]);
            if r > 0.0 && abs(m - r) <= params.tolerance_abs + params.tolerance_per_m2 * r * r {
                return true;
            }
        }
    }
    return false;
}

@compute @workgroup_size(WG_LINEAR)
fn frame_evidence(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>, @builtin(local_invocation_index) li: u32) {
    let g = flat_workgroup(wid, nwg) * WG_LINEAR + li;
    if g >= params.total_pixels {
        return;
    }
    var k = 0u;
    for (var c = 1u; c < params.camera_count; c++) {
        if g >= params.cameras[c].pixel_offset {
            k = c;
        }
    }
    let camera = params.cameras[k];
    if g - camera.pixel_offset >= camera.pixel_count {
        return;
    }
    let word = depth_in[g];
    let m = to_metres(word);
    var r = 0.0;
    var exit = 0.0;
    if camera.has_robot != ROBOT_NONE {
        r = to_metres(robot_in[2u * g]);
    }
    if camera.has_robot == ROBOT_ENTRY_EXIT {
        exit = to_metres(robot_in[2u * g + 1u]);
    }
    var kind = pixel_kind(m, r);
    if kind == KIND_SURFACE && r == 0.0 && camera.has_robot != ROBOT_NONE && in_silhouette_ring(camera, g - camera.pixel_offset, m) {
        // The robot's edge just outside its model's outline: nothing assumed behind it.
        kind = KIND_ROBOT;
        r = m;
        exit = m;
    }
    // Where the robot ends along the ray (RobotShadow::robot_end).
    let robot_end = max(exit, r + params.thickness);
    if k == 0u {
        var occupied = 0.0;
        var seen = 0u;
        if kind == KIND_INVALID {
            occupied = hole_fill(word);
        } else if kind == KIND_SURFACE {
            occupied = free_depth(m, camera);
            seen = 1u;
        } else if kind == KIND_ROBOT {
            // Case iv: free up to the robot, the robot's own extent, then gray.
            occupied = robot_end;
        }
        evidence_depth[g] = occupied;
        observed[g] = seen;
    } else {
        var free = 0.0;
        if kind == KIND_INVALID {
            free = hole_fill(word);
        } else if kind == KIND_SURFACE {
            free = free_depth(m, camera);
        } else if kind == KIND_ROBOT {
            if params.shadow_free != 0u {
                free = infinity();
            } else {
                free = robot_end;
            }
        }
        evidence_depth[g] = free;
    }
}
