//! What live mode plays: a [`LiveSource`] gives, at any instant of its own time, each camera's
//! depth image, the robot's joint state and the control points. The animated bundled scene is
//! one ([`AnimatedScene`]); a recorded run (issue 14's CSV player) is meant to be another: it
//! answers from its records and returns `None` where it has none, and the cameras then submit
//! nothing, so the monitor reports them stale.

use std::time::Duration;

use depthgrid::frame::DepthImage;
use depthgrid::monitor::JointState;
use depthgrid::query::ControlPoint;
use depthgrid::rig::Rig;
use depthgrid::scene::bundled;

/// A control point of a source and its own size.
#[derive(Clone, Debug, PartialEq)]
pub struct LivePoint {
    pub point: ControlPoint,
    /// The point's own radius (metres), when known: clearance is `distance - radius`.
    pub radius: Option<f64>,
}

/// Live mode's inputs, by source time `t` (seconds). Called from the camera, joint and query
/// threads, so it must be cheap to share; `image` may take long (a render), the others not.
pub trait LiveSource: Send + Sync {
    /// What is played, in words.
    fn describe(&self) -> String;

    /// Camera `camera`'s (rig order) frame rate (Hz).
    fn camera_hz(&self, camera: usize) -> f64;

    /// Joint states per second.
    fn joint_hz(&self) -> f64;

    /// Camera `camera`'s raw depth image (metres; 0, NaN and negative values invalid) at `t`;
    /// `None` when the source has no image there (the camera submits nothing).
    fn image(&self, camera: usize, t: f64) -> Option<DepthImage>;

    /// The robot's joint state at `t`; `None` when it has none (no robot, or none recorded).
    fn joints(&self, t: f64) -> Option<JointState>;

    /// The control points at `t`, in the world (each with its own `rho`).
    fn points(&self, t: f64) -> Vec<LivePoint>;
}

/// The bundled scene animated by [`bundled::scene_at`]: the arm sways ([`bundled::animated_joints`]),
/// the person walks in and reaches toward the tool. Each image is ray cast with the bundled
/// Kinect noise, so it takes a while (about 0.1 s per camera here).
#[derive(Clone, Debug)]
pub struct AnimatedScene {
    rig: Rig,
}

/// The bundled cameras' frame rate (a Kinect's).
pub const BUNDLED_CAMERA_HZ: f64 = 30.0;
/// The bundled arm's joint states per second.
pub const BUNDLED_JOINT_HZ: f64 = 500.0;

impl AnimatedScene {
    /// The animated scene seen by `rig` (the bundled rig, or one with other cameras).
    pub fn new(rig: Rig) -> Self {
        AnimatedScene { rig }
    }
}

impl LiveSource for AnimatedScene {
    fn describe(&self) -> String {
        "the animated bundled scene".into()
    }

    fn camera_hz(&self, _camera: usize) -> f64 {
        BUNDLED_CAMERA_HZ
    }

    fn joint_hz(&self) -> f64 {
        BUNDLED_JOINT_HZ
    }

    fn image(&self, camera: usize, t: f64) -> Option<DepthImage> {
        let camera = self.rig.cameras.get(camera)?;
        let (scene, _) = bundled::scene_at(t);
        let mut render = scene.render(camera);
        bundled::measure(camera, &mut render);
        let i = camera.intrinsics;
        DepthImage::from_metres(i.width, i.height, render.depth)
    }

    fn joints(&self, t: f64) -> Option<JointState> {
        Some(bundled::arm_joints(bundled::animated_joints(t)))
    }

    fn points(&self, t: f64) -> Vec<LivePoint> {
        let posed = bundled::posed_arm(bundled::animated_joints(t));
        let set = bundled::point_set();
        let points = set.resolve(Some(&posed)).expect("the bundled points are on the arm's links");
        points.into_iter().zip(&set.points).map(|(point, spec)| LivePoint { point, radius: spec.radius }).collect()
    }
}

/// Tick `n` of a clock running at `hz` from `phase`, as a duration.
pub fn tick(hz: f64, phase: Duration, n: u64) -> Duration {
    phase + Duration::from_nanos(((n as f64) * 1e9 / hz).round() as u64)
}

/// The first tick of a clock at `hz` from `phase` at or after `at`.
pub fn first_tick_at_or_after(hz: f64, phase: Duration, at: Duration) -> u64 {
    let Some(since) = at.checked_sub(phase) else { return 0 };
    let mut n = (since.as_secs_f64() * hz).floor() as u64;
    while tick(hz, phase, n) < at {
        n += 1;
    }
    n
}

/// The last tick of a clock at `hz` (phase 0) at or before `at`.
pub fn last_tick_at_or_before(hz: f64, at: Duration) -> u64 {
    let mut n = (at.as_secs_f64() * hz).floor() as u64;
    while n > 0 && tick(hz, Duration::ZERO, n) > at {
        n -= 1;
    }
    while tick(hz, Duration::ZERO, n + 1) <= at {
        n += 1;
    }
    n
}
