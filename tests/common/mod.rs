//! Shared helpers of the `reference` and `errata` test files: a seeded PRNG, rigs built from
//! parts, rendering a scene into a frame, and the evidence / map / query plumbing.
//!
//! Nothing here reuses the library's query, map or evidence logic: cameras are built from
//! `depthgrid::camera` types, images come from the scene renderer, and the only library calls
//! are the public entry points under test.

#![allow(dead_code)]

use std::path::Path;

use depthgrid::camera::{Camera, Intrinsics, Pose};
use depthgrid::frame::{Evidence, Frame, RobotShadow};
use depthgrid::grid::{GridParams, Quantization};
use depthgrid::map::DepthGridMap;
use depthgrid::query::{ControlPoint, PointResult, Query, QueryOptions};
use depthgrid::rig::{DepthNoise, Rig, RobotTolerance};
use depthgrid::scene::Scene;
use glam::{DMat3, DVec3};

pub use depthgrid::scene::rng::SplitMix64;

/// Intrinsics with the principal point at the image centre (pixel-centre convention).
pub fn intrinsics(width: u32, height: u32, f: f64) -> Intrinsics {
    Intrinsics { fx: f, fy: f, cx: (width as f64 - 1.0) / 2.0, cy: (height as f64 - 1.0) / 2.0, width, height }
}

#[allow(unused_imports, reason = "not every test file aims cameras")]
pub use depthgrid::scene::bundled::look_at;

pub fn camera(name: &str, intrinsics: Intrinsics, world_from_camera: Pose) -> Camera {
    Camera { name: name.into(), intrinsics, depth_scale: 0.001, world_from_camera }
}

pub fn uniform_grid(d_min: f64, delta_d: f64, cells: u32) -> GridParams {
    GridParams { d_min, delta_d, cells, quantization: Quantization::Uniform }
}

/// A rig without workspace, with the default robot tolerance and an exact sensor
/// ([`DepthNoise::EXACT`]): the images of these tests are exact renders.
pub fn rig(cameras: Vec<Camera>, grid: GridParams) -> Rig {
    with_noise(noisy_rig(cameras, grid), DepthNoise::EXACT)
}

/// [`rig`] with the rig's default (Kinect-like) sensor model on every camera.
pub fn noisy_rig(cameras: Vec<Camera>, grid: GridParams) -> Rig {
    Rig::new(cameras, grid, None, RobotTolerance::default(), Path::new("<test rig>")).expect("valid test rig")
}

/// `rig` with `noise` on every camera.
pub fn with_noise(mut rig: Rig, noise: DepthNoise) -> Rig {
    for name in rig.cameras.iter().map(|c| c.name.clone()).collect::<Vec<_>>() {
        rig = rig.with_noise(&name, noise, Path::new("<test rig>")).expect("valid noise");
    }
    rig
}

/// Rendered depth (and robot depth) images of a scene, one per rig camera, in metres.
#[derive(Clone, Debug)]
pub struct Images {
    pub depth: Vec<Vec<f32>>,
    pub robot: Vec<Vec<f32>>,
}

impl Images {
    /// Renders every camera of `rig` without noise.
    pub fn render(rig: &Rig, scene: &Scene) -> Self {
        let mut depth = Vec::new();
        let mut robot = Vec::new();
        for c in &rig.cameras {
            let r = scene.render(c);
            depth.push(r.depth);
            robot.push(r.robot);
        }
        Images { depth, robot }
    }

    /// The frame, with the robot images when `with_robot`.
    pub fn frame(&self, rig: &Rig, with_robot: bool) -> Frame {
        let depth: Vec<&[f32]> = self.depth.iter().map(|d| d.as_slice()).collect();
        let robot: Vec<&[f32]> = self.robot.iter().map(|d| d.as_slice()).collect();
        Frame::from_slices(rig, &depth, with_robot.then_some(robot.as_slice())).expect("frame matches rig")
    }

    pub fn evidence(&self, rig: &Rig, with_robot: bool, shadow: RobotShadow) -> Evidence {
        Evidence::new(rig, &self.frame(rig, with_robot), shadow)
    }
}

/// Builds the map of a rig.
pub fn map(rig: &Rig) -> DepthGridMap {
    DepthGridMap::build(rig, &mut |_| {})
}

pub fn point(position: DVec3, rho: f64) -> ControlPoint {
    ControlPoint { id: "p".into(), position, rho }
}

/// One query of one point.
pub fn eval(map: &DepthGridMap, evidence: &Evidence, position: DVec3, rho: f64, options: QueryOptions) -> PointResult {
    Query::new(map).evaluate_point(evidence, &point(position, rho), &options)
}

/// A world point of camera `c` at image coordinates `(px, py)` (pixels) and depth `d` (metres).
pub fn world_at(c: &Camera, px: f64, py: f64, d: f64) -> DVec3 {
    let i = &c.intrinsics;
    let p = DVec3::new((px - i.cx) * d / i.fx, (py - i.cy) * d / i.fy, d);
    c.world_from_camera.rotation * p + c.world_from_camera.translation
}

/// Camera-frame coordinates of a world point (own arithmetic: `R^T (p - t)`).
pub fn to_camera(c: &Camera, p: DVec3) -> DVec3 {
    c.world_from_camera.rotation.transpose() * (p - c.world_from_camera.translation)
}

/// Image coordinates and depth of a world point in camera `c` (own arithmetic).
pub fn project(c: &Camera, p: DVec3) -> (f64, f64, f64) {
    let q = to_camera(c, p);
    let i = &c.intrinsics;
    (q.x * i.fx / q.z + i.cx, q.y * i.fy / q.z + i.cy, q.z)
}

/// The pixel holding image coordinates `(u, v)` under the pixel-centre convention, if on the
/// image: `floor(u + 0.5)` with the image spanning `[-0.5, W - 0.5)`.
pub fn pixel_of(i: &Intrinsics, u: f64, v: f64) -> Option<(usize, usize)> {
    if !(u >= -0.5 && v >= -0.5 && u < i.width as f64 - 0.5 && v < i.height as f64 - 0.5) {
        return None;
    }
    Some(((u + 0.5).floor() as usize, (v + 0.5).floor() as usize))
}

/// Whether the whole axis-aligned cube of half-side `half` around `p` is seen by camera `c`
/// with every corner at least `margin_px` pixels inside the image and in depth `[d_lo, d_hi]`.
pub fn cube_in_view(c: &Camera, p: DVec3, half: f64, margin_px: f64, d_lo: f64, d_hi: f64) -> bool {
    let i = &c.intrinsics;
    (0..8).all(|k| {
        let s = |bit: usize| if k & bit == 0 { -half } else { half };
        let (u, v, d) = project(c, p + DVec3::new(s(1), s(2), s(4)));
        d >= d_lo
            && d <= d_hi
            && u >= -0.5 + margin_px
            && v >= -0.5 + margin_px
            && u < i.width as f64 - 0.5 - margin_px
            && v < i.height as f64 - 0.5 - margin_px
    })
}

/// A camera at the world origin looking along `+z` (the world frame is its optical frame).
pub fn identity_camera(name: &str, intrinsics: Intrinsics) -> Camera {
    camera(name, intrinsics, Pose::IDENTITY)
}

/// A camera at `eye` with the given world-from-camera rotation.
pub fn posed_camera(name: &str, intrinsics: Intrinsics, eye: DVec3, rotation: DMat3) -> Camera {
    camera(name, intrinsics, Pose { rotation, translation: eye })
}

/// A rotation whose optical axis (`z`) is `forward`, with image `y` as close to `down` as possible.
pub fn facing(forward: DVec3, down: DVec3) -> DMat3 {
    let z = forward.normalize();
    let y = (down - z * down.dot(z)).normalize();
    let x = y.cross(z);
    DMat3::from_cols(x, y, z)
}
