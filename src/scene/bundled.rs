//! The paper's experimental setup (Secs. VII-VIII) as a synthetic scene: two Kinects about 4 m
//! apart, a 7R arm like the KUKA LWR-IV at the world origin, a table, a person whose raised arm
//! casts a gray area next to the robot in the principal view (Fig. 8), and a hand hidden from the
//! principal camera right behind a link (Fig. 9).
//!
//! World frame: origin at the robot base, `z` up, metres; the floor is at `z = -0.5`, the bottom
//! of the monitored workspace `[-1.5, 1.5] x [-1.5, 1.5] x [-0.5, 1.5]`.

use std::f64::consts::{FRAC_PI_2, PI};
use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use glam::{DMat3, DVec3};

use crate::camera::{Camera, Intrinsics, Pose};
use crate::frame::Frame;
use crate::grid::{GridParams, Quantization};
use crate::points::{Anchor, PointSet, PointSpec};
use crate::query::ControlPoint;
use crate::rig::{Aabb, Rig, RigRobot, RobotTolerance};
use crate::robot::{GeometrySource, JointPositions, LoadOptions, PosedRobot, RobotModel};

use super::depth_png::write_depth_png;
use super::noise::NoiseModel;
use super::primitive::{Capsule, Cuboid, Plane, Shape, Sphere};
use super::render::DepthRender;
use super::robot::robot_primitives;
use super::world::{Primitive, Scene};

/// The bundled arm's URDF (`assets/bundled/robot/arm.urdf`): the [`DH`] arm's capsule links
/// as cylinders and spheres, the tool and the pedestal.
pub const ARM_URDF: &str = include_str!("../../assets/bundled/robot/arm.urdf");

/// Where [`ARM_URDF`] lives in the repository.
pub fn arm_urdf_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/bundled/robot/arm.urdf")
}

/// The bundled arm's model, parsed once.
pub fn arm_model() -> Arc<RobotModel> {
    static MODEL: OnceLock<Arc<RobotModel>> = OnceLock::new();
    let parse = || RobotModel::parse(ARM_URDF, &arm_urdf_path(), &LoadOptions::default());
    MODEL.get_or_init(|| Arc::new(parse().expect("the bundled URDF is valid"))).clone()
}

/// The joint positions `q` (radians) of the bundled arm's `joint1`..`joint7`.
pub fn arm_joints(q: [f64; 7]) -> JointPositions {
    let mut joints = JointPositions::new();
    for (i, qi) in q.into_iter().enumerate() {
        joints.set(format!("joint{}", i + 1), qi);
    }
    joints
}

/// The bundled arm at joint positions `q`, its base at the world origin.
pub fn posed_arm(q: [f64; 7]) -> PosedRobot {
    arm_model().pose(&Pose::IDENTITY, &arm_joints(q)).expect("every bundled joint has a position")
}

/// Surveillance radius of every bundled control point (metres).
pub const RHO: f64 = 0.4;

/// Height of the floor (metres).
pub const FLOOR_Z: f64 = -0.5;

/// The principal camera ("right"): 2.3 m from the base horizontally, at azimuth -60 degrees, 1.5 m
/// up (2.75 m from the base), looking down at a point above the base.
pub const RIGHT_EYE: DVec3 = DVec3::new(1.15, -1.992, 1.5);
/// The secondary camera ("left"), mirrored to azimuth +60 degrees: 3.984 m from "right".
pub const LEFT_EYE: DVec3 = DVec3::new(1.15, 1.992, 1.5);
/// Where both cameras look (metres): above the robot base, near the elbow.
pub const LOOK_AT: DVec3 = DVec3::new(0.0, 0.0, 0.45);

/// The hand right behind the robot in the principal view (Fig. 9), hidden by the upper arm.
/// Its centre is 0.2 m beyond control point cp3 on the principal camera's ray through cp3.
pub const HIDDEN_HAND: Sphere = Sphere { centre: DVec3::new(-0.244, 0.102, 0.453), radius: 0.05 };

/// Joint angles (radians) of the arm in the static scene: a bent pose, elbow up, wrist forward.
pub const STATIC_JOINTS: [f64; 7] = [0.35, 0.6, 0.0, -1.35, 0.0, 0.9, 0.0];

/// Where the person stands in the static scene (floor point, metres) and where the raised right
/// hand is: between the principal camera and the robot, far from it (Fig. 8).
const PERSON_STATIC: DVec3 = DVec3::new(-0.06, -1.45, FLOOR_Z);
const PERSON_STATIC_HAND: DVec3 = DVec3::new(0.53, -1.35, 1.275);

const INTRINSICS: Intrinsics = Intrinsics { fx: 525.0, fy: 525.0, cx: 319.5, cy: 239.5, width: 640, height: 480 };

/// Noise seed of each camera's bundled frame.
const NOISE_SEEDS: [(&str, u64); 2] = [("right", 0x5249_4748_5400_0001), ("left", 0x4c45_4654_0000_0002)];

/// The world pose of a camera at `eye` whose optical axis (`z`) points at `target`, with image
/// `x` horizontal (to the right of the view) and image `y` toward the floor (OpenCV frame); a
/// camera looking straight up or down takes world `+y` as its up instead.
pub fn look_at(eye: DVec3, target: DVec3) -> Pose {
    let z = (target - eye).normalize();
    let up = if z.cross(DVec3::Z).length() < 1e-6 { DVec3::Y } else { DVec3::Z };
    let x = z.cross(up).normalize();
    let y = z.cross(x);
    Pose { rotation: DMat3::from_cols(x, y, z), translation: eye }
}

/// The bundled rig: "right" (principal) and "left", Kinect v1 intrinsics at 640x480, the paper's
/// grid (`d_min = 0.2882` m, `delta_d = 0.01` m, 343 uniform cells) and workspace.
pub fn rig() -> Rig {
    rig_of(&[("right", RIGHT_EYE), ("left", LEFT_EYE)], "<bundled rig>")
}

/// Where [`three_camera_rig`]'s third camera stands (metres, world): behind the arm as the bundled
/// cameras see it, looking at [`LOOK_AT`].
pub const BACK_EYE: DVec3 = DVec3::new(-1.6, 0.3, 1.6);

/// The bundled rig with a third camera, "back", at [`BACK_EYE`] (the same optics). Not the
/// bundled scene's rig: the avoidance run's option (`demo --avoid --third-camera`) for the
/// question of what a rig that sees the back of the links gives (README).
pub fn three_camera_rig() -> Rig {
    rig_of(&[("right", RIGHT_EYE), ("left", LEFT_EYE), ("back", BACK_EYE)], "<bundled rig, three cameras>")
}

/// The bundled rig's grid, workspace and robot with one camera per `(name, eye)` (the first the
/// principal), each looking at [`LOOK_AT`] with Kinect v1 optics.
fn rig_of(eyes: &[(&str, DVec3)], source: &str) -> Rig {
    let cameras = eyes
        .iter()
        .map(|&(name, eye)| Camera {
            name: name.into(),
            intrinsics: INTRINSICS,
            depth_scale: 0.001,
            world_from_camera: look_at(eye, LOOK_AT),
        })
        .collect();
    let grid = GridParams { d_min: 0.2882, delta_d: 0.01, cells: 343, quantization: Quantization::Uniform };
    let workspace = Aabb { min: DVec3::new(-1.5, -1.5, -0.5), max: DVec3::new(1.5, 1.5, 1.5) };
    let mut rig = Rig::new(cameras, grid, Some(workspace), RobotTolerance::default(), Path::new(source))
        .expect("the bundled cameras make a valid rig");
    rig.robot = Some(RigRobot {
        model: arm_model(),
        world_from_base: Pose::IDENTITY,
        urdf: arm_urdf_path(),
        options: LoadOptions::default(),
    });
    rig
}

/// Denavit-Hartenberg parameters `(d, alpha)` of a 7R arm with the LWR-IV's link lengths (all
/// `a = 0`): shoulder 0.31 m above the base, upper arm 0.4 m, forearm 0.39 m, flange 0.078 m.
const DH: [(f64, f64); 7] = [
    (0.31, FRAC_PI_2),
    (0.0, -FRAC_PI_2),
    (0.4, -FRAC_PI_2),
    (0.0, FRAC_PI_2),
    (0.39, FRAC_PI_2),
    (0.0, -FRAC_PI_2),
    (0.078, 0.0),
];

/// Length of the tool past the flange (metres); its tip is the end-effector control point.
const TOOL: f64 = 0.1;

/// Frame origins of the arm (metres, world): base, shoulder, elbow, wrist, flange, tool tip, by
/// forward kinematics `T_i = Rz(q_i) Tz(d_i) Rx(alpha_i)`.
pub fn arm_points(q: [f64; 7]) -> [DVec3; 6] {
    let mut r = DMat3::IDENTITY;
    let mut p = DVec3::ZERO;
    let mut origins = [DVec3::ZERO; 8];
    for (i, ((d, alpha), qi)) in DH.into_iter().zip(q).enumerate() {
        r *= DMat3::from_rotation_z(qi);
        p += r * DVec3::new(0.0, 0.0, d);
        r *= DMat3::from_rotation_x(alpha);
        origins[i + 1] = p;
    }
    let tip = p + r * DVec3::new(0.0, 0.0, TOOL);
    [DVec3::ZERO, origins[1], origins[3], origins[5], origins[7], tip]
}

/// The bundled control points: 9 points on the link axes, bound to the links (offsets in the
/// link frames, metres), each with the radius of its link as its own `radius`.
pub fn point_set() -> PointSet {
    // (link, offset along the link's z, link radius): base to shoulder, three on the upper arm
    // (shoulder, 1/3, 2/3), the elbow, three on the forearm (1/3, 2/3, wrist), the tool tip.
    const POINTS: [(&str, f64, f64); 9] = [
        ("link1", 0.155, 0.07),
        ("link1", 0.31, 0.07),
        ("link3", 0.4 / 3.0, 0.065),
        ("link3", 0.8 / 3.0, 0.065),
        ("link3", 0.4, 0.065),
        ("link5", 0.13, 0.06),
        ("link5", 0.26, 0.06),
        ("link5", 0.39, 0.06),
        ("link7", 0.078 + TOOL, 0.04),
    ];
    let points = POINTS
        .iter()
        .enumerate()
        .map(|(i, &(link, z, radius))| PointSpec {
            id: format!("cp{i}"),
            anchor: Anchor::Link { link: link.into(), offset: DVec3::new(0.0, 0.0, z) },
            rho: RHO,
            radius: Some(radius),
            line: 0,
        })
        .collect();
    PointSet { points, source: "<bundled points>".into() }
}

/// The arm's solids (robot = true, from [`ARM_URDF`]), its posed model and its 9 control points.
fn arm(q: [f64; 7]) -> (Vec<Primitive>, Arc<PosedRobot>, Vec<ControlPoint>) {
    let posed = posed_arm(q);
    let solids = robot_primitives(ARM_URDF, &arm_urdf_path(), GeometrySource::Visual, &posed)
        .expect("the bundled URDF has primitive geometry only");
    let points = point_set().resolve(Some(&posed)).expect("the bundled points are on the arm's links");
    (solids, Arc::new(posed), points)
}

/// Index of the right arm in [`person`]'s list.
const RIGHT_ARM: usize = 2;

/// A standing person (robot = false) on the floor at `feet`, facing the horizontal direction
/// `facing`, with the right hand at `right_hand` (the arm is clamped to 0.62 m) and the left arm
/// hanging. Body 1.7 m tall: a capsule trunk of radius 0.16 m and a head of radius 0.11 m.
pub fn person(feet: DVec3, facing: DVec3, right_hand: DVec3) -> Vec<Primitive> {
    let facing = DVec3::new(facing.x, facing.y, 0.0).normalize();
    let right = facing.cross(DVec3::Z);
    let up = |z: f64| DVec3::new(feet.x, feet.y, feet.z + z);
    let right_shoulder = up(1.3) + right * 0.2;
    let left_shoulder = up(1.3) - right * 0.2;
    let reach = right_hand - right_shoulder;
    let right_hand = right_shoulder + reach.clamp_length_max(0.62);
    // Keep the right arm at index RIGHT_ARM.
    vec![
        Primitive::obstacle(Capsule { a: up(0.18), b: up(1.28), radius: 0.16 }),
        Primitive::obstacle(Sphere { centre: up(1.58), radius: 0.11 }),
        Primitive::obstacle(Capsule { a: right_shoulder, b: right_hand, radius: 0.045 }),
        Primitive::obstacle(Capsule {
            a: left_shoulder,
            b: left_shoulder - DVec3::Z * 0.6 + facing * 0.08,
            radius: 0.045,
        }),
    ]
}

/// The room: the floor, three walls 1 m outside the workspace (so that every pixel measures
/// something, as indoors) and a table beside the robot (behind it from both cameras).
pub fn room() -> Vec<Primitive> {
    let plane = |point: DVec3, normal: DVec3| Primitive::obstacle(Plane { point, normal });
    vec![
        plane(DVec3::new(0.0, 0.0, FLOOR_Z), DVec3::Z),
        plane(DVec3::new(-2.5, 0.0, 0.0), DVec3::X),
        plane(DVec3::new(0.0, 2.5, 0.0), -DVec3::Y),
        plane(DVec3::new(0.0, -2.5, 0.0), DVec3::Y),
        Primitive::obstacle(Cuboid::axis_aligned(DVec3::new(-0.8, 0.1, -0.2), DVec3::new(0.3, 0.5, 0.3))),
    ]
}

/// The person of the static scene (robot = false): trunk, head, raised right arm, left arm.
pub fn static_person() -> Vec<Primitive> {
    person(PERSON_STATIC, -PERSON_STATIC, PERSON_STATIC_HAND)
}

/// The person's raised right arm in the static scene, whose gray area in the principal view
/// passes next to the robot's upper arm (Fig. 8).
pub fn raised_arm() -> Capsule {
    match static_person()[RIGHT_ARM].shape {
        Shape::Capsule(c) => c,
        _ => unreachable!("person() puts the right arm's capsule at RIGHT_ARM"),
    }
}

/// The static scene of Figs. 8-9, the rig and the 9 control points.
pub fn scene() -> (Rig, Scene, Vec<ControlPoint>) {
    let (robot, posed, points) = arm(STATIC_JOINTS);
    let mut primitives = room();
    primitives.extend(robot);
    primitives.extend(static_person());
    primitives.push(Primitive::obstacle(HIDDEN_HAND));
    (rig(), Scene { primitives, robot: Some(posed) }, points)
}

pub fn smoothstep(t: f64, t0: f64, t1: f64) -> f64 {
    let s = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

/// The arm's joint positions (radians, `joint1`..`joint7`) in [`scene_at`] at `t_seconds`: a slow
/// sway about [`STATIC_JOINTS`].
pub fn animated_joints(t_seconds: f64) -> [f64; 7] {
    let wave = |amplitude: f64, period: f64, phase: f64| amplitude * (2.0 * PI * t_seconds / period + phase).sin();
    let mut q = STATIC_JOINTS;
    q[0] += wave(0.3, 20.0, 0.0);
    q[1] += wave(0.15, 15.0, 1.0);
    q[3] += wave(0.2, 12.0, 2.0);
    q[5] += wave(0.2, 17.0, 0.5);
    q
}

/// The animated scene at `t_seconds`: the arm sways slowly about [`STATIC_JOINTS`] (periods of
/// 12-20 s, at most 0.3 rad); the person walks in from outside the workspace during 0-4 s, then
/// reaches toward the end-effector during 4-7 s, the hand stopping 0.25 m short of it, and stays.
pub fn scene_at(t_seconds: f64) -> (Scene, Vec<ControlPoint>) {
    let t = t_seconds;
    let (robot, posed, points) = arm(animated_joints(t));
    let tip = points[8].position;

    let start = DVec3::new(-1.0, -2.2, FLOOR_Z);
    let stop = DVec3::new(-0.3, -0.95, FLOOR_Z);
    let feet = start.lerp(stop, smoothstep(t, 0.0, 4.0));
    let facing = if t < 4.0 { stop - start } else { tip - feet };
    let shoulder_height = DVec3::new(feet.x, feet.y, feet.z + 1.3);
    let rest = shoulder_height + DVec3::new(0.0, 0.0, -0.6);
    let target = tip + (shoulder_height - tip).normalize() * 0.25;
    let hand = rest.lerp(target, smoothstep(t, 4.0, 7.0));

    let mut primitives = room();
    primitives.extend(robot);
    primitives.extend(person(feet, facing, hand));
    (Scene { primitives, robot: Some(posed) }, points)
}

/// The noise seed of a camera's frame: the bundled cameras' own, else one made from the name
/// (FNV-1a), so that every camera of a rig gets its own noise.
pub fn noise_seed(camera: &str) -> u64 {
    let fnv = || camera.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ b as u64).wrapping_mul(0x0100_0000_01b3));
    NOISE_SEEDS.iter().find(|(name, _)| *name == camera).map_or_else(fnv, |&(_, seed)| seed)
}

/// The bundled sensor: [`bundled_noise`] with the camera's [`noise_seed`], for
/// [`Scene::frame`] and [`Scene::camera_frame`].
pub fn measure(camera: &Camera, render: &mut DepthRender) {
    bundled_noise().apply(&mut render.depth, render.width, render.height, noise_seed(&camera.name));
}

/// `scene` as the bundled cameras measure it, from every camera of `rig`.
pub fn frame(rig: &Rig, scene: &Scene) -> Frame {
    scene.frame(rig, measure)
}

/// The bundled frames' noise: a Kinect v1's ([`NoiseModel::kinect`]): depth noise, millimetre
/// steps, random dropouts and black spots. The method allows for them: the rig's [`DepthNoise`]
/// on both sides of the secondary test, and the hole rule (`crate::frame::holes`) for the
/// dropouts; the black spots, larger than the detection capability, stay unknown.
///
/// [`DepthNoise`]: crate::rig::DepthNoise
pub fn bundled_noise() -> NoiseModel {
    NoiseModel::kinect()
}

/// Writes the bundled assets under `dir`: `rig.toml` (naming `robot/arm.urdf`), the URDF,
/// `points.csv` (points on the links), and `frame/<camera>.png` per camera (measured depth with
/// [`bundled_noise`], millimetres, 0 = invalid) with `frame/joints.csv`. No robot images: the
/// robot's body comes from its URDF and the joint positions.
pub fn write_assets(dir: &Path) -> std::io::Result<()> {
    let (mut rig, scene, _) = scene();
    std::fs::create_dir_all(dir.join("frame"))?;
    std::fs::create_dir_all(dir.join("robot"))?;
    let urdf = dir.join("robot").join("arm.urdf");
    std::fs::write(&urdf, ARM_URDF)?;
    if let Some(robot) = &mut rig.robot {
        robot.urdf = urdf;
    }
    std::fs::write(dir.join("rig.toml"), rig.to_toml_in(dir))?;
    std::fs::write(dir.join("points.csv"), point_set().to_csv())?;
    let joints: String = arm_joints(STATIC_JOINTS).iter().map(|(j, q)| format!("{j},{q:?}\n")).collect();
    std::fs::write(dir.join("frame").join(crate::frame::JOINTS_FILE), format!("joint,position\n{joints}"))?;
    for (camera, f) in rig.cameras.iter().zip(frame(&rig, &scene).cameras) {
        let (w, h, scale) = (f.depth.width as usize, f.depth.height as usize, camera.depth_scale);
        write_depth_png(&dir.join("frame").join(format!("{}.png", camera.name)), &f.depth.metres, w, h, scale)?;
    }
    Ok(())
}
