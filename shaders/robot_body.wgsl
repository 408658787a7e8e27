// The robot's body along each pixel's ray: one invocation per pixel walks its tile's triangles
// (set up and binned on the host), keeps up to BODY_MAX_HITS hits, sorts them by depth (entries
// first at equal depths) and resolves the first stretch inside the robot. More hits than kept:
// exit = entry = the nearest hit (safe). CPU twin: src/gpu/cpu/robot_body.rs.

@group(0) @binding(0) var<uniform> params: BodyParams;
@group(0) @binding(1) var<storage, read> tile_start: array<u32>;
@group(0) @binding(2) var<storage, read> tile_entries: array<BodyTileEntry>;
@group(0) @binding(3) var<storage, read> triangles: array<BodyTriangle>;
@group(0) @binding(4) var<storage, read_write> body: array<vec2<f32>>;

// Inside an edge: positive, or exactly 0 on a top-left edge.
fn edge_inside(e: f32, tie: bool) -> bool {
    return e > 0.0 || (e == 0.0 && tie);
}

@compute @workgroup_size(BODY_TILE, BODY_TILE)
fn robot_body(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>, @builtin(local_invocation_id) lid: vec3<u32>) {
    let tile = flat_workgroup(wid, nwg);
    if tile >= params.tiles_x * params.tiles_y {
        return;
    }
    let u = (tile % params.tiles_x) * BODY_TILE + lid.x;
    let v = (tile / params.tiles_x) * BODY_TILE + lid.y;
    if u >= params.width || v >= params.height {
        return;
    }
    let x = f32(lid.x);
    let y = f32(lid.y);
    var zs: array<f32, BODY_MAX_HITS>;
    var facings: array<i32, BODY_MAX_HITS>;
    var n = 0u;
    var overflow = false;
    var nearest = infinity();
    for (var k = tile_start[tile]; k < tile_start[tile + 1u]; k++) {
        let entry = tile_entries[k];
        let t = triangles[entry.triangle];
        let e0 = t.a.x * x + (t.b.x * y + entry.c.x);
        let e1 = t.a.y * x + (t.b.y * y + entry.c.y);
        let e2 = t.a.z * x + (t.b.z * y + entry.c.z);
        let inside = edge_inside(e0, (t.ties & 1u) != 0u) && edge_inside(e1, (t.ties & 2u) != 0u)
            && edge_inside(e2, (t.ties & 4u) != 0u);
        if !inside {
            continue;
        }
        let z = t.a.w / (e0 + e1 + e2);
        if !(z > params.near && z < infinity()) {
            continue;
        }
        nearest = min(nearest, z);
        if n < BODY_MAX_HITS {
            zs[n] = z;
            facings[n] = t.facing;
            n++;
        } else {
            overflow = true;
        }
    }
    // Insertion sort: depth, then entries before surfaces before exits.
    for (var i = 1u; i < n; i++) {
        let z = zs[i];
        let f = facings[i];
        var j = i;
        while j > 0u && (zs[j - 1u] > z || (zs[j - 1u] == z && facings[j - 1u] < f)) {
            zs[j] = zs[j - 1u];
            facings[j] = facings[j - 1u];
            j--;
        }
        zs[j] = z;
        facings[j] = f;
    }
    var z_in = 0.0;
    var z_out = 0.0;
    if overflow {
        z_in = nearest;
        z_out = nearest;
    } else if n > 0u {
        z_in = zs[0];
        z_out = z_in;
        if facings[0] == 1 {
            var inside_count = 0;
            for (var i = 0u; i < n; i++) {
                inside_count += facings[i];
                if inside_count == 0 && facings[i] == -1 {
                    // The next closed hit: an entry within `touch` continues the stretch.
                    var touching = false;
                    for (var j = i + 1u; j < n; j++) {
                        if facings[j] != 0 {
                            touching = facings[j] == 1 && zs[j] - zs[i] <= params.touch;
                            break;
                        }
                    }
                    if !touching {
                        z_out = zs[i];
                        break;
                    }
                }
            }
        }
    }
    body[v * params.width + u] = vec2<f32>(z_in, z_out);
}
