//! Shared by `tests/monitor.rs` and `tests/soak.rs`: the bundled scene with the arm at any joint
//! state, rendered small and without noise; a robot renderer of that arm; and what a fresh
//! engine answers on the frame an answer names, rebuilt from the test's own records.

#![allow(dead_code, reason = "each test file uses part of it")]

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use depthgrid::engine::Target;
use depthgrid::frame::{DepthImage, Frame};
use depthgrid::map::DepthGridMap;
use depthgrid::monitor::{Answer, CameraState, Monitor, RobotImage, RobotRenderer, camera_frame};
use depthgrid::query::{ControlPoint, PointResult, QueryOptions, Status};
use depthgrid::rig::Rig;
use depthgrid::robot::render_body;
use depthgrid::scene::bundled::{STATIC_JOINTS, arm_points};
use depthgrid::scene::{Primitive, Scene};
use glam::DVec3;

pub use depthgrid::monitor::JointState;

/// The bundled URDF arm's joints.
pub const JOINTS: [&str; 7] = ["joint1", "joint2", "joint3", "joint4", "joint5", "joint6", "joint7"];

pub fn joint_state(q: [f64; 7]) -> JointState {
    JOINTS.iter().copied().zip(q).collect()
}

pub fn q_of(j: &JointState) -> [f64; 7] {
    JOINTS.map(|n| j.get(n).expect("every joint"))
}

/// The arm at `q` as the bundled scene builds it: the exact solids of its URDF (robot).
pub fn arm(q: [f64; 7]) -> Vec<Primitive> {
    use depthgrid::scene::bundled::{ARM_URDF, arm_urdf_path, posed_arm};
    depthgrid::scene::robot::robot_primitives(ARM_URDF, &arm_urdf_path(), Default::default(), &posed_arm(q))
        .expect("the bundled URDF's primitives")
}

/// Control points on the arm's link axes at `q` (radius `rho`).
pub fn points(q: [f64; 7], rho: f64) -> Vec<ControlPoint> {
    let [base, shoulder, elbow, wrist, _, tip] = arm_points(q);
    [base.lerp(shoulder, 0.5), shoulder, shoulder.lerp(elbow, 0.5), elbow, elbow.lerp(wrist, 0.5), wrist, tip]
        .into_iter()
        .enumerate()
        .map(|(i, position)| ControlPoint { id: format!("cp{i}"), position, rho })
        .collect()
}

/// The bundled room and person (everything of the static scene but the robot) seen by a small
/// rig, with the arm wherever the joints put it.
pub struct ArmScene {
    pub rig: Rig,
    pub map: Arc<DepthGridMap>,
    obstacles: Vec<Primitive>,
}

impl ArmScene {
    pub fn new(cameras: usize, width: u32, height: u32) -> Self {
        let mut rig = depthgrid::bench::inputs::rig(cameras, width, height);
        rig.robot = depthgrid::scene::bundled::rig().robot;
        let map = Arc::new(DepthGridMap::build(&rig, &mut |_| {}));
        let (_, scene, _) = depthgrid::scene::bundled::scene();
        let obstacles = scene.primitives.into_iter().filter(|p| !p.robot).collect();
        ArmScene { rig, map, obstacles }
    }

    fn image(&self, metres: Vec<f32>, k: usize) -> DepthImage {
        let i = self.rig.cameras[k].intrinsics;
        DepthImage::from_metres(i.width, i.height, metres).expect("a render has its camera's size")
    }

    /// Camera `k`'s exact depth with the arm at `q`.
    pub fn depth(&self, k: usize, q: [f64; 7]) -> DepthImage {
        let mut primitives = self.obstacles.clone();
        primitives.extend(arm(q));
        self.image(Scene::new(primitives).render(&self.rig.cameras[k]).depth, k)
    }

    /// The robot's body in camera `k` at `q`, from its URDF: entry and exit depths.
    pub fn robot(&self, k: usize, q: [f64; 7]) -> (DepthImage, Option<DepthImage>) {
        let (_, _, entry, exit) =
            render_body(&depthgrid::scene::bundled::posed_arm(q), &self.rig.cameras[k]).into_parts();
        (self.image(entry, k), Some(self.image(exit, k)))
    }
}

/// Renders [`ArmScene::robot`] at the joints asked.
pub struct ArmRenderer(pub Arc<ArmScene>);

impl RobotRenderer for ArmRenderer {
    fn render(&self, joints: &JointState, camera: usize) -> depthgrid::Result<Option<DepthImage>> {
        Ok(Some(self.0.robot(camera, q_of(joints)).0))
    }

    fn render_body(
        &self,
        joints: &JointState,
        camera: usize,
    ) -> depthgrid::Result<Option<(DepthImage, Option<DepthImage>)>> {
        Ok(Some(self.0.robot(camera, q_of(joints))))
    }
}

/// Renders the arm at `q`, whatever the joints asked (a renderer that is late or wrong).
pub struct FixedArmRenderer(pub Arc<ArmScene>, pub [f64; 7]);

impl RobotRenderer for FixedArmRenderer {
    fn render(&self, _: &JointState, camera: usize) -> depthgrid::Result<Option<DepthImage>> {
        Ok(Some(self.0.robot(camera, self.1).0))
    }

    fn render_body(
        &self,
        _: &JointState,
        camera: usize,
    ) -> depthgrid::Result<Option<(DepthImage, Option<DepthImage>)>> {
        Ok(Some(self.0.robot(camera, self.1)))
    }
}

/// The default q, moving: joint 1 at `rate` rad/s from `STATIC_JOINTS` (linear in time, so that
/// interpolation between two states is exact).
pub fn q_at(t: Duration, rate: f64) -> [f64; 7] {
    let mut q = STATIC_JOINTS;
    q[1] += rate * t.as_secs_f64();
    q[3] -= 0.5 * rate * t.as_secs_f64();
    q
}

/// Queries until the answer's frame holds principal image `seq` (real time, at most 20 s).
pub fn wait_for(monitor: &Monitor, points: &[ControlPoint], options: &QueryOptions, seq: u64) -> Answer {
    let start = Instant::now();
    loop {
        let answer = monitor.query(points, options).expect("a query");
        if answer.frame.as_ref().is_some_and(|f| f.cameras[0].seq >= Some(seq)) {
            return answer;
        }
        assert!(start.elapsed() < Duration::from_secs(20), "the worker never built a frame of principal image {seq}");
        std::thread::sleep(Duration::from_micros(200));
    }
}

/// What a fresh engine answers on the frame `answer` names, rebuilt from the images the test
/// submitted (`images[(camera, seq)]`) and, where the answer says the robot was rendered, the
/// robot rendered again at the joint state it names; stale and missing secondaries disabled.
pub fn expected(
    map: &Arc<DepthGridMap>,
    answer: &Answer,
    images: &HashMap<(usize, u64), DepthImage>,
    renderer: Option<&dyn RobotRenderer>,
    points: &[ControlPoint],
    options: &QueryOptions,
    shadow: depthgrid::frame::RobotShadow,
) -> Vec<PointResult> {
    let rig = map.rig();
    let frame = answer.frame.as_ref().expect("an answer from a frame");
    if answer.cameras[0].state != CameraState::Fresh {
        return vec![unknown(); points.len()];
    }
    let mut cameras = Vec::new();
    for (k, input) in frame.cameras.iter().enumerate() {
        let i = rig.cameras[k].intrinsics;
        let depth = match input.seq {
            Some(seq) => {
                let raw = images.get(&(k, seq)).unwrap_or_else(|| panic!("camera {k} image {seq} was submitted"));
                DepthImage::from_metres(raw.width, raw.height, raw.metres.clone()).expect("the submitted size")
            }
            None => DepthImage { width: i.width, height: i.height, metres: vec![0.0; i.pixel_count()] },
        };
        let robot = match (&input.robot, &input.joints, renderer) {
            (RobotImage::Rendered, Some(joints), Some(r)) => r.render_body(&joints.state, k).expect("renders"),
            (RobotImage::Rendered, ..) => panic!("camera {k}: rendered without joints or renderer"),
            _ => None,
        };
        let (entry, exit) = robot.map_or((None, None), |(entry, exit)| (Some(entry), exit));
        cameras.push(camera_frame(&depth, entry.as_ref(), exit.as_ref()));
    }
    let frame = Frame::new(rig, cameras, Path::new("<expected>")).expect("the rig's sizes");
    let mut options = *options;
    for (s, c) in answer.cameras.iter().enumerate().skip(1) {
        if c.state != CameraState::Fresh {
            options.disabled_secondaries |= 1 << (s - 1);
        }
    }
    let mut engine = Target::Cpu.engine(map.clone()).expect("a CPU engine");
    engine.new_frame(&frame, shadow).expect("the frame fits");
    engine.evaluate(points, &options).expect("evaluates")
}

pub fn unknown() -> PointResult {
    PointResult { distance: 0.0, direction: DVec3::ZERO, count: 0, nearest: None, status: Status::Unknown }
}
