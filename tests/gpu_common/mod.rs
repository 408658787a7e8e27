//! Helpers of `tests/gpu.rs`: the test device (lavapipe preferred, for reproducible runs; a
//! missing adapter fails the test and says what to install), seeded random rigs, scenes, frames
//! and control points, and comparisons that print both sides.

#![allow(dead_code)]

use std::path::Path;
use std::sync::OnceLock;

use depthgrid::camera::{Camera, Intrinsics};
use depthgrid::frame::Frame;
use depthgrid::gpu::{AdapterPreference, GpuContext};
use depthgrid::grid::{GridParams, Quantization};
use depthgrid::query::ControlPoint;
use depthgrid::rig::{Aabb, Rig, RobotTolerance};
use depthgrid::scene::primitive::{Capsule, Cuboid, Plane, Sphere};
use depthgrid::scene::{Primitive, Scene};
use glam::DVec3;

/// The device every GPU test shares, opened once; the adapter is printed.
pub fn gpu() -> &'static GpuContext {
    static CONTEXT: OnceLock<GpuContext> = OnceLock::new();
    CONTEXT.get_or_init(|| match GpuContext::headless(AdapterPreference::PreferSoftware) {
        Ok(context) => {
            eprintln!("GPU tests run on: {:?}", context.info);
            context
        }
        Err(e) => panic!("no GPU adapter for the GPU tests: {e}. Install a Vulkan driver (`apt-get install mesa-vulkan-drivers` gives lavapipe); scripts/test does it."),
    })
}

/// The seeded generator the other test files use.
pub use super::common::SplitMix64 as Rng;

pub use depthgrid::scene::bundled::look_at;

/// A random case from `seed`: a rig, a scene and its frame with a share `invalid` of invalid
/// pixels (robot images when `with_robot`), and the generator for what the test draws next.
pub fn random_case(seed: u64, invalid: f64, with_robot: bool) -> (Rig, Scene, Frame, Rng) {
    let mut rng = Rng::new(seed);
    let rig = random_rig(&mut rng);
    let scene = random_scene(&mut rng);
    let frame = render_frame(&rig, &scene, &mut rng, invalid, with_robot);
    (rig, scene, frame, rng)
}

/// A random rig: a principal and one or two secondaries around the origin, small images.
pub fn random_rig(rng: &mut Rng) -> Rig {
    let sizes = [(64, 48), (80, 60), (96, 72), (120, 90), (160, 120)];
    let cameras = 2 + rng.below(2);
    let mut list = Vec::new();
    for k in 0..cameras {
        let (w, h) = sizes[rng.below(sizes.len())];
        let f = w as f64 * rng.range(0.75, 0.9);
        let i = Intrinsics {
            fx: f,
            fy: f * rng.range(0.98, 1.02),
            cx: (w as f64 - 1.0) / 2.0 + rng.range(-2.0, 2.0),
            cy: (h as f64 - 1.0) / 2.0 + rng.range(-2.0, 2.0),
            width: w,
            height: h,
        };
        let angle = k as f64 * 2.1 + rng.range(-0.3, 0.3);
        let eye = DVec3::new(2.6 * angle.cos(), 2.6 * angle.sin(), rng.range(0.8, 1.6));
        let target = rng.vec(-0.2, 0.2) + DVec3::new(0.0, 0.0, 0.4);
        list.push(Camera {
            name: format!("c{k}"),
            intrinsics: i,
            depth_scale: 0.001,
            world_from_camera: look_at(eye, target),
        });
    }
    let quantization = if rng.below(3) == 0 { Quantization::Proportional } else { Quantization::Uniform };
    let grid = GridParams {
        d_min: rng.range(0.25, 0.45),
        delta_d: rng.range(0.015, 0.03),
        cells: 150 + rng.below(60) as u32,
        quantization,
    };
    let workspace =
        (rng.below(2) == 0).then(|| Aabb { min: DVec3::new(-1.2, -1.2, -0.1), max: DVec3::new(1.2, 1.2, 1.6) });
    Rig::new(list, grid, workspace, RobotTolerance::default(), Path::new("<gpu test rig>")).expect("valid random rig")
}

/// A random scene: a floor, obstacles, and a two-link robot (marked as such).
pub fn random_scene(rng: &mut Rng) -> Scene {
    let mut p = vec![Primitive::obstacle(Plane { point: DVec3::ZERO, normal: DVec3::Z })];
    for _ in 0..2 + rng.below(4) {
        let c = rng.vec(-0.8, 0.8) + DVec3::new(0.0, 0.0, 0.8);
        match rng.below(3) {
            0 => p.push(Primitive::obstacle(Sphere { centre: c, radius: rng.range(0.05, 0.25) })),
            1 => p.push(Primitive::obstacle(Cuboid::axis_aligned(c, rng.vec(0.03, 0.2)))),
            _ => p.push(Primitive::obstacle(Capsule { a: c, b: c + rng.vec(-0.4, 0.4), radius: rng.range(0.03, 0.1) })),
        }
    }
    let base = DVec3::new(rng.range(-0.2, 0.2), rng.range(-0.2, 0.2), 0.0);
    let elbow = base + DVec3::new(rng.range(-0.3, 0.3), rng.range(-0.3, 0.3), 0.5);
    let tip = elbow + rng.vec(-0.35, 0.35);
    p.push(Primitive::robot(Capsule { a: base, b: elbow, radius: 0.06 }));
    p.push(Primitive::robot(Capsule { a: elbow, b: tip, radius: 0.05 }));
    Scene::new(p)
}

/// Renders the scene in every camera, then marks about `invalid` of the pixels invalid (0, NaN,
/// inf, negative, in turn).
pub fn render_frame(rig: &Rig, scene: &Scene, rng: &mut Rng, invalid: f64, with_robot: bool) -> Frame {
    let (mut depth, mut robot) = (Vec::new(), Vec::new());
    for c in &rig.cameras {
        let r = scene.render(c);
        let mut d = r.depth;
        let bad = [0.0, f32::NAN, f32::INFINITY, -1.0];
        for (n, v) in d.iter_mut().enumerate() {
            if rng.uniform() < invalid {
                *v = bad[n % bad.len()];
            }
        }
        depth.push(d);
        robot.push(r.robot);
    }
    let depth: Vec<&[f32]> = depth.iter().map(|d| d.as_slice()).collect();
    let robot: Vec<&[f32]> = robot.iter().map(|d| d.as_slice()).collect();
    Frame::from_slices(rig, &depth, with_robot.then_some(robot.as_slice())).expect("frame matches rig")
}

fn world_at(c: &Camera, px: f64, py: f64, d: f64) -> DVec3 {
    let i = &c.intrinsics;
    c.world_from_camera.transform_point(DVec3::new((px - i.cx) * d / i.fx, (py - i.cy) * d / i.fy, d))
}

/// Control points of every kind the query distinguishes: inside the view, near the image border,
/// behind the principal camera, with the cube reaching the camera plane, outside the grid.
pub fn random_points(rig: &Rig, rng: &mut Rng, n: usize) -> Vec<ControlPoint> {
    let c = rig.principal();
    let i = c.intrinsics;
    let (w, h) = (i.width as f64, i.height as f64);
    let d_max = rig.grid.d_min + rig.grid.delta_d * rig.grid.cells as f64;
    (0..n)
        .map(|k| {
            let (position, rho) = match k % 8 {
                // Near the image border, inside or just outside.
                0 => {
                    let px = if rng.below(2) == 0 { rng.range(-1.0, 2.0) } else { rng.range(w - 3.0, w) };
                    (world_at(c, px, rng.range(-0.5, h - 0.5), rng.range(1.5, 3.2)), rng.range(0.1, 0.4))
                }
                1 => (
                    world_at(
                        c,
                        rng.range(-0.5, w - 0.5),
                        if rng.below(2) == 0 { rng.range(-1.0, 1.0) } else { rng.range(h - 1.5, h) },
                        rng.range(1.5, 3.2),
                    ),
                    rng.range(0.1, 0.4),
                ),
                // Behind the camera.
                2 => (world_at(c, w / 2.0, h / 2.0, -rng.range(0.1, 1.0)), 0.3),
                // The cube reaches the camera plane: d_p - rho <= 0.
                3 => {
                    let d = rng.range(rig.grid.d_min + 0.01, 0.7);
                    (world_at(c, rng.range(0.0, w - 1.0), rng.range(0.0, h - 1.0), d), d + rng.range(0.0, 0.3))
                }
                // Outside the grid (in front of d_min, or beyond d_max).
                4 => (
                    world_at(c, w / 2.0, h / 2.0, if rng.below(2) == 0 { rig.grid.d_min * 0.5 } else { d_max + 0.5 }),
                    0.3,
                ),
                // In the scene, near surfaces and the robot.
                _ => (rng.vec(-0.7, 0.7) + DVec3::new(0.0, 0.0, 0.7), rng.range(0.05, 0.5)),
            };
            ControlPoint { id: format!("p{k}"), position, rho }
        })
        .collect()
}
