//! The paper's collision avoidance experiment (Sec. VIII, Fig. 15), simulated: the bundled arm's
//! end effector follows a hexagon in a vertical plane at 0.4 m/s under a 500 Hz control loop, a
//! person walks in and reaches into its path, both bundled cameras capture at 30 Hz with the
//! Kinect-like noise, and the arm reacts to the distances of its 9 control points
//! ([`crate::avoidance`]) and resumes its task.
//!
//! Clocks: simulated time in steps of the control period; a frame is rendered at each camera
//! instant (k / 30 s) from the scene at that instant and handed to the [`DistanceSource`] at once
//! ("processed as soon as captured"); each control tick asks the source about the points at the
//! arm's current pose, which answers from the latest frame. The query's wall clock is measured
//! per tick; nothing else of the simulation is timed.

use std::f64::consts::PI;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use glam::{DMat3, DVec3};

use crate::avoidance::{BodyConstraint, Constraint, Repulsion, enforce_constraints, needs_stop};
use crate::camera::Pose;
use crate::engine::{Engine, Target};
use crate::error::{Error, Result};
use crate::frame::{CameraFrame, DepthImage, Frame, RobotShadow};
use crate::map::DepthGridMap;
use crate::monitor::{ManualClock, Monitor, MonitorConfig, UrdfRenderer};
use crate::points::Anchor;
use crate::query::{ControlPoint, PointResult, QueryOptions, Status};
use crate::rig::Rig;
use crate::robot::kinematics::{Motion, child_pose, pose_from_origin};
use crate::robot::{GeometrySource, JointPositions, LoadOptions, PosedRobot, RobotModel};

use super::bundled::{self, ARM_URDF, FLOOR_Z, arm_joints, arm_urdf_path, noise_seed};
use super::primitive::{Capsule, Shape};
use super::robot::robot_primitives;
use super::world::{Primitive, Scene};

/// Joints of the bundled arm.
pub const DOF: usize = 7;

/// Where the run gets its distances: the one boundary between the controller and the monitor.
/// Each camera's image is given when it is captured (simulated time `t`, seconds), with the arm
/// as it was posed then; the joint positions at every control tick; `distances` answers for the
/// points at tick time `t`.
pub trait DistanceSource {
    fn submit_image(&mut self, t: f64, camera: usize, depth: DepthImage, arm: &PosedRobot) -> Result<()>;
    fn submit_joints(&mut self, _t: f64, _joints: &JointPositions) -> Result<()> {
        Ok(())
    }
    fn distances(&mut self, t: f64, points: &[ControlPoint]) -> Result<Vec<PointResult>>;
    /// Whether the source reads the cameras' images (else the run renders none).
    fn needs_images(&self) -> bool {
        true
    }
}

/// A [`DistanceSource`] on an [`Engine`] in the same thread: each principal image makes a frame
/// with every camera's newest image, the robot's body rendered in all of them at the principal
/// image's pose (one pose for every camera: a secondary image from another instant then shows the
/// arm where the body is not; [`MonitorSource`] renders each image at its own pose).
pub struct EngineSource {
    rig: Rig,
    engine: Engine,
    shadow: RobotShadow,
    options: QueryOptions,
    latest: Vec<Option<DepthImage>>,
}

impl EngineSource {
    pub fn new(rig: &Rig, engine: Engine, shadow: RobotShadow, options: QueryOptions) -> EngineSource {
        EngineSource { rig: rig.clone(), engine, shadow, options, latest: vec![None; rig.cameras.len()] }
    }
}

impl DistanceSource for EngineSource {
    fn submit_image(&mut self, _t: f64, camera: usize, depth: DepthImage, arm: &PosedRobot) -> Result<()> {
        self.latest[camera] = Some(depth);
        if camera != 0 || self.latest.iter().any(Option::is_none) {
            return Ok(());
        }
        let cameras = self
            .latest
            .iter()
            .map(|d| CameraFrame {
                depth: d.clone().expect("every camera has an image"),
                robot: None,
                robot_exit: None,
            })
            .collect();
        let frame = Frame::new(&self.rig, cameras, Path::new("<simulated>"))?.with_robot_body(&self.rig, arm);
        self.engine.new_frame(&frame, self.shadow)
    }

    fn distances(&mut self, _t: f64, points: &[ControlPoint]) -> Result<Vec<PointResult>> {
        self.engine.evaluate(points, &self.options)
    }
}

/// A [`DistanceSource`] on a [`Monitor`] run on the simulation's time: its clock is a
/// [`ManualClock`] set to each tick's time, the joints are submitted at every tick and each
/// image at its capture instant; the monitor renders the robot's body in each image at the
/// joint state interpolated at the image's timestamp. After a principal image the run waits (wall
/// clock) until the monitor has built the frame with it, so that the simulated controller sees
/// each frame from its capture on, whatever this machine's speed; [`MonitorSource::frame_ms`]
/// keeps how long each frame took (a real controller gets it that much later).
pub struct MonitorSource {
    monitor: Monitor,
    clock: Arc<ManualClock>,
    options: QueryOptions,
    /// Wall time from each principal image's submission to its frame being ready (milliseconds).
    pub frame_ms: Vec<f64>,
    /// Answers that were [`crate::monitor::Unknown`] (every point at distance 0).
    pub unknown_answers: usize,
}

impl MonitorSource {
    /// A monitor on `target` for `rig`, whose robot (the rig's URDF) it renders itself, with
    /// `shadow` behind the robot's pixels.
    pub fn new(
        rig: &Rig,
        map: Arc<DepthGridMap>,
        target: Target,
        options: QueryOptions,
        shadow: RobotShadow,
    ) -> Result<MonitorSource> {
        let clock = Arc::new(ManualClock::new(Duration::ZERO));
        let renderer = UrdfRenderer::new(rig).ok_or_else(|| Error::Option {
            option: "avoid".into(),
            message: "the run's rig has no robot URDF for the monitor to render".into(),
        })?;
        let monitor = Monitor::builder(map)
            .target(target)
            .config(MonitorConfig { shadow, ..MonitorConfig::new(rig) })
            .renderer(Arc::new(renderer))
            .clock(clock.clone())
            .start()?;
        Ok(MonitorSource { monitor, clock, options, frame_ms: Vec::new(), unknown_answers: 0 })
    }

    fn at(t: f64) -> Duration {
        Duration::from_secs_f64(t.max(0.0))
    }
}

impl DistanceSource for MonitorSource {
    fn submit_image(&mut self, t: f64, camera: usize, depth: DepthImage, _arm: &PosedRobot) -> Result<()> {
        self.clock.set(Self::at(t));
        let before = self.monitor.health().frames;
        let started = Instant::now();
        self.monitor.submit_frame(camera, Self::at(t), depth)?;
        if camera == 0 {
            loop {
                let health = self.monitor.health();
                if health.frames > before {
                    break;
                }
                if !health.worker_running {
                    return Err(Error::Option {
                        option: "avoid".into(),
                        message: format!("the monitor's worker stopped: {:?}", health.last_failure),
                    });
                }
                std::thread::sleep(Duration::from_micros(200));
            }
            self.frame_ms.push(started.elapsed().as_secs_f64() * 1e3);
        }
        Ok(())
    }

    fn submit_joints(&mut self, t: f64, joints: &JointPositions) -> Result<()> {
        self.clock.set(Self::at(t));
        self.monitor.submit_joints(Self::at(t), joints)
    }

    fn distances(&mut self, t: f64, points: &[ControlPoint]) -> Result<Vec<PointResult>> {
        self.clock.set(Self::at(t));
        let answer = self.monitor.query(points, &self.options)?;
        self.unknown_answers += usize::from(answer.unknown.is_some());
        Ok(answer.points)
    }
}

/// The reference [`DistanceSource`]: each point's exact distance to the scene's obstacles (the
/// room and the person at tick time, the arm left out), with no camera, no latency and no unseen
/// space. What a run on it does is what the scenario and the controller allow with perfect
/// distances; a run on the monitor is judged against it. The direction is the unit vector toward
/// the nearest obstacle point (`-grad` of the distance, by central differences of 0.1 mm: the
/// primitives give distances only), which is `V_mean` of a single obstacle point.
pub struct ExactSource {
    scenario: Scenario,
}

impl ExactSource {
    pub fn new(scenario: &Scenario) -> ExactSource {
        ExactSource { scenario: scenario.clone() }
    }

    /// The answer for `p` among the obstacles of `scene`.
    fn answer(scene: &Scene, p: &ControlPoint) -> PointResult {
        let d = scene.distance_to_obstacles(p.position);
        if !(d <= p.rho) {
            return PointResult {
                distance: f64::INFINITY,
                direction: DVec3::ZERO,
                count: 0,
                nearest: None,
                status: Status::Clear,
            };
        }
        const H: f64 = 1e-4;
        let along = |e: DVec3| {
            scene.distance_to_obstacles(p.position + e * H) - scene.distance_to_obstacles(p.position - e * H)
        };
        let toward = -DVec3::new(along(DVec3::X), along(DVec3::Y), along(DVec3::Z)).normalize_or_zero();
        PointResult {
            distance: d,
            direction: toward,
            count: 1,
            nearest: Some(p.position + toward * d),
            status: Status::Obstacle,
        }
    }
}

impl DistanceSource for ExactSource {
    fn submit_image(&mut self, _t: f64, _camera: usize, _depth: DepthImage, _arm: &PosedRobot) -> Result<()> {
        Ok(())
    }

    fn needs_images(&self) -> bool {
        false
    }

    fn distances(&mut self, t: f64, points: &[ControlPoint]) -> Result<Vec<PointResult>> {
        let mut primitives = bundled::room();
        primitives.extend(self.scenario.person(t));
        let scene = Scene::new(primitives);
        Ok(points.iter().map(|p| Self::answer(&scene, p)).collect())
    }
}

/// One joint of the serial chain from the URDF's root to the tool tip.
#[derive(Clone, Debug)]
struct ChainJoint {
    child: String,
    origin: Pose,
    motion: Motion,
}

/// The bundled arm's kinematic chain read from [`ARM_URDF`] (base to `tool_tip`), with its links'
/// capsules (every cylinder visual with its end spheres), for forward kinematics and Jacobians at
/// control rate without posing the whole triangle model.
#[derive(Clone, Debug)]
pub struct Chain {
    joints: Vec<ChainJoint>,
    /// `(link index in the chain, a, b in the link frame, radius)`.
    capsules: Vec<(usize, DVec3, DVec3, f64)>,
}

/// The chain's pose at joint positions `q`: every link's `world_from_link` (chain order, the root
/// first), and per actuated joint its world axis and position.
#[derive(Clone, Debug)]
pub struct ChainPose {
    pub links: Vec<(String, Pose)>,
    axes: Vec<(DVec3, DVec3)>,
    /// Per link: actuated joints upstream of it.
    upstream: Vec<usize>,
}

impl Chain {
    /// The chain of the bundled URDF.
    pub fn bundled() -> Chain {
        let robot = urdf_rs::read_from_string(ARM_URDF).expect("the bundled URDF is valid");
        let mut joints = Vec::new();
        let mut link = "tool_tip".to_string();
        while let Some(j) = robot.joints.iter().find(|j| j.child.link == link) {
            let motion = match j.joint_type {
                urdf_rs::JointType::Fixed => Motion::Fixed,
                _ => Motion::Rotation(DVec3::from_array(j.axis.xyz.0).normalize()),
            };
            joints.push(ChainJoint {
                child: link.clone(),
                origin: pose_from_origin(j.origin.xyz.0, j.origin.rpy.0),
                motion,
            });
            link = j.parent.link.clone();
        }
        joints.reverse();
        let mut capsules = Vec::new();
        for (i, j) in joints.iter().enumerate() {
            let Some(l) = robot.links.iter().find(|l| l.name == j.child) else { continue };
            for v in &l.visual {
                if let urdf_rs::Geometry::Cylinder { radius, length } = v.geometry
                    && v.origin.rpy.0 == [0.0; 3]
                {
                    let c = DVec3::from_array(v.origin.xyz.0);
                    let half = DVec3::new(0.0, 0.0, length / 2.0);
                    capsules.push((i + 1, c - half, c + half, radius));
                }
            }
        }
        Chain { joints, capsules }
    }

    /// Forward kinematics (metres, radians) with `base` as the root's pose.
    pub fn pose(&self, q: &[f64; DOF]) -> ChainPose {
        let mut links = vec![(String::from("base"), Pose::IDENTITY)];
        let mut axes = Vec::new();
        let mut upstream = vec![0];
        let mut k = 0;
        for j in &self.joints {
            let parent = links.last().map(|l| l.1).unwrap_or(Pose::IDENTITY);
            let frame = parent.compose(&j.origin);
            let value = match j.motion {
                Motion::Fixed => 0.0,
                Motion::Rotation(axis) => {
                    axes.push((frame.rotation * axis, frame.translation));
                    k += 1;
                    q[k - 1]
                }
                Motion::Translation(_) => unreachable!("the bundled arm is 7R"),
            };
            links.push((j.child.clone(), child_pose(&parent, &j.origin, &j.motion, value)));
            upstream.push(k);
        }
        ChainPose { links, axes, upstream }
    }

    /// Joint positions near `q` that put the tool tip at `target` (metres, world): damped least
    /// squares from `q`, 0.1 mm or `None` after 2,000 steps (out of reach).
    pub fn reach(&self, q: &[f64; DOF], target: DVec3) -> Option<[f64; DOF]> {
        let mut q = *q;
        for _ in 0..2000 {
            let pose = self.pose(&q);
            let error = target - pose.tip();
            if error.length() < 1e-4 {
                return Some(q);
            }
            let (step, _) = dls(&pose.jacobian("link7", pose.tip()), error.clamp_length_max(0.05), 0.05);
            for (qi, s) in q.iter_mut().zip(step) {
                *qi += s;
            }
        }
        None
    }

    /// The arm's capsules in the world at `pose` (the moving links; the pedestal is static).
    pub fn capsules(&self, pose: &ChainPose) -> Vec<Capsule> {
        self.capsules
            .iter()
            .map(|&(i, a, b, radius)| {
                let p = pose.links[i].1;
                Capsule { a: p.transform_point(a), b: p.transform_point(b), radius }
            })
            .collect()
    }
}

impl ChainPose {
    fn link(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.0 == name)
    }

    /// The tool tip (metres, world).
    pub fn tip(&self) -> DVec3 {
        self.links.last().expect("the chain has links").1.translation
    }

    /// Linear-velocity Jacobian (columns, m/rad) of the world point `p` moving with link `link`.
    pub fn jacobian(&self, link: &str, p: DVec3) -> [DVec3; DOF] {
        let n = self.link(link).map_or(DOF, |i| self.upstream[i]);
        let mut j = [DVec3::ZERO; DOF];
        for (c, (axis, origin)) in j.iter_mut().zip(&self.axes).take(n) {
            *c = axis.cross(p - *origin);
        }
        j
    }
}

/// Exact distance between segments `[p1, q1]` and `[p2, q2]` (Ericson, Real-Time Collision
/// Detection, 5.1.9).
pub fn segment_distance(p1: DVec3, q1: DVec3, p2: DVec3, q2: DVec3) -> f64 {
    let (d1, d2, r) = (q1 - p1, q2 - p2, p1 - p2);
    let (a, e, f) = (d1.length_squared(), d2.length_squared(), d2.dot(r));
    let (s, t) = if a <= 1e-18 && e <= 1e-18 {
        (0.0, 0.0)
    } else if a <= 1e-18 {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(r);
        if e <= 1e-18 {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(d2);
            let denom = a * e - b * b;
            let mut s = if denom > 1e-18 { ((b * f - c * e) / denom).clamp(0.0, 1.0) } else { 0.0 };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    ((p1 + d1 * s) - (p2 + d2 * t)).length()
}

/// Exact distance between two capsules' surfaces (metres; negative when they overlap).
pub fn capsule_distance(x: &Capsule, y: &Capsule) -> f64 {
    segment_distance(x.a, x.b, y.a, y.b) - x.radius - y.radius
}

/// The person's solids as capsules (a sphere is a capsule of zero length).
fn as_capsule(p: &Primitive) -> Option<Capsule> {
    match p.shape {
        Shape::Capsule(c) => Some(c),
        Shape::Sphere(s) => Some(Capsule { a: s.centre, b: s.centre, radius: s.radius }),
        _ => None,
    }
}

/// The end effector's task: a regular hexagon in a vertical plane, traversed at constant speed.
#[derive(Clone, Copy, Debug)]
pub struct Hexagon {
    pub centre: DVec3,
    /// Circumradius = side (metres).
    pub radius: f64,
    /// Horizontal unit axis of the plane (the other is world `z`).
    pub horizontal: DVec3,
    /// Nominal speed (m/s).
    pub speed: f64,
}

impl Hexagon {
    pub fn vertex(&self, k: usize) -> DVec3 {
        let a = (k % 6) as f64 * PI / 3.0;
        self.centre + self.radius * (a.cos() * self.horizontal + a.sin() * DVec3::Z)
    }

    /// Desired position (metres) and velocity (m/s) at time `t` (seconds), from vertex 0.
    pub fn at(&self, t: f64) -> (DVec3, DVec3) {
        let s = (self.speed * t).rem_euclid(6.0 * self.radius);
        let k = (s / self.radius).floor() as usize;
        let (a, b) = (self.vertex(k), self.vertex(k + 1));
        let along = (s - k as f64 * self.radius) / self.radius;
        (a.lerp(b, along), (b - a).normalize() * self.speed)
    }
}

/// When the person moves (seconds of simulated time): walks in, reaches, withdraws, walks out.
#[derive(Clone, Copy, Debug)]
pub struct Timeline {
    pub walk_in: (f64, f64),
    pub reach: (f64, f64),
    pub withdraw: (f64, f64),
    pub walk_out: (f64, f64),
    pub end: f64,
}

impl Timeline {
    /// The full run (16 s): the person enters from outside the workspace at 1-4 s, reaches into the
    /// hexagon's top edge at 4-6.5 s, holds until 10 s, withdraws by 12 s and leaves by 14 s.
    pub const FULL: Timeline =
        Timeline { walk_in: (1.0, 4.0), reach: (4.0, 6.5), withdraw: (10.0, 12.0), walk_out: (12.0, 14.0), end: 16.0 };
    /// The test's run (6.5 s): the person already stands by the arm, reaches at 0.3-1.8 s, holds
    /// until 3 s, withdraws by 4 s; the task then has 2.5 s to resume.
    pub const SHORT: Timeline =
        Timeline { walk_in: (0.0, 0.0), reach: (0.3, 1.8), withdraw: (3.0, 4.0), walk_out: (6.5, 6.5), end: 6.5 };
}

fn ramp(t: f64, (t0, t1): (f64, f64)) -> f64 {
    if t >= t1 {
        return 1.0;
    }
    if t <= t0 {
        return 0.0;
    }
    let s = (t - t0) / (t1 - t0);
    s * s * (3.0 - 2.0 * s)
}

/// The controller's gains and the reaction's laws.
#[derive(Clone, Copy, Debug)]
pub struct Controller {
    /// The end effector's repulsion (ref. [7]).
    pub repulsion: Repulsion,
    /// The other points' constraint, on clearance (distance minus the point's radius).
    pub body: BodyConstraint,
    /// Position gain of the task (1/s) and the largest correction it adds (m/s).
    pub kp: f64,
    pub feedback_max: f64,
    /// Damping of the least-squares inverse (metres).
    pub damping: f64,
    /// Largest joint speed (rad/s, the URDF's limit).
    pub joint_speed_max: f64,
}

impl Default for Controller {
    fn default() -> Self {
        Controller {
            repulsion: Repulsion { v_max: 1.0, rho: bundled::RHO, alpha: 6.0 },
            body: BodyConstraint { d_stop: 0.06, d_influence: 0.2, v_limit: 0.3 },
            kp: 4.0,
            feedback_max: 0.3,
            damping: 0.05,
            joint_speed_max: 2.0,
        }
    }
}

/// The bundled hexagon's centre (metres, world). Where the bundled rig's first scenes put it,
/// the hexagon ran 5 cm above the table beside the robot (the room's cuboid): with exact
/// distances ([`ExactSource`]) the end effector's repulsion then acted on the whole run, person
/// or not, and no distance source could let the task resume. Here every tool tip position of the
/// run on exact distances stays at least 0.46 m from the room, the whole hexagon is in the
/// principal camera's view and grid, and the person's hand reaches its top edge (BENCHMARKS.md
/// has the reference run's figures).
pub const HEXAGON_CENTRE: DVec3 = DVec3::new(-0.3, -0.6, 0.7);

/// Everything a run needs besides its distance source.
#[derive(Clone, Debug)]
pub struct Scenario {
    pub timeline: Timeline,
    pub hexagon: Hexagon,
    pub controller: Controller,
    /// Control period (seconds) and camera period (seconds).
    pub control_dt: f64,
    pub camera_dt: f64,
    /// The padding of the robot's body in the frames (metres). 0 by default: with 0.02 m the
    /// measured surface of the exact solids lies inside the padded body and every point reads 0.
    pub body_padding: f64,
    /// The start pose (on the hexagon's vertex 0).
    pub q0: [f64; DOF],
    /// Where the person's hand reaches to (metres, world) and where the person stands then.
    pub hand_target: DVec3,
    pub feet_stop: DVec3,
    pub feet_start: DVec3,
}

impl Scenario {
    /// The bundled arm's tool tip on the hexagon's vertex 0 (side 0.2 m, in the world `x`-`z`
    /// plane, centre [`HEXAGON_CENTRE`]; the start pose reached from [`bundled::STATIC_JOINTS`]),
    /// the person coming from the principal camera's side (`-y`) and reaching 0.06 m past the
    /// hexagon's top edge toward the robot.
    pub fn bundled(timeline: Timeline) -> Scenario {
        let chain = Chain::bundled();
        let radius = 0.2;
        let hexagon = Hexagon { centre: HEXAGON_CENTRE, radius, horizontal: DVec3::X, speed: 0.4 };
        let q0 = chain.reach(&bundled::STATIC_JOINTS, hexagon.vertex(0)).expect("the bundled hexagon is in reach");
        let top = (hexagon.vertex(1) + hexagon.vertex(2)) / 2.0;
        let hand_target = top + DVec3::new(0.0, 0.06, -0.02);
        let feet_stop = DVec3::new(hand_target.x - 0.2, hand_target.y - 0.55, FLOOR_Z);
        let feet_start = DVec3::new(feet_stop.x - 0.6, -2.2, FLOOR_Z);
        Scenario {
            timeline,
            hexagon,
            controller: Controller::default(),
            control_dt: 0.002,
            camera_dt: 1.0 / 30.0,
            body_padding: 0.0,
            q0,
            hand_target,
            feet_stop,
            feet_start,
        }
    }

    /// The person's solids at time `t`.
    pub fn person(&self, t: f64) -> Vec<Primitive> {
        let tl = &self.timeline;
        let away = ramp(t, tl.walk_out);
        let feet = self.feet_start.lerp(self.feet_stop, ramp(t, tl.walk_in) - away);
        let shoulder = feet + DVec3::new(0.2, 0.0, 1.3);
        let rest = shoulder + DVec3::new(0.0, 0.0, -0.6);
        let reach = ramp(t, tl.reach) - ramp(t, tl.withdraw);
        let facing = if t < tl.walk_in.1 || t > tl.walk_out.0 { self.feet_stop - self.feet_start } else { DVec3::Y };
        bundled::person(feet, facing, rest.lerp(self.hand_target, reach))
    }
}

/// One control tick of a run.
#[derive(Clone, Debug)]
pub struct Tick {
    pub t: f64,
    /// `D` of each control point (metres, `inf` when clear), the bundled point order (cp8 = tip).
    pub distances: Vec<f64>,
    /// The end effector's repulsive speed (m/s).
    pub repulsion: f64,
    /// `|x_d - x|` of the tool tip (metres).
    pub tracking_error: f64,
    /// Exact distance between the arm's surface and the person's (metres).
    pub surface_distance: f64,
    /// Wall clock of the query (milliseconds).
    pub query_ms: f64,
    /// Principal images captured so far.
    pub frames: usize,
    /// Whether the tick stopped the arm ([`needs_stop`]).
    pub stopped: bool,
    pub tip: DVec3,
}

/// A finished run.
#[derive(Clone, Debug)]
pub struct Run {
    pub ticks: Vec<Tick>,
    pub point_ids: Vec<String>,
    /// Wall clock of rendering the frames and of submitting them (seconds, all frames).
    pub render_s: f64,
    pub submit_s: f64,
}

fn padded_model(padding: f64) -> RobotModel {
    let mut text = String::new();
    let mut rest = ARM_URDF;
    while let Some(i) = rest.find("radius=\"") {
        let (head, tail) = rest.split_at(i + 8);
        let end = tail.find('"').expect("a closed attribute");
        let r: f64 = tail[..end].parse().expect("the bundled radii are numbers");
        text.push_str(head);
        text.push_str(&format!("{}", r + padding));
        rest = &tail[end..];
    }
    text.push_str(rest);
    RobotModel::parse(&text, &arm_urdf_path(), &LoadOptions::default()).expect("the padded bundled URDF is valid")
}

/// The 3 x DOF damped least-squares inverse applied to `v`: `J^T (J J^T + lambda^2 I)^-1 v`, and
/// the null-space projector `I - J^T (J J^T + lambda^2 I)^-1 J` (row-major).
fn dls(j: &[DVec3; DOF], v: DVec3, lambda: f64) -> ([f64; DOF], Vec<f64>) {
    let mut jjt = DMat3::from_diagonal(DVec3::splat(lambda * lambda));
    for c in j {
        jjt += DMat3::from_cols(*c * c.x, *c * c.y, *c * c.z);
    }
    let inv = jjt.inverse();
    let y = inv * v;
    let qdot = j.map(|c| c.dot(y));
    let mut null = vec![0.0; DOF * DOF];
    for r in 0..DOF {
        let a = inv * j[r];
        for c in 0..DOF {
            null[r * DOF + c] = f64::from(u8::from(r == c)) - a.dot(j[c]);
        }
    }
    (qdot, null)
}

/// Runs `scenario` on `rig` (the bundled rig) with distances from `source`.
pub fn run(scenario: &Scenario, rig: &Rig, source: &mut dyn DistanceSource) -> Result<Run> {
    let chain = Chain::bundled();
    let model =
        if scenario.body_padding == 0.0 { bundled::arm_model() } else { Arc::new(padded_model(scenario.body_padding)) };
    let spec = bundled::point_set();
    let c = scenario.controller;
    let mut q = scenario.q0;
    let mut ticks = Vec::new();
    let (mut render_s, mut submit_s) = (0.0, 0.0);
    let steps = (scenario.timeline.end / scenario.control_dt).round() as usize;
    // Per camera, the next capture's number; camera k captures at (n + k / cameras) camera
    // periods: each on its own clock, none in step with another.
    let mut captured = vec![0usize; rig.cameras.len()];
    let offset = |k: usize| k as f64 / rig.cameras.len() as f64 * scenario.camera_dt;
    let noise = bundled::bundled_noise();
    let mut frames = 0usize;
    for step in 0..steps {
        let t = step as f64 * scenario.control_dt;
        let pose = chain.pose(&q);
        let joints = arm_joints(q);
        source.submit_joints(t, &joints)?;
        for (k, camera) in rig.cameras.iter().enumerate() {
            if !source.needs_images() || (captured[k] as f64 * scenario.camera_dt + offset(k)) > t + 1e-9 {
                continue;
            }
            let started = Instant::now();
            // One pose for both: a padding changes the radii, not where the links are.
            let body: PosedRobot = model.pose(&Pose::IDENTITY, &joints).expect("every bundled joint has a position");
            let mut primitives = bundled::room();
            primitives.extend(
                robot_primitives(ARM_URDF, &arm_urdf_path(), GeometrySource::Visual, &body)
                    .expect("the bundled URDF has primitive geometry only"),
            );
            primitives.extend(scenario.person(t));
            let scene = Scene::new(primitives);
            let n = captured[k] as u64;
            let image = scene.camera_frame(camera, |r| {
                let seed = noise_seed(&camera.name) ^ n.wrapping_mul(0x9e37_79b9_7f4a_7c15);
                noise.apply(&mut r.depth, r.width, r.height, seed);
            });
            let rendered = Instant::now();
            source.submit_image(t, k, image.depth, &body)?;
            render_s += (rendered - started).as_secs_f64();
            submit_s += rendered.elapsed().as_secs_f64();
            captured[k] += 1;
            frames += usize::from(k == 0);
        }
        // The control points at the current pose, from the chain's link poses.
        let mut points = Vec::with_capacity(spec.points.len());
        let mut links = Vec::with_capacity(spec.points.len());
        for p in &spec.points {
            let Anchor::Link { link, offset } = &p.anchor else { unreachable!("the bundled points are on links") };
            let i = pose.link(link).expect("the bundled points' links are on the chain");
            points.push(ControlPoint {
                id: p.id.clone(),
                position: pose.links[i].1.transform_point(*offset),
                rho: p.rho,
            });
            links.push((link.as_str(), p.radius.unwrap_or(0.0)));
        }
        let started = Instant::now();
        let results = source.distances(t, &points)?;
        let query_ms = started.elapsed().as_secs_f64() * 1e3;

        // The task with the end effector's repulsion, by damped least squares.
        let tip = pose.tip();
        let (x_d, v_d) = scenario.hexagon.at(t);
        let error = x_d - tip;
        let v_rep = c.repulsion.velocity(&results[8]);
        let v = v_d + (error * c.kp).clamp_length_max(c.feedback_max) + v_rep;
        let (mut qdot, null) = dls(&pose.jacobian("link7", tip), v, c.damping);
        // The other points as constraints on their approach speed.
        let mut constraints = Vec::new();
        let mut stopped = false;
        for (i, r) in results.iter().enumerate().take(8) {
            stopped |= needs_stop(r, links[i].1 + c.body.d_stop);
            let n = r.direction.length();
            let Some(bound) = c.body.allowed_speed(r.distance - links[i].1) else { continue };
            if n > 1e-12 {
                let dir = r.direction / n;
                let j = pose.jacobian(links[i].0, points[i].position);
                constraints.push(Constraint { row: j.iter().map(|col| col.dot(dir)).collect(), bound });
            }
        }
        stopped |= needs_stop(&results[8], links[8].1 + c.body.d_stop);
        enforce_constraints(&mut qdot, &constraints, &null);
        let fastest = qdot.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if fastest > c.joint_speed_max {
            qdot = qdot.map(|v| v * c.joint_speed_max / fastest);
        }
        if stopped {
            qdot = [0.0; DOF];
        }
        for (qi, v) in q.iter_mut().zip(qdot) {
            *qi += v * scenario.control_dt;
        }

        let arm = chain.capsules(&pose);
        let person: Vec<Capsule> = scenario.person(t).iter().filter_map(as_capsule).collect();
        let surface_distance =
            arm.iter().flat_map(|a| person.iter().map(move |p| capsule_distance(a, p))).fold(f64::INFINITY, f64::min);
        ticks.push(Tick {
            t,
            distances: results.iter().map(|r| r.distance).collect(),
            repulsion: v_rep.length(),
            tracking_error: error.length(),
            surface_distance,
            query_ms,
            frames,
            stopped,
            tip,
        });
    }
    Ok(Run { ticks, point_ids: spec.points.iter().map(|p| p.id.clone()).collect(), render_s, submit_s })
}

/// Summary numbers of a run.
#[derive(Clone, Copy, Debug)]
pub struct Summary {
    pub ticks: usize,
    pub frames: usize,
    pub query_median_ms: f64,
    pub query_p99_ms: f64,
    pub query_max_ms: f64,
    /// Ticks per second of query wall clock (`ticks / sum of query times`).
    pub loop_rate_hz: f64,
    /// Share of ticks whose query took at most `deadline_ms`.
    pub met_deadline: f64,
    pub deadline_ms: f64,
    /// Smallest exact arm-to-person surface distance (metres) and when (seconds).
    pub min_surface_distance: f64,
    pub min_surface_t: f64,
    pub stopped_ticks: usize,
    pub max_repulsion: f64,
}

impl Run {
    pub fn summary(&self, deadline_ms: f64) -> Summary {
        let mut ms: Vec<f64> = self.ticks.iter().map(|t| t.query_ms).collect();
        ms.sort_by(f64::total_cmp);
        let at = |f: f64| ms.get(((ms.len() as f64 - 1.0) * f).round() as usize).copied().unwrap_or(f64::NAN);
        let total: f64 = ms.iter().sum();
        let closest = self.ticks.iter().min_by(|a, b| a.surface_distance.total_cmp(&b.surface_distance));
        Summary {
            ticks: self.ticks.len(),
            frames: self.ticks.last().map_or(0, |t| t.frames),
            query_median_ms: at(0.5),
            query_p99_ms: at(0.99),
            query_max_ms: at(1.0),
            loop_rate_hz: self.ticks.len() as f64 / (total / 1e3),
            met_deadline: ms.iter().filter(|&&m| m <= deadline_ms).count() as f64 / ms.len().max(1) as f64,
            deadline_ms,
            min_surface_distance: closest.map_or(f64::INFINITY, |t| t.surface_distance),
            min_surface_t: closest.map_or(f64::NAN, |t| t.t),
            stopped_ticks: self.ticks.iter().filter(|t| t.stopped).count(),
            max_repulsion: self.ticks.iter().map(|t| t.repulsion).fold(0.0, f64::max),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::rng::SplitMix64;

    #[test]
    fn chain_matches_the_model_posed_from_the_urdf() {
        let chain = Chain::bundled();
        let mut rng = SplitMix64::new(11);
        for _ in 0..20 {
            let q: [f64; DOF] = std::array::from_fn(|_| rng.range(-2.0, 2.0));
            let posed = bundled::posed_arm(q);
            let pose = chain.pose(&q);
            let tip = posed.link_pose("link7").unwrap().transform_point(DVec3::new(0.0, 0.0, 0.178));
            assert!((pose.tip() - tip).length() < 1e-12);
            for (name, p) in &pose.links {
                if let Some(m) = posed.link_pose(name) {
                    assert!((m.translation - p.translation).length() < 1e-12, "{name}");
                }
            }
        }
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let chain = Chain::bundled();
        let mut rng = SplitMix64::new(12);
        let q: [f64; DOF] = std::array::from_fn(|_| rng.range(-1.5, 1.5));
        let j = chain.pose(&q).jacobian("link7", chain.pose(&q).tip());
        for (k, col) in j.iter().enumerate() {
            let mut qp = q;
            qp[k] += 1e-6;
            let fd = (chain.pose(&qp).tip() - chain.pose(&q).tip()) / 1e-6;
            assert!((fd - *col).length() < 1e-5, "joint {k}: {fd} vs {col}");
        }
    }

    #[test]
    fn capsules_are_the_arms_solids() {
        // The capsules' distance equals the ray caster's exact solids' (pedestal left out) at
        // random points around the arm.
        let chain = Chain::bundled();
        let mut rng = SplitMix64::new(13);
        let q = bundled::STATIC_JOINTS;
        let caps = chain.capsules(&chain.pose(&q));
        let solids =
            robot_primitives(ARM_URDF, &arm_urdf_path(), GeometrySource::Visual, &bundled::posed_arm(q)).unwrap();
        let scene = Scene::new(solids.into_iter().filter(|p| !matches!(p.shape, Shape::Cuboid(_))).collect());
        for _ in 0..500 {
            let p = rng.vec(-1.0, 1.0) + DVec3::new(0.0, 0.0, 0.5);
            let exact = scene.distance_to_robot(p);
            let ours = caps.iter().map(|c| segment_distance(c.a, c.b, p, p) - c.radius).fold(f64::INFINITY, f64::min);
            if exact > 0.0 {
                assert!((exact - ours).abs() < 1e-9, "{p}: {exact} vs {ours}");
            }
        }
    }

    #[test]
    fn segment_distance_against_sampling() {
        let mut rng = SplitMix64::new(14);
        for _ in 0..200 {
            let [a, b, c, d] = std::array::from_fn(|_| rng.vec(-1.0, 1.0));
            let exact = segment_distance(a, b, c, d);
            let mut sampled = f64::INFINITY;
            for i in 0..=200 {
                for k in 0..=200 {
                    sampled = sampled.min((a.lerp(b, i as f64 / 200.0) - c.lerp(d, k as f64 / 200.0)).length());
                }
            }
            assert!(exact <= sampled + 1e-12 && sampled - exact < 0.01, "{exact} vs {sampled}");
        }
    }

    #[test]
    fn hexagon_runs_at_its_speed_through_its_vertices() {
        let h = Hexagon { centre: DVec3::new(0.5, 0.0, 0.5), radius: 0.2, horizontal: DVec3::X, speed: 0.4 };
        assert!((h.at(0.0).0 - h.vertex(0)).length() < 1e-12);
        assert!((h.at(0.5).0 - h.vertex(1)).length() < 1e-12);
        assert!((h.at(3.0).0 - h.vertex(0)).length() < 1e-9);
        let (p, v) = h.at(0.7);
        assert!((v.length() - 0.4).abs() < 1e-12 && (p - h.centre).y.abs() < 1e-12);
    }
}
