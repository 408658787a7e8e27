//! The synthetic scene: exact ray casts and distances, rendering, noise, and the bundled setup of
//! the paper's experiments with its committed assets.

use std::path::{Path, PathBuf};

use depthgrid::camera::{Camera, Intrinsics, Pose};
use depthgrid::frame::{Frame, load_robot_pose};
use depthgrid::points::{PointSet, PointSpec};
use depthgrid::query::ControlPoint;
use depthgrid::rig::Rig;
use depthgrid::scene::bundled;
use depthgrid::scene::depth_png::depth_units;
use depthgrid::scene::{Capsule, Cuboid, NoiseModel, Plane, Primitive, Scene, Shape, Sphere};
use glam::{DMat3, DVec3};

const EPS: f64 = 1e-12;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= EPS * (1.0 + b.abs())
}

// ---- ray intersections -------------------------------------------------------------------

#[test]
fn sphere_ray_hits_at_the_analytic_root() {
    let s = Sphere { centre: DVec3::new(0.0, 0.0, 5.0), radius: 1.0 };
    assert!(close(s.ray(DVec3::ZERO, DVec3::Z).unwrap(), 4.0));
    // Off-centre by 0.6: t = 5 - sqrt(1 - 0.36) = 4.2.
    assert!(close(s.ray(DVec3::new(0.6, 0.0, 0.0), DVec3::Z).unwrap(), 4.2));
    assert_eq!(s.ray(DVec3::new(1.01, 0.0, 0.0), DVec3::Z), None);
    assert_eq!(s.ray(DVec3::ZERO, -DVec3::Z), None, "behind the origin");
    assert_eq!(s.ray(DVec3::new(0.0, 0.0, 5.5), DVec3::X), Some(0.0), "from inside");
    // Along the diagonal from (-5, 0, 0) the ray passes through the centre at t = sqrt(50).
    let d = DVec3::new(1.0, 0.0, 1.0).normalize();
    assert!(close(s.ray(DVec3::new(-5.0, 0.0, 0.0), d).unwrap(), 50f64.sqrt() - 1.0));
}

#[test]
fn plane_ray_is_the_half_space_entry() {
    let p = Plane { point: DVec3::new(0.0, 0.0, -0.5), normal: DVec3::new(0.0, 0.0, 2.0) };
    let d = DVec3::new(3.0, 0.0, -4.0) / 5.0;
    // Height 2.5 above the boundary, descending at 0.8 per metre: t = 3.125.
    assert!(close(p.ray(DVec3::new(0.0, 0.0, 2.0), d).unwrap(), 3.125));
    assert_eq!(p.ray(DVec3::new(0.0, 0.0, 2.0), DVec3::X), None, "parallel");
    assert_eq!(p.ray(DVec3::new(0.0, 0.0, 2.0), DVec3::Z), None, "away");
    assert_eq!(p.ray(DVec3::new(0.0, 0.0, -1.0), DVec3::Z), Some(0.0), "inside the solid side");
}

#[test]
fn rotated_cuboid_ray_uses_the_slab_method_in_its_frame() {
    let r = DMat3::from_rotation_z(std::f64::consts::FRAC_PI_4);
    let c = Cuboid { centre: DVec3::new(2.0, 0.0, 0.0), half_extents: DVec3::new(0.5, 0.5, 0.5), rotation: r };
    // Along x the box is a diamond whose near vertex is at x = 2 - 0.5 sqrt(2).
    assert!(close(c.ray(DVec3::ZERO, DVec3::X).unwrap(), 2.0 - 0.5 * 2f64.sqrt()));
    // Passing 0.71 m beside the centre misses the diamond (half-diagonal 0.7071).
    assert_eq!(c.ray(DVec3::new(0.0, 0.71, 0.0), DVec3::X), None);
    let aa = Cuboid::axis_aligned(DVec3::ZERO, DVec3::new(1.0, 2.0, 3.0));
    assert!(close(aa.ray(DVec3::new(0.0, 0.0, 10.0), -DVec3::Z).unwrap(), 7.0));
    assert!(close(aa.ray(DVec3::new(0.0, -5.0, 0.0), DVec3::Y).unwrap(), 3.0));
    assert_eq!(aa.ray(DVec3::new(0.5, 0.5, 0.5), DVec3::X), Some(0.0));
}

#[test]
fn capsule_ray_hits_tube_and_caps() {
    let c = Capsule { a: DVec3::new(0.0, 0.0, 0.0), b: DVec3::new(0.0, 0.0, 1.0), radius: 0.1 };
    // Side of the tube.
    assert!(close(c.ray(DVec3::new(-2.0, 0.0, 0.5), DVec3::X).unwrap(), 1.9));
    // 0.06 off the axis line: t = 2 - sqrt(0.01 - 0.0036).
    assert!(close(c.ray(DVec3::new(-2.0, 0.06, 0.5), DVec3::X).unwrap(), 2.0 - 0.0064f64.sqrt()));
    // Beside the top cap at height 1.05: the ball at b, t = 2 - sqrt(0.01 - 0.0025).
    assert!(close(c.ray(DVec3::new(-2.0, 0.0, 1.05), DVec3::X).unwrap(), 2.0 - 0.0075f64.sqrt()));
    // Oblique ray through the bottom cap's pole.
    let d = DVec3::new(1.0, 0.0, 1.0).normalize();
    let t = c.ray(DVec3::new(-1.0, 0.0, -1.0), d).unwrap();
    assert!(close(t, 2f64.sqrt() - 0.1));
    assert_eq!(c.ray(DVec3::new(-2.0, 0.0, 1.2), DVec3::X), None);
    assert_eq!(c.ray(DVec3::new(0.0, 0.05, 0.3), DVec3::X), Some(0.0));
}

// ---- distances ---------------------------------------------------------------------------

#[test]
fn distances_match_the_closed_forms() {
    let s = Sphere { centre: DVec3::new(1.0, 2.0, 3.0), radius: 0.5 };
    assert!(close(s.distance(DVec3::new(1.0, 2.0, 6.0)), 2.5));
    assert_eq!(s.distance(DVec3::new(1.2, 2.0, 3.0)), 0.0);

    let p = Plane { point: DVec3::new(0.0, 0.0, -0.5), normal: DVec3::new(0.0, 0.0, 3.0) };
    assert!(close(p.distance(DVec3::new(7.0, -4.0, 1.0)), 1.5));
    assert_eq!(p.distance(DVec3::new(0.0, 0.0, -0.7)), 0.0);

    let b = Cuboid::axis_aligned(DVec3::ZERO, DVec3::new(1.0, 1.0, 1.0));
    // Face, edge and corner regions.
    assert!(close(b.distance(DVec3::new(3.0, 0.2, -0.4)), 2.0));
    assert!(close(b.distance(DVec3::new(4.0, 5.0, 0.0)), 5.0));
    assert!(close(b.distance(DVec3::new(2.0, 3.0, -3.0)), 3.0));
    assert_eq!(b.distance(DVec3::new(0.9, -0.9, 0.9)), 0.0);

    let c = Capsule { a: DVec3::ZERO, b: DVec3::new(2.0, 0.0, 0.0), radius: 0.25 };
    assert!(close(c.distance(DVec3::new(1.0, 3.0, 4.0)), 4.75));
    assert!(close(c.distance(DVec3::new(5.0, 4.0, 0.0)), 4.75));
    assert!(close(c.distance(DVec3::new(-3.0, 0.0, 0.0)), 2.75));
    assert_eq!(c.distance(DVec3::new(1.9, 0.1, 0.1)), 0.0);
}

#[test]
fn ray_hit_points_lie_on_the_surface() {
    let shapes: [Shape; 4] = [
        Sphere { centre: DVec3::new(0.3, -0.2, 3.0), radius: 0.7 }.into(),
        Cuboid {
            centre: DVec3::new(-0.4, 0.1, 2.5),
            half_extents: DVec3::new(0.3, 0.6, 0.2),
            rotation: DMat3::from_euler(glam::EulerRot::ZYX, 0.4, -0.3, 0.9),
        }
        .into(),
        Capsule { a: DVec3::new(-1.0, 0.5, 3.0), b: DVec3::new(1.0, -0.3, 2.2), radius: 0.15 }.into(),
        Plane { point: DVec3::new(0.0, 0.0, 4.0), normal: DVec3::new(0.1, 0.2, -1.0) }.into(),
    ];
    for shape in shapes {
        let mut hits = 0;
        for i in 0..41 {
            for j in 0..41 {
                let dir = DVec3::new(-0.6 + 0.03 * i as f64, -0.6 + 0.03 * j as f64, 1.0).normalize();
                let Some(t) = shape.ray(DVec3::ZERO, dir) else {
                    continue;
                };
                hits += 1;
                let p = dir * t;
                // On the surface: distance 0 there, and positive a hair before it.
                assert!(shape.distance(p) < 1e-9, "{shape:?} at {p}");
                assert!(shape.distance(dir * (t - 1e-6)) > 0.0, "{shape:?} entered before {t}");
            }
        }
        assert!(hits > 20, "{shape:?} was hardly hit ({hits})");
    }
}

#[test]
fn scene_nearest_hit_and_obstacle_distance() {
    let scene = Scene::new(vec![
        Primitive::obstacle(Sphere { centre: DVec3::new(0.0, 0.0, 5.0), radius: 1.0 }),
        Primitive::robot(Sphere { centre: DVec3::new(0.0, 0.0, 3.0), radius: 0.5 }),
        Primitive::obstacle(Plane { point: DVec3::new(0.0, 0.0, 10.0), normal: -DVec3::Z }),
    ]);
    let hit = scene.nearest_hit(DVec3::ZERO, DVec3::Z).unwrap();
    assert!(close(hit.t, 2.5) && hit.robot);
    let hit = scene.nearest_hit(DVec3::new(0.8, 0.0, 0.0), DVec3::Z).unwrap();
    assert!(close(hit.t, 5.0 - 0.36f64.sqrt()) && !hit.robot);
    let hit = scene.nearest_hit(DVec3::new(3.0, 0.0, 0.0), DVec3::Z).unwrap();
    assert!(close(hit.t, 10.0) && !hit.robot);
    assert_eq!(scene.nearest_hit(DVec3::new(3.0, 0.0, 0.0), -DVec3::Z), None);
    // The robot sphere at 0.5 m is not an obstacle; the big sphere is 1.5 m away.
    assert!(close(scene.distance_to_obstacles(DVec3::new(0.0, 0.0, 2.5)), 1.5));
    assert!(close(scene.distance_to_robot(DVec3::new(0.0, 0.0, 2.0)), 0.5));
    let robot_only = Scene::new(vec![Primitive::robot(Sphere { centre: DVec3::ZERO, radius: 1.0 })]);
    assert_eq!(robot_only.distance_to_obstacles(DVec3::X * 3.0), f64::INFINITY);
}

// ---- rendering ---------------------------------------------------------------------------

/// A camera at the world origin looking along world +z, with the optical axis through pixel
/// (320, 240).
fn test_camera() -> Camera {
    Camera {
        name: "test".into(),
        intrinsics: Intrinsics { fx: 525.0, fy: 500.0, cx: 320.0, cy: 240.0, width: 640, height: 480 },
        depth_scale: 0.001,
        world_from_camera: Pose::IDENTITY,
    }
}

/// Analytic z-depth of a ball of radius `r` centred at `(0, 0, d)` in the camera frame through
/// pixel `(x, y)`: the smaller root `s` of `s^2 |q|^2 - 2 s d + d^2 - r^2 = 0`, `q` the ray with
/// `q_z = 1`.
fn ball_depth(c: &Camera, x: f64, y: f64, d: f64, r: f64) -> Option<f64> {
    let q = c.intrinsics.ray_camera(x, y);
    let q2 = q.length_squared();
    let disc = d * d - q2 * (d * d - r * r);
    (disc >= 0.0).then(|| (d - disc.sqrt()) / q2)
}

#[test]
fn render_of_a_ball_gives_analytic_z_depth() {
    let camera = test_camera();
    let (d, r) = (2.0, 0.3);
    let scene = Scene::new(vec![Primitive::obstacle(Sphere { centre: DVec3::new(0.0, 0.0, d), radius: r })]);
    let img = scene.render(&camera);
    assert_eq!((img.width, img.height, img.depth.len()), (640, 480, 640 * 480));
    assert_eq!(img.depth[img.index(320, 240)], (d - r) as f32);
    let mut inside = 0;
    for y in (0..480).step_by(7) {
        for x in (0..640).step_by(7) {
            let z = img.depth[img.index(x, y)];
            match ball_depth(&camera, x as f64, y as f64, d, r) {
                Some(expected) => {
                    inside += 1;
                    assert!((z as f64 - expected).abs() < 1e-6, "pixel ({x}, {y}): {z} vs {expected}");
                }
                None => assert_eq!(z, 0.0, "pixel ({x}, {y}) should see nothing"),
            }
        }
    }
    assert!(inside > 100);
    assert!(img.robot.iter().all(|&z| z == 0.0), "no robot in the scene");
}

#[test]
fn render_robot_image_ignores_what_occludes_the_robot() {
    let mut camera = test_camera();
    // Move the camera, to check the world-to-camera pose is used: 1 m back along world z.
    camera.world_from_camera = Pose { rotation: DMat3::IDENTITY, translation: DVec3::new(0.0, 0.0, -1.0) };
    let scene = Scene::new(vec![
        Primitive::obstacle(Sphere { centre: DVec3::new(0.0, 0.0, 1.0), radius: 0.2 }),
        Primitive::robot(Cuboid::axis_aligned(DVec3::new(0.0, 0.0, 3.0), DVec3::new(1.0, 1.0, 0.5))),
    ]);
    let img = scene.render(&camera);
    let centre = img.index(320, 240);
    assert_eq!(img.depth[centre], 1.8, "the ball in front");
    assert_eq!(img.robot[centre], 3.5, "the box face at world z = 2.5");
    // Away from the ball, both images see the box; beyond the box, nothing.
    let side = img.index(320 + 100, 240 - 100);
    assert_eq!((img.depth[side], img.robot[side]), (3.5, 3.5));
    assert_eq!((img.depth[0], img.robot[0]), (0.0, 0.0));
}

// ---- noise -------------------------------------------------------------------------------

#[test]
fn noise_is_deterministic_for_a_seed() {
    let (w, h) = (160, 120);
    let mut a = vec![2.0f32; w * h];
    let mut b = a.clone();
    let mut c = a.clone();
    let model = NoiseModel::kinect();
    model.apply(&mut a, w, h, 42);
    model.apply(&mut b, w, h, 42);
    model.apply(&mut c, w, h, 43);
    assert_eq!(a, b);
    assert_ne!(a, c);
    // A fixed value, so that a change of generator cannot pass unnoticed.
    let mut one = vec![1.0f32; 4];
    NoiseModel { dropout: 0.0, blobs: 0, ..model }.apply(&mut one, 2, 2, 7);
    assert_eq!(one, [1.001, 1.0, 1.0, 1.002]);
}

#[test]
fn noise_statistics_match_the_model() {
    let (w, h) = (640, 480);
    let z = 2.0f64;
    let mut img = vec![z as f32; w * h];
    let model = NoiseModel { blobs: 0, ..NoiseModel::kinect() };
    model.apply(&mut img, w, h, 1);
    let zeros = img.iter().filter(|&&v| v == 0.0).count() as f64 / (w * h) as f64;
    assert!((zeros - 0.02).abs() < 0.002, "dropout fraction {zeros}");
    let valid: Vec<f64> = img.iter().filter(|&&v| v > 0.0).map(|&v| v as f64).collect();
    for &v in &valid {
        let steps = v / 0.001;
        assert!((steps - steps.round()).abs() < 1e-3, "{v} is not on the 1 mm grid");
    }
    let n = valid.len() as f64;
    let mean = valid.iter().sum::<f64>() / n;
    let std = (valid.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
    // sigma = 1.5e-3 * 2^2 = 6 mm, plus the 1 mm rounding's variance 1/12 mm^2.
    let expected = (0.006f64.powi(2) + 0.001f64.powi(2) / 12.0).sqrt();
    assert!((mean - z).abs() < 1e-4, "mean {mean}");
    assert!((std / expected - 1.0).abs() < 0.02, "std {std} vs {expected}");

    // Blobs add discs of zeros on top of the dropouts; invalid input stays invalid.
    let mut spotted = vec![z as f32; w * h];
    spotted[0] = 0.0;
    NoiseModel { dropout: 0.0, blobs: 3, blob_radius_px: 12.0, ..NoiseModel::kinect() }.apply(&mut spotted, w, h, 1);
    let zeros = spotted.iter().filter(|&&v| v == 0.0).count();
    assert_eq!(spotted[0], 0.0);
    // Three discs of radius 6-18 px, each centred on the image (so at least a quarter inside).
    assert!(zeros > 1 + 3 * 28 && zeros <= 1 + 3 * 1018, "{zeros} blob pixels");
}

// ---- the bundled setup -------------------------------------------------------------------

/// Points of the gray area that `occluder` casts as seen from `eye`, sampled along rays through
/// its surface, at the ray point nearest to `target` (no nearer to `eye` than the occluder).
fn shadow_point_nearest(eye: DVec3, occluder: &Capsule, target: DVec3) -> DVec3 {
    let axis = (occluder.b - occluder.a).normalize();
    let (u, w) = axis.any_orthonormal_pair();
    let mut best = (f64::INFINITY, DVec3::ZERO);
    for i in 0..=60 {
        for j in 0..36 {
            for k in 1..=4 {
                let angle = std::f64::consts::TAU * j as f64 / 36.0;
                let radial = occluder.radius * k as f64 / 4.0 * 0.98;
                let q = occluder.a.lerp(occluder.b, i as f64 / 60.0) + radial * (u * angle.cos() + w * angle.sin());
                let dir = (q - eye).normalize();
                let t = (target - eye).dot(dir).max((q - eye).length() + occluder.radius);
                let x = eye + dir * t;
                let dist = (x - target).length();
                if dist < best.0 {
                    best = (dist, x);
                }
            }
        }
    }
    best.1
}

fn eye(camera: &Camera) -> DVec3 {
    camera.world_from_camera.translation
}

#[test]
fn bundled_rig_matches_the_paper() {
    let (rig, _, points) = bundled::scene();
    assert_eq!(rig.cameras.iter().map(|c| c.name.as_str()).collect::<Vec<_>>(), ["right", "left"]);
    let baseline = (eye(&rig.cameras[0]) - eye(&rig.cameras[1])).length();
    assert!((3.8..4.2).contains(&baseline), "cameras {baseline} m apart");
    for c in &rig.cameras {
        let i = &c.intrinsics;
        assert_eq!(
            (i.width, i.height, i.fx, i.fy, i.cx, i.cy, c.depth_scale),
            (640, 480, 525.0, 525.0, 319.5, 239.5, 0.001)
        );
    }
    assert_eq!((rig.grid.d_min, rig.grid.delta_d, rig.grid.cells), (0.2882, 0.01, 343));
    assert_eq!(points.len(), 9);
    let workspace = rig.workspace.unwrap();
    for (n, p) in points.iter().enumerate() {
        assert_eq!(p.id, format!("cp{n}"));
        assert_eq!(p.rho, 0.4);
        assert!(workspace.contains(p.position));
    }
}

#[test]
fn bundled_control_points_lie_on_the_links_within_the_principal_grid() {
    let (rig, scene, points) = bundled::scene();
    let grid = depthgrid::grid::DepthGrid::new(rig.grid);
    let right = rig.principal();
    for p in &points {
        assert_eq!(scene.distance_to_robot(p.position), 0.0, "{} is not inside a link", p.id);
        let q = right.depth_point_from_world(p.position);
        assert!(right.intrinsics.contains(q.px, q.py), "{} is outside the principal image", p.id);
        // The whole surveillance cube within the grid's depths.
        assert!(q.d - p.rho > grid.d_min() && q.d + p.rho < grid.d_max(), "{} at principal depth {}", p.id, q.d);
        // The robot stands clear of obstacles; the nearest is the hidden hand, 0.15 m from cp3.
        assert!(scene.distance_to_obstacles(p.position) > 0.1, "{}", p.id);
    }
    // The robot's pixels in the principal image all lie well inside the grid.
    let img = scene.render(right);
    let robot: Vec<f32> = img.robot.iter().copied().filter(|&z| z > 0.0).collect();
    assert!(robot.len() > 2000, "robot covers {} pixels", robot.len());
    assert!(robot.iter().all(|&z| (z as f64) > grid.d_min() + 0.4 && (z as f64) < grid.d_max() - 0.4));
}

#[test]
fn bundled_person_is_far_from_the_robot() {
    let (_, _, points) = bundled::scene();
    let person = Scene::new(bundled::static_person());
    for p in &points {
        assert!(
            person.distance_to_obstacles(p.position) > 0.6,
            "{} is {} m from the person",
            p.id,
            person.distance_to_obstacles(p.position)
        );
    }
}

#[test]
fn bundled_hand_is_hidden_from_the_principal_and_seen_by_the_secondary() {
    let (rig, scene, points) = bundled::scene();
    let (right, left) = (eye(&rig.cameras[0]), eye(&rig.cameras[1]));
    let hand = bundled::HIDDEN_HAND;
    // Every point of the hand's surface is behind a robot link from the principal camera (Fig. 9).
    for i in 0..24 {
        for j in 0..48 {
            let (theta, phi) =
                (std::f64::consts::PI * (i as f64 + 0.5) / 24.0, std::f64::consts::TAU * j as f64 / 48.0);
            let p =
                hand.centre + hand.radius * DVec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos());
            let v = p - right;
            let hit = scene.nearest_hit(right, v.normalize()).unwrap();
            assert!(hit.robot && hit.t < v.length() - 0.05, "hand point {p} visible from the principal camera");
        }
    }
    // The secondary camera's ray to the hand's centre ends on the hand.
    let v = hand.centre - left;
    let hit = scene.nearest_hit(left, v.normalize()).unwrap();
    assert!(!hit.robot);
    assert!(close(hit.t, hand.ray(left, v.normalize()).unwrap()));
    // Close to the arm: 0.15-0.3 m from the nearest control point, and not touching the robot.
    let nearest = points.iter().map(|p| hand.distance(p.position)).fold(f64::INFINITY, f64::min);
    assert!((0.1..=0.3).contains(&nearest), "hand {nearest} m from the nearest control point");
    assert!(scene.distance_to_robot(hand.centre) > hand.radius);
    // Its depth in the principal camera is well inside the grid.
    let d = rig.principal().depth_point_from_world(hand.centre).d;
    assert!(d > 0.2882 + 0.4 && d < 3.7182 - 0.4, "hand at principal depth {d}");
}

#[test]
fn bundled_raised_arm_casts_a_gray_area_that_the_secondary_sees_free() {
    let (rig, scene, points) = bundled::scene();
    let (right, left) = (eye(&rig.cameras[0]), eye(&rig.cameras[1]));
    let arm = bundled::raised_arm();
    let mut near = Vec::new();
    for p in &points {
        let x = shadow_point_nearest(right, &arm, p.position);
        let dist = (x - p.position).length();
        // The gray area never reaches the robot itself (Fig. 8: a shadow next to it).
        assert!(dist > 0.09, "gray area {dist} m from {}", p.id);
        if dist <= 0.2 {
            near.push(p.id.clone());
            // Hidden from the principal camera by the person's arm ...
            let v = x - right;
            let hit = scene.nearest_hit(right, v.normalize()).unwrap();
            assert!(!hit.robot && hit.t < v.length() - 0.5);
            assert!(close(hit.t, arm.ray(right, v.normalize()).unwrap()), "occluded by the arm itself");
            // ... within the principal grid ...
            let d = rig.principal().depth_point_from_world(x).d;
            assert!(d > 0.2882 + 0.4 && d < 3.7182 - 0.4);
            // ... and seen as free by the secondary camera, whose ray ends well beyond it.
            let v = x - left;
            let hit = scene.nearest_hit(left, v.normalize()).unwrap();
            assert!(hit.t > v.length() + 0.1, "{} shadow point {x} not seen free from the left", p.id);
        }
    }
    assert!(!near.is_empty(), "the gray area passes within 0.2 m of no control point");
}

#[test]
fn bundled_animation_walks_in_and_reaches_toward_the_arm() {
    let (rig, _, _) = bundled::scene();
    let workspace = rig.workspace.unwrap();
    let trunk_centre = |scene: &Scene| match scene.primitives.iter().filter(|p| !p.robot).nth(5).unwrap().shape {
        Shape::Capsule(c) => c.a,
        other => panic!("expected the person's trunk, got {other:?}"),
    };
    let (start, _) = bundled::scene_at(0.0);
    assert!(!workspace.contains(trunk_centre(&start)), "the person starts outside the workspace");
    let mut previous: Option<Vec<ControlPoint>> = None;
    for k in 0..=40 {
        let t = k as f64 * 0.25;
        let (scene, points) = bundled::scene_at(t);
        for p in &points {
            assert!(scene.distance_to_obstacles(p.position) > 0.1, "t = {t}: {} touches an obstacle", p.id);
        }
        if let Some(prev) = &previous {
            // The arm moves slowly: under 0.1 m per 0.25 s.
            for (a, b) in prev.iter().zip(&points) {
                assert!((a.position - b.position).length() < 0.1, "t = {t}: {} jumps", a.id);
            }
        }
        previous = Some(points);
    }
    let (late, points) = bundled::scene_at(8.0);
    let tip = points[8].position;
    assert!(workspace.contains(trunk_centre(&late)));
    let right_arm = late.primitives.iter().filter(|p| !p.robot).nth(7).unwrap().shape;
    let reach = right_arm.distance(tip);
    assert!((0.1..0.3).contains(&reach), "the hand stops {reach} m from the end-effector");
}

// ---- assets ------------------------------------------------------------------------------

fn assets_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets").join("bundled")
}

fn unique_temp_dir(tag: &str) -> PathBuf {
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_nanos();
    std::env::temp_dir().join(format!("depthgrid-{tag}-{}-{nanos}", std::process::id()))
}

const ASSET_FILES: [&str; 6] =
    ["rig.toml", "points.csv", "robot/arm.urdf", "frame/right.png", "frame/left.png", "frame/joints.csv"];

/// Checks that the generator still produces the committed assets byte for byte; with
/// `UPDATE_ASSETS=1` it rewrites those that differ instead (only those, so that tests reading the
/// assets at the same time see whole files).
#[test]
fn bundled_assets_are_reproducible() {
    let update = std::env::var_os("UPDATE_ASSETS").is_some_and(|v| v == "1");
    let dir = unique_temp_dir("assets");
    bundled::write_assets(&dir).unwrap();
    for name in ASSET_FILES {
        let fresh = std::fs::read(dir.join(name)).unwrap();
        let committed_path = assets_dir().join(name);
        let committed = std::fs::read(&committed_path).ok();
        if update && committed.as_ref() != Some(&fresh) {
            std::fs::create_dir_all(committed_path.parent().unwrap()).unwrap();
            std::fs::write(&committed_path, &fresh).unwrap();
            continue;
        }
        let committed =
            committed.unwrap_or_else(|| panic!("assets/bundled/{name} is missing (UPDATE_ASSETS=1 creates it)"));
        assert!(
            fresh == committed,
            "assets/bundled/{name} differs from the generator's output (UPDATE_ASSETS=1 rewrites it)"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

fn read_png16(path: &Path) -> (u32, u32, Vec<u16>) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.color_type, info.bit_depth), (png::ColorType::Grayscale, png::BitDepth::Sixteen));
    let units = buf[..info.buffer_size()].chunks(2).map(|b| u16::from_be_bytes([b[0], b[1]])).collect();
    (info.width, info.height, units)
}

#[test]
fn bundled_assets_hold_the_scene() {
    let dir = assets_dir();
    let (rig, scene, points) = bundled::scene();
    assert_eq!(Rig::load(&dir.join("rig.toml")).unwrap(), rig);

    let csv = std::fs::read_to_string(dir.join("points.csv")).unwrap();
    assert!(csv.starts_with("id,link,x,y,z,rho,radius\n"));
    // The project's own readers get the exact values back: the points on their links, at the
    // joint positions of frame/joints.csv.
    let posed = load_robot_pose(&rig, &dir.join("frame")).unwrap().expect("the bundled rig has a robot");
    let set = PointSet::parse(&csv, Path::new("points.csv")).unwrap();
    let without_lines = |s: &PointSet| s.points.iter().map(|p| PointSpec { line: 0, ..p.clone() }).collect::<Vec<_>>();
    assert_eq!(without_lines(&set), without_lines(&bundled::point_set()));
    for (got, want) in set.resolve(Some(&posed)).unwrap().iter().zip(&points) {
        assert_eq!(got.id, want.id);
        assert!((got.position - want.position).length() < 1e-12, "{}: {} vs {}", got.id, got.position, want.position);
    }
    assert_eq!(csv.lines().count(), 1 + points.len());

    let frame = Frame::load_dir(&rig, &dir.join("frame")).unwrap();
    for (camera, f) in rig.cameras.iter().zip(&frame.cameras) {
        let render = scene.render(camera);
        // The robot's body from its URDF enters where the ray caster meets the robot's exact
        // solids: never in front of them (the tessellation is inscribed) and at most its 0.5 mm
        // radial error behind, 2.5 mm along a ray at up to 78 degrees from the normal; a ray that
        // grazes the silhouette (at most 1 % of the pixels) may meet one and miss the other.
        let entry = &f.robot.as_ref().expect("the body from the URDF").metres;
        let (mut both, mut off) = (0, 0);
        for (&e, &r) in entry.iter().zip(&render.robot) {
            if e > 0.0 && r > 0.0 {
                both += 1;
                let ok = e >= r - 1e-5 && e - r <= 2.5e-3;
                off += usize::from(!ok);
            }
        }
        assert!(
            both > 10_000 && off * 100 < both,
            "{}: {off} of {both} robot pixels off the exact solids",
            camera.name
        );
        let (_, _, measured) = read_png16(&dir.join("frame").join(format!("{}.png", camera.name)));
        let exact = depth_units(&render.depth, camera.depth_scale);
        // `bundled_noise` invents no measurement, and drops about its 2 % of pixels plus its five
        // spots (at most 5 pi 15^2 pixels, 1.2 % of the image).
        let invented = measured.iter().zip(&exact).filter(|&(&m, &e)| m != 0 && e == 0).count();
        assert_eq!(invented, 0, "{}: pixels valid in the measured image only", camera.name);
        let dropped = measured.iter().zip(&exact).filter(|&(&m, &e)| m == 0 && e != 0).count() as f64;
        let share = dropped / measured.len() as f64;
        assert!((0.019..=0.033).contains(&share), "{}: {share} of the pixels dropped", camera.name);
        // The noise is within 6 sigma of the exact depth wherever the pixel is valid.
        for (&m, &e) in measured.iter().zip(&exact) {
            if m != 0 {
                let z = e as f64 * 0.001;
                assert!((m as f64 - e as f64).abs() * 0.001 <= 6.0 * 1.5e-3 * z * z + 0.001, "{m} vs {e}");
            }
        }
    }
    let total: u64 = ASSET_FILES.iter().map(|f| std::fs::metadata(dir.join(f)).unwrap().len()).sum();
    assert!(total < 1_000_000, "assets take {total} bytes");
}

/// Every surface pixel of the bundled views lies on a solid of the scene, checked with the
/// primitives' exact distance functions (not the ray caster's intersections): a rendered depth
/// off by more than 10 µm along the ray fails. (The render's time is in the criterion bench,
/// `scene_render`, not asserted here.)
#[test]
fn bundled_render_depths_lie_on_the_scene_surfaces() {
    let (rig, scene, _) = bundled::scene();
    for camera in &rig.cameras {
        let render = scene.render(camera);
        let i = camera.intrinsics;
        let mut surface = 0;
        for y in (0..i.height).step_by(7) {
            for x in (0..i.width).step_by(7) {
                let z = render.depth[render.index(x as usize, y as usize)] as f64;
                if z == 0.0 {
                    continue;
                }
                let p = camera.world_from_camera.transform_point(i.ray_camera(x as f64, y as f64) * z);
                let gap = scene.distance_to_obstacles(p).min(scene.distance_to_robot(p));
                // f32 depth: a relative error of 2^-24 along the ray, plus the 10 µm allowed.
                assert!(
                    gap <= 1e-5 + z * 1e-7,
                    "{} pixel ({x}, {y}): depth {z} m is {gap} m off any surface",
                    camera.name
                );
                surface += 1;
            }
        }
        assert!(surface > 3000, "{}: only {surface} sampled pixels see a surface", camera.name);
    }
}
