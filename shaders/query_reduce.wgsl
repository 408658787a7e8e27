// Each point's tiles reduced in job order: counts and direction sums added, the nearest taken
// with ties to the lowest scan key. CPU twin: src/gpu/cpu/query_reduce.rs.

@group(0) @binding(0) var<storage, read> params: QueryParams;
@group(0) @binding(1) var<storage, read> points: array<PointJob>;
@group(0) @binding(2) var<storage, read> partials: array<Accum>;
@group(0) @binding(3) var<storage, read_write> accums: array<Accum>;

@compute @workgroup_size(WG_LINEAR)
fn query_reduce(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>, @builtin(local_invocation_index) li: u32) {
    let n = flat_workgroup(wid, nwg) * WG_LINEAR + li;
    if n >= params.point_count {
        return;
    }
    let point = points[n];
    var best_bits = INF_BITS;
    var key = NO_HIT;
    var nearest = vec3<f32>(0.0);
    var sum = vec3<f32>(0.0);
    var count = 0u;
    for (var j = 0u; j < point.jobs; j++) {
        let part = partials[point.job_offset + j];
        count += part.count;
        sum += part.sum;
        let bits = bitcast<u32>(part.best);
        if part.count > 0u && (bits < best_bits || (bits == best_bits && part.key < key)) {
            best_bits = bits;
            key = part.key;
            nearest = part.nearest;
        }
    }
    accums[n] = Accum(nearest, bitcast<f32>(best_bits), sum, count, key, 0u, 0u, 0u);
}
