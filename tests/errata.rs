//! One test per errata item 1-8 of `/work/shared/paper/README.md`: each builds a case where the
//! printed formula gives a wrong (mostly unsafe) answer, and checks the corrected behaviour
//! against independently computed values, in both directions where a value is expected.

mod common;

use common::*;
use depthgrid::camera::{Camera, Intrinsics};
use depthgrid::frame::{Evidence, Frame, RobotShadow};
use depthgrid::grid::DepthGrid;
use depthgrid::query::point_cell_distance::{ColumnRay, point_cell_distance_printed};
use depthgrid::query::{
    Confirmation, Mode, PixelWindow, PointResult, Query, QueryOptions, Status, surveillance_window,
    surveillance_window_printed,
};
use depthgrid::rig::Rig;
use depthgrid::scene::{Capsule, Cuboid, Plane, Primitive, Scene, Sphere};
use glam::{DMat3, DVec3};

fn opts() -> QueryOptions {
    QueryOptions::default()
}

fn principal_only() -> QueryOptions {
    QueryOptions { principal_only: true, ..QueryOptions::default() }
}

/// A constant depth image (metres).
fn constant(i: &Intrinsics, d: f32) -> Vec<f32> {
    vec![d; i.pixel_count()]
}

fn evidence_from(rig: &Rig, depth: &[Vec<f32>], shadow: RobotShadow) -> Evidence {
    let slices: Vec<&[f32]> = depth.iter().map(|d| d.as_slice()).collect();
    let frame = Frame::from_slices(rig, &slices, None).expect("frame");
    Evidence::new(rig, &frame, shadow)
}

/// The principal-frame depth of the reported nearest point and that pixel's measured depth.
fn nearest_vs_measured(c: &Camera, depth: &[f32], r: &PointResult) -> (f64, f64) {
    let n = r.nearest.expect("an obstacle has a nearest point");
    let (u, v, d) = project(c, n);
    let i = &c.intrinsics;
    // The nearest point lies on its pixel's edge at worst: look at both sides' pixels.
    let (x, y) = pixel_of(i, u.clamp(-0.5, i.width as f64 - 0.51), v.clamp(-0.5, i.height as f64 - 0.51)).unwrap();
    (d, depth[y * i.width as usize + x] as f64)
}

// ---------------------------------------------------------------------------------------------
// Item 1: the surveillance window.

/// Pixels hit by samples of the cube of side `2 rho` around `p` (camera frame): the samples cover
/// the volume on an `n^3` lattice, corners included. Returns the pixel indices (unclamped).
fn cube_sample_pixels(i: &Intrinsics, p: DVec3, rho: f64, n: usize) -> Vec<(i64, i64)> {
    let mut out = Vec::with_capacity(n * n * n);
    for a in 0..n {
        for b in 0..n {
            for c in 0..n {
                let s = |k: usize| -rho + 2.0 * rho * k as f64 / (n - 1) as f64;
                let q = p + DVec3::new(s(a), s(b), s(c));
                let u = q.x * i.fx / q.z + i.cx;
                let v = q.y * i.fy / q.z + i.cy;
                out.push(((u + 0.5).floor() as i64, (v + 0.5).floor() as i64));
            }
        }
    }
    out
}

fn in_window(w: &Option<PixelWindow>, x: i64, y: i64) -> bool {
    w.is_some_and(|w| x >= 0 && y >= 0 && w.contains(x as u32, y as u32))
}

#[test]
fn item1_window_holds_every_pixel_the_cube_meets_and_the_printed_window_misses_some() {
    let i = Intrinsics { fx: 140.0, fy: 150.0, cx: 79.5, cy: 59.5, width: 160, height: 120 };
    let mut rng = SplitMix64::new(0x5eed_0001);
    let (mut printed_misses_on_axis, mut printed_misses_off_axis, mut doubled_misses_off_axis) = (0, 0, 0);
    for case in 0..300 {
        let on_axis = case < 60;
        let d = rng.range(0.6, 3.5);
        let rho = rng.range(0.03, 0.45).min(0.9 * d);
        let (px, py) = if on_axis { (i.cx, i.cy) } else { (rng.range(-0.5, 159.49), rng.range(-0.5, 119.49)) };
        let p = DVec3::new((px - i.cx) * d / i.fx, (py - i.cy) * d / i.fy, d);
        let window = surveillance_window(&i, p, rho);
        let printed = surveillance_window_printed(&i, p, rho);
        let pixels = cube_sample_pixels(&i, p, rho, 11);
        let (mut x0, mut x1, mut y0, mut y1) = (i64::MAX, i64::MIN, i64::MAX, i64::MIN);
        let mut missed = false;
        let mut missed_doubled = false;
        // The printed formula with the full near-face half-width x_s, still centred on p_x.
        let xs = rho * i.fx / (d - rho);
        let ys = rho * i.fy / (d - rho);
        let pix = |u: f64| (u + 0.5).floor() as i64;
        for &(x, y) in &pixels {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
            if x < 0 || y < 0 || x >= i.width as i64 || y >= i.height as i64 {
                continue;
            }
            assert!(in_window(&window, x, y), "case {case}: pixel ({x},{y}) of the cube outside window {window:?}");
            missed |= !in_window(&printed, x, y);
            missed_doubled |= !(pix(px - xs) <= x && x <= pix(px + xs) && pix(py - ys) <= y && y <= pix(py + ys));
        }
        // Not too large either: the window is exactly the (clamped) box of the corner pixels.
        let expected = PixelWindow {
            x0: x0.max(0) as u32,
            y0: y0.max(0) as u32,
            x1: x1.min(i.width as i64 - 1) as u32,
            y1: y1.min(i.height as i64 - 1) as u32,
        };
        assert_eq!(window, Some(expected), "case {case}: p {p} rho {rho}");
        if on_axis {
            printed_misses_on_axis += missed as u32;
        } else {
            printed_misses_off_axis += missed as u32;
            // Off axis, even the doubled symmetric window misses the outer side (when not clamped).
            let lateral = (px - i.cx).abs().max((py - i.cy).abs());
            if lateral > 30.0 {
                doubled_misses_off_axis += missed_doubled as u32;
            }
        }
    }
    println!(
        "printed window missed cube pixels in {printed_misses_on_axis}/60 on-axis and {printed_misses_off_axis}/240 off-axis cases; \
         a symmetric window of half-width x_s missed in {doubled_misses_off_axis} off-axis cases"
    );
    assert!(printed_misses_on_axis >= 55, "the printed window covers only half the near face");
    assert!(printed_misses_off_axis >= 200);
    assert!(doubled_misses_off_axis >= 20, "off-axis asymmetry");

    // The cube reaching the camera plane: the whole image, for both forms.
    let whole = Some(PixelWindow::whole(&i));
    for (z, rho) in [(0.3, 0.3), (0.3, 0.5), (0.01, 0.2)] {
        let p = DVec3::new(0.05, -0.02, z);
        assert_eq!(surveillance_window(&i, p, rho), whole, "z {z} rho {rho}");
        assert_eq!(surveillance_window_printed(&i, p, rho), whole, "z {z} rho {rho}");
    }
}

#[test]
fn item1_obstacle_inside_the_ball_but_outside_the_printed_window_is_found() {
    // One camera at the world origin looking along +z; a far wall beyond the grid (free).
    let i = intrinsics(160, 120, 140.0);
    let rig = rig(vec![identity_camera("c", i)], uniform_grid(0.2, 0.01, 380));
    let sphere = Sphere { centre: DVec3::new(0.27, 0.0, 1.0), radius: 0.03 };
    let scene = Scene::new(vec![
        Primitive::obstacle(Plane { point: DVec3::new(0.0, 0.0, 6.0), normal: -DVec3::Z }),
        Primitive::obstacle(sphere),
    ]);
    let images = Images::render(&rig, &scene);
    let p = DVec3::new(0.0, 0.0, 1.0);
    let rho = 0.3;
    // Every pixel that sees the sphere is outside the printed window.
    let printed = surveillance_window_printed(&i, p, rho).unwrap();
    let mut sphere_pixels = 0;
    for y in 0..i.height {
        for x in 0..i.width {
            if images.depth[0][(y * i.width + x) as usize] < 5.0 {
                sphere_pixels += 1;
                assert!(!printed.contains(x, y), "sphere pixel ({x},{y}) inside the printed window {printed:?}");
            }
        }
    }
    assert!(sphere_pixels > 10);
    let map = map(&rig);
    let evidence = images.evidence(&rig, false, RobotShadow::default());
    // The sphere and its shadow: nearest possibly-occupied point about 0.24 m away (sphere
    // surface 0.24 m; the shadow's cone edge is no nearer where it is occupied).
    for mode in [Mode::All, Mode::Min, Mode::Image] {
        let r = eval(&map, &evidence, p, rho, QueryOptions { mode, ..opts() });
        println!("{mode:?}: {r:?}");
        assert_eq!(r.status, Status::Obstacle, "{mode:?}");
        assert!((r.distance - 0.24).abs() < 0.012, "{mode:?}: distance {} expected 0.24", r.distance);
    }
}

// ---------------------------------------------------------------------------------------------
// Item 2: the case-iii search range.

#[test]
fn item2_search_never_reports_in_front_of_the_observed_surface() {
    // A plate in front of the point's depth, off to the side, where the column's nearest
    // approach to the point (t*) lies in front of the plate: that space is free.
    let i = Intrinsics { fx: 50.0, fy: 50.0, cx: 63.5, cy: 63.5, width: 128, height: 128 };
    let principal = identity_camera("p", i);
    // The secondary sees nothing (all invalid): it confirms every cell it sees, so it cannot
    // clear anything in front of the plate.
    let secondary = posed_camera("s", i, DVec3::new(1.6, 0.0, 0.9), facing(DVec3::new(-1.0, 0.0, 0.1), -DVec3::Y));
    let rig = rig(vec![principal.clone(), secondary], uniform_grid(0.1, 0.01, 390));
    let plate = Cuboid::axis_aligned(DVec3::new(0.855, 0.0, 0.96), DVec3::new(0.095, 0.1, 0.01));
    let scene = Scene::new(vec![
        Primitive::obstacle(Plane { point: DVec3::new(0.0, 0.0, 6.0), normal: -DVec3::Z }),
        Primitive::obstacle(plate),
    ]);
    let images = Images::render(&rig, &scene);
    let depth = vec![images.depth[0].clone(), constant(&i, 0.0)];
    let evidence = evidence_from(&rig, &depth, RobotShadow::default());
    let map = map(&rig);
    let p = DVec3::new(0.0, 0.0, 1.0);
    let rho = 0.85;
    // Nearest point of the plate's visible face and of the gray behind it: its inner front edge.
    let truth = (DVec3::new(0.76, 0.0, 0.95) - p).length();
    // What a search in front of the surface would report: the nearest approach of the column
    // through the plate's inner edge, (x/z = 0.8), which is free space in front of the plate.
    let u = DVec3::new(0.8, 0.0, 1.0);
    let in_front = (p - u * (p.dot(u) / u.length_squared())).length();
    assert!(truth - in_front > 0.1);
    for options in [opts(), principal_only(), QueryOptions { mode: Mode::Min, ..opts() }] {
        let r = eval(&map, &evidence, p, rho, options);
        println!("{options:?}: {r:?} (truth {truth:.4}, in front {in_front:.4})");
        assert_eq!(r.status, Status::Obstacle);
        // One principal pixel (2 cm at 1 m) of discretization toward the point, never beyond.
        assert!(r.distance <= truth + 1e-3, "distance {} > truth {truth}", r.distance);
        assert!(r.distance >= truth - 0.03, "distance {} reports space in front of the plate", r.distance);
        let (d, measured) = nearest_vs_measured(&principal, &depth[0], &r);
        assert!(d >= measured - 1e-4, "nearest point at depth {d} in front of the surface at {measured}");
    }
}

#[test]
fn item2_search_goes_no_further_than_rho() {
    // A plate hides everything behind it from the principal; a block behind the plate, 0.4 m
    // from the point, is seen by a secondary looking back from behind.
    let i = intrinsics(96, 96, 60.0);
    let principal = identity_camera("p", i);
    let secondary = posed_camera("s", i, DVec3::new(0.0, 0.0, 2.5), facing(-DVec3::Z, DVec3::Y));
    let rig = rig(vec![principal, secondary], uniform_grid(0.3, 0.01, 300));
    let scene = Scene::new(vec![
        Primitive::obstacle(Cuboid::axis_aligned(DVec3::new(0.0, 0.0, 0.5), DVec3::new(0.6, 0.6, 0.005))),
        Primitive::obstacle(Cuboid::axis_aligned(DVec3::new(0.0, 0.0, 0.7), DVec3::new(0.3, 0.3, 0.1))),
        Primitive::obstacle(Plane { point: DVec3::new(0.0, 0.0, -1.0), normal: DVec3::Z }),
        Primitive::obstacle(Plane { point: DVec3::new(0.0, 0.0, 6.0), normal: -DVec3::Z }),
    ]);
    let images = Images::render(&rig, &scene);
    let evidence = images.evidence(&rig, false, RobotShadow::default());
    let map = map(&rig);
    let p = DVec3::new(0.0, 0.0, 1.2);
    let r = eval(&map, &evidence, p, 0.3, opts());
    println!("rho 0.3: {r:?}");
    assert_eq!(r.status, Status::Clear, "the block is 0.4 m away, beyond rho = 0.3");
    let r = eval(&map, &evidence, p, 0.5, opts());
    println!("rho 0.5: {r:?}");
    assert_eq!(r.status, Status::Obstacle);
    assert!((r.distance - 0.4).abs() < 0.015, "distance {} expected 0.4 (the block's back face)", r.distance);
    // Principal only: the point is in the plate's gray area.
    let r = eval(&map, &evidence, p, 0.3, principal_only());
    assert!(r.status == Status::Obstacle && r.distance < 1e-9, "{r:?}");
}

// ---------------------------------------------------------------------------------------------
// Item 3: confirmation by a secondary camera.

#[test]
fn item3_secondary_seeing_a_surface_inside_a_gray_cell_confirms_it_printed_test_does_not() {
    // Principal at the origin looking +z, coarse pixels (f = 20): columns are 7.5 cm wide at
    // 1.5 m, centred at x = 0.075 (k - 32) z / 1.5. A plate at z = 0.5 leaves everything behind
    // gray. An object's face at x = -0.225 (the centre of column 29 at z = 1.5) is seen by a
    // secondary at x = 2 looking along -x.
    let i = Intrinsics { fx: 20.0, fy: 20.0, cx: 32.0, cy: 32.0, width: 64, height: 64 };
    let si = intrinsics(96, 96, 60.0);
    let secondary = posed_camera("s", si, DVec3::new(2.0, 0.0, 1.5), facing(-DVec3::X, -DVec3::Y));
    let params = uniform_grid(0.3, 0.02, 150);
    let rig = rig(vec![identity_camera("p", i), secondary], params);
    let face_x = -0.225;
    let scene = Scene::new(vec![
        Primitive::obstacle(Cuboid::axis_aligned(DVec3::new(0.0, 0.0, 0.5), DVec3::new(0.5, 0.5, 0.005))),
        Primitive::obstacle(Cuboid::axis_aligned(DVec3::new(-0.4125, 0.0, 1.5), DVec3::new(0.1875, 0.5, 0.5))),
        Primitive::obstacle(Plane { point: DVec3::new(-1.0, 0.0, 0.0), normal: DVec3::X }),
        Primitive::obstacle(Plane { point: DVec3::new(0.0, 0.0, 5.0), normal: -DVec3::Z }),
    ]);
    let images = Images::render(&rig, &scene);
    let evidence = images.evidence(&rig, false, RobotShadow::default());
    let map = map(&rig);
    let query = Query::new(&map);
    let printed = QueryOptions { confirmation: Confirmation::Printed, ..opts() };
    let grid = DepthGrid::new(params);
    // The cell of column 29, row 32 around z = 1.5 holds the face.
    let gd = grid.cell_of_depth(1.51).unwrap();
    assert!(
        query.is_confirmed(&evidence, 29, 32, gd, &opts()),
        "conservative test must confirm the cell holding the surface"
    );
    assert!(
        !query.is_confirmed(&evidence, 29, 32, gd, &printed),
        "printed test reports the cell free (the bug kept as an option)"
    );
    // The point's own cell is in front of the face: both clear it.
    let gp = grid.cell_of_depth(1.5).unwrap();
    assert!(!query.is_confirmed(&evidence, 32, 32, gp, &opts()));
    assert!(!query.is_confirmed(&evidence, 32, 32, gp, &printed));
    // End to end: the face is 0.225 m from the point.
    let p = DVec3::new(0.0, 0.0, 1.5);
    let truth = -face_x;
    let r = eval(&map, &evidence, p, 0.3, opts());
    let rp = eval(&map, &evidence, p, 0.3, printed);
    println!("conservative {r:?}\nprinted {rp:?}");
    assert_eq!(r.status, Status::Obstacle);
    assert!(r.distance <= truth, "conservative {} beyond the true 0.225", r.distance);
    // Column 29's inner edge is the nearest part of the cell holding the face: x/z = -0.125.
    let expected = 1.5 * 0.125 / (1.0f64 + 0.125 * 0.125).sqrt();
    assert!((r.distance - expected).abs() < 2e-3, "conservative {} expected {expected}", r.distance);
    // The printed test skips that cell: its nearest obstacle is the next column, past the face.
    assert!(rp.distance > truth + 0.02, "printed {} should overshoot the true 0.225", rp.distance);
}

// ---------------------------------------------------------------------------------------------
// Item 4: invalid measurements.

const INVALID: [f32; 5] = [0.0, f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -1.0];

#[test]
fn item4_invalid_principal_pixel_is_gray_from_the_sensor_on() {
    let i = intrinsics(64, 48, 60.0);
    let c = identity_camera("p", i);
    let rig = rig(vec![c.clone()], uniform_grid(0.3, 0.01, 370));
    let map = map(&rig);
    let (gx, gy) = (40usize, 23usize);
    for bad in INVALID {
        let mut depth = constant(&i, 6.0);
        depth[gy * 64 + gx] = bad;
        let evidence = evidence_from(&rig, &[depth], RobotShadow::default());
        for d in [0.36, 0.5, 1.0, 2.0, 3.5] {
            // A point 2.5 pixels left of the column's left edge (x = 39.5), on its row.
            let p = world_at(&c, 37.0, gy as f64, d);
            // Exact distance to the column's side plane x fx = (39.5 - cx) z.
            let a = (39.5 - i.cx) / i.fx;
            let expected = (a * p.z - p.x) / (1.0 + a * a).sqrt();
            let r = eval(&map, &evidence, p, 0.2, opts());
            assert_eq!(r.status, Status::Obstacle, "value {bad}, depth {d}: {r:?}");
            assert!(
                r.distance >= expected - 1e-9 && r.distance <= expected * (1.0 + 1e-4),
                "value {bad}, depth {d}: distance {} expected {expected}",
                r.distance
            );
        }
    }
    // The same pixel valid and far: nothing.
    let evidence = evidence_from(&rig, &[constant(&i, 6.0)], RobotShadow::default());
    assert_eq!(eval(&map, &evidence, world_at(&c, 37.0, 23.0, 1.0), 0.2, opts()).status, Status::Clear);
}

/// Principal at the origin behind a plate (all gray beyond z = 0.5); secondaries as given.
fn gray_behind_plate(secondaries: Vec<Camera>) -> (Rig, Images) {
    let i = intrinsics(64, 48, 60.0);
    let mut cameras = vec![identity_camera("p", i)];
    cameras.extend(secondaries);
    let rig = rig(cameras, uniform_grid(0.3, 0.01, 370));
    let scene = Scene::new(vec![
        Primitive::obstacle(Cuboid::axis_aligned(DVec3::new(0.0, 0.0, 0.5), DVec3::new(0.6, 0.6, 0.005))),
        Primitive::obstacle(Plane { point: DVec3::new(0.0, 0.0, -2.0), normal: DVec3::Z }),
        Primitive::obstacle(Plane { point: DVec3::new(0.0, 0.0, 7.0), normal: -DVec3::Z }),
    ]);
    let images = Images::render(&rig, &scene);
    (rig, images)
}

#[test]
fn item4_invalid_secondary_pixel_confirms() {
    let si = intrinsics(64, 48, 60.0);
    let behind = posed_camera("s", si, DVec3::new(0.0, 0.0, 3.0), facing(-DVec3::Z, DVec3::Y));
    let (rig, images) = gray_behind_plate(vec![behind.clone()]);
    let map = map(&rig);
    let p = DVec3::new(0.0, 0.0, 1.5);
    let valid = images.evidence(&rig, false, RobotShadow::default());
    assert_eq!(eval(&map, &valid, p, 0.2, opts()).status, Status::Clear, "the secondary sees all of it free");
    let (u, v, _) = project(&behind, p);
    let (x, y) = pixel_of(&si, u, v).unwrap();
    for bad in INVALID {
        let mut depth = images.depth.clone();
        depth[1][y * 64 + x] = bad;
        let evidence = evidence_from(&rig, &depth, RobotShadow::default());
        let r = eval(&map, &evidence, p, 0.2, opts());
        assert_eq!(r.status, Status::Obstacle, "value {bad}");
        assert!(r.distance < 1e-9, "value {bad}: the point's own cell is unknown, distance {}", r.distance);
    }
}

#[test]
fn item4_cell_no_secondary_sees_stays_an_obstacle() {
    let si = intrinsics(64, 48, 60.0);
    let away = posed_camera("away", si, DVec3::new(0.0, 0.0, 3.0), facing(DVec3::Z, DVec3::Y));
    let behind = posed_camera("behind", si, DVec3::new(0.0, 0.0, 3.0), facing(-DVec3::Z, DVec3::Y));
    let p = DVec3::new(0.0, 0.0, 1.5);
    // Only a camera that does not see the cell: gray stays obstacle.
    let (rig, images) = gray_behind_plate(vec![away.clone()]);
    let r = eval(&map(&rig), &images.evidence(&rig, false, RobotShadow::default()), p, 0.2, opts());
    assert!(r.status == Status::Obstacle && r.distance < 1e-9, "{r:?}");
    // Add one that sees it free: decided by that one.
    let (rig, images) = gray_behind_plate(vec![away, behind]);
    let r = eval(&map(&rig), &images.evidence(&rig, false, RobotShadow::default()), p, 0.2, opts());
    assert_eq!(r.status, Status::Clear, "{r:?}");
}

// ---------------------------------------------------------------------------------------------
// Item 5: case iv, behind a robot pixel.

#[test]
fn item5_obstacle_behind_the_robot_far_beyond_the_robot_depth_is_found() {
    let i = intrinsics(192, 192, 120.0);
    let principal = identity_camera("p", i);
    let secondary = posed_camera("s", i, DVec3::new(1.5, 0.0, 1.5), facing(-DVec3::X, -DVec3::Y));
    let params = uniform_grid(0.3, 0.01, 370);
    let rig = rig(vec![principal.clone(), secondary], params);
    let robot = Cuboid::axis_aligned(DVec3::new(0.0, 0.0, 0.6), DVec3::new(0.4, 0.15, 0.03));
    let hand = Sphere { centre: DVec3::new(0.1, 0.05, 1.5), radius: 0.04 };
    let room = || {
        vec![
            Primitive::robot(robot),
            Primitive::obstacle(Plane { point: DVec3::new(-1.5, 0.0, 0.0), normal: DVec3::X }),
            Primitive::obstacle(Plane { point: DVec3::new(0.0, 0.0, 6.0), normal: -DVec3::Z }),
        ]
    };
    let mut with_hand = room();
    with_hand.push(Primitive::obstacle(hand));
    let p = DVec3::new(0.3, 0.0, 1.5);
    let rho = 0.3;
    let d_r = 0.57;
    assert!(p.z - d_r > rho, "case iv far in front of the point");
    let truth = hand.distance(p);
    let map = map(&rig);
    for (primitives, expect) in [(with_hand, true), (room(), false)] {
        let images = Images::render(&rig, &Scene::new(primitives));
        // The hand is hidden from the principal.
        let (u, v, _) = project(&principal, hand.centre);
        let (x, y) = pixel_of(&i, u, v).unwrap();
        assert!((images.depth[0][y * 192 + x] - d_r as f32).abs() < 1e-4);
        let evidence = images.evidence(&rig, true, RobotShadow::default());
        let r = eval(&map, &evidence, p, rho, opts());
        println!("hand {expect}: {r:?} (truth {truth:.4})");
        if !expect {
            assert_eq!(r.status, Status::Clear);
            continue;
        }
        assert_eq!(r.status, Status::Obstacle);
        assert!(r.distance <= truth + 1e-3 && r.distance >= truth - 0.05, "distance {} truth {truth}", r.distance);
        let n = r.nearest.unwrap();
        assert!(hand.distance(n) < 0.04, "nearest point {n} is not at the hand");
        // The printed range stops at depth d_r + rho + delta_d: the hand lies beyond it.
        assert!(n.z > d_r + rho + 0.01 + 0.4, "nearest point depth {}", n.z);
    }
}

// ---------------------------------------------------------------------------------------------
// Item 6: eqs. (5)-(7) against the exact point-to-cell distance.

/// The 8 corners of cell `(ox, oy)` between depths `d1`, `d2` (pixel edges at `o +- 0.5`).
fn cell_corners(i: &Intrinsics, ox: f64, oy: f64, d1: f64, d2: f64) -> [DVec3; 8] {
    std::array::from_fn(|k| {
        let x = ox + if k & 1 == 0 { -0.5 } else { 0.5 };
        let y = oy + if k & 2 == 0 { -0.5 } else { 0.5 };
        let d = if k & 4 == 0 { d1 } else { d2 };
        DVec3::new((x - i.cx) * d / i.fx, (y - i.cy) * d / i.fy, d)
    })
}

fn segment_distance(p: DVec3, a: DVec3, b: DVec3) -> f64 {
    let ab = b - a;
    let s = ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
    (p - (a + ab * s)).length()
}

/// Exact distance from `p` to the convex frustum piece: 0 inside; otherwise the nearest point is
/// in the relative interior of a face (the plane projection, when it is inside the cell) or on
/// one of the 12 edges.
fn exact_cell_distance(i: &Intrinsics, p: DVec3, ox: f64, oy: f64, d1: f64, d2: f64) -> f64 {
    let (xa, xb) = ((ox - 0.5 - i.cx) / i.fx, (ox + 0.5 - i.cx) / i.fx);
    let (ya, yb) = ((oy - 0.5 - i.cy) / i.fy, (oy + 0.5 - i.cy) / i.fy);
    // Half-spaces n . q >= c, n unit.
    let planes: [(DVec3, f64); 6] = [
        (DVec3::new(1.0, 0.0, -xa), 0.0),
        (DVec3::new(-1.0, 0.0, xb), 0.0),
        (DVec3::new(0.0, 1.0, -ya), 0.0),
        (DVec3::new(0.0, -1.0, yb), 0.0),
        (DVec3::Z, d1),
        (-DVec3::Z, -d2),
    ]
    .map(|(n, c)| {
        let l = n.length();
        (n / l, c / l)
    });
    let inside = |q: DVec3, tol: f64| planes.iter().all(|(n, c)| n.dot(q) - c >= -tol);
    if inside(p, 0.0) {
        return 0.0;
    }
    let v = cell_corners(i, ox, oy, d1, d2);
    let mut best = f64::INFINITY;
    for a in 0..8 {
        for bit in [1, 2, 4] {
            if a & bit == 0 {
                best = best.min(segment_distance(p, v[a], v[a | bit]));
            }
        }
    }
    for (n, c) in &planes {
        let s = n.dot(p) - c;
        if s < 0.0 {
            let q = p - *n * s;
            if inside(q, 1e-12) {
                best = best.min(-s);
            }
        }
    }
    best
}

fn random_intrinsics(rng: &mut SplitMix64) -> Intrinsics {
    let (width, height) = (64 + rng.below(600) as u32, 48 + rng.below(450) as u32);
    let fx = rng.range(40.0, 700.0);
    Intrinsics {
        fx,
        fy: fx * rng.range(0.9, 1.1),
        cx: rng.range(0.3, 0.7) * width as f64,
        cy: rng.range(0.3, 0.7) * height as f64,
        width,
        height,
    }
}

#[test]
fn item6_exact_distance_method_agrees_with_dense_sampling() {
    // The independent exact method itself, checked against a dense sampling of the cell.
    let mut rng = SplitMix64::new(0x5eed_0006);
    for _ in 0..300 {
        let i = random_intrinsics(&mut rng);
        let (ox, oy) = (rng.below(i.width as usize) as f64, rng.below(i.height as usize) as f64);
        let d1 = rng.range(0.3, 3.0);
        let d2 = d1 + rng.range(0.005, 0.1);
        let v = cell_corners(&i, ox, oy, d1, d2);
        let centre = v.iter().copied().sum::<DVec3>() / 8.0;
        let p = centre + rng.unit_vector() * rng.range(0.0, 0.3);
        let exact = exact_cell_distance(&i, p, ox, oy, d1, d2);
        let n = 24;
        let mut sampled = f64::INFINITY;
        for a in 0..=n {
            for b in 0..=n {
                for c in 0..=n {
                    let f = |k: usize| k as f64 / n as f64;
                    let d = d1 + (d2 - d1) * f(c);
                    let x = ox - 0.5 + f(a);
                    let y = oy - 0.5 + f(b);
                    let q = DVec3::new((x - i.cx) * d / i.fx, (y - i.cy) * d / i.fy, d);
                    sampled = sampled.min((q - p).length());
                }
            }
        }
        let diameter =
            (v[0] - v[7]).length().max((v[1] - v[6]).length()).max((v[2] - v[5]).length()).max((v[3] - v[4]).length());
        assert!(exact <= sampled + 1e-12, "exact {exact} above a sampled cell point {sampled}");
        assert!(sampled <= exact + diameter / n as f64 * 1.8, "exact {exact} far below every sample {sampled}");
    }
}

/// Worst overestimates of eqs. (5)-(7) over `samples` random point/cell pairs, cameras with a
/// horizontal half field of view up to `max_half_fov_deg`.
#[derive(Debug, Default)]
struct Eq567Errors {
    ours: f64,
    ours_rel: f64,
    ours_of_bound: f64,
    ours_near: f64,
    ours_near_rel: f64,
    printed: f64,
    printed_rel: f64,
    above_printed_rel: f64,
    worst_case: String,
}

fn eq_5_7_errors(seed: u64, samples: usize, max_half_fov_deg: f64, kinect: bool) -> Eq567Errors {
    let mut rng = SplitMix64::new(seed);
    let mut e = Eq567Errors::default();
    for n in 0..samples {
        let i = if kinect {
            Intrinsics { fx: 525.0, fy: 525.0, cx: 319.5, cy: 239.5, width: 640, height: 480 }
        } else {
            let mut i = random_intrinsics(&mut rng);
            // Every image edge within the half field of view.
            let reach = [i.cx + 0.5, i.width as f64 - 0.5 - i.cx, i.cy + 0.5, i.height as f64 - 0.5 - i.cy];
            let min_f = reach.iter().fold(0.0f64, |m, &r| m.max(r)) / max_half_fov_deg.to_radians().tan();
            i.fx = i.fx.max(min_f * 1.05);
            i.fy = i.fx * rng.range(0.96, 1.04);
            i
        };
        // A point in view, then a cell near its projection.
        let d_p = rng.range(0.4, 4.0);
        let (px, py) = (rng.range(-0.5, i.width as f64 - 0.5), rng.range(-0.5, i.height as f64 - 0.5));
        let p = DVec3::new((px - i.cx) * d_p / i.fx, (py - i.cy) * d_p / i.fy, d_p);
        let spread = 1 + rng.below(if kinect { 40 } else { 12 }) as i64;
        let ox = ((px + 0.5).floor() as i64 + rng.below(2 * spread as usize + 1) as i64 - spread)
            .clamp(0, i.width as i64 - 1);
        let oy = ((py + 0.5).floor() as i64 + rng.below(2 * spread as usize + 1) as i64 - spread)
            .clamp(0, i.height as i64 - 1);
        let delta = if kinect { 0.01 } else { rng.range(0.002, 0.15) };
        let d1 = match n % 3 {
            0 => (d_p - rng.range(0.0, 1.0) * delta).max(0.2),
            1 => (d_p + rng.range(-0.5, 0.5)).max(0.2),
            _ => (d_p - rng.range(0.0, 0.2)).max(0.2),
        };
        let d2 = d1 + delta;
        let exact = exact_cell_distance(&i, p, ox as f64, oy as f64, d1, d2);
        let ray = ColumnRay::new(&i, p, px, py, ox as u32, oy as u32);
        let ours = ray.distance_at(ray.nearest_depth(d1, d2));
        let (printed, _) = point_cell_distance_printed(&i, p, px, py, ox as u32, oy as u32, d1, d2);
        assert!(ours >= exact - 1e-9, "ours {ours} below exact {exact}");
        assert!(printed >= exact - 1e-9, "printed {printed} below exact {exact}");
        // `ColumnRay` gets the squared distance to its ray line as `|P|^2 - |u|^2 t*^2`, which
        // cancels when P is on the line: up to ~sqrt(eps) |P| (tens of nanometres) above the
        // printed value there. Measured and reported; allowed up to 1e-7 |P|.
        e.above_printed_rel = e.above_printed_rel.max((ours - printed) / p.length());
        assert!(ours <= printed + 1e-12 + 1e-7 * p.length(), "ours {ours} above printed {printed}");
        let v = cell_corners(&i, ox as f64, oy as f64, d1, d2);
        let diameter =
            (0..8).flat_map(|a| (0..8).map(move |b| (a, b))).map(|(a, b)| (v[a] - v[b]).length()).fold(0.0, f64::max);
        // Derived bound: the eq.-(5) ray meets every cross-section of the cell, so at the depth
        // t_y of the exact nearest point its point is within that cross-section's diagonal
        // t_y sqrt(1/fx^2 + 1/fy^2) <= d2 sqrt(1/fx^2 + 1/fy^2); the chosen depth is no worse.
        let bound = d2 * (1.0 / (i.fx * i.fx) + 1.0 / (i.fy * i.fy)).sqrt();
        assert!(ours - exact <= bound + 1e-12, "ours {ours} exact {exact} bound {bound}");
        e.ours_of_bound = e.ours_of_bound.max((ours - exact) / bound);
        if ours - exact > e.ours {
            e.worst_case = format!(
                "p {p:.4} (px {px:.2}, py {py:.2}) cell ({ox},{oy}) [{d1:.4},{d2:.4}] fx {:.1} cx {:.1}: exact {exact:.5} ours {ours:.5}",
                i.fx, i.cx
            );
        }
        e.ours = e.ours.max(ours - exact);
        e.ours_rel = e.ours_rel.max((ours - exact) / diameter);
        e.printed = e.printed.max(printed - exact);
        e.printed_rel = e.printed_rel.max((printed - exact) / diameter);
        if exact <= 0.5 {
            e.ours_near = e.ours_near.max(ours - exact);
            e.ours_near_rel = e.ours_near_rel.max((ours - exact) / diameter);
        }
    }
    let name = if kinect {
        "Kinect 640x480 f=525, delta_d = 1 cm".to_string()
    } else {
        format!("half FOV <= {max_half_fov_deg} deg")
    };
    println!("eqs. (5)-(7), {name}, {samples} point/cell pairs:");
    println!("  ours (t* clamped):     worst overestimate {:.3e} m = {:.4} cell diameters", e.ours, e.ours_rel);
    println!(
        "  ours:                  worst overestimate {:.4} of the derived bound d2 sqrt(1/fx^2 + 1/fy^2)",
        e.ours_of_bound
    );
    println!(
        "  ours, exact <= 0.5 m:  worst overestimate {:.3e} m = {:.4} cell diameters",
        e.ours_near, e.ours_near_rel
    );
    println!("  printed (d_p clamped): worst overestimate {:.3e} m = {:.4} cell diameters", e.printed, e.printed_rel);
    println!("  worst case for ours: {}", e.worst_case);
    println!("  ours above printed by at most {:.3e} |P| (rounding of h^2)", e.above_printed_rel);
    e
}

#[test]
fn item6_eqs_5_7_are_upper_bounds_of_the_exact_distance_with_measured_error() {
    // Any lens up to 85 degrees half field of view: only the derived bound (asserted inside).
    let wide = eq_5_7_errors(0x5eed_0066, 100_000, 85.0, false);
    // Depth cameras (Kinect-like fields of view, up to 50 degrees half angle).
    let normal = eq_5_7_errors(0x5eed_0067, 100_000, 50.0, false);
    let kinect = eq_5_7_errors(0x5eed_0068, 100_000, 50.0, true);
    // Stated bounds: the derived one (asserted per sample inside) is nearly reached by very wide
    // lenses (0.99 of it measured at 85 degrees). For fields of view up to 50 degrees, at most
    // 0.9 of the derived bound (the cell's far cross-section diagonal) and 0.65 cell diameters
    // (measured 0.79 and 0.54); under 8 mm on the paper's Kinect grid (measured 6.2 mm).
    assert!(wide.ours_of_bound <= 1.0);
    for e in [&normal, &kinect] {
        assert!(e.ours_of_bound <= 0.9, "ours overestimates by {} of the cross-section diagonal", e.ours_of_bound);
        assert!(e.ours_rel <= 0.65, "ours overestimates by {} cell diameters", e.ours_rel);
    }
    assert!(kinect.ours <= 8e-3, "ours overestimates by {} m on the Kinect grid", kinect.ours);
    // The printed eq. (6) is measurably worse (it was kept for comparison).
    assert!(normal.printed > normal.ours && kinect.printed > kinect.ours && wide.printed > wide.ours);
}

// ---------------------------------------------------------------------------------------------
// Item 7: pixel-centre convention.

#[test]
fn item7_point_at_k_plus_0_6_lies_in_pixel_k_plus_1() {
    let i = intrinsics(64, 48, 60.0);
    let c = identity_camera("p", i);
    let rig = rig(vec![c.clone()], uniform_grid(0.3, 0.01, 370));
    let map = map(&rig);
    let (k, row) = (39usize, 20usize);
    let d = 1.25;
    let p = world_at(&c, k as f64 + 0.6, row as f64, d);
    let (u, _, _) = project(&c, p);
    assert!((u - (k as f64 + 0.6)).abs() < 1e-9);
    // Exact distance from p to the plane of pixel column edges at x = k + 0.5 (a pixel's edges
    // are at o +- 0.5).
    let a = (k as f64 + 0.5 - i.cx) / i.fx;
    let to_edge = (p.x - a * p.z) / (1.0 + a * a).sqrt();
    assert!(to_edge > 0.0);
    // Pixel k + 2 starts at k + 1.5: 0.9 px away.
    let a2 = (k as f64 + 1.5 - i.cx) / i.fx;
    let to_far_edge = (a2 * p.z - p.x) / (1.0 + a2 * a2).sqrt();
    // Under the floor convention the point would be inside pixel k (distance 0 to column k),
    // 0.4 px from column k + 1 and 1.4 px from column k + 2.
    for (column, expected) in [(k + 1, 0.0), (k, to_edge), (k + 2, to_far_edge)] {
        // Only `column` (one pixel) is unknown; the rest sees a far wall.
        let mut depth = constant(&i, 6.0);
        depth[row * 64 + column] = 0.0;
        let evidence = evidence_from(&rig, &[depth], RobotShadow::default());
        let r = eval(&map, &evidence, p, 0.2, opts());
        println!("unknown column {column}: {r:?}, expected {expected}");
        assert_eq!(r.status, Status::Obstacle, "column {column}");
        if expected == 0.0 {
            assert!(r.distance < 1e-9, "the point is inside pixel k + 1, distance {}", r.distance);
        } else {
            assert!(
                r.distance >= expected - 1e-9 && r.distance <= expected * (1.0 + 1e-3),
                "column {column}: distance {} expected {expected}",
                r.distance
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Item 8: the robot's own hidden volume.

#[test]
fn item8_obstacle_hidden_behind_the_robot_from_every_camera_found_by_default_and_thickness_missed_with_free() {
    let i = intrinsics(128, 128, 60.0);
    let principal = identity_camera("p", i);
    let secondary = posed_camera("s", i, DVec3::new(0.3, 0.0, 0.0), DMat3::IDENTITY);
    let rig = rig(vec![principal, secondary], uniform_grid(0.2, 0.01, 380));
    let robot = Cuboid::axis_aligned(DVec3::new(0.0, 0.0, 0.8), DVec3::new(0.4, 0.4, 0.02));
    let hidden = Sphere { centre: DVec3::new(0.0, 0.0, 1.1), radius: 0.05 };
    let scene = Scene::new(vec![
        Primitive::robot(robot),
        Primitive::obstacle(hidden),
        Primitive::obstacle(Plane { point: DVec3::new(0.0, 0.0, 5.0), normal: -DVec3::Z }),
    ]);
    // Hidden from both cameras.
    for c in &rig.cameras {
        assert!(!scene.visible_from(c.world_from_camera.translation, hidden.centre - DVec3::Z * hidden.radius, 1e-6));
        let r = scene.render(c);
        assert!(r.depth.iter().all(|&d| d > 4.9 || (d - 0.78).abs() < 1e-4), "camera {} sees the sphere", c.name);
    }
    let images = Images::render(&rig, &scene);
    let map = map(&rig);
    let p = DVec3::new(0.0, 0.0, 0.7);
    let rho = 0.45;
    let truth = hidden.distance(p);
    let t = 0.15;
    let thick = images.evidence(&rig, true, RobotShadow::Thickness { metres: t });
    let free = images.evidence(&rig, true, RobotShadow::Free);
    let r = eval(&map, &thick, p, rho, opts());
    println!("thickness {t}: {r:?} (truth {truth})");
    assert_eq!(r.status, Status::Obstacle);
    assert!(r.distance <= truth, "the hidden sphere at {truth} must be covered, got {}", r.distance);
    // Nothing reported inside the robot's assumed extent [d_r, d_r + T]: d_r = 0.78.
    assert!(r.distance >= 0.78 + t - p.z - 1e-3, "distance {} inside the robot's thickness", r.distance);
    let rf = eval(&map, &free, p, rho, opts());
    println!("free: {rf:?}");
    // The risk of the paper's practice, documented: the sphere within rho is reported free.
    assert_eq!(rf.status, Status::Clear, "RobotShadow::Free should (riskily) clear the hidden sphere: {rf:?}");
    // The default policy is the safe one: with robot images and no geometry, nothing behind the
    // robot's surface is assumed, and the hidden sphere is within reach.
    let default = images.evidence(&rig, true, RobotShadow::default());
    assert_eq!(default, images.evidence(&rig, true, RobotShadow::Surface));
    let rd = eval(&map, &default, p, rho, opts());
    println!("default: {rd:?}");
    assert_eq!(rd.status, Status::Obstacle);
    assert!(rd.distance <= truth, "the hidden sphere at {truth} must be covered, got {}", rd.distance);
}

#[test]
fn item8_control_point_on_the_link_axis_does_not_see_its_own_link() {
    let i = intrinsics(128, 128, 60.0);
    let principal = identity_camera("p", i);
    let side = posed_camera("s", i, DVec3::new(0.0, -1.2, 1.0), facing(DVec3::Y, -DVec3::Z));
    let link = Capsule { a: DVec3::new(-0.4, 0.0, 1.0), b: DVec3::new(0.4, 0.0, 1.0), radius: 0.06 };
    let scene = Scene::new(vec![
        Primitive::robot(link),
        Primitive::obstacle(Plane { point: DVec3::new(0.0, 0.0, 5.0), normal: -DVec3::Z }),
        Primitive::obstacle(Plane { point: DVec3::new(0.0, 4.0, 0.0), normal: -DVec3::Y }),
    ]);
    let p = DVec3::new(0.0, 0.0, 1.0);
    let rho = 0.3;
    let extent = 2.0 * link.radius;
    for cameras in [vec![principal.clone()], vec![principal.clone(), side.clone()]] {
        let n = cameras.len();
        let rig = rig(cameras, uniform_grid(0.3, 0.01, 370));
        let images = Images::render(&rig, &scene);
        let map = map(&rig);
        // T = 0.15 >= the link's 0.12 m extent along the axis ray: the gray starts 0.15 m behind
        // the front surface at 0.94 m, 0.09 m behind the point.
        let thick = images.evidence(&rig, true, RobotShadow::Thickness { metres: 0.15 });
        let r = eval(&map, &thick, p, rho, opts());
        println!("{n} camera(s), T 0.15: {r:?}");
        if n == 1 {
            assert_eq!(r.status, Status::Obstacle);
            assert!((r.distance - (0.15 - link.radius)).abs() < 2e-3, "distance {} expected 0.09", r.distance);
        } else {
            assert!(r.status == Status::Clear || r.distance >= 0.15 - link.radius - 2e-3, "{r:?}");
        }
        assert!(r.distance > link.radius, "the point sees its own link");
        // T = 0 (below the extent): the link's own hidden volume reads as an obstacle.
        let thin = images.evidence(&rig, true, RobotShadow::Thickness { metres: 0.0 });
        let r0 = eval(&map, &thin, p, rho, principal_only());
        assert!(r0.status == Status::Obstacle && r0.distance < 1e-9, "{r0:?}");
        assert!(extent <= 0.15);
    }
}
