// The depth grid map (Sec. V) of one secondary camera k. CPU twin: src/gpu/cpu/map_build.rs;
// core: SecondaryMap::build and SecondaryMap::visible_interval in src/map.rs.

@group(0) @binding(0) var<uniform> params: MapParams;
@group(0) @binding(1) var<storage, read_write> rays: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> visible: array<vec2<f32>>;

// `a = K_k R_kp u` of every principal pixel corner, `u` through `(i - 0.5, j - 0.5)` with z = 1.
@compute @workgroup_size(WG_LINEAR)
fn corner_rays(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>, @builtin(local_invocation_index) li: u32) {
    let c = flat_workgroup(wid, nwg) * WG_LINEAR + li;
    let cw = params.principal.width + 1u;
    if c >= cw * (params.principal.height + 1u) {
        return;
    }
    let i = c % cw;
    let j = c / cw;
    let u = vec3<f32>((f32(i) - 0.5 - params.principal.cx) / params.principal.fx, (f32(j) - 0.5 - params.principal.cy) / params.principal.fy, 1.0);
    let a = params.m0.xyz * u.x + params.m1.xyz * u.y + params.m2.xyz * u.z;
    rays[params.corner_offset + c] = vec4<f32>(a, 0.0);
}

// Per principal pixel, the principal depths where its four corner rays are inside camera k's
// image: each constraint `alpha t + beta > 0` is a half-line. `(1, 0)` when never.
@compute @workgroup_size(WG_LINEAR)
fn visible_intervals(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>, @builtin(local_invocation_index) li: u32) {
    let c = flat_workgroup(wid, nwg) * WG_LINEAR + li;
    if c >= params.principal.width * params.principal.height {
        return;
    }
    let gx = c % params.principal.width;
    let gy = c / params.principal.width;
    let cw = params.principal.width + 1u;
    let base = params.corner_offset + gy * cw + gx;
    let w = f32(params.k_width) - 0.5;
    let h = f32(params.k_height) - 0.5;
    let b = params.origin.xyz;
    var lo = params.d_min;
    var hi = params.d_max;
    var never = false;
    for (var n = 0u; n < 4u; n++) {
        let a = rays[base + (n & 1u) + (n >> 1u) * cw].xyz;
        var alpha = array<f32, 5>(a.z, a.x + 0.5 * a.z, w * a.z - a.x, a.y + 0.5 * a.z, h * a.z - a.y);
        var beta = array<f32, 5>(b.z - MIN_DEPTH_K, b.x + 0.5 * b.z, w * b.z - b.x, b.y + 0.5 * b.z, h * b.z - b.y);
        for (var m = 0u; m < 5u; m++) {
            if alpha[m] > 0.0 {
                lo = max(lo, -beta[m] / alpha[m]);
            } else if alpha[m] < 0.0 {
                hi = min(hi, -beta[m] / alpha[m]);
            } else if beta[m] <= 0.0 {
                never = true;
            }
        }
    }
    if never || lo > hi {
        visible[params.visible_offset + c] = vec2<f32>(1.0, 0.0);
    } else {
        visible[params.visible_offset + c] = vec2<f32>(lo, hi);
    }
}
