//! Lens distortion and range depth: the models against OpenCV, their inverse, the remap onto the
//! virtual pinhole camera, and the bundled scene seen through distorted lenses.
//!
//! Golden values: `tests/data/opencv_distortion_golden.json`, made once by
//! `scripts/opencv_golden.py` (the command is in the file and the script).

mod common;

use std::path::{Path, PathBuf};

use common::SplitMix64;
use depthgrid::camera::{Camera, Intrinsics};
use depthgrid::distortion::{Distortion, DistortionModel};
use depthgrid::frame::{DepthImage, Evidence, Frame, RobotShadow};
use depthgrid::map::DepthGridMap;
use depthgrid::query::{ControlPoint, PointResult, Query, QueryOptions, Status};
use depthgrid::remap::{DepthKind, MAX_SHIFT_PX, RemapTable};
use depthgrid::rig::Rig;
use depthgrid::scene::Scene;
use glam::{DVec2, DVec3};

const GOLDEN: &str = include_str!("data/opencv_distortion_golden.json");

/// `(model, coefficients, [(ideal, OpenCV's distorted)])` per golden case.
type GoldenCase = (DistortionModel, Vec<f64>, Vec<(DVec2, DVec2)>);

fn golden() -> Vec<GoldenCase> {
    let json: serde_json::Value = serde_json::from_str(GOLDEN).expect("golden JSON");
    let point = |v: &serde_json::Value| DVec2::new(v[0].as_f64().unwrap(), v[1].as_f64().unwrap());
    json["cases"]
        .as_array()
        .expect("cases")
        .iter()
        .map(|case| {
            let name = case["model"].as_str().unwrap();
            let model = DistortionModel::from_name(name).unwrap_or_else(|| panic!("golden model `{name}`"));
            let coefficients = case["coefficients"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
            let ideal = case["ideal"].as_array().unwrap().iter().map(point);
            let distorted = case["distorted"].as_array().unwrap().iter().map(point);
            (model, coefficients, ideal.zip(distorted).collect())
        })
        .collect()
}

fn golden_sets(model: DistortionModel) -> Vec<Distortion> {
    let sets: Vec<Distortion> = golden()
        .into_iter()
        .filter(|(m, _, _)| *m == model)
        .map(|(m, k, _)| Distortion::new(m, &k).expect("golden coefficients"))
        .collect();
    assert!(sets.len() >= 2, "the golden file has {} sets for {}", sets.len(), model.name());
    sets
}

// ---------------------------------------------------------------------------------------------
// The models against OpenCV

#[test]
fn golden_values_from_opencv_for_every_model() {
    let cases = golden();
    for model in DistortionModel::ALL {
        assert!(cases.iter().filter(|c| c.0 == model).count() >= 2, "no golden cases for {}", model.name());
    }
    // The same formulas as OpenCV's, evaluated in another order in places: the only differences
    // are rounding, a few 1e-16 of values below 2.
    let tolerance = 1e-12;
    let mut worst = 0.0f64;
    let mut checked = 0;
    for (model, k, points) in &cases {
        let d = Distortion::new(*model, k).unwrap();
        for (ideal, expected) in points {
            let got = d.distort(*ideal);
            let err = (got - *expected).abs().max_element();
            worst = worst.max(err);
            assert!(
                err <= tolerance,
                "{} {k:?}: distort({ideal}) = {got}, OpenCV {expected} (error {err:e})",
                model.name()
            );
            // The points are far from the centre too: distortion moves them.
            checked += usize::from((*expected - *ideal).length() > 1e-4);
        }
    }
    assert!(checked >= 40, "only {checked} golden points are moved by their lens");
    println!("largest difference from OpenCV: {worst:e} (normalized)");
}

// ---------------------------------------------------------------------------------------------
// Round trip over the image

fn vga() -> Intrinsics {
    Intrinsics { fx: 525.0, fy: 523.0, cx: 321.2, cy: 238.7, width: 640, height: 480 }
}

/// Pixel coordinates to normalized ones and back.
fn normalized(i: &Intrinsics, u: DVec2) -> DVec2 {
    DVec2::new((u.x - i.cx) / i.fx, (u.y - i.cy) / i.fy)
}

fn pixels(i: &Intrinsics, p: DVec2) -> DVec2 {
    DVec2::new(i.fx * p.x + i.cx, i.fy * p.y + i.cy)
}

/// Every third pixel centre and the last row and column, and the image's corners.
fn pixel_grid(i: &Intrinsics) -> Vec<DVec2> {
    let xs: Vec<u32> = (0..i.width).step_by(3).chain([i.width - 1]).collect();
    let ys: Vec<u32> = (0..i.height).step_by(3).chain([i.height - 1]).collect();
    let mut grid: Vec<DVec2> =
        ys.iter().flat_map(|&y| xs.iter().map(move |&x| DVec2::new(x as f64, y as f64))).collect();
    let (w, h) = (i.width as f64 - 0.5, i.height as f64 - 0.5);
    grid.extend([
        DVec2::new(-0.5, -0.5),
        DVec2::new(w - 1e-9, -0.5),
        DVec2::new(-0.5, h - 1e-9),
        DVec2::new(w - 1e-9, h - 1e-9),
    ]);
    grid
}

/// Raw pixels → undistort → distort lands back within 1e-6 px, for every pixel of the image
/// that the lens reaches; and ideal points whose distortion falls on the image come back within
/// 1e-6 px.
fn round_trip(model: DistortionModel) {
    let i = vga();
    let grid = pixel_grid(&i);
    for d in golden_sets(model) {
        // The farthest the lens bends a ray, along x: past it (a lens that folds inside the
        // image, like the second rational set's corners) no ideal point exists.
        let reach = d.distort(DVec2::new(d.domain().max_radius.min(1e6), 0.0)).x;
        let (mut worst_raw, mut unreached) = (0.0f64, 0);
        for &u in &grid {
            let p = normalized(&i, u);
            let Some(ideal) = d.undistort(p) else {
                assert!(
                    p.length() > 0.99 * reach,
                    "{} {:?}: pixel {u} has no ideal point, the lens reaches {reach}",
                    model.name(),
                    d.coefficients()
                );
                unreached += 1;
                continue;
            };
            let back = pixels(&i, d.distort(ideal));
            worst_raw = worst_raw.max((back - u).length());
        }
        assert!(unreached * 100 < grid.len(), "{}: {unreached} pixels not reached", model.name());
        let mut worst_ideal = 0.0f64;
        let mut inverted = 0;
        for &v in &grid {
            let ideal = normalized(&i, v);
            let raw = pixels(&i, d.distort(ideal));
            if ideal.length() >= d.domain().max_radius || !i.contains(raw.x, raw.y) {
                continue;
            }
            let back = d
                .undistort(d.distort(ideal))
                .unwrap_or_else(|| panic!("{}: ideal {ideal} not recovered", model.name()));
            worst_ideal = worst_ideal.max((pixels(&i, back) - v).length());
            inverted += 1;
        }
        println!(
            "{} {:?}: raw round trip {worst_raw:.2e} px ({unreached} pixels beyond the lens's reach {reach:.4}), ideal {worst_ideal:.2e} px ({inverted} points)",
            model.name(),
            d.coefficients()
        );
        assert!(worst_raw < 1e-6, "{} {:?}: raw round trip {worst_raw:e} px", model.name(), d.coefficients());
        assert!(worst_ideal < 1e-6, "{} {:?}: ideal round trip {worst_ideal:e} px", model.name(), d.coefficients());
        assert!(inverted * 2 > grid.len(), "{}: only {inverted} ideal points fall on the image", model.name());
    }
}

#[test]
fn round_trip_plumb_bob_below_1e_6_px_over_the_image() {
    round_trip(DistortionModel::PlumbBob);
}

#[test]
fn round_trip_rational_polynomial_below_1e_6_px_over_the_image() {
    round_trip(DistortionModel::RationalPolynomial);
}

#[test]
fn round_trip_equidistant_below_1e_6_px_over_the_image() {
    round_trip(DistortionModel::Equidistant);
}

#[test]
fn undistort_refuses_points_beyond_the_fold() {
    // Strong barrel: r_d(r) = r (1 - 0.4 r²) peaks at r = 0.913, r_d = 0.609. An ideal point past
    // the peak distorts back inside it, but is not the one undistort gives.
    let d = Distortion::new(DistortionModel::PlumbBob, &[-0.4, 0.0, 0.0, 0.0, 0.0]).unwrap();
    let beyond = DVec2::new(1.2, 0.0);
    let folded = d.distort(beyond);
    assert!(folded.x < 0.609 && folded.x > 0.0, "{folded}");
    let back = d.undistort(folded).expect("inside the peak");
    assert!(back.x < 0.913 && (d.distort(back) - folded).length() < 1e-12, "{back}");
    assert_eq!(d.undistort(DVec2::new(0.62, 0.0)), None, "beyond the peak there is no ideal point");
}

// ---------------------------------------------------------------------------------------------
// The remap: nearest neighbour, the nearest depth wins, never a blend

fn small() -> Intrinsics {
    Intrinsics { fx: 60.0, fy: 58.0, cx: 39.5, cy: 29.5, width: 80, height: 60 }
}

fn random_image(rng: &mut SplitMix64, n: usize, invalid: f64) -> Vec<f32> {
    (0..n).map(|_| if rng.uniform() < invalid { 0.0 } else { rng.range(0.5, 4.0) as f32 }).collect()
}

/// Lenses that compress (pincushion), magnify (barrel) and both, on the small camera.
fn remap_lenses() -> Vec<Distortion> {
    vec![
        Distortion::new(DistortionModel::PlumbBob, &[-0.3, 0.08, 0.002, -0.001, 0.0]).unwrap(),
        Distortion::new(DistortionModel::PlumbBob, &[0.25, 0.05, -0.003, 0.002, 0.01]).unwrap(),
        Distortion::new(DistortionModel::RationalPolynomial, &[0.42, -0.09, 0.0011, -0.0013, 0.004, 0.78, 0.05, 0.012])
            .unwrap(),
        Distortion::new(DistortionModel::Equidistant, &[0.1, -0.05, 0.01, -0.002]).unwrap(),
        Distortion::new(DistortionModel::Equidistant, &[-0.013, 0.045, -0.05, 0.02]).unwrap(),
    ]
}

fn centre(i: &Intrinsics, k: usize) -> DVec2 {
    DVec2::new((k % i.width as usize) as f64, (k / i.width as usize) as f64)
}

#[test]
fn remap_table_follows_the_lens() {
    let i = small();
    for d in remap_lenses() {
        let table = RemapTable::new(i, Some(&d), DepthKind::Z);
        let n = i.pixel_count();
        let mut forward_holes_in_view = 0;
        let mut holes_in_view = 0;
        let mut landed = vec![false; n];
        for k in 0..n {
            let ideal = d.undistort(normalized(&i, centre(&i, k)));
            let expected = ideal.map(|p| pixels(&i, p)).filter(|u| i.contains(u.x, u.y));
            match (table.forward(k), expected) {
                (Some(j), Some(u)) => {
                    assert!((u - centre(&i, j)).abs().max_element() <= 0.5, "raw {k} lands at {u}, the table says {j}");
                    landed[j] = true;
                }
                (None, None) => {}
                (got, want) => {
                    panic!("{:?}: raw pixel {k}: table {got:?}, undistorted centre {want:?}", d.coefficients())
                }
            }
        }
        for (j, &landed) in landed.iter().enumerate() {
            let ideal = normalized(&i, centre(&i, j));
            let raw = pixels(&i, d.distort(ideal));
            if let Some(s) = table.backward(j) {
                assert!(
                    (raw - centre(&i, s)).abs().max_element() <= 0.5,
                    "virtual {j}: distorted at {raw}, raw pixel {s}"
                );
                let shift = (pixels(&i, d.undistort(normalized(&i, centre(&i, s))).unwrap()) - centre(&i, j)).length();
                assert!(shift <= MAX_SHIFT_PX, "virtual {j} takes raw {s} from {shift} px away");
            }
            // In view: the virtual centre is seen by the raw image, inside the model's domain.
            let in_view = ideal.length() < d.domain().max_radius && i.contains(raw.x, raw.y);
            forward_holes_in_view += usize::from(in_view && !landed);
            holes_in_view += usize::from(in_view && !landed && table.backward(j).is_none());
        }
        println!(
            "{} {:?}: {forward_holes_in_view} virtual pixels in view that forward mapping misses, {holes_in_view} left unfilled; max shift {:.3} px",
            d.model().name(),
            d.coefficients(),
            table.max_shift_px()
        );
        assert_eq!(holes_in_view, 0, "{:?}: virtual pixels in view left without a depth", d.coefficients());
        assert!(table.max_shift_px() <= MAX_SHIFT_PX);
    }
    // The barrel lens magnifies toward the corners: forward mapping alone leaves holes there,
    // which is why the backward fill exists.
    let barrel = &remap_lenses()[0];
    let table = RemapTable::new(i, Some(barrel), DepthKind::Z);
    let hit: std::collections::HashSet<usize> = (0..i.pixel_count()).filter_map(|k| table.forward(k)).collect();
    let filled = (0..i.pixel_count()).filter(|j| !hit.contains(j) && table.backward(*j).is_some()).count();
    assert!(filled > 0, "the barrel lens should leave forward holes that the backward fill covers");
}

#[test]
fn remap_keeps_the_nearest_contributor_never_a_blend() {
    let i = small();
    let n = i.pixel_count();
    let mut rng = SplitMix64::new(0xd157_0001);
    for d in remap_lenses() {
        let table = RemapTable::new(i, Some(&d), DepthKind::Z);
        for round in 0..4 {
            let depth = random_image(&mut rng, n, 0.08);
            // Robot depths: half the pixels none, the others near the measured depth.
            let robot: Vec<f32> = depth
                .iter()
                .map(|&z| if rng.uniform() < 0.5 { 0.0 } else { z + rng.range(-0.05, 0.3) as f32 })
                .collect();
            let raw = DepthImage::from_metres(i.width, i.height, depth.clone()).unwrap();
            let raw_robot = DepthImage::from_metres(i.width, i.height, robot.clone()).unwrap();
            let (out, out_robot) = table.remap(&raw, Some(&raw_robot)).unwrap();
            let out_robot = out_robot.unwrap();
            let mut contributors = vec![Vec::new(); n];
            for k in 0..n {
                if let Some(j) = table.forward(k) {
                    contributors[j].push(k);
                }
            }
            for (j, c) in contributors.iter_mut().enumerate() {
                c.extend(table.backward(j));
            }
            let mut valid = 0;
            let mut several = 0;
            for (j, c) in contributors.iter().enumerate() {
                let (z, r) = (out.metres[j], out_robot.metres[j]);
                let nearest = c.iter().map(|&k| raw.metres[k]).fold(f32::INFINITY, f32::min);
                let context = || {
                    format!(
                        "{:?} round {round}, virtual {j}: got {z} (robot {r}), contributors {:?}",
                        d.coefficients(),
                        c.iter().map(|&k| (k, raw.metres[k], raw_robot.metres[k])).collect::<Vec<_>>()
                    )
                };
                if c.is_empty() {
                    assert!(z == 0.0 && r == 0.0, "no contributor, invalid expected: {}", context());
                    continue;
                }
                if nearest == 0.0 {
                    // Invalid wins; the robot image still comes from that pixel (and is unused).
                    assert_eq!(z, 0.0, "an invalid contributor, invalid expected: {}", context());
                    assert!(c.iter().any(|&k| raw.metres[k] == 0.0 && raw_robot.metres[k] == r), "{}", context());
                    continue;
                }
                valid += 1;
                several += usize::from(c.len() > 1);
                assert_eq!(z, nearest, "not the nearest: {}", context());
                // One measurement: depth and robot depth from the same raw pixel.
                assert!(
                    c.iter().any(|&k| raw.metres[k] == z && raw_robot.metres[k] == r),
                    "depth and robot from different pixels: {}",
                    context()
                );
            }
            assert!(
                valid * 2 > n && several > 0,
                "{:?}: {valid} valid, {several} with several contributors",
                d.coefficients()
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Range depth: a flat wall

/// A new empty directory under the system temp dir.
fn temp_dir(tag: &str) -> PathBuf {
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().subsec_nanos();
    let dir = std::env::temp_dir().join(format!("depthgrid-distortion-{tag}-{}-{nanos}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn range_of_a_flat_wall_becomes_its_depth() {
    const WALL: f64 = 2.0;
    let wide = Intrinsics { fx: 40.0, fy: 41.0, cx: 31.5, cy: 23.5, width: 64, height: 48 };
    let pinhole = common::rig(vec![common::identity_camera("wide", wide)], common::uniform_grid(0.5, 0.02, 200));
    let lenses = [None, Some(Distortion::new(DistortionModel::PlumbBob, &[-0.2, 0.03, 0.001, 0.0005, 0.0]).unwrap())];
    for lens in lenses {
        let source = Path::new("wall.toml");
        let rig = pinhole.clone().with_raw_camera("wide", lens.clone(), DepthKind::Range, source).unwrap();
        // Through the rig file, as a user gives it.
        let rig = Rig::from_toml(&rig.to_toml(), source).unwrap();
        let c = rig.principal();
        let i = c.intrinsics;
        let raw = rig.raw_camera("wide").expect("a range camera has a raw camera");
        assert_eq!(raw.depth_kind, DepthKind::Range);
        // The range each raw pixel measures to the plane z = WALL along its (undistorted) ray.
        let range: Vec<f32> = (0..i.pixel_count())
            .map(|k| {
                let p = normalized(&i, centre(&i, k));
                let ideal = match &raw.distortion {
                    Some(d) => d.undistort(p).unwrap(),
                    None => p,
                };
                (WALL * ideal.extend(1.0).length()) as f32
            })
            .collect();
        let dir = temp_dir("wall");
        for name in ["wide.png", "wide.robot.png"] {
            depthgrid::scene::depth_png::write_depth_png(&dir.join(name), &range, 64, 48, c.depth_scale).unwrap();
        }
        let frame = Frame::load_dir(&rig, &dir).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        let f = &frame.cameras[0];
        // 16-bit PNG in millimetres: range within 0.5 mm, and z = range * (z / range <= 1).
        let tolerance = 0.5e-3 * 1.0001 + 1e-6;
        for (what, image) in [("depth", &f.depth), ("robot depth", f.robot.as_ref().unwrap())] {
            let valid: Vec<f32> = image.metres.iter().copied().filter(|v| *v > 0.0).collect();
            let worst = valid.iter().map(|v| (*v as f64 - WALL).abs()).fold(0.0, f64::max);
            println!(
                "{what} through {}: {} valid of {}, worst |z - {WALL}| = {worst:.2e} m",
                lens.as_ref().map_or("no lens", |d| d.model().name()),
                valid.len(),
                image.metres.len()
            );
            assert!(worst <= tolerance, "{what}: z off the wall by {worst} m");
            assert!(valid.len() * 10 >= image.metres.len() * 9, "{what}: only {} valid pixels", valid.len());
            if lens.is_none() {
                assert_eq!(valid.len(), image.metres.len(), "without distortion every pixel stays");
            }
        }
        // The corner pixel measured about 1.4 times the wall's depth: the conversion mattered.
        assert!(range[0] as f64 > 1.3 * WALL);
    }
}

// ---------------------------------------------------------------------------------------------
// The bundled scene through distorted lenses

/// What each raw pixel of a distorted camera sees: the ray of its centre's undistorted
/// direction, depth as camera-frame `z` (`0.0` where it meets nothing or has no ideal point).
fn render_distorted(scene: &Scene, camera: &Camera, d: &Distortion) -> (Vec<f32>, Vec<f32>) {
    let i = camera.intrinsics;
    let pose = &camera.world_from_camera;
    let mut depth = vec![0.0f32; i.pixel_count()];
    let mut robot = vec![0.0f32; i.pixel_count()];
    for k in 0..i.pixel_count() {
        let Some(ideal) = d.undistort(normalized(&i, centre(&i, k))) else { continue };
        let ray = ideal.extend(1.0);
        let len = ray.length();
        let dir = pose.rotation * (ray / len);
        depth[k] = scene.nearest_hit(pose.translation, dir).map_or(0.0, |h| (h.t / len) as f32);
        robot[k] = scene.nearest_robot_hit(pose.translation, dir).map_or(0.0, |h| (h.t / len) as f32);
    }
    (depth, robot)
}

fn evaluate(rig: &Rig, depth: &[Vec<f32>], robot: &[Vec<f32>], points: &[ControlPoint]) -> Vec<PointResult> {
    let depth: Vec<&[f32]> = depth.iter().map(Vec::as_slice).collect();
    let robot: Vec<&[f32]> = robot.iter().map(Vec::as_slice).collect();
    let frame = Frame::from_slices(rig, &depth, Some(&robot)).unwrap();
    let map = DepthGridMap::build(rig, &mut |_| {});
    let evidence = Evidence::new(rig, &frame, RobotShadow::default());
    Query::new(&map).evaluate(&evidence, points, &QueryOptions::default()).unwrap()
}

/// The bundled control points and more around the arm (seeded), all monitored by the principal.
fn bundled_points(points: &[ControlPoint], rng: &mut SplitMix64) -> Vec<ControlPoint> {
    let mut all = points.to_vec();
    for n in 0..40 {
        let position = DVec3::new(rng.range(-1.0, 0.4), rng.range(-0.9, 0.6), rng.range(0.0, 1.2));
        all.push(ControlPoint { id: format!("r{n}"), position, rho: 0.4 });
    }
    all
}

/// A principal pixel's diagonal at depth `d` (metres): the library's own safety slack `w(D)`.
fn pixel_diagonal(c: &Camera, d: f64) -> f64 {
    d * (1.0 / (c.intrinsics.fx * c.intrinsics.fx) + 1.0 / (c.intrinsics.fy * c.intrinsics.fy)).sqrt()
}

/// Per virtual pixel, whether some raw pixel gives it a depth.
fn covered(table: &RemapTable) -> Vec<bool> {
    let n = table.intrinsics().pixel_count();
    let mut covered: Vec<bool> = (0..n).map(|j| table.backward(j).is_some()).collect();
    for k in 0..n {
        if let Some(j) = table.forward(k) {
            covered[j] = true;
        }
    }
    covered
}

/// Whether every pixel of the image box around the projection of `p`'s surveillance cube is
/// covered.
fn cube_covered(c: &Camera, covered: &[bool], p: &ControlPoint) -> bool {
    let i = c.intrinsics;
    let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
    for k in 0..8 {
        let s = |bit: usize| if k & bit == 0 { -p.rho } else { p.rho };
        let q = c.camera_from_world(p.position + DVec3::new(s(1), s(2), s(4)));
        if q.z <= 0.0 {
            return false;
        }
        let u = DVec2::new(i.fx * q.x / q.z + i.cx, i.fy * q.y / q.z + i.cy);
        (lo, hi) = (lo.min(u), hi.max(u));
    }
    let max = DVec2::new(i.width as f64 - 1.0, i.height as f64 - 1.0);
    let (lo, hi) = (lo.round().clamp(DVec2::ZERO, max), hi.round().clamp(DVec2::ZERO, max));
    (lo.y as usize..=hi.y as usize).all(|y| (lo.x as usize..=hi.x as usize).all(|x| covered[y * i.width as usize + x]))
}

/// The bundled scene rendered through each lens (both cameras), loaded through a rig file with
/// the lens, and queried at the bundled control points and 40 seeded ones. The reference is the
/// same query on the exact pinhole render, which `tests/reference.rs` holds to the brute-force
/// model of possibly-occupied space, and the scene's true distance to its obstacles.
///
/// Safety: never farther than either by more than `b_safe = (s + 2) w(D)`: nearest neighbour
/// moves a surface sideways by at most the table's largest shift `s` (virtual pixels), plus a
/// pixel of slack (`w(D)`, the principal pixel's diagonal at the point's depth plus `rho`) for
/// each answer. Usefulness: not nearer than the pinhole answer by more than 3 cm where every
/// lens covers the point's surveillance cube.
#[test]
fn bundled_scene_through_distorted_lenses_is_safe_against_the_pinhole_answer() {
    let (pinhole_rig, scene, points) = depthgrid::scene::bundled::scene();
    let mut rng = SplitMix64::new(0xd157_0002);
    let points = bundled_points(&points, &mut rng);
    let rendered: Vec<_> = pinhole_rig.cameras.iter().map(|c| scene.render(c)).collect();
    let depth: Vec<Vec<f32>> = rendered.iter().map(|r| r.depth.clone()).collect();
    let robot: Vec<Vec<f32>> = rendered.iter().map(|r| r.robot.clone()).collect();
    let pinhole = evaluate(&pinhole_rig, &depth, &robot, &points);
    let monitored = |r: &PointResult| matches!(r.status, Status::Obstacle | Status::Clear);
    assert!(pinhole.iter().filter(|r| monitored(r)).count() >= 30, "too few monitored points");

    let lenses = [
        Distortion::new(DistortionModel::PlumbBob, &[0.2624, -0.9531, -0.0054, 0.0026, 1.1633]).unwrap(),
        Distortion::new(DistortionModel::PlumbBob, &[-0.28, 0.07, 0.0012, -0.0007, -0.008]).unwrap(),
        Distortion::new(DistortionModel::RationalPolynomial, &[-0.35, 0.12, -0.002, 0.001, -0.02, 0.1, -0.04, 0.01])
            .unwrap(),
        Distortion::new(DistortionModel::Equidistant, &[0.1, -0.05, 0.01, -0.002]).unwrap(),
    ];
    let mut failures = Vec::new();
    for d in &lenses {
        // Through the rig file, as a user gives it.
        let mut rig = pinhole_rig.clone();
        for c in &pinhole_rig.cameras {
            rig = rig.with_raw_camera(&c.name, Some(d.clone()), DepthKind::Z, Path::new("<test>")).unwrap();
        }
        let text = rig.to_toml();
        let rig = Rig::from_toml(&text, Path::new("distorted.toml")).unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert!(text.contains(&format!("model = \"{}\"", d.model().name())), "{text}");
        let max_shift = rig.raw_cameras.iter().map(|r| r.table().max_shift_px()).fold(0.0, f64::max);
        let raw: Vec<_> = rig.cameras.iter().map(|c| render_distorted(&scene, c, d)).collect();
        let depth: Vec<Vec<f32>> = raw.iter().map(|r| r.0.clone()).collect();
        let robot: Vec<Vec<f32>> = raw.iter().map(|r| r.1.clone()).collect();
        let distorted = evaluate(&rig, &depth, &robot, &points);
        let covered: Vec<Vec<bool>> = rig.raw_cameras.iter().map(|r| covered(r.table())).collect();
        let (mut worst_farther, mut worst_nearer, mut useful_checked) = (0.0f64, 0.0f64, 0);
        let mut worst_of_bound = 0.0f64;
        for ((p, a), b) in points.iter().zip(&pinhole).zip(&distorted) {
            if !monitored(a) {
                continue;
            }
            let depth_in_principal = pinhole_rig.principal().camera_from_world(p.position).z + p.rho;
            let w = pixel_diagonal(pinhole_rig.principal(), depth_in_principal);
            // Nearest neighbour moves a surface sideways by at most the table's shift (virtual
            // pixels), and each answer has its own pixel of slack.
            let b_safe = (max_shift + 2.0) * w;
            let (da, db) = (a.distance.min(p.rho), b.distance.min(p.rho));
            worst_farther = worst_farther.max(db - da);
            worst_of_bound = worst_of_bound.max((db - da) / b_safe);
            if db > da + b_safe {
                failures.push(format!(
                    "SAFETY {} {:?} at {}: distorted {b:?}, pinhole {a:?}, b_safe {b_safe:.4}",
                    d.model().name(),
                    d.coefficients(),
                    p.id
                ));
            }
            let truth = scene.distance_to_obstacles(p.position);
            if db < p.rho && db > truth + b_safe {
                failures.push(format!(
                    "SAFETY {} at {}: distorted {db:.4} beyond the true distance {truth:.4}",
                    d.model().name(),
                    p.id
                ));
            }
            // Usefulness, where every camera's lens covers the point's surveillance cube (the
            // virtual image's rim that no raw pixel reaches is unknown, so an obstacle): a
            // one-pixel erosion of edges (an invalid contributor wins) costs little.
            let in_cover = rig.cameras.iter().zip(&covered).all(|(c, cov)| cube_covered(c, cov, p));
            if !in_cover {
                continue;
            }
            useful_checked += 1;
            worst_nearer = worst_nearer.max(da - db);
            if da - db > 0.03 {
                failures.push(format!(
                    "USEFULNESS {} {:?} at {}: distorted {b:?}, pinhole {a:?}",
                    d.model().name(),
                    d.coefficients(),
                    p.id
                ));
            }
        }
        println!(
            "{} {:?}: max shift {max_shift:.3} px; distorted farther than pinhole by at most {worst_farther:.4} m ({worst_of_bound:.2} of b_safe), nearer by at most {worst_nearer:.4} m ({useful_checked} points in the lenses' cover)",
            d.model().name(),
            d.coefficients()
        );
        assert!(useful_checked >= 20, "only {useful_checked} points where the lenses cover the views");
    }
    assert!(failures.is_empty(), "{} failures:\n{}", failures.len(), failures.join("\n"));
}

#[test]
fn pinhole_cameras_are_untouched() {
    let (rig, scene, _) = depthgrid::scene::bundled::scene();
    assert!(rig.raw_cameras.is_empty());
    let r = scene.render(rig.principal());
    let s = scene.render(&rig.cameras[1]);
    let frame = Frame::from_slices(&rig, &[&r.depth, &s.depth], Some(&[&r.robot, &s.robot])).unwrap();
    assert_eq!(frame.cameras[0].depth.metres, r.depth);
    assert_eq!(frame.cameras[1].robot.as_ref().unwrap().metres, s.robot);
    // Distortion then none again: no raw camera left.
    let d = Distortion::new(DistortionModel::Equidistant, &[0.0; 4]).unwrap();
    let rig2 = rig.clone().with_raw_camera("left", Some(d), DepthKind::Z, Path::new("<t>")).unwrap();
    assert_eq!(rig2.raw_cameras.len(), 1);
    let rig3 = rig2.with_raw_camera("left", None, DepthKind::Z, Path::new("<t>")).unwrap();
    assert_eq!(rig3, rig);
    // A zero-coefficient lens maps every pixel to itself.
    let zero = Distortion::new(DistortionModel::PlumbBob, &[0.0; 5]).unwrap();
    let table = RemapTable::new(rig.principal().intrinsics, Some(&zero), DepthKind::Z);
    let i = rig.principal().intrinsics;
    assert!((0..i.pixel_count()).all(|k| table.forward(k) == Some(k) && table.backward(k) == Some(k)));
}
