//! The check of each secondary camera: register it onto the principal camera
//! ([`super::icp`]), then judge the estimated correction. A camera that did not pass is
//! registered and judged again with the views of the secondaries that passed added (its samples
//! onto their planes and theirs onto its, at the rig's poses): where the principal camera shares
//! mostly the floor with it, another secondary may see what pins the rest down. A result that
//! stays undecided keeps the first.
//!
//! When the frame's robot bodies come from the rig's URDF, every camera's view of the robot joins
//! its registration ([`RobotViews`]): the robot, seen by every camera, needs no overlap.
//!
//! The verdict, in order:
//! 1. `undecided` when fewer than [`CalibrationOptions::min_overlap_points`] samples match the
//!    principal surface: the cameras share too little view;
//! 2. when some direction of the pose is determined to worse than its threshold over
//!    `c =` [`CalibrationOptions::confidence_sigmas`] ([`super::observability`]; a single plane
//!    leaves three): `failed` if the iteration converged and the estimate projected on the
//!    determined directions exceeds twice a threshold (the threshold plus at least `c σ`), else
//!    `undecided`, naming the free direction;
//! 3. `undecided` when the iteration did not converge;
//! 4. `failed` when the rotation or the camera-centre correction exceeds its threshold by more
//!    than `c σ`, `passed` when both are within their thresholds, else `undecided`.
//!
//! A `failed` of 2 or 4 becomes `undecided` when the corrected pose explains the samples no
//! better than the rig's by [`super::icp`]'s robust cost (its `cost_corrected` against
//! `cost_at_rig`): a failure needs the data to prefer the correction, not only the fit.

use glam::{DMat3, DVec3};

use crate::camera::Pose;
use crate::frame::Frame;
use crate::rig::Rig;

use super::correction::PoseCorrection;
use super::error::CalibrationError;
use super::icp::{Moves, PlanesOf, Registration, View, register};
use super::observability::{Observability, observability};
use super::options::CalibrationOptions;
use super::report::{CalibrationReport, CameraCheck, Verdict};
use super::residual::residual_image;
use super::surface::{Sample, SurfacePlanes, samples, surface_mask};

/// Checks every secondary camera of `rig` against the principal one on `frame`.
pub fn check_calibration(
    rig: &Rig,
    frame: &Frame,
    options: &CalibrationOptions,
) -> Result<CalibrationReport, CalibrationError> {
    options.validate()?;
    check_frame(rig, frame)?;
    let surfaces: Vec<CameraSurface> =
        (0..rig.cameras.len()).map(|k| CameraSurface::new(rig, frame, k, options)).collect();
    let evidence = RobotEvidence::gather(rig, frame, &surfaces, options);
    let robot = match &evidence {
        RobotEvidence::Used(views) => Some(views),
        _ => None,
    };
    let mut cameras: Vec<CameraCheck> =
        (1..rig.cameras.len()).map(|k| check_secondary(rig, frame, k, &surfaces, robot, &[], options)).collect();
    // A second round for the cameras that did not pass: the secondaries that passed add their
    // views of the camera (the secondary-to-secondary evidence), at the rig's poses. An
    // undecided camera may be decided by them, a failed one's estimate is made with more of the
    // scene; a result that stays undecided keeps the first.
    let passed: Vec<usize> = cameras.iter().filter(|c| c.verdict == Verdict::Passed).map(|c| c.camera).collect();
    for check in cameras.iter_mut().filter(|c| c.verdict != Verdict::Passed) {
        let helpers: Vec<usize> = passed.iter().copied().filter(|&j| j != check.camera).collect();
        if helpers.is_empty() {
            continue;
        }
        let again = check_secondary(rig, frame, check.camera, &surfaces, robot, &helpers, options);
        if again.verdict != Verdict::Undecided {
            *check = again;
        }
    }
    if let RobotEvidence::Contradicted(note) = &evidence {
        for check in &mut cameras {
            check.reason = format!("{} ({note}).", check.reason.trim_end_matches('.'));
        }
    }
    Ok(CalibrationReport { cameras, options: *options })
}

fn check_frame(rig: &Rig, frame: &Frame) -> Result<(), CalibrationError> {
    if frame.cameras.len() != rig.cameras.len() {
        return Err(CalibrationError::Frame {
            camera: rig.principal().name.clone(),
            message: format!("{} depth images given, the rig has {} cameras", frame.cameras.len(), rig.cameras.len()),
        });
    }
    for (c, f) in rig.cameras.iter().zip(&frame.cameras) {
        let n = c.intrinsics.pixel_count();
        let robot_ok = f.robot.as_ref().is_none_or(|r| r.metres.len() == n);
        if f.depth.metres.len() != n || !robot_ok {
            return Err(CalibrationError::Frame {
                camera: c.name.clone(),
                message: format!("images do not hold {}x{} pixels", c.intrinsics.width, c.intrinsics.height),
            });
        }
    }
    Ok(())
}

/// A camera's surface as the registration uses it.
struct CameraSurface {
    /// Surface pixels (not robot, not invalid).
    mask: Vec<bool>,
    planes: SurfacePlanes,
    /// Its samples in the principal camera frame, at the rig's pose.
    samples: Vec<Sample>,
    /// `principal_from_camera`, the rig's.
    pose: Pose,
}

impl CameraSurface {
    fn new(rig: &Rig, frame: &Frame, k: usize, options: &CalibrationOptions) -> CameraSurface {
        let camera = &rig.cameras[k];
        let mask = surface_mask(&frame.cameras[k], &rig.robot_tolerance);
        let pose = rig.principal().world_from_camera.inverse().compose(&camera.world_from_camera);
        let (k_noise, floor) = (options.noise_per_m2, options.noise_floor_m);
        let planes =
            SurfacePlanes::new(camera, &frame.cameras[k].depth.metres, &mask, options.normal_window_px, k_noise, floor);
        let samples = samples(camera, &planes, &pose, options.sample_stride, k_noise, floor);
        CameraSurface { mask, planes, samples, pose }
    }
}

/// How far (pixels) around the rendered robot a camera's measurements are taken as its view of
/// the robot: a silhouette moves by `f e / z` for a pose error `e` at depth `z`; 24 px holds the
/// initial gate's 0.3 m at 6.5 m, or 5 cm at 1.1 m, for `f = 525`.
const ROBOT_MARGIN_PX: usize = 24;

/// The rendered body's planes: from `(2 · 2 + 1)²` windows, small enough that a link's curvature
/// stays within the fit's test at [`RENDER_SIGMA_M`] (the rendering has no noise; its normals' noise
/// matrix must not take away information that is real).
const RENDER_WINDOW_PX: usize = 2;
const RENDER_SIGMA_M: f64 = 1e-4;

/// Every camera's view of the robot, when the frame's robot bodies come from the rig's URDF
/// rendered at the rig's poses (`CameraFrame::robot_exit`) and the principal camera's own view of
/// the robot does not contradict where the rig puts it.
///
/// **Why.** The robot's body at the frame's joint positions is known in the world, and every
/// camera sees it: matching a camera's measurements near it against its rendering at the rig's
/// pose measures that camera's pose error against the robot, whatever it shares with the others.
/// Cameras that face each other share mostly the floor, which leaves a turn about the vertical
/// and a horizontal shift free (README, Calibration check); the robot's links, at several
/// orientations, pin those down. Robot images given as images (no URDF) are not used: they were
/// made with each camera's true pose, not the rig's, and would agree with any rig.
///
/// **Relative to the principal camera.** The check reports each secondary against the principal
/// camera, and a robot view measures it against the robot: the two agree when the rig places the
/// robot right for the principal camera. That camera's own view of the robot is registered first;
/// where it determines the pose and puts the robot more than a threshold from the rig's placement,
/// no robot view is used and every camera's reason says so. Where it sees too little of the robot
/// to say (people in front), the rig's placement is taken as it is.
struct RobotViews {
    /// Per camera (rig order): the rendered body's planes in that camera's frame, and its
    /// measurements around the rendering as samples (principal frame, the rig's pose).
    cameras: Vec<Option<RobotSurface>>,
}

struct RobotSurface {
    planes: SurfacePlanes,
    samples: Vec<Sample>,
    /// `principal_from_camera`, the rig's: where the rendering lies in the principal frame.
    pose: Pose,
}

impl RobotSurface {
    fn new(rig: &Rig, frame: &Frame, k: usize, pose: &Pose, options: &CalibrationOptions) -> Option<RobotSurface> {
        let camera = &rig.cameras[k];
        let f = &frame.cameras[k];
        f.robot_exit.as_ref()?;
        let entry = &f.robot.as_ref()?.metres;
        let rendered: Vec<bool> = entry.iter().map(|&r| r > 0.0).collect();
        if !rendered.iter().any(|&r| r) {
            return None;
        }
        let (width, height) = (camera.intrinsics.width as usize, camera.intrinsics.height as usize);
        let near = dilate(&rendered, width, height, ROBOT_MARGIN_PX);
        let measured: Vec<bool> = near.iter().zip(&f.depth.metres).map(|(&n, &m)| n && m > 0.0).collect();
        let (window, k_noise, floor) = (options.normal_window_px, options.noise_per_m2, options.noise_floor_m);
        let planes = SurfacePlanes::new(camera, entry, &rendered, RENDER_WINDOW_PX, 0.0, RENDER_SIGMA_M);
        let own = SurfacePlanes::new(camera, &f.depth.metres, &measured, window, k_noise, floor);
        let samples = samples(camera, &own, pose, options.sample_stride, k_noise, floor);
        Some(RobotSurface { planes, samples, pose: *pose })
    }

    fn view<'a>(&'a self, intrinsics: &'a crate::camera::Intrinsics) -> View<'a> {
        View {
            surface: &self.planes,
            intrinsics,
            samples: &self.samples,
            moves: Moves::Samples { principal_from_surface: self.pose },
            planes_of: PlanesOf::Robot,
        }
    }
}

/// What [`RobotEvidence::gather`] found.
enum RobotEvidence {
    /// No robot body from a URDF in the frame.
    None,
    /// The principal camera's own view of the robot contradicts the rig (the reason): not used.
    Contradicted(String),
    Used(RobotViews),
}

impl RobotEvidence {
    fn gather(rig: &Rig, frame: &Frame, surfaces: &[CameraSurface], options: &CalibrationOptions) -> RobotEvidence {
        let surface = |k: usize| RobotSurface::new(rig, frame, k, &surfaces[k].pose, options);
        let Some(principal) = surface(0) else { return RobotEvidence::None };
        // The principal camera against the robot: where its view determines the pose, it must
        // agree with the rig within the thresholds. A view that sees too little of the robot (a
        // person in front) cannot contradict it, and the rig's placement is taken as it is.
        let reg = register(&[principal.view(&rig.principal().intrinsics)], options);
        // The principal camera's centre is its frame's origin.
        let (centre, u) = in_thresholds(&reg.correction, DVec3::ZERO, options);
        let seen = observability(&reg, centre, u, options);
        let sees = reg.converged && reg.robot_inliers >= options.min_overlap_points;
        if sees && (seen.determined_rotation > 1.0 || seen.determined_translation > 1.0) {
            return RobotEvidence::Contradicted(format!(
                "the robot was not used: the principal camera's own view of it puts it {:.2}° and {:.1} mm from \
                 where the rig's `[robot]` and poses do, beyond the thresholds in what that view determines",
                glam::DQuat::from_mat3(&reg.correction.rotation).to_axis_angle().1.to_degrees(),
                reg.correction.translation.length() * 1e3
            ));
        }
        let cameras = std::iter::once(Some(principal)).chain((1..rig.cameras.len()).map(surface)).collect();
        RobotEvidence::Used(RobotViews { cameras })
    }
}

impl RobotViews {
    /// Camera `k`'s view of the robot.
    fn view<'a>(&'a self, rig: &'a Rig, k: usize) -> Option<View<'a>> {
        Some(self.cameras[k].as_ref()?.view(&rig.cameras[k].intrinsics))
    }
}

/// A correction `C` (principal frame) in the verdict's units for the camera centred at
/// `rig_centre` (principal frame, the rig's): the corrected centre, and `u` (the rotation vector
/// and the centre's displacement over their thresholds).
fn in_thresholds(correction: &Pose, rig_centre: DVec3, options: &CalibrationOptions) -> (DVec3, [f64; 6]) {
    let centre = correction.transform_point(rig_centre);
    let (axis, angle) = glam::DQuat::from_mat3(&correction.rotation).to_axis_angle();
    let omega = axis * angle / options.max_rotation_deg.to_radians();
    let moved = (centre - rig_centre) / options.max_translation_m;
    (centre, [omega.x, omega.y, omega.z, moved.x, moved.y, moved.z])
}

/// `mask` grown by `r` pixels in each direction (a square): a row pass, then a column pass.
fn dilate(mask: &[bool], width: usize, height: usize, r: usize) -> Vec<bool> {
    let pass = |src: &[bool], len: usize, lines: usize, at: &dyn Fn(usize, usize) -> usize| {
        let mut out = vec![false; src.len()];
        for line in 0..lines {
            // The last set position seen, walking forward, then backward.
            let mut last: Option<usize> = None;
            for i in 0..len {
                if src[at(line, i)] {
                    last = Some(i);
                }
                out[at(line, i)] = last.is_some_and(|l| i - l <= r);
            }
            last = None;
            for i in (0..len).rev() {
                if src[at(line, i)] {
                    last = Some(i);
                }
                out[at(line, i)] |= last.is_some_and(|l| l - i <= r);
            }
        }
        out
    };
    let rows = pass(mask, width, height, &|y, x| y * width + x);
    pass(&rows, height, width, &|x, y| y * width + x)
}

/// Checks secondary camera `k` (rig index, not 0) against the principal surface, against those
/// of the secondaries `helpers` (rig indices) at the rig's poses, and against the robot.
fn check_secondary(
    rig: &Rig,
    frame: &Frame,
    k: usize,
    surfaces: &[CameraSurface],
    robot: Option<&RobotViews>,
    helpers: &[usize],
    options: &CalibrationOptions,
) -> CameraCheck {
    let principal = rig.principal();
    let camera = &rig.cameras[k];
    let (own, principal_surface) = (&surfaces[k], &surfaces[0]);
    let (mask, points, principal_from_secondary) = (&own.mask, &own.samples, own.pose);
    // Its samples onto a camera's planes, and that camera's samples onto its planes.
    let views_with = |j: usize| {
        let other = &surfaces[j];
        [
            View {
                surface: &other.planes,
                intrinsics: &rig.cameras[j].intrinsics,
                samples: points,
                moves: Moves::Samples { principal_from_surface: other.pose },
                planes_of: PlanesOf::Camera,
            },
            View {
                surface: &own.planes,
                intrinsics: &camera.intrinsics,
                samples: &other.samples,
                moves: Moves::Planes { principal_from_secondary },
                planes_of: PlanesOf::Camera,
            },
        ]
    };
    let mut views: Vec<View> = std::iter::once(0).chain(helpers.iter().copied()).flat_map(views_with).collect();
    views.extend(robot.and_then(|r| r.view(rig, k)));
    let principal_mask = &principal_surface.mask;
    let reg = register(&views, options);
    let correction =
        PoseCorrection::from_principal_frame(&principal.world_from_camera, &camera.world_from_camera, &reg.correction);
    let residual = |p| residual_image(principal, &frame.cameras[0], principal_mask, camera, &frame.cameras[k], mask, p);
    let residual_before = residual(&principal_from_secondary);
    let residual_after = residual(&reg.correction.compose(&principal_from_secondary));

    let (axis, angle) = correction.axis_angle();
    // The secondary camera centre in the principal frame, at the corrected pose.
    let (centre, u) = in_thresholds(&reg.correction, principal_from_secondary.translation, options);
    let seen = observability(&reg, centre, u, options);
    let estimate = Estimate { rotation_deg: angle.to_degrees(), translation_m: correction.translation.length() };
    let (verdict, reason) = judge(&reg, &seen, &estimate, principal.world_from_camera.rotation, options, points.len());
    let name = &camera.name;
    CameraCheck {
        camera: k,
        name: name.clone(),
        verdict,
        reason: if helpers.is_empty() {
            format!("`{name}`: {reason}")
        } else {
            let names: Vec<String> = helpers.iter().map(|&j| format!("`{}`", rig.cameras[j].name)).collect();
            format!("`{name}`, with the views of {}, which passed: {reason}", names.join(", "))
        },
        rotation_error_deg: estimate.rotation_deg,
        rotation_axis: axis.to_array(),
        translation_error_m: estimate.translation_m,
        translation: correction.translation.to_array(),
        overlap: if points.is_empty() { 0.0 } else { reg.inliers as f64 / points.len() as f64 },
        overlap_points: reg.inliers,
        sampled_points: points.len(),
        residual_before_m: reg.residual_before_m,
        residual_after_m: reg.residual_after_m,
        determined: seen.all_determined,
        uncertainty: options.confidence_sigmas * seen.worst_sigma,
        rotation_sigma_deg: seen.rotation_sigma.to_degrees(),
        translation_sigma_m: seen.translation_sigma,
        iterations: reg.iterations,
        correction,
        residual_before,
        residual_after,
    }
}

/// The estimated error's size.
struct Estimate {
    rotation_deg: f64,
    translation_m: f64,
}

fn judge(
    reg: &Registration,
    seen: &Observability,
    estimate: &Estimate,
    world_from_principal: DMat3,
    options: &CalibrationOptions,
    sampled: usize,
) -> (Verdict, String) {
    let o = options;
    if reg.inliers + reg.robot_inliers < o.min_overlap_points {
        return (
            Verdict::Undecided,
            format!(
                "only {} of {sampled} sampled surface pixels match the principal camera's surface{} (at least {} \
                 needed): the cameras share too little view to say.",
                reg.inliers,
                if reg.robot_inliers > 0 { format!(", and {} the robot's", reg.robot_inliers) } else { String::new() },
                o.min_overlap_points
            ),
        );
    }
    let numbers = format!(
        "estimated error {:.2}° and {:.1} mm (σ {:.2}°, {:.1} mm) over {} matched pixels, median residual {:.1} mm \
         before and {:.1} mm after correction{} (passes up to {}° and {} mm)",
        estimate.rotation_deg,
        estimate.translation_m * 1e3,
        seen.rotation_sigma.to_degrees(),
        seen.translation_sigma * 1e3,
        reg.inliers,
        reg.residual_before_m * 1e3,
        reg.residual_after_m * 1e3,
        if reg.robot_inliers > 0 {
            format!(", and {} pixels matched on the robot", reg.robot_inliers)
        } else {
            String::new()
        },
        o.max_rotation_deg,
        o.max_translation_m * 1e3
    );
    // A correction that explains the samples no better than the rig's pose (by the robust cost,
    // which also charges samples left unmatched or in the principal camera's free space) is the
    // fit drifting along what the view leaves nearly free, not evidence of an error: a true
    // facing camera, rendered without noise, was so failed at 1.2° and 63 mm (BENCHMARKS.md,
    // sixteenth session).
    let unexplained = reg.cost_corrected >= reg.cost_at_rig;
    let not_explained = || {
        (
            Verdict::Undecided,
            format!(
                "the correction found explains the samples no better than the rig's pose (robust cost {:.0} against \
                 {:.0} at the rig's pose), so the shared view does not settle it: {numbers}.",
                reg.cost_corrected, reg.cost_at_rig
            ),
        )
    };
    if !seen.all_determined {
        // Each determined direction has `confidence_sigmas σ ≤ 1` threshold: beyond 2 thresholds
        // the error exceeds its threshold by more than that.
        if reg.converged && (seen.determined_rotation > 2.0 || seen.determined_translation > 2.0) {
            if unexplained {
                return not_explained();
            }
            return (
                Verdict::Failed,
                format!(
                    "pose is off in the directions the shared view determines ({:.1} and {:.1} times the rotation and \
                     translation thresholds there): {numbers}.",
                    seen.determined_rotation, seen.determined_translation
                ),
            );
        }
        let v = seen.worst_direction;
        let (rotation, translation) = (DVec3::new(v[0], v[1], v[2]), DVec3::new(v[3], v[4], v[5]));
        let direction = if rotation.length() > translation.length() {
            let a = world_from_principal * rotation.normalize();
            format!("the rotation about ({:+.2}, {:+.2}, {:+.2})", a.x, a.y, a.z)
        } else {
            let a = world_from_principal * translation.normalize();
            format!("the translation along ({:+.2}, {:+.2}, {:+.2})", a.x, a.y, a.z)
        };
        return (
            Verdict::Undecided,
            format!(
                "the shared view does not constrain {direction} (world frame): {}σ there is {:.1} times its threshold, \
                 as when only one plane is seen; the directions it does constrain agree within the thresholds.",
                o.confidence_sigmas,
                o.confidence_sigmas * seen.worst_sigma
            ),
        );
    }
    if !reg.converged {
        return (Verdict::Undecided, format!("the registration did not converge in {} iterations.", o.max_iterations));
    }
    let c = o.confidence_sigmas;
    let rotation_sigma_deg = seen.rotation_sigma.to_degrees();
    if estimate.rotation_deg > o.max_rotation_deg + c * rotation_sigma_deg
        || estimate.translation_m > o.max_translation_m + c * seen.translation_sigma
    {
        if unexplained { not_explained() } else { (Verdict::Failed, format!("pose is off: {numbers}.")) }
    } else if estimate.rotation_deg <= o.max_rotation_deg && estimate.translation_m <= o.max_translation_m {
        (Verdict::Passed, format!("agrees with the principal camera: {numbers}."))
    } else {
        (
            Verdict::Undecided,
            format!("the estimate is beyond a threshold by less than its {c}σ uncertainty: {numbers}."),
        )
    }
}
