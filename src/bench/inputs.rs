//! The bench's inputs, all generated before timing: rigs of 1-4 cameras around the bundled robot
//! at any image size, their noisy frames rendered from the bundled scene, and control points
//! sampled near the robot's links from a seed.

use std::collections::HashMap;
use std::path::Path;

use glam::DVec3;

use crate::camera::{Camera, Intrinsics};
use crate::frame::{CameraFrame, Frame};
use crate::query::ControlPoint;
use crate::rig::Rig;
use crate::scene::Scene;
use crate::scene::bundled::{self, LOOK_AT, STATIC_JOINTS, look_at};
use crate::scene::rng::SplitMix64;

/// Camera centres (world, metres): the bundled "right" (principal) and "left" at azimuths -60 and
/// +60 degrees, then "back" (180) and "front" (0), all 2.3 m from the base and 1.5 m up, looking
/// at [`LOOK_AT`].
pub const EYES: [(&str, DVec3); 4] = [
    ("right", bundled::RIGHT_EYE),
    ("left", bundled::LEFT_EYE),
    ("back", DVec3::new(-2.3, 0.0, 1.5)),
    ("front", DVec3::new(2.3, 0.0, 1.5)),
];

/// The bundled intrinsics scaled to `width` x `height`: focal lengths by the size ratio, the
/// principal point kept at the same place of the image (pixel-centre convention).
pub fn scaled_intrinsics(i: Intrinsics, width: u32, height: u32) -> Intrinsics {
    let (sx, sy) = (width as f64 / i.width as f64, height as f64 / i.height as f64);
    Intrinsics { fx: i.fx * sx, fy: i.fy * sy, cx: (i.cx + 0.5) * sx - 0.5, cy: (i.cy + 0.5) * sy - 0.5, width, height }
}

/// The bundled rig with its first `cameras` of [`EYES`] at `width` x `height`.
///
/// # Panics
/// If `cameras` is not 1..=4.
pub fn rig(cameras: usize, width: u32, height: u32) -> Rig {
    assert!((1..=EYES.len()).contains(&cameras), "the bench has 1 to {} cameras, asked for {cameras}", EYES.len());
    let base = bundled::rig();
    let intrinsics = scaled_intrinsics(base.principal().intrinsics, width, height);
    let list = EYES[..cameras]
        .iter()
        .map(|&(name, eye)| Camera {
            name: name.into(),
            intrinsics,
            depth_scale: base.principal().depth_scale,
            world_from_camera: look_at(eye, LOOK_AT),
        })
        .collect();
    Rig::new(list, base.grid, base.workspace, base.robot_tolerance, Path::new("<bench rig>"))
        .expect("the bench rig is valid")
}

/// Renders cameras of the bundled static scene with the bundled noise, each camera's image
/// rendered once per size however many rigs use it.
pub struct Frames {
    scene: Scene,
    rendered: HashMap<(String, u32, u32), CameraFrame>,
}

impl Default for Frames {
    fn default() -> Self {
        Frames::new()
    }
}

impl Frames {
    pub fn new() -> Self {
        let (_, scene, _) = bundled::scene();
        Frames { scene, rendered: HashMap::new() }
    }

    /// The frame of `rig` (cameras named as in [`EYES`]).
    pub fn frame(&mut self, rig: &Rig) -> Frame {
        let cameras = rig.cameras.iter().map(|c| self.camera(c)).collect();
        Frame::new(rig, cameras, Path::new("<bench frame>")).expect("rendered at the rig's sizes")
    }

    fn camera(&mut self, camera: &Camera) -> CameraFrame {
        let i = camera.intrinsics;
        let key = (camera.name.clone(), i.width, i.height);
        let scene = &self.scene;
        self.rendered.entry(key).or_insert_with(|| scene.camera_frame(camera, |r| bundled::measure(camera, r))).clone()
    }
}

/// The 9 bundled control points with surveillance radius `rho` (metres).
pub fn bundled_points(rho: f64) -> Vec<ControlPoint> {
    let (_, _, points) = bundled::scene();
    points.into_iter().map(|p| ControlPoint { rho, ..p }).collect()
}

/// `n` control points near the robot of the static scene: a point uniform along the links (base
/// to tool tip, by length), plus an offset uniform in a ball of 0.1 m; radius `rho` (metres).
pub fn sampled_points(n: usize, rho: f64, seed: u64) -> Vec<ControlPoint> {
    let joints = bundled::arm_points(STATIC_JOINTS);
    let lengths: Vec<f64> = joints.windows(2).map(|w| (w[1] - w[0]).length()).collect();
    let total: f64 = lengths.iter().sum();
    let mut rng = SplitMix64::new(seed);
    (0..n)
        .map(|k| {
            let mut s = rng.uniform() * total;
            let mut link = 0;
            while link + 1 < lengths.len() && s > lengths[link] {
                s -= lengths[link];
                link += 1;
            }
            let on_axis = joints[link].lerp(joints[link + 1], (s / lengths[link]).min(1.0));
            let offset = loop {
                let v = DVec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 2.0 - DVec3::ONE;
                if v.length_squared() <= 1.0 {
                    break v * 0.1;
                }
            };
            ControlPoint { id: format!("s{k}"), position: on_axis + offset, rho }
        })
        .collect()
}
