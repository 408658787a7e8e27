//! The baselines on scenes whose answer is known in closed form, so that the benchmark compares
//! the depth grid with baselines that do what they should: the voxel grid (ray-cast free space,
//! unknown kept unknown) and the k-d tree over the back-projected points (blind to occlusion).

use std::path::Path;

use depthgrid::baseline::{PointCloud, PointCloudTree, VoxelGrid, VoxelState};
use depthgrid::camera::{Camera, Intrinsics};
use depthgrid::frame::{CameraFrame, DepthImage, Frame, RobotShadow};
use depthgrid::grid::{GridParams, Quantization};
use depthgrid::rig::{Aabb, Rig, RobotTolerance};
use depthgrid::scene::bundled::look_at;
use depthgrid::scene::{Cuboid, Plane, Primitive, Scene, Sphere};
use glam::DVec3;

// Neighbouring rays must be closer than a voxel (here 6.7 mm at 2 m): a voxel that no ray crosses
// stays unknown, so a coarser image leaves unknown holes in seen space at 1 cm.
const WIDTH: u32 = 400;
const HEIGHT: u32 = 300;
const F: f64 = 300.0;

/// The spacing of neighbouring pixels' rays at `depth` metres.
fn footprint(depth: f64) -> f64 {
    depth / F
}

fn camera(name: &str, eye: DVec3, target: DVec3) -> Camera {
    let intrinsics = Intrinsics {
        fx: F,
        fy: F,
        cx: (WIDTH as f64 - 1.0) / 2.0,
        cy: (HEIGHT as f64 - 1.0) / 2.0,
        width: WIDTH,
        height: HEIGHT,
    };
    Camera { name: name.into(), intrinsics, depth_scale: 0.001, world_from_camera: look_at(eye, target) }
}

fn workspace() -> Aabb {
    Aabb { min: DVec3::new(0.5, -1.2, -1.0), max: DVec3::new(3.8, 1.8, 1.0) }
}

fn rig(cameras: Vec<Camera>) -> Rig {
    let grid = GridParams { d_min: 0.3, delta_d: 0.02, cells: 200, quantization: Quantization::Uniform };
    Rig::new(cameras, grid, Some(workspace()), RobotTolerance::default(), Path::new("<baseline test rig>")).unwrap()
}

/// Exact (noise-free) depth and robot images of every camera.
fn frame(rig: &Rig, scene: &Scene) -> Frame {
    let cameras = rig
        .cameras
        .iter()
        .map(|c| {
            let r = scene.render(c);
            CameraFrame {
                depth: DepthImage::from_metres(WIDTH, HEIGHT, r.depth).unwrap(),
                robot: Some(DepthImage::from_metres(WIDTH, HEIGHT, r.robot).unwrap()),
                robot_exit: None,
            }
        })
        .collect();
    Frame::new(rig, cameras, Path::new("<rendered>")).unwrap()
}

/// Camera A at the origin looking along +x; behind the scene a wall (x = 3.5) so that every pixel
/// measures something and the space in front of the wall can be seen free.
fn camera_a() -> Camera {
    camera("a", DVec3::ZERO, DVec3::X)
}

fn wall_x() -> Primitive {
    Primitive::obstacle(Plane { point: DVec3::new(3.5, 0.0, 0.0), normal: -DVec3::X })
}

const SPHERE: Sphere = Sphere { centre: DVec3::new(2.0, 0.0, 0.0), radius: 0.2 };

fn sphere_scene() -> Scene {
    Scene::new(vec![wall_x(), Primitive::obstacle(SPHERE)])
}

const SHADOW: RobotShadow = RobotShadow::Thickness { metres: 0.15 };

#[test]
fn voxel_grid_in_front_of_a_sphere_is_the_analytic_distance() {
    let rig = rig(vec![camera_a()]);
    let scene = sphere_scene();
    let frame = frame(&rig, &scene);
    for voxel in [0.02, 0.01] {
        let grid = VoxelGrid::from_frame(workspace(), voxel, &rig, &frame, SHADOW, 0);
        assert!(grid.count(VoxelState::Occupied) > 0 && grid.count(VoxelState::Free) > 0);
        // Seen space in front of the sphere, on and off the optical axis.
        for p in [DVec3::new(1.5, 0.0, 0.0), DVec3::new(1.7, 0.15, 0.1), DVec3::new(1.9, -0.3, 0.0)] {
            let truth = scene.distance_to_obstacles(p);
            let got = grid.nearest(p, 0.6).expect("the sphere is within rho");
            let tolerance = 3f64.sqrt() * voxel + footprint(2.0);
            assert!(
                (got.distance - truth).abs() <= tolerance,
                "voxel {voxel} at {p}: {} vs exact {truth}",
                got.distance
            );
            // The reported point lies in the reported voxel's box, at that distance.
            assert!(((got.point - p).length() - got.distance).abs() < 1e-9);
        }
        // Nothing within rho: all seen free (the edge of the view, unknown beyond, is 0.54 m away).
        assert_eq!(grid.nearest(DVec3::new(1.2, 0.0, 0.0), 0.3), None);
        assert!(grid.nearest(DVec3::new(1.2, 0.0, 0.0), 0.6).is_some_and(|n| n.distance > 0.5));
    }
}

#[test]
fn voxel_grid_counts_unknown_space_behind_a_sphere() {
    let rig = rig(vec![camera_a()]);
    let scene = sphere_scene();
    let grid = VoxelGrid::from_frame(workspace(), 0.02, &rig, &frame(&rig, &scene), SHADOW, 0);
    // In the sphere's shadow, 0.3 m behind its surface: unknown, so an obstacle at distance 0.
    let behind = DVec3::new(2.5, 0.0, 0.0);
    assert_eq!(grid.state_at(behind), Some(VoxelState::Unknown));
    assert_eq!(grid.nearest(behind, 0.4).unwrap().distance, 0.0);
    // Beside the shadow, seen free: the sphere, or the shadow's edge, a little nearer.
    let beside = DVec3::new(2.0, 0.45, 0.0);
    assert_eq!(grid.state_at(beside), Some(VoxelState::Free));
    let d = grid.nearest(beside, 0.4).unwrap().distance;
    let truth = scene.distance_to_obstacles(beside);
    assert!(d <= truth + 0.04 && d > 0.1, "beside the shadow: {d} vs exact {truth}");
}

#[test]
fn kd_tree_in_front_of_a_sphere_is_the_analytic_distance() {
    let rig = rig(vec![camera_a()]);
    let scene = sphere_scene();
    let frame = frame(&rig, &scene);
    let tree = PointCloudTree::build(PointCloud::from_frame(&rig, &frame, Some(workspace())));
    assert!(!tree.is_empty());
    for p in [DVec3::new(1.5, 0.0, 0.0), DVec3::new(1.7, 0.15, 0.1), DVec3::new(1.9, -0.3, 0.0)] {
        let truth = scene.distance_to_obstacles(p);
        let got = tree.nearest(p, 0.6).expect("the sphere is within rho");
        // Every cloud point is on a surface, so never nearer than the truth (f32 storage aside);
        // the nearest surface point is seen, within a pixel's spacing.
        assert!(
            got.distance >= truth - 1e-5 && got.distance <= truth + 2.0 * footprint(2.0),
            "at {p}: {} vs {truth}",
            got.distance
        );
    }
    assert_eq!(tree.nearest(DVec3::new(1.2, 0.0, 0.0), 0.5), None);
}

#[test]
fn kd_tree_is_blind_behind_a_sphere() {
    let rig = rig(vec![camera_a()]);
    let scene = sphere_scene();
    let tree = PointCloudTree::build(PointCloud::from_frame(&rig, &frame(&rig, &scene), Some(workspace())));
    // 0.3 m behind the sphere's far surface, on the axis: the nearest seen point is on the rim of
    // the visible cap, at angle acos(r / D) from the direction to the camera (D = 2 m):
    // distance^2 = (s + r cos)^2 + (r sin)^2 with s = 0.5 m from the centre.
    let (r, big_d, s) = (SPHERE.radius, 2.0, 0.5);
    let cos = r / big_d;
    let sin = (1.0 - cos * cos).sqrt();
    let rim = ((s + r * cos).powi(2) + (r * sin).powi(2)).sqrt();
    let got = tree.nearest(DVec3::new(2.0 + s, 0.0, 0.0), 0.8).expect("the rim is within rho");
    assert!((got.distance - rim).abs() <= 2.0 * footprint(2.0), "{} vs rim {rim}", got.distance);
    assert!(got.distance > scene.distance_to_obstacles(DVec3::new(2.0 + s, 0.0, 0.0)) + 0.2);
}

/// A box seen by A from the front and by B from the side (B looks along +y from y = -2 m, a wall
/// at y = 1.5 m behind): B sees the space behind the box from A free.
#[test]
fn a_second_camera_clears_the_voxel_grids_shadow() {
    let cube = Cuboid::axis_aligned(DVec3::new(2.0, 0.0, 0.0), DVec3::splat(0.15));
    let scene = Scene::new(vec![
        wall_x(),
        Primitive::obstacle(Plane { point: DVec3::new(0.0, 1.5, 0.0), normal: -DVec3::Y }),
        Primitive::obstacle(cube),
    ]);
    let behind = DVec3::new(2.5, 0.0, 0.0);
    let truth = cube.distance(behind);
    assert!((truth - 0.35).abs() < 1e-12);

    let one = rig(vec![camera_a()]);
    let grid = VoxelGrid::from_frame(workspace(), 0.02, &one, &frame(&one, &scene), SHADOW, 0);
    assert_eq!(grid.nearest(behind, 0.5).unwrap().distance, 0.0, "one camera: the shadow is unknown");

    let two = rig(vec![camera_a(), camera("b", DVec3::new(2.0, -2.0, 0.0), DVec3::new(2.0, 0.0, 0.0))]);
    let frame = frame(&two, &scene);
    for threads in [1, 2] {
        let grid = VoxelGrid::from_frame(workspace(), 0.02, &two, &frame, SHADOW, threads);
        assert_eq!(grid.state_at(behind), Some(VoxelState::Free));
        let d = grid.nearest(behind, 0.5).unwrap().distance;
        assert!((d - truth).abs() <= 3f64.sqrt() * 0.02, "two cameras: {d} vs exact {truth}");
    }
    // The k-d tree sees only surfaces: the nearest seen point is an edge of B's face, not the
    // unseen back face.
    let tree = PointCloudTree::build(PointCloud::from_frame(&two, &frame, Some(workspace())));
    let d = tree.nearest(behind, 0.5).unwrap().distance;
    let edge = (0.35f64.powi(2) + 0.15f64.powi(2)).sqrt();
    assert!(d >= truth && (d - edge).abs() <= 2.0 * footprint(2.0), "k-d tree: {d} vs seen edge {edge}");
}

/// A robot sphere in front of the wall: its pixels are removed from the k-d tree and carve free
/// space through it in the voxel grid (thickness 0.3 m > its 0.2 m diameter).
#[test]
fn robot_pixels_are_no_obstacle() {
    let robot = Sphere { centre: DVec3::new(2.0, 0.0, 0.0), radius: 0.1 };
    let scene = Scene::new(vec![wall_x(), Primitive::robot(robot)]);
    let rig = rig(vec![camera_a()]);
    let frame = frame(&rig, &scene);
    let tree = PointCloudTree::build(PointCloud::from_frame(&rig, &frame, Some(workspace())));
    assert_eq!(tree.nearest(robot.centre, 0.5), None);
    let thick = RobotShadow::Thickness { metres: 0.3 };
    let grid = VoxelGrid::from_frame(workspace(), 0.02, &rig, &frame, thick, 0);
    assert_eq!(grid.state_at(robot.centre), Some(VoxelState::Free));
    assert_eq!(grid.nearest(robot.centre, 0.15), None);
    // Beyond the thickness the robot's shadow is unknown: 0.3 m behind its front surface.
    let d = grid.nearest(robot.centre, 0.5).unwrap().distance;
    assert!((d - 0.2).abs() <= 0.05, "shadow beyond the thickness at {d} m");
    // Free: the robot casts no shadow.
    let grid = VoxelGrid::from_frame(workspace(), 0.02, &rig, &frame, RobotShadow::Free, 0);
    assert_eq!(grid.nearest(robot.centre, 0.5), None);
}
