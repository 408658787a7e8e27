//! The compact depth grid map against an independent dense per-cell build, and its memory at the
//! paper's size.

use std::path::{Path, PathBuf};
use std::time::Instant;

use depthgrid::camera::{Camera, DepthPoint, Intrinsics, Pose};
use depthgrid::grid::{DepthGrid, GridParams, Quantization};
use depthgrid::map::{DepthGridMap, Footprint};
use depthgrid::rig::{Rig, RobotTolerance};
use glam::{DMat3, DVec3};

use depthgrid::scene::rng::SplitMix64 as Rng;

/// `world_from_camera` for a camera at `eye` looking at `target` (OpenCV frame: z forward), rolled
/// by `roll` radians about its optical axis.
fn look_at(eye: DVec3, target: DVec3, up_hint: DVec3, roll: f64) -> Pose {
    let z = (target - eye).normalize();
    let hint = if z.cross(up_hint).length() < 1e-3 { z.any_orthonormal_vector() } else { up_hint };
    let x0 = z.cross(hint).normalize();
    let y0 = z.cross(x0);
    let (s, c) = roll.sin_cos();
    let x = x0 * c + y0 * s;
    let y = z.cross(x);
    let rotation = DMat3::from_cols(x, y, z);
    assert!((rotation.determinant() - 1.0).abs() < 1e-12);
    Pose { rotation, translation: eye }
}

fn camera(name: &str, width: u32, height: u32, f: f64, pose: Pose) -> Camera {
    Camera {
        name: name.into(),
        intrinsics: Intrinsics {
            fx: f,
            fy: f * 1.03,
            cx: (width as f64 - 1.0) / 2.0 + 0.3,
            cy: (height as f64 - 1.0) / 2.0 - 0.2,
            width,
            height,
        },
        depth_scale: 0.001,
        world_from_camera: pose,
    }
}

/// The dense, independent footprint of cell `(gx, gy)` between `near` and `far` in camera `k`,
/// computed through the world frame. `Err(())` when a corner lies within `eps` of a decision
/// boundary (image edge, pixel edge or the `z` cut), where rounding may legitimately flip the
/// answer.
fn dense_footprint(p: &Camera, k: &Camera, gx: u32, gy: u32, near: f64, far: f64) -> Result<Option<Footprint>, ()> {
    const MIN_Z: f64 = 1e-6;
    let eps = 1e-7;
    let ki = &k.intrinsics;
    let (w, h) = (ki.width as f64 - 0.5, ki.height as f64 - 0.5);
    let mut ambiguous = false;
    let mut outside = false;
    let (mut umin, mut umax, mut vmin, mut vmax) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    let (mut zmin, mut zmax) = (f64::INFINITY, f64::NEG_INFINITY);
    for (dx, dy) in [(-0.5, -0.5), (0.5, -0.5), (-0.5, 0.5), (0.5, 0.5)] {
        for d in [near, far] {
            // Principal depth point -> principal camera frame -> world -> camera k's frame.
            let pc = DVec3::new(
                (gx as f64 + dx - p.intrinsics.cx) * d / p.intrinsics.fx,
                (gy as f64 + dy - p.intrinsics.cy) * d / p.intrinsics.fy,
                d,
            );
            let world = p.world_from_camera.rotation * pc + p.world_from_camera.translation;
            let kc = k.world_from_camera.rotation.transpose() * (world - k.world_from_camera.translation);
            let scale = 1.0 + kc.length();
            if (kc.z - MIN_Z).abs() <= eps * scale {
                ambiguous = true;
            }
            if kc.z <= MIN_Z {
                outside = true;
                continue;
            }
            let u = ki.fx * kc.x / kc.z + ki.cx;
            let v = ki.fy * kc.y / kc.z + ki.cy;
            let su = eps * (1.0 + u.abs()) * (1.0 + 1.0 / kc.z);
            let sv = eps * (1.0 + v.abs()) * (1.0 + 1.0 / kc.z);
            for (c, s, lim) in [(u, su, w), (v, sv, h)] {
                if (c + 0.5).abs() <= s || (c - lim).abs() <= s {
                    ambiguous = true;
                }
            }
            if !(u >= -0.5 && u < w && v >= -0.5 && v < h) {
                outside = true;
            }
            umin = umin.min(u);
            umax = umax.max(u);
            vmin = vmin.min(v);
            vmax = vmax.max(v);
            zmin = zmin.min(kc.z);
            zmax = zmax.max(kc.z);
        }
    }
    if ambiguous {
        return Err(());
    }
    if outside {
        return Ok(None);
    }
    // Pixel-edge ambiguity of the rectangle's bounds.
    for c in [umin, umax, vmin, vmax] {
        let frac = (c + 0.5) - (c + 0.5).round();
        if frac.abs() <= eps * (1.0 + c.abs()) * 10.0 {
            return Err(());
        }
    }
    let px = |c: f64| (c + 0.5).floor() as u32;
    Ok(Some(Footprint { x0: px(umin), y0: px(vmin), x1: px(umax), y1: px(vmax), d_start: zmin, d_end: zmax }))
}

/// The rig: a principal 24x18 camera with a non-trivial pose, and secondary cameras that see all
/// of the grid, part of it, nothing (behind), and one among the cells.
fn test_rig(quantization: Quantization, cells: u32, seed: u64) -> (Rig, Vec<&'static str>) {
    let mut rng = Rng::new(seed);
    let p_pose = look_at(DVec3::new(0.3, -0.2, 2.5), DVec3::new(0.1, 0.2, 0.0), DVec3::Z, 0.2);
    let principal = camera("principal", 24, 18, 22.0, p_pose);
    let grid = GridParams {
        d_min: 0.6,
        delta_d: if quantization == Quantization::Uniform { 0.06 } else { 0.04 },
        cells,
        quantization,
    };
    let g = DepthGrid::new(grid);
    // Centre of the grid volume, in the world.
    let mid = 0.5 * (g.d_min() + g.d_max());
    let centre = principal.world_from_depth_point(DepthPoint { px: 11.5, py: 8.5, d: mid });
    let span = g.d_max() - g.d_min();
    let mut cams = vec![principal];
    let mut kinds = vec!["principal"];
    // Whole view: far enough with a wide lens.
    for n in 0..3 {
        let dir = rng.unit_vector();
        let eye = centre + dir * rng.range(2.5, 4.0) * span.max(1.0);
        let (w, h) = [(32, 24), (40, 30), (20, 26)][n];
        let pose = look_at(eye, centre + rng.unit_vector() * 0.05, DVec3::Z, rng.range(-3.0, 3.0));
        cams.push(camera(&format!("whole{n}"), w, h, rng.range(14.0, 20.0), pose));
        kinds.push("whole");
    }
    // Partial view: closer, narrower, and aimed off centre.
    for n in 0..3 {
        let dir = rng.unit_vector();
        let eye = centre + dir * rng.range(0.8, 1.6) * span.max(1.0);
        let target = centre + rng.unit_vector() * 0.4 * span;
        let pose = look_at(eye, target, DVec3::Z, rng.range(-3.0, 3.0));
        cams.push(camera(&format!("part{n}"), 30 + 2 * n as u32, 22, rng.range(25.0, 45.0), pose));
        kinds.push("part");
    }
    // Behind: looks away from the grid.
    // Farther from the grid's centre than any cell, looking straight away from it.
    let eye = centre + rng.unit_vector() * (span + g.d_max() + 1.0);
    let pose = look_at(eye, eye + (eye - centre), DVec3::Z, 0.7);
    cams.push(camera("behind", 32, 24, 20.0, pose));
    kinds.push("behind");
    // Among the cells: some corners behind its image plane.
    let eye = centre + rng.unit_vector() * 0.05 * span;
    let pose = look_at(eye, eye + rng.unit_vector(), DVec3::Z, -0.4);
    cams.push(camera("inside", 36, 28, 12.0, pose));
    kinds.push("inside");
    let rig = Rig::new(cams, grid, None, RobotTolerance::default(), Path::new("map-test")).expect("valid test rig");
    (rig, kinds)
}

fn check_against_dense(quantization: Quantization, cells: u32, seed: u64) {
    let (rig, kinds) = test_rig(quantization, cells, seed);
    let map = DepthGridMap::build(&rig, &mut |_| {});
    let g = map.grid();
    assert_eq!(g.cells(), cells);
    let p = rig.principal();
    assert_eq!(map.secondaries().len(), rig.cameras.len() - 1);
    let mut failures = Vec::new();
    for s in map.secondaries() {
        let k = &rig.cameras[s.camera];
        let kind = kinds[s.camera];
        let (mut some, mut none, mut skipped) = (0usize, 0usize, 0usize);
        for gd in 0..cells {
            let (near, far) = (g.near(gd), g.far(gd));
            for gy in 0..p.intrinsics.height {
                for gx in 0..p.intrinsics.width {
                    let got = s.footprint(gx, gy, near, far);
                    let want = match dense_footprint(p, k, gx, gy, near, far) {
                        Ok(w) => w,
                        Err(()) => {
                            skipped += 1;
                            continue;
                        }
                    };
                    let ok = match (&got, &want) {
                        (None, None) => true,
                        (Some(a), Some(b)) => {
                            let rel = |x: f64, y: f64| (x - y).abs() <= 1e-9 * y.abs().max(1e-300);
                            (a.x0, a.y0, a.x1, a.y1) == (b.x0, b.y0, b.x1, b.y1)
                                && rel(a.d_start, b.d_start)
                                && rel(a.d_end, b.d_end)
                        }
                        _ => false,
                    };
                    if ok {
                        if want.is_some() { some += 1 } else { none += 1 }
                    } else if failures.len() < 20 {
                        failures.push(format!("{quantization:?} camera `{}` cell ({gx}, {gy}, {gd}) [{near}, {far}]: map {got:?}, dense {want:?}", k.name));
                    } else {
                        failures.push(String::new());
                    }
                }
            }
        }
        let total = (cells * p.intrinsics.width * p.intrinsics.height) as usize;
        println!("{quantization:?} {:>7} ({kind}): {some} seen, {none} not seen, {skipped} on a boundary", k.name);
        assert!(skipped * 1000 <= total, "camera `{}`: too many boundary cases ({skipped} of {total})", k.name);
        // The poses must exercise what they are meant to.
        match kind {
            "whole" => {
                assert!(some * 10 >= total * 9, "camera `{}` should see nearly every cell: {some} of {total}", k.name)
            }
            "part" | "inside" => assert!(
                some > 0 && none > 0,
                "camera `{}` should see part of the grid: {some} seen, {none} not",
                k.name
            ),
            "behind" => assert_eq!(some, 0, "camera `{}` looks away", k.name),
            _ => unreachable!(),
        }
    }
    let n = failures.len();
    failures.retain(|f| !f.is_empty());
    assert!(n == 0, "{n} cells differ from the dense build:\n{}", failures.join("\n"));
}

#[test]
fn compact_map_matches_dense_build_uniform() {
    check_against_dense(Quantization::Uniform, 30, 0x5EED_0001);
    check_against_dense(Quantization::Uniform, 20, 0x5EED_0002);
}

#[test]
fn compact_map_matches_dense_build_proportional() {
    check_against_dense(Quantization::Proportional, 40, 0x5EED_0003);
    check_against_dense(Quantization::Proportional, 25, 0x5EED_0004);
}

#[test]
fn compact_map_matches_dense_build_more_seeds() {
    for seed in 10..14u64 {
        let q = if seed % 2 == 0 { Quantization::Uniform } else { Quantization::Proportional };
        check_against_dense(q, 20 + seed as u32, seed);
    }
}

#[test]
fn footprint_of_a_cell_seen_by_a_shifted_twin() {
    // Hand-checkable case: a secondary camera at the principal's pose, its principal point
    // shifted by (1.25, 0.25) pixels, sees cell column (gx, gy) between u = gx + 0.75 and
    // gx + 1.75, v = gy - 0.25 and gy + 0.75, at the principal's own depths.
    let pose = look_at(DVec3::new(0.0, 0.0, 3.0), DVec3::ZERO, DVec3::Y, 0.0);
    let p = camera("p", 24, 18, 22.0, pose);
    let mut k = p.clone();
    k.name = "k".into();
    k.intrinsics.cx += 1.25;
    k.intrinsics.cy += 0.25;
    let grid = GridParams { d_min: 0.5, delta_d: 0.1, cells: 10, quantization: Quantization::Uniform };
    let rig = Rig::new(vec![p, k], grid, None, RobotTolerance::default(), Path::new("twin")).unwrap();
    let map = DepthGridMap::build(&rig, &mut |_| {});
    let s = &map.secondaries()[0];
    let g = map.grid();
    for gd in 0..10 {
        let (near, far) = (g.near(gd), g.far(gd));
        for gy in 0..17 {
            for gx in 0..22 {
                let f = s.footprint(gx, gy, near, far).unwrap_or_else(|| panic!("cell ({gx}, {gy}, {gd}) not seen"));
                assert_eq!((f.x0, f.x1, f.y0, f.y1), (gx + 1, gx + 2, gy, gy + 1), "cell ({gx}, {gy}, {gd})");
                assert!((f.d_start - near).abs() < 1e-12 && (f.d_end - far).abs() < 1e-12, "{f:?}");
            }
            // Columns 22 and 23 reach u = 23.75 and 24.75, past the image's last pixel edge 23.5.
            assert_eq!(s.footprint(22, gy, near, far), None);
            assert_eq!(s.footprint(23, gy, near, far), None);
        }
        // The last row reaches v = 17.75 > 17.5.
        assert_eq!(s.footprint(3, 17, near, far), None);
    }
}

/// A file under the temp dir, removed on drop.
struct TempFile(PathBuf);

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

#[test]
fn memory_at_the_papers_size() {
    const LIMIT: usize = 64_000_000;
    let p_pose = look_at(DVec3::new(0.0, 0.0, 2.5), DVec3::ZERO, DVec3::Y, 0.0);
    let p = Camera {
        name: "principal".into(),
        intrinsics: Intrinsics { fx: 525.0, fy: 525.0, cx: 319.5, cy: 239.5, width: 640, height: 480 },
        depth_scale: 0.001,
        world_from_camera: p_pose,
    };
    // About 4 m from the principal, looking at the grid's middle.
    let target = DVec3::new(0.0, 0.0, 0.5);
    let k_pose = look_at(DVec3::new(3.6, 1.2, 1.3), target, DVec3::Z, 0.0);
    assert!((k_pose.translation - p_pose.translation).length() > 3.5);
    let k = Camera { name: "secondary".into(), world_from_camera: k_pose, ..p.clone() };
    let grid = GridParams { d_min: 0.2882, delta_d: 0.01, cells: 343, quantization: Quantization::Uniform };
    let rig = Rig::new(vec![p, k], grid, None, RobotTolerance::default(), Path::new("paper")).unwrap();
    let start = Instant::now();
    let map = DepthGridMap::build(&rig, &mut |_| {});
    let build = start.elapsed();
    println!("paper-size map (640x480, 343 cells, 1 secondary): built in {build:.2?}, {} bytes", map.memory_bytes());
    let bytes = map.memory_bytes();
    assert!(bytes > 0);
    assert!(bytes <= LIMIT, "map holds {bytes} bytes for one secondary camera, limit {LIMIT}");

    let file = TempFile(std::env::temp_dir().join(format!(
        "depthgrid-map-paper-{}-{}.dgmap",
        std::process::id(),
        start.elapsed().as_nanos()
    )));
    map.save(&file.0).unwrap();
    let len = std::fs::metadata(&file.0).unwrap().len() as usize;
    println!("saved file: {len} bytes");
    assert!(len <= LIMIT, "saved map is {len} bytes, limit {LIMIT}");
    // memory_bytes must account for the tables the file holds (it may not under-report).
    assert!(bytes + 4096 >= len, "memory_bytes() = {bytes} but the file holds {len} bytes of tables");
    let back = DepthGridMap::load(&file.0, &rig).unwrap();
    assert!(back == map);

    // The map is usable at this size: spot checks against the dense build.
    let s = &map.secondaries()[0];
    let g = map.grid();
    let mut rng = Rng::new(42);
    let mut seen = 0;
    for _ in 0..2000 {
        let gx = (rng.next_u64() % 640) as u32;
        let gy = (rng.next_u64() % 480) as u32;
        let gd = (rng.next_u64() % 343) as u32;
        let (near, far) = (g.near(gd), g.far(gd));
        if let Ok(want) = dense_footprint(rig.principal(), &rig.cameras[1], gx, gy, near, far) {
            let got = s.footprint(gx, gy, near, far);
            match (&got, &want) {
                (None, None) => {}
                (Some(a), Some(b)) => {
                    seen += 1;
                    assert_eq!((a.x0, a.y0, a.x1, a.y1), (b.x0, b.y0, b.x1, b.y1), "cell ({gx}, {gy}, {gd})");
                    assert!(
                        (a.d_start - b.d_start).abs() <= 1e-9 * b.d_start
                            && (a.d_end - b.d_end).abs() <= 1e-9 * b.d_end
                    );
                }
                _ => panic!("cell ({gx}, {gy}, {gd}): map {got:?}, dense {want:?}"),
            }
        }
    }
    assert!(seen > 100, "the secondary camera should see many cells, saw {seen} of 2000");
}
