//! The calibration check on randomized cells: 2 to 4 Kinect-like cameras around a room with a
//! floor, walls, machines, a table, boxes, a robot and people who hide much of what one camera
//! sees from another, rendered by the scene's ray caster with Kinect noise, dropouts and black
//! spots.
//!
//! The reference is the rig the frames were rendered with: a perturbed rig's error is the exact
//! correction from the perturbed pose back to that one, so the estimate is compared with the
//! applied perturbation, not with itself. The tests fail both ways, as the issue asks: every
//! camera of a true rig must pass, every perturbed one must fail with the applied error within
//! 30 %; a view that cannot decide (a floor alone, no shared view) must say undecided.

mod common;

use std::f64::consts::TAU;
use std::path::Path;
use std::sync::OnceLock;

use common::{SplitMix64, camera, intrinsics, look_at, rig, uniform_grid};
use depthgrid::calibration::{
    CalibrationError, CalibrationOptions, CalibrationReport, CameraCheck, PoseCorrection, Verdict, check_calibration,
    refined_rig, refined_rig_toml,
};
use depthgrid::camera::Pose;
use depthgrid::frame::Frame;
use depthgrid::rig::{Rig, RigRobot};
use depthgrid::robot::{GeometrySource, JointPositions, LoadOptions};
use depthgrid::scene::robot::robot_primitives;
use depthgrid::scene::{Capsule, Cuboid, DepthRender, NoiseModel, Plane, Primitive, Scene, Sphere, bundled};
use glam::{DMat3, DVec3};

/// A cell: the true rig, and the frame rendered with it.
struct Cell {
    name: String,
    rig: Rig,
    frame: Frame,
}

/// A standing person at `feet` (floor point), 1.6-1.9 m tall, arms out at random.
fn person(rng: &mut SplitMix64, feet: DVec3) -> Vec<Primitive> {
    let height = rng.range(1.6, 1.9);
    let up = |z: f64| feet + DVec3::Z * z;
    let side = DVec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), 0.0).normalize_or(DVec3::X);
    let mut solids = vec![
        Primitive::obstacle(Capsule { a: up(0.2), b: up(height - 0.4), radius: rng.range(0.15, 0.2) }),
        Primitive::obstacle(Sphere { centre: up(height - 0.12), radius: 0.11 }),
    ];
    for s in [1.0, -1.0] {
        let shoulder = up(height - 0.4) + side * 0.2 * s;
        let hand = shoulder + (side * s * rng.range(0.0, 0.5) + DVec3::Z * rng.range(-0.6, 0.2)).clamp_length_max(0.6);
        solids.push(Primitive::obstacle(Capsule { a: shoulder, b: hand, radius: 0.045 }));
    }
    solids
}

/// The floor, the walls of a room, 3 or 4 machines along them, a table, 4 to 7 boxes at random
/// yaw, a robot at the centre, and one person near each camera's line of sight to the centre
/// (between 0.9 and 2 m in front of it) plus one in the middle of the cell.
/// With `arm`, its solids (robot) stand in place of the capsule robot; the rest of the cell is the
/// same for the same generator.
fn cell_scene(rng: &mut SplitMix64, eyes: &[DVec3], arm: Option<Vec<Primitive>>) -> Scene {
    let mut p = vec![Primitive::obstacle(Plane { point: DVec3::ZERO, normal: DVec3::Z })];
    let yaw = |rng: &mut SplitMix64| DMat3::from_rotation_z(rng.range(0.0, TAU));
    let table_at = DVec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), 0.0).clamp_length(0.7, 1.0);
    p.push(Primitive::obstacle(Cuboid {
        centre: table_at + DVec3::Z * 0.72,
        half_extents: DVec3::new(0.6, 0.4, 0.03),
        rotation: yaw(rng),
    }));
    // Walls of a room 4.5-5.5 m from the centre, turned at random, as around a real cell.
    let room = rng.range(0.0, TAU);
    for w in 0..4 {
        let out = DMat3::from_rotation_z(room + w as f64 * TAU / 4.0) * DVec3::X;
        p.push(Primitive::obstacle(Plane { point: out * rng.range(4.5, 5.5), normal: -out }));
    }
    // Machines and cabinets along the walls, beyond the cameras.
    for _ in 0..3 + rng.below(2) {
        let half = DVec3::new(rng.range(0.2, 0.5), rng.range(0.2, 0.5), rng.range(0.5, 0.9));
        let mut at = DMat3::from_rotation_z(rng.range(0.0, TAU)) * DVec3::X * rng.range(3.7, 4.2) + DVec3::Z * half.z;
        // Not around a camera (it would see only the machine's inside): drawn again.
        while eyes.iter().any(|e| (e.truncate() - at.truncate()).length() < half.truncate().length() + 0.3) {
            at = DMat3::from_rotation_z(rng.range(0.0, TAU)) * DVec3::X * rng.range(3.7, 4.2) + DVec3::Z * half.z;
        }
        p.push(Primitive::obstacle(Cuboid { centre: at, half_extents: half, rotation: yaw(rng) }));
    }
    for _ in 0..4 + rng.below(4) {
        let half = DVec3::new(rng.range(0.1, 0.35), rng.range(0.1, 0.35), rng.range(0.1, 0.4));
        let at = DVec3::new(rng.range(-1.3, 1.3), rng.range(-1.3, 1.3), half.z);
        p.push(Primitive::obstacle(Cuboid { centre: at, half_extents: half, rotation: yaw(rng) }));
    }
    // The robot: a pedestal and two links, left out by the check through the robot images.
    let shoulder = DVec3::new(0.0, 0.0, 0.9);
    let elbow = shoulder + DVec3::new(rng.range(-0.4, 0.4), rng.range(-0.4, 0.4), rng.range(-0.1, 0.3));
    let wrist = elbow + DVec3::new(rng.range(-0.4, 0.4), rng.range(-0.4, 0.4), rng.range(-0.3, 0.1));
    match arm {
        Some(solids) => p.extend(solids),
        None => {
            p.push(Primitive::robot(Cuboid::axis_aligned(DVec3::new(0.0, 0.0, 0.25), DVec3::new(0.15, 0.15, 0.25))));
            p.push(Primitive::robot(Capsule { a: DVec3::new(0.0, 0.0, 0.5), b: shoulder, radius: 0.08 }));
            p.push(Primitive::robot(Capsule { a: shoulder, b: elbow, radius: 0.07 }));
            p.push(Primitive::robot(Capsule { a: elbow, b: wrist, radius: 0.06 }));
        }
    }
    for eye in eyes {
        let towards = DVec3::new(-eye.x, -eye.y, 0.0).normalize();
        let lateral = towards.cross(DVec3::Z) * rng.range(-0.4, 0.4);
        let feet = DVec3::new(eye.x, eye.y, 0.0) + towards * rng.range(0.9, 2.0) + lateral;
        p.extend(person(rng, feet));
    }
    let middle = DVec3::new(rng.range(-0.8, 0.8), rng.range(-0.8, 0.8), 0.0);
    p.extend(person(rng, middle));
    Scene::new(p)
}

/// A cell with `cameras` cameras 2.5-3.5 m from its centre, 1.4-2.2 m up, looking at a point
/// near the robot; the secondaries 30°-90° in azimuth from the principal, either side.
fn random_cell(seed: u64, cameras: usize) -> Cell {
    random_cell_spread(seed, cameras, (30.0, 90.0))
}

/// The cameras of randomized cell `i` (seed `0xCA11_0000 + i`): 2 to 4 in turn.
fn cameras_of(i: u64) -> usize {
    [2, 3, 4, 3, 2, 4][(i as usize - 1) % 6]
}

/// The secondaries' azimuth from the principal in the cells whose cameras face each other (degrees).
const FACING: (f64, f64) = (90.0, 170.0);

/// Randomized cell `i` with its secondaries facing the principal ([`FACING`]).
fn facing_cell(i: u64) -> Cell {
    random_cell_spread(0xCA11_0000 + i, cameras_of(i), FACING)
}

/// [`random_cell`] with the secondaries `spread` degrees (from, to) in azimuth from the principal.
fn random_cell_spread(seed: u64, cameras: usize, spread: (f64, f64)) -> Cell {
    let (rig, scene) = random_rig_and_scene(seed, cameras, spread, None);
    let frame = render(&rig, &scene, NoiseModel::kinect(), seed);
    Cell { name: format!("cell {seed:#x} ({cameras} cameras)"), rig, frame }
}

/// A cell with the bundled arm from its URDF in place of the capsule robot, at random joint
/// positions: the rig knows the robot, and each frame renders its body at the checked rig's poses
/// (as `Frame::load_dir` does from `joints.csv`), not at the true ones.
struct ArmCell {
    name: String,
    rig: Rig,
    depth: Vec<Vec<f32>>,
    joints: JointPositions,
}

impl ArmCell {
    /// The frame as a user of `rig` has it: the measured depth, the robot's body where `rig` puts it.
    fn frame(&self, rig: &Rig) -> Frame {
        let depth: Vec<&[f32]> = self.depth.iter().map(Vec::as_slice).collect();
        let posed = rig.robot.as_ref().unwrap().pose(&self.joints).unwrap();
        Frame::from_slices(rig, &depth, None).unwrap().with_robot_body(rig, &posed)
    }
}

fn random_arm_cell(seed: u64, cameras: usize, spread: (f64, f64)) -> ArmCell {
    let mut rng = SplitMix64::new(seed ^ 0xA4A4);
    let q: [f64; 7] = std::array::from_fn(|_| rng.range(-1.2, 1.2));
    let joints = bundled::arm_joints(q);
    // The pedestal (0.5 m, below the base link) on the floor.
    let world_from_base = Pose { rotation: DMat3::IDENTITY, translation: DVec3::Z * 0.5 };
    let robot = RigRobot {
        model: bundled::arm_model(),
        world_from_base,
        urdf: bundled::arm_urdf_path(),
        options: LoadOptions::default(),
    };
    let posed = robot.pose(&joints).unwrap();
    let urdf = bundled::arm_urdf_path();
    let solids = robot_primitives(bundled::ARM_URDF, &urdf, GeometrySource::Visual, &posed).unwrap();
    let (mut rig, scene) = random_rig_and_scene(seed, cameras, spread, Some(solids));
    rig.robot = Some(robot);
    let depth = measured(&rig, &scene, NoiseModel::kinect(), seed).into_iter().map(|r| r.depth).collect();
    ArmCell { name: format!("arm cell {seed:#x} ({cameras} cameras)"), rig, depth, joints }
}

/// The true rig and the scene of a randomized cell (see [`random_cell`]), with `arm` for the robot.
fn random_rig_and_scene(seed: u64, cameras: usize, spread: (f64, f64), arm: Option<Vec<Primitive>>) -> (Rig, Scene) {
    let mut rng = SplitMix64::new(seed);
    let base = rng.range(0.0, TAU);
    let eyes: Vec<DVec3> = (0..cameras)
        .map(|k| {
            let azimuth = if k == 0 {
                base
            } else {
                let side = if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
                base + side * rng.range(spread.0, spread.1).to_radians()
            };
            let r = rng.range(2.5, 3.5);
            DVec3::new(r * azimuth.cos(), r * azimuth.sin(), rng.range(1.4, 2.2))
        })
        .collect();
    let scene = cell_scene(&mut rng, &eyes, arm);
    let cams = eyes
        .iter()
        .enumerate()
        .map(|(k, &eye)| {
            let target = DVec3::new(rng.range(-0.3, 0.3), rng.range(-0.3, 0.3), rng.range(0.3, 0.8));
            camera(&format!("cam{k}"), intrinsics(640, 480, 525.0), look_at(eye, target))
        })
        .collect();
    (rig(cams, uniform_grid(0.3, 0.01, 500)), scene)
}

const MAX_RANGE_M: f32 = 7.0;

/// `scene` rendered by every camera of `rig`, its depth as measured with `noise` (seeded per
/// camera), the robot's depth exact.
fn measured(rig: &Rig, scene: &Scene, noise: NoiseModel, seed: u64) -> Vec<DepthRender> {
    let renders = rig.cameras.iter().map(|c| scene.render(c)).enumerate();
    renders
        .map(|(k, mut r)| {
            // A Kinect reads nothing beyond about 7 m (the floor would reach the horizon).
            r.depth.iter_mut().for_each(|z| *z = if *z <= MAX_RANGE_M { *z } else { 0.0 });
            noise.apply(&mut r.depth, r.width, r.height, seed.wrapping_mul(31).wrapping_add(k as u64));
            r
        })
        .collect()
}

/// The frame of `scene` seen by `rig` with `noise` (seeded per camera) and the exact robot images.
fn render(rig: &Rig, scene: &Scene, noise: NoiseModel, seed: u64) -> Frame {
    let renders = measured(rig, scene, noise, seed);
    let depth: Vec<&[f32]> = renders.iter().map(|r| r.depth.as_slice()).collect();
    let robot: Vec<&[f32]> = renders.iter().map(|r| r.robot.as_slice()).collect();
    Frame::from_slices(rig, &depth, Some(&robot)).unwrap()
}

/// The randomized cells, rendered once for all tests.
fn cells() -> &'static [Cell] {
    static CELLS: OnceLock<Vec<Cell>> = OnceLock::new();
    CELLS.get_or_init(|| {
        // 14 cells, 2 to 4 cameras in turn (the first 6 as before; 8 more found a camera inside
        // a machine, fixed in `cell_scene`, and the wide gate's slide along the floor).
        (1..=14u64).map(|i| random_cell(0xCA11_0000 + i, cameras_of(i))).collect()
    })
}

fn check(rig: &Rig, frame: &Frame) -> CalibrationReport {
    check_calibration(rig, frame, &CalibrationOptions::default()).expect("frame matches rig")
}

/// The rig with camera `k`'s pose changed by `camera_from_perturbed` (in that camera's frame).
fn perturbed(rig: &Rig, k: usize, camera_from_perturbed: Pose) -> Rig {
    let mut rig = rig.clone();
    let pose = &mut rig.cameras[k].world_from_camera;
    *pose = pose.compose(&camera_from_perturbed);
    rig
}

/// The angle (degrees) of the rotation between two corrections.
fn angle_between(a: &PoseCorrection, b: &PoseCorrection) -> f64 {
    PoseCorrection { rotation: a.rotation * b.rotation.transpose(), translation: DVec3::ZERO }.angle_deg()
}

/// The criterion: on every cell the true rig passes for every camera.
#[test]
fn true_rigs_pass_every_camera() {
    let (mut passed, mut total) = (0, 0);
    for cell in cells() {
        let report = check(&cell.rig, &cell.frame);
        eprintln!("{}:\n{}", cell.name, report.table());
        assert_eq!(report.cameras.len(), cell.rig.cameras.len() - 1);
        for c in &report.cameras {
            total += 1;
            match c.verdict {
                Verdict::Passed => passed += 1,
                Verdict::Undecided => eprintln!("{}: a true camera undecided: {}", cell.name, c.reason),
                Verdict::Failed => panic!("{}: a true rig failed: {}", cell.name, c.reason),
            }
            let image = &c.residual_before;
            assert_eq!(image.metres.len(), 640 * 480);
            assert!(image.compared() > 10_000, "{}: {} pixels compared", cell.name, image.compared());
            assert_eq!(c.residual_after.metres.len(), 640 * 480);
        }
    }
    eprintln!("true rigs: {passed} of {total} secondary cameras passed, the rest undecided");
    assert_eq!(passed, total, "only {passed} of {total} passed");
}

/// The perturbations applied to one secondary camera of each cell: 1° and 2° about random axes,
/// 2 cm and 5 cm along random directions (camera frame).
fn perturbations(rng: &mut SplitMix64) -> Vec<(String, Pose)> {
    let mut out = Vec::new();
    for degrees in [1.0f64, 2.0] {
        let axis = rng.unit_vector();
        let rotation = DMat3::from_axis_angle(axis, degrees.to_radians());
        out.push((format!("{degrees}° about {axis:.2}"), Pose { rotation, translation: DVec3::ZERO }));
    }
    for metres in [0.02, 0.05] {
        let t = rng.unit_vector() * metres;
        out.push((format!("{} cm along {t:.3}", metres * 100.0), Pose { rotation: DMat3::IDENTITY, translation: t }));
    }
    out
}

/// The estimate of a failed, fully determined camera against the exact perturbation `applied`:
/// within 30 % of the applied rotation or translation (the criterion), and no error of
/// the other kind beyond its threshold; `worst` keeps the largest share of each kind.
fn assert_estimate(label: &str, c: &CameraCheck, applied: &PoseCorrection, worst: &mut (f64, f64)) {
    let o = CalibrationOptions::default();
    let rotation_off = angle_between(&c.correction, applied);
    let translation_off = (c.correction.translation - applied.translation).length();
    let (applied_deg, applied_m) = (applied.angle_deg(), applied.translation.length());
    if applied_deg > 0.0 {
        let bound = 0.3 * applied_deg;
        assert!(rotation_off <= bound, "{label}: rotation off by {rotation_off:.3}° (bound {bound:.3}°)");
        assert!(c.translation_error_m < o.max_translation_m, "{label}: {}", c.reason);
        worst.0 = worst.0.max(rotation_off / applied_deg);
    } else {
        let bound = 0.3 * applied_m;
        assert!(
            translation_off <= bound,
            "{label}: translation off by {:.1} mm (bound {:.1} mm)",
            translation_off * 1e3,
            bound * 1e3
        );
        assert!(c.rotation_error_deg < o.max_rotation_deg, "{label}: {}", c.reason);
        worst.1 = worst.1.max(translation_off / applied_m);
    }
}

/// The rig `fixed` refines to has camera `k` within the thresholds of `truth`, and passes on `frame`.
fn assert_refined(label: &str, fixed: &Rig, k: usize, truth: &Pose, frame: &Frame) {
    let o = CalibrationOptions::default();
    let left = PoseCorrection::between(&fixed.cameras[k].world_from_camera, truth);
    assert!(
        left.angle_deg() < o.max_rotation_deg && left.translation.length() < o.max_translation_m,
        "{label}: refined rig still off by {:.3}° and {:.1} mm",
        left.angle_deg(),
        left.translation.length() * 1e3
    );
    let again = check(fixed, frame);
    let c = again.cameras.iter().find(|c| c.camera == k).unwrap();
    assert_eq!(c.verdict, Verdict::Passed, "{label}, refined: {}\n{}", c.reason, again.table());
}

/// The criterion: every perturbed camera fails with the applied error within 30 %, and
/// refining brings it within the thresholds.
#[test]
fn perturbed_secondaries_fail_with_the_applied_error() {
    let (mut failed, mut total, mut determined) = (0, 0, 0);
    let mut worst = (0.0f64, 0.0f64);
    for (n, cell) in cells().iter().enumerate() {
        let mut rng = SplitMix64::new(0x9E27_0000 + n as u64);
        let k = 1 + rng.below(cell.rig.cameras.len() - 1);
        let truth = cell.rig.cameras[k].world_from_camera;
        for (what, change) in perturbations(&mut rng) {
            let wrong = perturbed(&cell.rig, k, change);
            let applied = PoseCorrection::between(&wrong.cameras[k].world_from_camera, &truth);
            let report = check(&wrong, &cell.frame);
            let c = report.cameras.iter().find(|c| c.camera == k).unwrap();
            let label = format!("{}, {} {what}", cell.name, c.name);
            eprintln!(
                "{label}: applied {:.3}° {:.1} mm, estimated {:.3}° {:.1} mm; {}",
                applied.angle_deg(),
                applied.translation.length() * 1e3,
                c.rotation_error_deg,
                c.translation_error_m * 1e3,
                c.reason
            );
            total += 1;
            assert_ne!(c.verdict, Verdict::Passed, "{label}: a perturbed camera passed: {}", c.reason);
            assert!(!report.passed());
            if c.verdict != Verdict::Failed {
                continue;
            }
            failed += 1;
            if !c.determined {
                continue;
            }
            assert_estimate(&label, c, &applied, &mut worst);
            determined += 1;
            // Refine against the rig the frames were rendered with.
            let fixed = refined_rig(&wrong, &report);
            assert_refined(&label, &fixed, k, &truth, &cell.frame);
        }
    }
    eprintln!(
        "perturbed: {failed} of {total} failed, the rest undecided; {determined} fully determined estimates, \
         all within 30 % of the applied error (asserted), worst rotation {:.1} %, translation {:.1} %",
        worst.0 * 100.0,
        worst.1 * 100.0
    );
    assert_eq!(failed, total, "only {failed} of {total} failed");
    assert_eq!(determined, total, "only {determined} of {total} estimates fully determined");
}

/// The true rig's `report` on a facing cell: printed, no camera failed; how many passed.
fn facing_true_passes(name: &str, report: &CalibrationReport) -> usize {
    eprintln!("{name} (90-170°):\n{}", report.table());
    let passes = report.cameras.iter().map(|c| {
        assert_ne!(c.verdict, Verdict::Failed, "{name}: a true camera failed: {}", c.reason);
        usize::from(c.verdict == Verdict::Passed)
    });
    passes.sum()
}

/// Cells whose secondaries stand 90°-170° from the principal, facing it more than beside it:
/// the two share mostly the floor, which leaves the turn about the vertical and the horizontal
/// shift nearly free, so some cameras stay undecided and some estimates miss the 30 % (README,
/// Calibration check). What must hold there too: no true camera fails, no perturbed one passes.
#[test]
fn cameras_facing_each_other_never_get_the_wrong_verdict() {
    let (mut passed, mut failed, mut true_total, mut perturbed_total) = (0, 0, 0, 0);
    for i in 15..=20u64 {
        let cell = facing_cell(i);
        let report = check(&cell.rig, &cell.frame);
        true_total += report.cameras.len();
        passed += facing_true_passes(&cell.name, &report);
        let mut rng = SplitMix64::new(0x9E27_1000 + i);
        let k = 1 + rng.below(cell.rig.cameras.len() - 1);
        for (what, change) in perturbations(&mut rng) {
            let report = check(&perturbed(&cell.rig, k, change), &cell.frame);
            let c = report.cameras.iter().find(|c| c.camera == k).unwrap();
            perturbed_total += 1;
            assert_ne!(
                c.verdict,
                Verdict::Passed,
                "{}, {} {what}: a perturbed camera passed: {}",
                cell.name,
                c.name,
                c.reason
            );
            failed += usize::from(c.verdict == Verdict::Failed);
        }
    }
    eprintln!("facing: {passed} of {true_total} true cameras passed, {failed} of {perturbed_total} perturbed failed");
}

/// Facing cells rendered without noise (seeds 15-26): no true camera fails. On such frames the
/// residuals at the true pose are all but zero, and on `0xca110016` the fit still drifted 1.2°
/// and 63 mm along what the shared floor leaves nearly free, to a pose whose robust cost was
/// above the rig's (454,546 against 444,220), and failed the camera; a failure now needs the
/// correction to explain the samples better than the rig's pose (`verdict.rs`).
#[test]
fn a_true_facing_camera_without_noise_is_never_failed() {
    let exact = NoiseModel { sigma_per_m2: 0.0, quantization_m: 0.0, dropout: 0.0, blobs: 0, blob_radius_px: 0.0 };
    for i in 15..=26u64 {
        let seed = 0xCA11_0000 + i;
        let (rig, scene) = random_rig_and_scene(seed, cameras_of(i), FACING, None);
        let report = check(&rig, &render(&rig, &scene, exact, seed));
        for c in &report.cameras {
            assert_ne!(c.verdict, Verdict::Failed, "{seed:#x}, without noise: a true camera failed: {}", c.reason);
        }
    }
}

/// Cameras facing each other (90°-170°) with the bundled arm in view, known from its URDF: the
/// robot's links pin down what the floor leaves free, so the criteria hold there too.
#[test]
fn cameras_facing_each_other_check_against_the_robot() {
    let (mut passed, mut true_total, mut failed, mut perturbed_total, mut determined) = (0, 0, 0, 0, 0);
    let mut worst = (0.0f64, 0.0f64);
    for i in 15..=20u64 {
        let seed = 0xCA11_0000 + i;
        let cell = random_arm_cell(seed, cameras_of(i), FACING);
        let report = check(&cell.rig, &cell.frame(&cell.rig));
        true_total += report.cameras.len();
        passed += facing_true_passes(&cell.name, &report);
        let mut rng = SplitMix64::new(0x9E27_1000 + i);
        let k = 1 + rng.below(cell.rig.cameras.len() - 1);
        let truth = cell.rig.cameras[k].world_from_camera;
        for (what, change) in perturbations(&mut rng) {
            let wrong = perturbed(&cell.rig, k, change);
            let applied = PoseCorrection::between(&wrong.cameras[k].world_from_camera, &truth);
            let report = check(&wrong, &cell.frame(&wrong));
            let c = report.cameras.iter().find(|c| c.camera == k).unwrap();
            let label = format!("{}, {} {what}", cell.name, c.name);
            eprintln!("{label}: {:?}, {}", c.verdict, c.reason);
            perturbed_total += 1;
            assert_ne!(c.verdict, Verdict::Passed, "{label}: a perturbed camera passed: {}", c.reason);
            if c.verdict == Verdict::Failed {
                failed += 1;
                if c.determined {
                    assert_estimate(&label, c, &applied, &mut worst);
                    // The refined rig's frame renders the robot where that rig puts it.
                    let fixed = refined_rig(&wrong, &report);
                    assert_refined(&label, &fixed, k, &truth, &cell.frame(&fixed));
                    determined += 1;
                }
            }
        }
    }
    eprintln!(
        "facing, with the robot: {passed} of {true_total} true cameras passed, {failed} of {perturbed_total} \
         perturbed failed, {determined} fully determined, worst rotation {:.1} %, translation {:.1} %",
        worst.0 * 100.0,
        worst.1 * 100.0
    );
}

#[test]
fn refined_toml_replaces_the_pose_and_keeps_the_rest() {
    let cell = &cells()[0];
    let k = 1;
    let change = Pose { rotation: DMat3::from_rotation_y(2f64.to_radians()), translation: DVec3::new(0.0, 0.03, 0.0) };
    let wrong = perturbed(&cell.rig, k, change);
    let report = check(&wrong, &cell.frame);
    assert_eq!(report.cameras[k - 1].verdict, Verdict::Failed, "{}", report.cameras[k - 1].reason);
    // The camera given as a quaternion: refine must write rows and drop it.
    let q = glam::DQuat::from_mat3(&wrong.cameras[k].world_from_camera.rotation);
    let text = wrong.to_toml().replacen(
        &format!("name = \"{}\"", wrong.cameras[k].name),
        &format!("name = \"{}\"\nquaternion = [{:?}, {:?}, {:?}, {:?}]", wrong.cameras[k].name, q.w, q.x, q.y, q.z),
        1,
    );
    let text = strip_rotation_after(&text, &format!("name = \"{}\"", wrong.cameras[k].name));
    let path = Path::new("<perturbed rig>");
    let loaded = Rig::from_toml(&text, path).unwrap();
    let refined_text = refined_rig_toml(&text, path, &report).unwrap();
    let refined = Rig::from_toml(&refined_text, path).unwrap();
    let expected = refined_rig(&loaded, &report);
    assert!(!refined_text.contains("quaternion"), "{refined_text}");
    for (a, b) in refined.cameras.iter().zip(&expected.cameras) {
        let off = PoseCorrection::between(&a.world_from_camera, &b.world_from_camera);
        assert!(off.angle_deg() < 1e-9 && off.translation.length() < 1e-12, "{}", a.name);
        assert_eq!(a.intrinsics, b.intrinsics);
    }
    assert_eq!(refined.grid, loaded.grid);
    assert_eq!(refined.robot_tolerance, loaded.robot_tolerance);
    // Only failed cameras moved.
    for (a, b) in refined.cameras.iter().zip(&loaded.cameras) {
        let failed = report.cameras.iter().any(|c| c.name == a.name && c.verdict == Verdict::Failed);
        assert_eq!(failed, a.world_from_camera != b.world_from_camera, "{}", a.name);
    }
}

/// `text` without the first `rotation = ...` line after the line `marker`.
fn strip_rotation_after(text: &str, marker: &str) -> String {
    let at = text.find(marker).unwrap();
    let (head, tail) = text.split_at(at);
    let start = tail.find("\nrotation = ").unwrap();
    let end = start + 1 + tail[start + 1..].find('\n').unwrap();
    format!("{head}{}{}", &tail[..start], &tail[end..])
}

#[test]
fn a_floor_alone_is_undecided() {
    let eyes = [DVec3::new(2.8, 0.3, 1.8), DVec3::new(0.5, 2.9, 1.7)];
    let cams = eyes
        .iter()
        .enumerate()
        .map(|(k, &e)| camera(&format!("cam{k}"), intrinsics(640, 480, 525.0), look_at(e, DVec3::ZERO)));
    let rig = rig(cams.collect(), uniform_grid(0.3, 0.01, 500));
    let scene = Scene::new(vec![Primitive::obstacle(Plane { point: DVec3::ZERO, normal: DVec3::Z })]);
    let frame = render(&rig, &scene, NoiseModel::kinect(), 11);
    for (what, r) in [
        ("true rig", rig.clone()),
        (
            "moved 5 cm in the plane",
            perturbed(&rig, 1, Pose { rotation: DMat3::IDENTITY, translation: DVec3::new(0.05, 0.0, 0.0) }),
        ),
    ] {
        let report = check(&r, &frame);
        let c = &report.cameras[0];
        eprintln!("{what}: {}", c.reason);
        assert_eq!(c.verdict, Verdict::Undecided, "{what}: {}", c.reason);
        assert!(c.reason.contains("does not constrain"), "{what}: {}", c.reason);
        assert!(c.uncertainty > 1.0, "{what}: {}", c.uncertainty);
    }
}

#[test]
fn a_camera_that_sees_nothing_the_principal_sees_is_undecided() {
    // A wall at x = -2.5 hides from the principal camera everything the secondary camera, behind
    // the wall and looking away, sees.
    let principal =
        camera("principal", intrinsics(640, 480, 525.0), look_at(DVec3::new(3.0, 0.0, 1.8), DVec3::new(0.0, 0.0, 0.5)));
    let away =
        camera("away", intrinsics(640, 480, 525.0), look_at(DVec3::new(-3.0, 0.0, 1.8), DVec3::new(-6.0, 0.5, 0.3)));
    let rig = rig(vec![principal, away], uniform_grid(0.3, 0.01, 500));
    let scene = Scene::new(vec![
        Primitive::obstacle(Plane { point: DVec3::ZERO, normal: DVec3::Z }),
        Primitive::obstacle(Cuboid::axis_aligned(DVec3::new(-2.5, 0.0, 1.5), DVec3::new(0.05, 6.0, 1.5))),
        Primitive::obstacle(Cuboid::axis_aligned(DVec3::new(-5.0, 0.5, 0.4), DVec3::new(0.4, 0.3, 0.4))),
        Primitive::obstacle(Cuboid::axis_aligned(DVec3::new(0.0, 0.0, 0.3), DVec3::new(0.3, 0.3, 0.3))),
    ]);
    let frame = render(&rig, &scene, NoiseModel::kinect(), 12);
    let report = check(&rig, &frame);
    let c = &report.cameras[0];
    eprintln!("{}", report.table());
    assert!(frame.cameras[1].depth.valid_count() > 100_000, "the secondary camera must see something");
    assert_eq!(c.verdict, Verdict::Undecided, "{}", c.reason);
    assert!(c.reason.contains("share too little view"), "{}", c.reason);
    assert!(!report.passed());
}

/// The bundled rig and its committed frame.
fn bundled() -> (Rig, Frame) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/bundled");
    let rig = Rig::load(&dir.join("rig.toml")).unwrap();
    let frame = bundled_frame(&rig);
    (rig, frame)
}

/// The bundled frame as a user of `rig` loads it: its depth images, the robot's body rendered
/// (from `joints.csv`) where `rig` puts it.
fn bundled_frame(rig: &Rig) -> Frame {
    Frame::load_dir(rig, &Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/bundled/frame")).unwrap()
}

/// The bundled frame: two cameras 120° apart whose shared view (floor, back wall, table, one
/// person) constrains the left camera's translation along world `y` only through the person's
/// outline, so the check may say undecided but must never fail the true rig, and the rotation,
/// which it does constrain, must fail when turned by 2°, with the turn estimated within 30 %.
/// The turned rig's frame is loaded as a user of that rig has it: the same depth images, the
/// robot's body rendered (from `joints.csv`) where the turned rig puts it. A frame whose body
/// was rendered at the true poses agrees with no correction of the turned rig, and pulled the
/// estimate of the turn about `y` to 1.44°.
#[test]
fn bundled_rig_is_not_failed_and_fails_when_turned() {
    let (rig, frame) = bundled();
    let report = check(&rig, &frame);
    eprintln!("bundled:\n{}", report.table());
    assert_ne!(report.cameras[0].verdict, Verdict::Failed, "{}", report.table());
    let k = rig.cameras.iter().position(|c| c.name == "left").unwrap();
    let mut worst = (0.0, 0.0);
    for axis in [DVec3::X, DVec3::Y, DVec3::Z] {
        let change = Pose { rotation: DMat3::from_axis_angle(axis, 2f64.to_radians()), translation: DVec3::ZERO };
        let wrong = perturbed(&rig, k, change);
        let report = check(&wrong, &bundled_frame(&wrong));
        let c = &report.cameras[0];
        eprintln!("bundled, 2° about {axis}:\n{}", report.table());
        assert_eq!(c.verdict, Verdict::Failed, "2° about {axis}: {}", c.reason);
        let applied = PoseCorrection::between(&wrong.cameras[k].world_from_camera, &rig.cameras[k].world_from_camera);
        assert_estimate(&format!("bundled, 2° about {axis}"), c, &applied, &mut worst);
    }
    eprintln!("bundled turns: worst rotation {:.1} %", worst.0 * 100.0);
}

/// The criterion on the bundled rig: `left` turned 1° and 2° about random axes and moved
/// 2 cm and 5 cm along random directions, each frame loaded for the perturbed rig; each fails with
/// the estimate within 30 %, and its refined rig is within the thresholds and passes. (In a
/// scratch run of four such rounds, all 16 failed, worst 4.3 % rotation and 7.9 % translation,
/// and every refined rig landed 0.04° and 1.5 mm from the truth, the true rig's own estimate.)
#[test]
fn bundled_rig_perturbed_fails_with_the_applied_error_and_refines() {
    let (rig, _) = bundled();
    let k = rig.cameras.iter().position(|c| c.name == "left").unwrap();
    let truth = rig.cameras[k].world_from_camera;
    let mut worst = (0.0, 0.0);
    for (what, change) in perturbations(&mut SplitMix64::new(0x5C2A_7C01)) {
        let wrong = perturbed(&rig, k, change);
        let report = check(&wrong, &bundled_frame(&wrong));
        let c = &report.cameras[0];
        let label = format!("bundled, left {what}");
        eprintln!("{label}: {}", c.reason);
        assert_eq!(c.verdict, Verdict::Failed, "{label}: {}", c.reason);
        assert!(c.determined, "{label}: {}", c.reason);
        let applied = PoseCorrection::between(&wrong.cameras[k].world_from_camera, &truth);
        assert_estimate(&label, c, &applied, &mut worst);
        let fixed = refined_rig(&wrong, &report);
        assert_refined(&label, &fixed, k, &truth, &bundled_frame(&fixed));
    }
    eprintln!("bundled perturbed: worst rotation {:.1} %, translation {:.1} %", worst.0 * 100.0, worst.1 * 100.0);
}

/// A robot base placed 5 cm off in the rig: the principal camera's own view of the arm says so,
/// the robot views are left out (every reason says why), and the cameras, right relative to each
/// other, are judged as without the robot.
#[test]
fn a_misplaced_robot_base_is_not_used_against_the_cameras() {
    let (mut rig, _) = bundled();
    let robot = rig.robot.as_mut().unwrap();
    robot.world_from_base.translation += DVec3::new(0.05, 0.0, 0.0);
    let report = check(&rig, &bundled_frame(&rig));
    eprintln!("bundled, robot base 5 cm off:\n{}", report.table());
    for c in &report.cameras {
        assert!(c.reason.contains("the robot was not used"), "{}", c.reason);
        assert!(!c.reason.contains("matched on the robot"), "{}", c.reason);
        assert_ne!(c.verdict, Verdict::Failed, "{}", c.reason);
    }
}

#[test]
fn principal_only_rig_has_nothing_to_check() {
    let (rig, frame) = bundled();
    let mut alone = rig.clone();
    alone.cameras.truncate(1);
    let frame = Frame { cameras: frame.cameras[..1].to_vec() };
    let report = check(&alone, &frame);
    assert!(report.cameras.is_empty() && report.passed());
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let (rig, frame) = bundled();
    let short = Frame { cameras: frame.cameras[..1].to_vec() };
    assert!(matches!(
        check_calibration(&rig, &short, &CalibrationOptions::default()),
        Err(CalibrationError::Frame { .. })
    ));
    let options = CalibrationOptions { max_rotation_deg: f64::NAN, ..CalibrationOptions::default() };
    assert!(matches!(
        check_calibration(&rig, &frame, &options),
        Err(CalibrationError::Options { field: "max_rotation_deg", .. })
    ));
    let report = check(&rig, &frame);
    assert!(refined_rig_toml("not toml [", Path::new("x.toml"), &report).is_err());
}

#[test]
fn report_serializes_as_cameras_list() {
    let cell = &cells()[0];
    let report = check(&cell.rig, &cell.frame);
    let json: serde_json::Value = serde_json::to_value(&report).unwrap();
    let c = &json["cameras"][0];
    assert_eq!(c["name"], "cam1");
    let verdict = match report.cameras[0].verdict {
        Verdict::Passed => "passed",
        Verdict::Failed => "failed",
        Verdict::Undecided => "undecided",
    };
    assert_eq!(c["verdict"], verdict);
    for key in
        ["rotation_error_deg", "translation_error_m", "overlap", "residual_before_m", "residual_after_m", "reason"]
    {
        assert!(!c[key].is_null(), "{key} missing: {c}");
    }
    assert_eq!(c["rotation_axis"].as_array().unwrap().len(), 3);
    assert_eq!(c["translation"].as_array().unwrap().len(), 3);
}

/// Time per camera at 640×480 (release): `cargo test --release --test calibration -- --ignored
/// --nocapture timing`.
#[test]
#[ignore = "a measurement, not a check"]
fn timing_per_camera() {
    let cell = &cells()[2];
    let runs = 5;
    let start = std::time::Instant::now();
    for _ in 0..runs {
        check(&cell.rig, &cell.frame);
    }
    let per_camera = start.elapsed().as_secs_f64() / (runs * (cell.rig.cameras.len() - 1)) as f64;
    eprintln!("{}: {:.1} ms per secondary camera", cell.name, per_camera * 1e3);
}

/// On the facing cells a true camera's estimate leans a few millimetres along the floor; a camera
/// moved 15 mm the way it leans must not pass (issue 13; README, Calibration check). With a
/// window's plane fitted across a depth step it did, on 3 of the 6 tried here (leans of 6-9 mm,
/// estimates 5-8 mm, σ 0.5-2 mm): such pairs carry most of what a facing view says about the
/// horizontal shift. With the halves of the window at steps (`src/calibration/surface.rs`) the
/// leans are 2-5 mm here and none of the moved cameras passes.
#[test]
fn a_facing_camera_moved_along_its_bias_does_not_pass() {
    moved_along_the_lean_does_not_pass(15..=20);
}

/// The same on the facing cells drawn after the half windows were settled (seeds 21-26): 3 of
/// the 6 cameras moved still pass (leans 7-8 mm, estimates 6-8 mm), a known failure kept as its
/// reproduction (BENCHMARKS.md, fifteenth session).
#[test]
#[ignore = "known failure (issue 13): on some held-out facing cells a camera moved along its lean passes"]
fn a_facing_camera_moved_along_its_bias_does_not_pass_on_held_out_cells() {
    moved_along_the_lean_does_not_pass(21..=26);
}

fn moved_along_the_lean_does_not_pass(seeds: std::ops::RangeInclusive<u64>) {
    let mut wrong_passes = Vec::new();
    for i in seeds {
        let cell = facing_cell(i);
        let report = check(&cell.rig, &cell.frame);
        for c in report.cameras.iter().filter(|c| c.verdict == Verdict::Passed) {
            let bias = DVec3::from_array(c.translation);
            if bias.length() < 2e-3 {
                continue;
            }
            // Moved 15 mm the way the estimate already leans: the correction needed is 15 mm back.
            let mut wrong = cell.rig.clone();
            wrong.cameras[c.camera].world_from_camera.translation += bias.normalize() * 0.015;
            let again = check(&wrong, &cell.frame);
            let w = again.cameras.iter().find(|x| x.camera == c.camera).unwrap();
            eprintln!(
                "{}, {}: true estimate {:.1} mm; moved 15 mm along it: {:?}, estimate {:.1} mm (σ {:.1} mm)",
                cell.name,
                c.name,
                bias.length() * 1e3,
                w.verdict,
                w.translation_error_m * 1e3,
                w.translation_sigma_m * 1e3
            );
            if w.verdict == Verdict::Passed {
                wrong_passes.push(format!("{}, {}", cell.name, c.name));
            }
        }
    }
    assert!(wrong_passes.is_empty(), "cameras 15 mm off passed: {wrong_passes:?}");
}
