//! The GPU path against its CPU twins and against the core CPU query, on lavapipe in CI.
//!
//! Tolerances. The GPU and its twins ([`CpuTwin`]) run the same f32 arithmetic: their per-point
//! accumulators must be equal bit for bit (counts, keys, distances, sums). Against the core
//! (f64 throughout) the statuses must be identical and distances within 1e-4 m; counts are
//! compared exactly too, except that a pixel whose f64 and f32 answers sit on the two sides of a
//! comparison (a cell boundary, `d >= rho`, a confirmation depth) may flip: such flips are
//! counted and must stay below 0.5% of the count plus one. Map: the GPU tables equal the twin's
//! exactly and the f64 rays within 1e-5 relative; footprints derived from them equal the CPU
//! map's (pixel indices equal, depths within 1e-5 relative) except where the f64 footprint's
//! image coordinate lies within 1e-3 px of a pixel edge.

mod common;
mod gpu_common;

use std::mem::{offset_of, size_of};
use std::time::Instant;

use depthgrid::camera::{Camera, Intrinsics};
use depthgrid::frame::{DepthImage, Evidence, PixelKind, RobotShadow};
use depthgrid::gpu::layout::*;
use depthgrid::gpu::pass::BodyInput;
use depthgrid::gpu::{CpuTwin, GpuError, GpuQuery, GpuRobotBody, bindings, layout};
use depthgrid::map::DepthGridMap;
use depthgrid::query::{Confirmation, ControlPoint, Mode, PointResult, Query, QueryOptions, Status};
use depthgrid::rig::Rig;
use depthgrid::robot::BodyImage;
use glam::DVec3;
use gpu_common::{Rng, gpu, random_points, random_rig, random_scene, render_frame};

fn parse(source: &str) -> naga::Module {
    naga::front::wgsl::parse_str(source)
        .unwrap_or_else(|e| panic!("WGSL does not parse:\n{}", e.emit_to_string(source)))
}

#[test]
fn every_shader_parses_and_validates_with_the_prelude() {
    for shader in bindings::SHADERS {
        let name = shader.name;
        let source = layout::shader_source(name).expect("listed");
        let module = parse(&source);
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::default())
            .validate(&module)
            .unwrap_or_else(|e| panic!("{name}.wgsl does not validate:\n{}", e.emit_to_string(&source)));
    }
}

/// Each shader's group-0 bindings as naga finds them: `(binding, name, kind)` in binding order.
fn declared_bindings(module: &naga::Module) -> Vec<(u32, String, bindings::Kind)> {
    let mut out: Vec<_> = module
        .global_variables
        .iter()
        .filter_map(|(_, g)| {
            let b = g.binding.as_ref()?;
            assert_eq!(b.group, 0, "{:?}: every binding is in group 0", g.name);
            let kind = match g.space {
                naga::AddressSpace::Uniform => bindings::Kind::Uniform,
                naga::AddressSpace::Storage { access } if access.contains(naga::StorageAccess::STORE) => {
                    bindings::Kind::StorageRw
                }
                naga::AddressSpace::Storage { .. } => bindings::Kind::Storage,
                other => panic!("{:?}: unexpected address space {other:?}", g.name),
            };
            Some((b.binding, g.name.clone().unwrap_or_default(), kind))
        })
        .collect();
    out.sort_by_key(|b| b.0);
    out
}

#[test]
fn bindings_declared_in_rust_match_every_shader_and_entry_point() {
    for shader in bindings::SHADERS {
        let source = layout::shader_source(shader.name).expect("listed");
        let module = parse(&source);
        let wgsl = declared_bindings(&module);
        let rust: Vec<_> =
            shader.bindings.iter().enumerate().map(|(n, b)| (n as u32, b.name.to_string(), b.kind)).collect();
        assert_eq!(wgsl, rust, "{}.wgsl: bindings in WGSL (left) against src/gpu/bindings.rs (right)", shader.name);
        let info =
            naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::default())
                .validate(&module)
                .expect("validated above");
        for (e, entry) in module.entry_points.iter().enumerate() {
            let used: Vec<String> = module
                .global_variables
                .iter()
                .filter(|(h, g)| g.binding.is_some() && !info.get_entry_point(e)[*h].is_empty())
                .map(|(_, g)| g.name.clone().unwrap_or_default())
                .collect();
            let declared =
                bindings::ENTRIES.iter().find(|d| d.name == entry.name && d.shader.name == shader.name).unwrap_or_else(
                    || panic!("entry point {} of {}.wgsl is not in bindings::ENTRIES", entry.name, shader.name),
                );
            let mut rust_uses: Vec<(u32, String)> =
                declared.bindings().into_iter().map(|(n, b)| (n, b.name.to_string())).collect();
            rust_uses.sort();
            let mut wgsl_uses: Vec<(u32, String)> =
                used.into_iter().map(|name| (wgsl.iter().find(|b| b.1 == name).unwrap().0, name)).collect();
            wgsl_uses.sort();
            assert_eq!(
                wgsl_uses, rust_uses,
                "{}: bindings the entry point uses (left) against its Entry (right)",
                entry.name
            );
        }
    }
    let entries: usize =
        bindings::SHADERS.iter().map(|s| parse(&layout::shader_source(s.name).unwrap()).entry_points.len()).sum();
    assert_eq!(entries, bindings::ENTRIES.len(), "every Entry names an entry point");
    // The query's parameters are a storage buffer, not a uniform: lavapipe recompiled the pass on
    // every dispatch of the uniform (BENCHMARKS.md, ninth session); its tiles are a list the host
    // makes (thirteenth session). Two over WebGPU's default of 8 per stage; native Vulkan drivers
    // allow far more, and a device with fewer is refused.
    assert_eq!(bindings::storage_bindings_needed(), 10, "the query pass binds 10 storage buffers");
}

fn struct_layout(module: &naga::Module, name: &str) -> (Vec<(String, u32)>, u32) {
    for (_, ty) in module.types.iter() {
        if ty.name.as_deref() == Some(name)
            && let naga::TypeInner::Struct { members, span } = &ty.inner
        {
            return (members.iter().map(|m| (m.name.clone().unwrap_or_default(), m.offset)).collect(), *span);
        }
    }
    panic!("struct {name} not in shaders/layout.wgsl");
}

macro_rules! check_layout {
    ($module:expr, $ty:ident { $($field:ident),* $(,)? }) => {{
        let (members, span) = struct_layout(&$module, stringify!($ty));
        let rust: Vec<(String, u32)> = vec![$((stringify!($field).to_string(), offset_of!($ty, $field) as u32)),*];
        assert_eq!(members, rust, "{}: WGSL members and offsets (left) against Rust's (right)", stringify!($ty));
        assert_eq!(span as usize, size_of::<$ty>(), "{}: WGSL size against Rust's", stringify!($ty));
    }};
}

#[test]
fn struct_layouts_match_naga() {
    let module = parse(&format!("{}\n{}", layout::prelude(), layout::LAYOUT_WGSL));
    check_layout!(
        module,
        MapParams {
            m0,
            m1,
            m2,
            origin,
            principal,
            k_width,
            k_height,
            d_min,
            d_max,
            corner_offset,
            visible_offset,
            pad0,
            pad1
        }
    );
    check_layout!(module, Pinhole { fx, fy, cx, cy, width, height, pad0, pad1 });
    check_layout!(
        module,
        Secondary {
            origin,
            width,
            height,
            corner_offset,
            visible_offset,
            free_offset,
            levels,
            pad0,
            pad1,
            level_offset
        }
    );
    check_layout!(module, MinimaCamera { src_offset, dst_offset, width, height, half, pad0, pad1, pad2 });
    check_layout!(module, MinimaLevel { cameras, camera_count, pad0, pad1, pad2 });
    check_layout!(
        module,
        EvidenceCamera { pixel_offset, pixel_count, depth_scale, has_robot, noise_a, noise_b, noise_k, width }
    );
    check_layout!(
        module,
        EvidenceParams {
            cameras,
            tolerance_abs,
            tolerance_per_m2,
            thickness,
            shadow_free,
            camera_count,
            total_pixels,
            pad0,
            pad1
        }
    );
    check_layout!(
        module,
        QueryParams {
            rot0,
            rot1,
            rot2,
            trans,
            ws_min,
            ws_max,
            principal,
            cells,
            secondary_count,
            d_min,
            d_max,
            delta_d,
            log_q,
            quantization,
            confirmation,
            principal_only,
            mode,
            workspace,
            job_count,
            point_count,
            tiles_x,
            disabled_secondaries,
            pad0,
        }
    );
    check_layout!(module, PointJob { p, rho, px, py, job_offset, jobs, x0, y0, x1, y1, tiles_x, pad0, pad1, pad2 });
    check_layout!(module, Accum { nearest, best, sum, count, key, pad0, pad1, pad2 });
    check_layout!(module, BodyParams { width, height, tiles_x, tiles_y, near, touch, pad0, pad1 });
    check_layout!(module, BodyTriangle { a, b, facing, ties, pad0, pad1 });
    check_layout!(module, BodyTileEntry { c, triangle });
}

fn engine(map: &DepthGridMap) -> GpuQuery {
    let g = gpu();
    let mut q = GpuQuery::new(&g.device, &g.queue, map).unwrap_or_else(|e| panic!("GPU engine: {e}"));
    q.poison = true;
    q.watch_device_lost(g.lost_flag());
    q
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-12)
}

/// Pixel edges are at half-integers: how far `u` is from the nearest one.
fn edge_distance(u: f64) -> f64 {
    ((u + 0.5) - (u + 0.5).round()).abs()
}

#[test]
fn gpu_map_equals_cpu_map() {
    for seed in 0..3u64 {
        let mut rng = Rng::new(0x6d61_7000 + seed);
        let rig = random_rig(&mut rng);
        let map = DepthGridMap::build(&rig, &mut |_| {});
        let gpu_query = engine(&map);
        let tables = gpu_query.read_map().expect("map readback");
        let twin = CpuTwin::new(&map).expect("twin");
        assert_eq!(tables.corner_rays.len(), twin.rays.len());
        let mut worst_twin = 0.0f64;
        for (g, t) in tables.corner_rays.iter().zip(&twin.rays) {
            let scale = t[..3].iter().fold(0.0f32, |m, x| m.max(x.abs())) as f64;
            for c in 0..3 {
                worst_twin = worst_twin.max((g[c] as f64 - t[c] as f64).abs() / scale);
            }
        }
        assert!(worst_twin <= 1e-5, "seed {seed}: GPU corner rays differ from the twin's by {worst_twin:e} relative");
        let p = rig.principal();
        let (w, h) = (p.intrinsics.width, p.intrinsics.height);
        let corners = ((w + 1) * (h + 1)) as usize;
        let grid = map.grid();
        let mut checked = 0;
        for (s, secondary) in map.secondaries().iter().enumerate() {
            let k = &rig.cameras[secondary.camera];
            let k_from_p = k.world_from_camera.inverse().compose(&p.world_from_camera);
            let ki = k.intrinsics;
            // The f64 rays, from the calibration.
            for j in 0..=h {
                for i in 0..=w {
                    let v = k_from_p.rotation * p.intrinsics.ray_camera(i as f64 - 0.5, j as f64 - 0.5);
                    let a = [ki.fx * v.x + ki.cx * v.z, ki.fy * v.y + ki.cy * v.z, v.z];
                    let g = tables.corner_rays[s * corners + (j * (w + 1) + i) as usize];
                    let scale = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                    for c in 0..3 {
                        assert!(
                            (g[c] as f64 - a[c]).abs() <= 1e-5 * scale,
                            "seed {seed} camera {s} corner ({i}, {j}): GPU {g:?}, f64 {a:?}"
                        );
                    }
                }
            }
            // Footprints of random cells from the GPU tables against the CPU map's.
            let origin = {
                let t = k_from_p.translation;
                [ki.fx * t.x + ki.cx * t.z, ki.fy * t.y + ki.cy * t.z, t.z]
            };
            for _ in 0..3000 {
                let (gx, gy, gd) = (
                    rng.below(w as usize) as u32,
                    rng.below(h as usize) as u32,
                    rng.below(grid.cells() as usize) as u32,
                );
                let (near, far) = (grid.near(gd), grid.far(gd));
                let cpu = secondary.footprint(gx, gy, near, far);
                let vis = tables.visible[s * (w * h) as usize + (gy * w + gx) as usize];
                let margin = 1e-5 * far;
                let may_see = near >= vis[0] as f64 - margin && far <= vis[1] as f64 + margin;
                // The GPU footprint: the 8 corners of the cell from the GPU rays.
                let base = s * corners + (gy * (w + 1) + gx) as usize;
                let mut bounds = [
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                ];
                let mut in_front = true;
                for n in 0..8 {
                    let a = tables.corner_rays[base + (n & 1) + ((n >> 1) & 1) * (w + 1) as usize];
                    let t = if n >= 4 { far } else { near };
                    let z = t * a[2] as f64 + origin[2];
                    in_front &= z > 1e-6;
                    let (u, v) = ((t * a[0] as f64 + origin[0]) / z, (t * a[1] as f64 + origin[1]) / z);
                    bounds = [
                        bounds[0].min(u),
                        bounds[1].max(u),
                        bounds[2].min(v),
                        bounds[3].max(v),
                        bounds[4].min(z),
                        bounds[5].max(z),
                    ];
                }
                let inside =
                    |u: f64, v: f64| u >= -0.5 && v >= -0.5 && u < ki.width as f64 - 0.5 && v < ki.height as f64 - 0.5;
                let gpu_fp = (may_see && in_front && inside(bounds[0], bounds[2]) && inside(bounds[1], bounds[3]))
                    .then(|| {
                        let px = |u: f64| (u + 0.5).floor() as u32;
                        (px(bounds[0]), px(bounds[2]), px(bounds[1]), px(bounds[3]), bounds[4], bounds[5])
                    });
                let near_edge = bounds[..4].iter().any(|&u| edge_distance(u) < 1e-3);
                match (cpu, gpu_fp) {
                    (None, None) => {}
                    (Some(c), Some(g)) => {
                        if !near_edge {
                            assert_eq!(
                                (c.x0, c.y0, c.x1, c.y1),
                                (g.0, g.1, g.2, g.3),
                                "seed {seed} camera {s} cell ({gx}, {gy}, {gd}): footprint indices"
                            );
                        }
                        assert!(
                            rel(c.d_start, g.4) <= 1e-5 && rel(c.d_end, g.5) <= 1e-5,
                            "seed {seed} cell ({gx}, {gy}, {gd}): depths {c:?} vs {g:?}"
                        );
                        checked += 1;
                    }
                    (c, g) => {
                        assert!(near_edge, "seed {seed} camera {s} cell ({gx}, {gy}, {gd}): CPU {c:?}, GPU {g:?}")
                    }
                }
            }
        }
        eprintln!("seed {seed}: {checked} footprints equal");
    }
}

#[test]
fn gpu_evidence_equals_core_and_twin() {
    // Pixels the hole rule filled with free depth, and with the robot, over all seeds.
    let (mut free_fills, mut robot_fills) = (0, 0);
    // Robot pixels outside the robot image's outline (the silhouette ring), over all seeds.
    let mut ring = 0;
    for seed in 0..6u64 {
        let mut rng = Rng::new(0x6576_6964 + seed);
        let mut rig = random_rig(&mut rng);
        if seed >= 4 {
            // These small images resolve a 5 cm object only near the cameras: a coarser
            // capability makes the hole rule fill their dropouts too.
            rig = rig.with_detection_capability(0.5, std::path::Path::new("<gpu test rig>")).expect("valid");
        }
        let scene = random_scene(&mut rng);
        let mut frame = render_frame(&rig, &scene, &mut rng, 0.05, seed % 2 == 0);
        if seed % 4 == 0 {
            // The robot's exit depth, as its geometry would give it: some way behind the entry.
            for f in &mut frame.cameras {
                let entry = f.robot.as_ref().expect("robot images");
                let metres = entry.metres.iter().map(|&e| if e > 0.0 { e + rng.range(0.0, 0.2) as f32 } else { 0.0 });
                f.robot_exit = DepthImage::from_metres(entry.width, entry.height, metres.collect());
            }
        }
        if seed % 4 == 2 {
            // A robot model inscribed in the robot: its images one pixel short of the outline, which
            // the measurements show (the silhouette ring).
            for f in &mut frame.cameras {
                let entry = f.robot.as_mut().expect("robot images");
                let (w, h) = (entry.width as usize, entry.height as usize);
                let before = entry.metres.clone();
                for y in 0..h {
                    for x in 0..w {
                        let off = |dx: isize, dy: isize| {
                            let (nx, ny) = (x as isize + dx, y as isize + dy);
                            nx < 0
                                || ny < 0
                                || nx >= w as isize
                                || ny >= h as isize
                                || before[ny as usize * w + nx as usize] == 0.0
                        };
                        if off(-1, 0) || off(1, 0) || off(0, -1) || off(0, 1) {
                            entry.metres[y * w + x] = 0.0;
                        }
                    }
                }
            }
        }
        let fills = depthgrid::frame::evidence::hole_fills(&rig, &frame);
        for f in fills.iter().flatten() {
            match f {
                depthgrid::frame::holes::Fill::Free(_) => free_fills += 1,
                depthgrid::frame::holes::Fill::Robot => robot_fills += 1,
                depthgrid::frame::holes::Fill::None => {}
            }
        }
        let map = DepthGridMap::build(&rig, &mut |_| {});
        let mut gpu_query = engine(&map);
        let mut twin = CpuTwin::new(&map).expect("twin");
        let shadows =
            [RobotShadow::Geometry, RobotShadow::Surface, RobotShadow::Thickness { metres: 0.15 }, RobotShadow::Free];
        for shadow in shadows {
            gpu_query.upload_frame(&frame, shadow).expect("upload");
            twin.upload_frame(&frame, shadow).expect("twin upload");
            let got = gpu_query.read_evidence().expect("evidence readback");
            let core = Evidence::new(&rig, &frame, shadow);
            for (kinds, f) in core.kinds().iter().zip(&frame.cameras) {
                if let Some(robot) = &f.robot {
                    let outside = kinds.iter().zip(&robot.metres).filter(|&(&k, &r)| k == PixelKind::Robot && r == 0.0);
                    ring += outside.count();
                }
            }
            let plan = gpu_query.plan();
            let n = plan.pixels() as usize;
            assert_eq!(got.depth[..n], core.occupied_from()[..], "seed {seed}: occupied_from");
            assert_eq!(
                got.observed.iter().map(|&o| o != 0).collect::<Vec<_>>(),
                core.observed(),
                "seed {seed}: observed"
            );
            for (s, free) in core.free_until().iter().enumerate() {
                let at = plan.cameras[s + 1].pixel_offset as usize;
                assert_eq!(&got.depth[at..at + free.len()], &free[..], "seed {seed}: free_until of camera {}", s + 1);
            }
            for (c, ranges) in plan.cameras.iter().enumerate() {
                let r = ranges.pixel_offset as usize..(ranges.pixel_offset + ranges.pixel_count) as usize;
                assert_eq!(
                    got.depth[r.clone()].iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                    twin.evidence_depth[r].iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                    "seed {seed} camera {c}: GPU vs twin"
                );
            }
        }
    }
    eprintln!("hole rule: {free_fills} pixels filled with free depth, {robot_fills} with the robot");
    assert!(free_fills > 0 && robot_fills > 0, "the seeds must exercise both fills");
    eprintln!("silhouette ring: {ring} pixels");
    assert!(ring > 0, "the seeds must exercise the silhouette ring");
}

#[test]
fn free_minima_levels_are_the_square_minima_of_the_evidence() {
    let mut squares = 0;
    for seed in 0..4u64 {
        let mut rng = Rng::new(0x7079_7261 + seed);
        let rig = random_rig(&mut rng);
        let scene = random_scene(&mut rng);
        let frame = render_frame(&rig, &scene, &mut rng, 0.03, seed % 2 == 0);
        let map = DepthGridMap::build(&rig, &mut |_| {});
        let mut gpu_query = engine(&map);
        let mut twin = CpuTwin::new(&map).expect("twin");
        gpu_query.upload_frame(&frame, RobotShadow::default()).expect("upload");
        twin.upload_frame(&frame, RobotShadow::default()).expect("twin upload");
        let got = gpu_query.read_evidence().expect("evidence readback").depth;
        assert_eq!(
            got.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            twin.evidence_depth.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            "seed {seed}: GPU evidence and minima against the twin's"
        );
        let plan = gpu_query.plan();
        assert_eq!(got.len(), plan.evidence_words as usize);
        for (s, sec) in plan.secondaries.iter().enumerate() {
            let (w, h) = (sec.width, sec.height);
            assert_eq!(sec.levels, MAX_MINIMA_LEVELS.min(w.min(h).ilog2()), "these small rigs get every level");
            let image = &got[sec.free_offset as usize..][..(w * h) as usize];
            // The exact formula: level k at (x, y) is the minimum of the image over
            // [x, x + 2^k) x [y, y + 2^k), cut at the image's edge.
            for k in 1..=sec.levels {
                let level = &got[sec.level_offset(k) as usize..][..(w * h) as usize];
                for y in 0..h {
                    for x in 0..w {
                        let mut min = f32::INFINITY;
                        for v in y..(y + (1 << k)).min(h) {
                            for u in x..(x + (1 << k)).min(w) {
                                min = min.min(image[(v * w + u) as usize]);
                            }
                        }
                        assert_eq!(
                            level[(y * w + x) as usize],
                            min,
                            "seed {seed} secondary {s} level {k} at ({x}, {y})"
                        );
                        squares += 1;
                    }
                }
            }
        }
    }
    assert!(squares > 10_000, "only {squares} squares checked");
}

#[test]
fn gpu_evidence_from_u16_equals_twin_and_core_within_an_ulp() {
    let mut rng = Rng::new(0x7531_6000);
    let rig = random_rig(&mut rng);
    let scene = random_scene(&mut rng);
    let frame = render_frame(&rig, &scene, &mut rng, 0.05, true);
    let units: Vec<Vec<u16>> = rig
        .cameras
        .iter()
        .zip(&frame.cameras)
        .map(|(c, f)| depthgrid::scene::depth_png::depth_units(&f.depth.metres, c.depth_scale))
        .collect();
    let robot_units: Vec<Vec<u16>> = rig
        .cameras
        .iter()
        .zip(&frame.cameras)
        .map(|(c, f)| depthgrid::scene::depth_png::depth_units(&f.robot.as_ref().unwrap().metres, c.depth_scale))
        .collect();
    let depth: Vec<&[u16]> = units.iter().map(|u| u.as_slice()).collect();
    let robot: Vec<&[u16]> = robot_units.iter().map(|u| u.as_slice()).collect();
    let map = DepthGridMap::build(&rig, &mut |_| {});
    let mut gpu_query = engine(&map);
    let mut twin = CpuTwin::new(&map).expect("twin");
    let shadow = RobotShadow::default();
    let frame = depthgrid::gpu::FrameU16 { depth: &depth, robot: Some(&robot), robot_exit: None };
    gpu_query.upload_frame_u16(frame, shadow).expect("upload");
    twin.upload_frame_u16(frame, shadow).expect("twin upload");
    let got = gpu_query.read_evidence().expect("readback");
    assert_eq!(
        got.depth.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        twin.evidence_depth.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        "GPU vs twin from u16"
    );
    // The core reads 16-bit PNGs as (units * depth_scale in f64) rounded to f32.
    let metres = |u: &[u16], c: &depthgrid::camera::Camera| {
        u.iter().map(|&v| (v as f64 * c.depth_scale) as f32).collect::<Vec<f32>>()
    };
    let dm: Vec<Vec<f32>> = units.iter().zip(&rig.cameras).map(|(u, c)| metres(u, c)).collect();
    let rm: Vec<Vec<f32>> = robot_units.iter().zip(&rig.cameras).map(|(u, c)| metres(u, c)).collect();
    let d: Vec<&[f32]> = dm.iter().map(|v| v.as_slice()).collect();
    let r: Vec<&[f32]> = rm.iter().map(|v| v.as_slice()).collect();
    let core = Evidence::new(&rig, &depthgrid::frame::Frame::from_slices(&rig, &d, Some(&r)).unwrap(), shadow);
    let n = gpu_query.plan().pixels() as usize;
    let mut off = 0;
    for (g, c) in got.depth[..n].iter().zip(core.occupied_from()) {
        // One ulp of the conversion, or a robot-tolerance flip at exactly the boundary.
        if (g - c).abs() > 2.0 * f32::EPSILON * c.abs().max(*g) {
            off += 1;
        }
    }
    assert!(off * 1000 <= n, "{off} of {n} principal pixels differ by more than an ulp");
}

/// Compares one cycle: GPU accumulators bit for bit against the twin's, results against the
/// core's as the module doc says. Returns the number of count flips against the core.
fn compare(
    label: &str,
    points: &[ControlPoint],
    gpu_acc: &[Accum],
    twin_acc: &[Accum],
    gpu: &[PointResult],
    core: &[PointResult],
) -> u64 {
    let mut flips = 0;
    for (n, point) in points.iter().enumerate() {
        let (g, t) = (gpu_acc[n], twin_acc[n]);
        assert!(
            bytemuck::bytes_of(&g) == bytemuck::bytes_of(&t),
            "{label} point {n} ({point:?}): GPU accumulator {g:?}\n twin {t:?}"
        );
        let (g, c) = (gpu[n], core[n]);
        assert_eq!(g.status, c.status, "{label} point {n} ({point:?}): status, GPU {g:?}\n core {c:?}");
        if c.distance.is_finite() || g.distance.is_finite() {
            assert!(
                (g.distance - c.distance).abs() <= 1e-4,
                "{label} point {n} ({point:?}): distance, GPU {g:?}\n core {c:?}"
            );
        }
        let diff = (g.count as i64 - c.count as i64).unsigned_abs();
        assert!(diff * 200 <= c.count as u64 + 200, "{label} point {n} ({point:?}): count, GPU {g:?}\n core {c:?}");
        flips += diff;
        // A unit vector toward a cell point within a few mm of the point is f32 noise: in the
        // mean of many it weighs little, alone (Mode::Min) it says nothing.
        let tolerance = if c.distance >= 5e-3 { 1e-4 } else { 1e-4 + 4.0 / c.count as f64 };
        if diff == 0 && c.count > 0 {
            assert!(
                (g.direction - c.direction).length() <= tolerance,
                "{label} point {n}: direction, GPU {g:?}\n core {c:?}"
            );
        }
    }
    flips
}

fn option_sets() -> Vec<QueryOptions> {
    let mut sets = Vec::new();
    for mode in [Mode::All, Mode::Min, Mode::Image] {
        sets.push(QueryOptions { mode, threads: 1, ..Default::default() });
    }
    sets.push(QueryOptions { confirmation: Confirmation::Printed, threads: 1, ..Default::default() });
    sets.push(QueryOptions { principal_only: true, threads: 1, ..Default::default() });
    sets.push(QueryOptions { disabled_secondaries: 1, threads: 1, ..Default::default() });
    sets
}

fn run_cycle(
    rig: &Rig,
    map: &DepthGridMap,
    frame: &depthgrid::frame::Frame,
    shadow: RobotShadow,
    points: &[ControlPoint],
    label: &str,
) -> (u64, u64) {
    let mut gpu_query = engine(map);
    let mut twin = CpuTwin::new(map).expect("twin");
    gpu_query.upload_frame(frame, shadow).expect("upload");
    twin.upload_frame(frame, shadow).expect("twin upload");
    // Per pass: the query's twin reads what the GPU's map build and evidence wrote.
    let tables = gpu_query.read_map().expect("map readback");
    (twin.rays, twin.visible) = (tables.corner_rays, tables.visible);
    twin.evidence_depth = gpu_query.read_evidence().expect("evidence readback").depth;
    let evidence = Evidence::new(rig, frame, shadow);
    let query = Query::new(map);
    let (mut flips, mut total) = (0, 0);
    for options in option_sets() {
        let label = format!("{label} {options:?}");
        let gpu_acc = gpu_query.evaluate_accums(points, &options).expect("GPU cycle").to_vec();
        let gpu_res = gpu_query.evaluate(points, &options).expect("GPU cycle");
        let twin_acc = twin.evaluate_accums(points, &options).expect("twin cycle").to_vec();
        let core = query.evaluate(&evidence, points, &options).expect("core");
        flips += compare(&label, points, &gpu_acc, &twin_acc, &gpu_res, &core);
        total += core.iter().map(|r| r.count as u64).sum::<u64>();
    }
    (flips, total)
}

#[test]
fn gpu_query_equals_twin_and_core_on_random_scenes() {
    let (mut flips, mut total) = (0, 0);
    let mut statuses = std::collections::BTreeMap::new();
    for seed in 0..6u64 {
        let mut rng = Rng::new(0x7175_6572 + seed);
        let rig = random_rig(&mut rng);
        let scene = random_scene(&mut rng);
        let frame = render_frame(&rig, &scene, &mut rng, if seed % 3 == 0 { 0.0 } else { 0.03 }, seed % 2 == 0);
        let map = DepthGridMap::build(&rig, &mut |_| {});
        let points = random_points(&rig, &mut rng, 24);
        let shadow = if seed % 4 == 3 { RobotShadow::Free } else { RobotShadow::default() };
        let (f, t) = run_cycle(&rig, &map, &frame, shadow, &points, &format!("seed {seed}"));
        flips += f;
        total += t;
        for r in
            Query::new(&map).evaluate(&Evidence::new(&rig, &frame, shadow), &points, &QueryOptions::default()).unwrap()
        {
            *statuses.entry(format!("{:?}", r.status)).or_insert(0) += 1;
        }
    }
    eprintln!("statuses covered: {statuses:?}; count flips against the f64 core: {flips} of {total}");
    for s in [Status::Obstacle, Status::BehindCamera, Status::OutsideGrid, Status::OutsideView] {
        assert!(statuses.contains_key(&format!("{s:?}")), "the random points never gave {s:?}: {statuses:?}");
    }
    assert!(flips * 1000 <= total, "{flips} count flips in {total}");
}

#[test]
fn bundled_scene_cycle_equals_core() {
    let (rig, scene, points) = depthgrid::scene::bundled::scene();
    let map = DepthGridMap::build(&rig, &mut |_| {});
    let renders: Vec<_> = rig.cameras.iter().map(|c| scene.render(c)).collect();
    let depth: Vec<&[f32]> = renders.iter().map(|r| r.depth.as_slice()).collect();
    let robot: Vec<&[f32]> = renders.iter().map(|r| r.robot.as_slice()).collect();
    let frame = depthgrid::frame::Frame::from_slices(&rig, &depth, Some(&robot)).unwrap();
    let shadow = RobotShadow::default();
    let mut gpu_query = engine(&map);
    gpu_query.poison = false;
    gpu_query.upload_frame(&frame, shadow).expect("upload");
    let options = QueryOptions::default();
    let evidence = Evidence::new(&rig, &frame, shadow);
    let core = Query::new(&map).evaluate(&evidence, &points, &options).unwrap();
    let gpu_res = gpu_query.evaluate(&points, &options).expect("cycle");
    for (n, (g, c)) in gpu_res.iter().zip(&core).enumerate() {
        assert_eq!((g.status, g.count), (c.status, c.count), "point {n}: GPU {g:?}\n core {c:?}");
        assert!(
            g.distance == c.distance || (g.distance - c.distance).abs() <= 1e-4,
            "point {n}: GPU {g:?}\n core {c:?}"
        );
    }
    let cycles = 5;
    let start = Instant::now();
    for _ in 0..cycles {
        gpu_query.evaluate(&points, &options).expect("cycle");
    }
    let per_cycle = start.elapsed() / cycles;
    let start = Instant::now();
    gpu_query.upload_frame(&frame, shadow).expect("upload");
    let upload = start.elapsed();
    eprintln!(
        "bundled scene on {}: {} points, {per_cycle:?} per query cycle (upload + dispatch + readback); frame upload + evidence {upload:?}",
        gpu().describe(),
        points.len()
    );
}

#[test]
fn the_verdict_memo_is_filled_once_per_frame_equal_to_the_twins() {
    let (mut judged, mut cleared) = (0, 0);
    for seed in 0..3u64 {
        let mut rng = Rng::new(0x6d65_6d6f + seed);
        let rig = random_rig(&mut rng);
        let scene = random_scene(&mut rng);
        let frame = render_frame(&rig, &scene, &mut rng, 0.03, seed % 2 == 0);
        let map = DepthGridMap::build(&rig, &mut |_| {});
        let points = random_points(&rig, &mut rng, 16);
        let shadow = RobotShadow::default();
        let mut gpu_query = engine(&map);
        let mut twin = CpuTwin::new(&map).expect("twin");
        gpu_query.upload_frame(&frame, shadow).expect("upload");
        twin.upload_frame(&frame, shadow).expect("twin upload");
        let tables = gpu_query.read_map().expect("map readback");
        (twin.rays, twin.visible) = (tables.corner_rays, tables.visible);
        twin.evidence_depth = gpu_query.read_evidence().expect("evidence readback").depth;
        let options = QueryOptions::default();
        let first = gpu_query.evaluate_accums(&points, &options).expect("GPU cycle").to_vec();
        let after_first = gpu_query.read_verdicts().expect("memo readback");
        let second = gpu_query.evaluate_accums(&points, &options).expect("GPU cycle").to_vec();
        // The second cycle on the frame judges nothing again and answers the same.
        assert_eq!(gpu_query.read_verdicts().expect("memo readback"), after_first, "seed {seed}");
        assert_eq!(
            bytemuck::cast_slice::<Accum, u8>(&first),
            bytemuck::cast_slice::<Accum, u8>(&second),
            "seed {seed}"
        );
        twin.evaluate_accums(&points, &options).expect("twin cycle");
        let twin_memo: Vec<u32> = twin.verdicts.iter().map(|v| v.load(std::sync::atomic::Ordering::Relaxed)).collect();
        assert_eq!(after_first, twin_memo, "seed {seed}: the GPU's verdicts against the twin's");
        // Each verdict, those of the runs cleared at once included, is the cell's own test's.
        let words = memo_words(map.grid().cells()) as usize;
        let width = rig.principal().intrinsics.width as usize;
        for (w, &word) in after_first.iter().enumerate() {
            for f in 0..16u32 {
                let state = (word >> (2 * f)) & 3;
                if state == 0 {
                    continue;
                }
                let (pixel, gd) = (w / words, (w % words) as u32 * 16 + f);
                let (gx, gy) = ((pixel % width) as u32, (pixel / width) as u32);
                let cell = twin.is_confirmed(&options, gx, gy, gd);
                assert_eq!(state == MEMO_CONFIRMED, cell, "seed {seed}: cell ({gx}, {gy}, {gd}) memo {state}");
                judged += 1;
                if !cell {
                    cleared += 1;
                }
            }
        }
        // A new frame starts with nothing judged.
        gpu_query.upload_frame(&frame, shadow).expect("upload");
        assert!(gpu_query.read_verdicts().expect("memo readback").iter().all(|&w| w == 0), "seed {seed}");
    }
    eprintln!("{judged} cells judged, {cleared} cleared");
    assert!(judged > 1000 && cleared > 0, "only {judged} cells judged ({cleared} cleared): the memo was hardly used");
}

#[test]
fn errors_are_typed() {
    let mut rng = Rng::new(0x6572_7200);
    let rig = random_rig(&mut rng);
    let map = DepthGridMap::build(&rig, &mut |_| {});
    let mut q = engine(&map);
    let points = [ControlPoint { id: "a".into(), position: DVec3::ZERO, rho: 0.3 }];
    assert!(matches!(q.evaluate(&points, &QueryOptions::default()), Err(GpuError::NoFrame)));
    let bad = [ControlPoint { id: "nan".into(), position: DVec3::NAN, rho: 0.3 }];
    assert!(matches!(q.evaluate(&bad, &QueryOptions::default()), Err(GpuError::Input(_))));
    // A device whose storage bindings are too small for the map: refused, naming the limit.
    let g = gpu();
    let limits = wgpu::Limits { max_storage_buffer_binding_size: 4096, ..g.adapter.limits() };
    let (device, queue) = pollster::block_on(g.adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("small limits"),
        required_limits: limits,
        ..Default::default()
    }))
    .expect("device");
    match GpuQuery::new(&device, &queue, &map) {
        Err(e @ GpuError::BindingTooLarge { .. }) => eprintln!("refused as expected: {e}"),
        Err(e) => panic!("expected BindingTooLarge, got {e}"),
        Ok(_) => panic!("expected BindingTooLarge, the map was accepted"),
    }
}

/// Pixels where two body images disagree: one hits and the other misses (`coverage`), or both
/// hit with an entry or exit more than `tolerance` apart (`depth`); and the pixels hit.
fn body_differences(a: &BodyImage, b: &BodyImage, tolerance: f32) -> (usize, usize, usize) {
    let (mut coverage, mut depth, mut hit) = (0, 0, 0);
    for p in 0..a.entry().len() {
        let (ha, hb) = (a.entry()[p] > 0.0, b.entry()[p] > 0.0);
        hit += ha as usize;
        if ha != hb {
            coverage += 1;
        } else if !((a.entry()[p] - b.entry()[p]).abs() <= tolerance && (a.exit()[p] - b.exit()[p]).abs() <= tolerance)
        {
            depth += 1;
        }
    }
    (coverage, depth, hit)
}

/// The robot body pass: GPU against its twin and the twin against the f64 rasterizer
/// (`robot::render_body`), on the synthetic arm in random poses seen by random cameras.
/// GPU and twin run the same f32 arithmetic but the device may fuse a multiply and an add or
/// divide within its own ULP bound: depths agree within 1e-5 m, and a pixel's coverage may
/// differ only where an edge function's rounding changes its sign (a pixel centre within about
/// 1e-4 px of an edge): counted, at most 0.1% of the pixels hit (measured on lavapipe: equal
/// everywhere). Twin against f64: edge functions rounded to f32 move edges by about 1e-4 px and,
/// on a triangle seen at a grazing angle (a small sum of edge functions), depths by up to a few
/// 1e-5 m: coverage and depths within 1e-4 m on all but 0.5% of the pixels hit.
#[test]
fn gpu_robot_body_equals_twin_and_the_cpu_rasterizer() {
    use depthgrid::robot::synthetic::{arm_urdf, random_arm_joints};
    use depthgrid::robot::{LoadOptions, RobotModel, render_body};
    let model = RobotModel::parse(&arm_urdf(6), std::path::Path::new("arm.urdf"), &LoadOptions::default()).unwrap();
    let mut body = GpuRobotBody::from_context(gpu()).expect("the robot body pass");
    body.poison = true;
    let (mut total_hit, mut gpu_cov, mut gpu_depth, mut cpu_cov, mut cpu_depth) = (0, 0, 0, 0, 0);
    for seed in 0..8u64 {
        let mut rng = Rng::new(0xb0d7_0000 + seed);
        let base = depthgrid::camera::Pose {
            rotation: glam::DMat3::from_rotation_z(rng.range(-3.0, 3.0)),
            translation: DVec3::ZERO,
        };
        let posed = model.pose(&base, &random_arm_joints(6, 2.0, &mut rng)).unwrap();
        let (w, h) = [(96, 72), (160, 120), (200, 150)][rng.below(3)];
        let eye = DVec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(0.0, 1.0)).normalize()
            * rng.range(1.2, 2.5)
            + DVec3::Z * 0.6;
        let camera = Camera {
            name: "c".into(),
            intrinsics: Intrinsics {
                fx: w as f64 * 1.2,
                fy: w as f64 * 1.2,
                cx: (w as f64 - 1.0) / 2.0,
                cy: (h as f64 - 1.0) / 2.0,
                width: w,
                height: h,
            },
            depth_scale: 0.001,
            world_from_camera: gpu_common::look_at(eye, DVec3::Z * 0.6 + rng.vec(-0.1, 0.1)),
        };
        let input = BodyInput::new(&posed, &camera);
        let twin = depthgrid::gpu::cpu::robot_body::robot_body_image(&input);
        let on_gpu = body.render(&posed, &camera).expect("the GPU render");
        assert!(
            on_gpu.entry().iter().chain(on_gpu.exit()).all(|z| z.is_finite()),
            "seed {seed}: a pixel left unwritten"
        );
        let cpu = render_body(&posed, &camera);
        let (c, d, hit) = body_differences(&on_gpu, &twin, 1e-5);
        eprintln!("seed {seed}: {hit} pixels hit; GPU against twin: {c} coverage, {d} depth differences");
        assert_eq!(d, 0, "seed {seed}: GPU and twin depths apart by more than 1e-5 m");
        let (c2, d2, _) = body_differences(&twin, &cpu, 1e-4);
        eprintln!("seed {seed}: twin against the f64 rasterizer: {c2} coverage, {d2} depth differences");
        total_hit += hit;
        (gpu_cov, gpu_depth, cpu_cov, cpu_depth) = (gpu_cov + c, gpu_depth + d, cpu_cov + c2, cpu_depth + d2);
    }
    assert!(total_hit > 10_000, "the arm must be in view: {total_hit} pixels hit");
    assert!(gpu_cov * 1000 <= total_hit, "GPU against twin: {gpu_cov} coverage differences of {total_hit}");
    assert!(gpu_depth == 0);
    assert!(
        (cpu_cov + cpu_depth) * 200 <= total_hit,
        "twin against f64: {cpu_cov} coverage and {cpu_depth} depth differences of {total_hit}"
    );
}

/// A pixel with more hits than the pass keeps gets exit = entry, the nearest hit (safe), where
/// the f64 rasterizer keeps them all.
#[test]
fn robot_body_pass_with_too_many_hits_assumes_nothing_behind_the_entry() {
    use depthgrid::robot::{JointPositions, LoadOptions, RobotModel, render_body};
    // 12 thin boxes one behind the other along the optical axis: 24 hits per central pixel.
    let mut links = String::new();
    for i in 0..12 {
        links += &format!(
            r#"<link name="b{i}"><visual><origin xyz="0 0 {}"/><geometry><box size="0.4 0.4 0.02"/></geometry></visual></link>"#,
            1.0 + 0.05 * i as f64
        );
        if i > 0 {
            links += &format!(r#"<joint name="j{i}" type="fixed"><parent link="b0"/><child link="b{i}"/></joint>"#);
        }
    }
    let urdf = format!(r#"<robot name="stack">{links}</robot>"#);
    let model = RobotModel::parse(&urdf, std::path::Path::new("stack.urdf"), &LoadOptions::default()).unwrap();
    let posed = model.pose(&depthgrid::camera::Pose::IDENTITY, &JointPositions::new()).unwrap();
    let camera = Camera {
        name: "c".into(),
        intrinsics: Intrinsics { fx: 40.0, fy: 40.0, cx: 15.5, cy: 11.5, width: 32, height: 24 },
        depth_scale: 0.001,
        world_from_camera: depthgrid::camera::Pose::IDENTITY,
    };
    let cpu = render_body(&posed, &camera);
    let twin = depthgrid::gpu::cpu::robot_body::robot_body_image(&BodyInput::new(&posed, &camera));
    let on_gpu = GpuRobotBody::from_context(gpu()).unwrap().render(&posed, &camera).unwrap();
    let centre = 12 * 32 + 16;
    assert!((cpu.entry()[centre] - 0.99).abs() < 1e-6 && (cpu.exit()[centre] - 1.01).abs() < 1e-6);
    for image in [&twin, &on_gpu] {
        assert!((image.entry()[centre] - 0.99).abs() < 1e-5, "entry {}", image.entry()[centre]);
        assert_eq!(image.exit()[centre], image.entry()[centre], "exit = entry on overflow");
    }
}

#[test]
fn the_gpu_path_refuses_the_capability_rule_it_does_not_have() {
    // The GPU path computes the method without the detection-capability rule (README, deviation
    // 17): an engine on it says so rather than answer a different function. The CPU answers.
    use depthgrid::engine::{GpuDevice, Target};
    let (rig, _, frame, mut rng) = gpu_common::random_case(0x17, 0.02, true);
    let points = random_points(&rig, &mut rng, 4);
    let map = std::sync::Arc::new(DepthGridMap::build(&rig, &mut |_| {}));
    let options = QueryOptions { capability_rule: true, ..QueryOptions::default() };
    for target in [Target::Cpu, Target::Twin, Target::Gpu(GpuDevice::from(gpu()))] {
        let mut engine = target.engine(map.clone()).expect("an engine");
        engine.new_frame(&frame, RobotShadow::default()).expect("the rig's own frame");
        let got = engine.evaluate(&points, &options);
        match (&target, got) {
            (Target::Cpu, Ok(results)) => assert_eq!(results.len(), points.len()),
            (Target::Cpu, Err(e)) => panic!("the CPU engine has the rule: {e}"),
            (_, Err(depthgrid::Error::Option { option, message })) => {
                assert!(option == "capability_rule" && message.contains("CPU"), "{option}: {message}")
            }
            (_, other) => panic!("{}: {other:?}", target.name()),
        }
    }
}
