//! CPU twin of `shaders/robot_body.wgsl`.

use crate::gpu::layout::{BODY_MAX_HITS, BODY_TILE, BodyParams, BodyTileEntry, BodyTriangle};

fn edge_inside(e: f32, tie: bool) -> bool {
    e > 0.0 || (e == 0.0 && tie)
}

/// Twin of the `robot_body` entry point: every invocation of every tile, in f32.
pub fn robot_body(
    params: &BodyParams,
    tile_start: &[u32],
    tile_entries: &[BodyTileEntry],
    triangles: &[BodyTriangle],
    body: &mut [[f32; 2]],
) {
    const MAX: usize = BODY_MAX_HITS as usize;
    for tile in 0..params.tiles_x * params.tiles_y {
        for ly in 0..BODY_TILE {
            for lx in 0..BODY_TILE {
                let u = (tile % params.tiles_x) * BODY_TILE + lx;
                let v = (tile / params.tiles_x) * BODY_TILE + ly;
                if u >= params.width || v >= params.height {
                    continue;
                }
                let (x, y) = (lx as f32, ly as f32);
                let mut zs = [0.0f32; MAX];
                let mut facings = [0i32; MAX];
                let mut n = 0usize;
                let mut overflow = false;
                let mut nearest = f32::INFINITY;
                for k in tile_start[tile as usize]..tile_start[tile as usize + 1] {
                    let entry = tile_entries[k as usize];
                    let t = triangles[entry.triangle as usize];
                    let e0 = t.a[0] * x + (t.b[0] * y + entry.c[0]);
                    let e1 = t.a[1] * x + (t.b[1] * y + entry.c[1]);
                    let e2 = t.a[2] * x + (t.b[2] * y + entry.c[2]);
                    let inside = edge_inside(e0, t.ties & 1 != 0)
                        && edge_inside(e1, t.ties & 2 != 0)
                        && edge_inside(e2, t.ties & 4 != 0);
                    if !inside {
                        continue;
                    }
                    let z = t.a[3] / (e0 + e1 + e2);
                    if !(z > params.near && z < f32::INFINITY) {
                        continue;
                    }
                    nearest = nearest.min(z);
                    if n < MAX {
                        zs[n] = z;
                        facings[n] = t.facing;
                        n += 1;
                    } else {
                        overflow = true;
                    }
                }
                // Insertion sort: depth, then entries before surfaces before exits.
                for i in 1..n {
                    let (z, f) = (zs[i], facings[i]);
                    let mut j = i;
                    while j > 0 && (zs[j - 1] > z || (zs[j - 1] == z && facings[j - 1] < f)) {
                        zs[j] = zs[j - 1];
                        facings[j] = facings[j - 1];
                        j -= 1;
                    }
                    zs[j] = z;
                    facings[j] = f;
                }
                let (mut z_in, mut z_out) = (0.0, 0.0);
                if overflow {
                    (z_in, z_out) = (nearest, nearest);
                } else if n > 0 {
                    z_in = zs[0];
                    z_out = z_in;
                    if facings[0] == 1 {
                        let mut inside_count = 0;
                        for i in 0..n {
                            inside_count += facings[i];
                            if inside_count == 0 && facings[i] == -1 {
                                // The next closed hit: an entry within `touch` continues the stretch.
                                let mut touching = false;
                                for j in i + 1..n {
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
                body[(v * params.width + u) as usize] = [z_in, z_out];
            }
        }
    }
}

/// The twin on `input`, as a [`crate::robot::BodyImage`].
pub fn robot_body_image(input: &crate::gpu::pass::robot_body::BodyInput) -> crate::robot::BodyImage {
    let p = &input.params;
    let mut body = vec![[f32::NAN; 2]; p.width as usize * p.height as usize];
    robot_body(p, &input.tile_start, &input.tile_entries, &input.triangles, &mut body);
    crate::robot::BodyImage::from_parts(
        p.width,
        p.height,
        body.iter().map(|b| b[0]).collect(),
        body.iter().map(|b| b[1]).collect(),
    )
}
