//! Point-to-plane ICP of a secondary camera's points onto the principal camera's surface, and of
//! the principal camera's points onto the secondary's (symmetric: each direction has its own
//! camera's noise, and the two together determined a horizontal shift that one alone left at
//! 4σ = 1.1 thresholds on a randomized cell).
//!
//! **Model.** A secondary sample `p` (principal camera frame, where the rig's poses put it) and
//! the principal plane `(m, n)` of the pixel it projects into (eqs. 1-2, pixel centres at
//! integers) give the residual `r = n · (C p − m)` (metres), with `C` the correction sought: the
//! rigid motion, in the principal camera frame, that takes the rig's `principal_from_secondary`
//! to the true one; the reverse [`View`] matches a principal sample `m` against the secondary
//! plane `(a, n)` it projects into at `C ∘ principal_from_secondary`, `r = n · (m − a)` with the
//! plane moved, so its Jacobian is the forward one's negative at `(m, n)`. Projective data association (the pixel `p` falls in, as in KinectFusion) is
//! exact for the point-to-plane distance whatever the in-plane offset, and costs one projection.
//!
//! **Step.** Linearising `C ← exp(ξ) C` about the samples' centroid `c`, with the twist
//! `ξ = (ω L, v)` (rotation scaled by the samples' RMS spread `L`, weighted by `1/σ²`, so that
//! all six components are displacements in metres): `r(ξ) ≈ r + Jᵀ ξ`, `J = (((p − c) × n) / L, n)`. Gauss-Newton solves
//! `(Σ wᵢ Jᵢ Jᵢᵀ) ξ = −Σ wᵢ Jᵢ rᵢ` with `wᵢ = ψ(rᵢ / gᵢ) / σᵢ²`: `σᵢ² = σ(z_s)² + σ_plane²` the
//! noise-aware variance, `ψ(u) = (1 − u²)²` Tukey's biweight, and `gᵢ` the correspondence gate.
//! Samples beyond their gate take no part.
//!
//! **Which pairs.** A pair counts only when the two cameras' own plane fits agree on the normal
//! within [`CalibrationOptions::max_normal_angle_deg`]: where the principal camera sees an
//! occluder's face and the secondary the floor or wall behind it, the normals differ, and the
//! pairs near the occluder's foot, whose residual is small but one-sided, are left out.
//!
//! **Why robust and gated.** Where one camera sees a surface that something hides from the other
//! (a person, a box), the secondary point lies behind the principal surface by the occluder's
//! distance: such residuals are large and one-sided, and a least-squares fit would follow them.
//! The gate starts at [`CalibrationOptions::initial_gate_m`], wide enough for the pose errors
//! the check must measure, and shrinks by [`CalibrationOptions::gate_shrink`] per iteration down
//! to [`CalibrationOptions::final_gate_sigmas`] `σᵢ` (at most
//! [`CalibrationOptions::max_final_gate_m`]): once the pose is nearly right only
//! surfaces both cameras see stay inside. The biweight makes the solution a smooth function of
//! the samples at the gate's edge.
//!
//! **Why it finds the pose.** At the true pose a pair on a surface both cameras see has a
//! zero-mean residual (depth noise along the secondary ray, the plane's own error), so the
//! weighted objective is least there; an occluded pair's residual is large and falls outside the
//! final gate. Starting at the rig's pose, within the first gate of the truth, each step solves
//! the linearised problem exactly, and the shrinking gate drops the occluded pairs as the pose
//! improves. Each sample is its own camera's fitted point, not the raw measurement: a noisy
//! point meets a curved principal surface's local plane slightly outside on average, a bias that
//! the weakest direction amplified to 1-3 cm on cells with people.
//!
//! **Two starts, and the free space.** The shrinking gate can also find a wrong pose: on a view
//! dominated by the floor, sliding the samples along it (a turn about the vertical and a shift)
//! moves floor the principal camera cannot see onto floor it sees, and the match count grows
//! while the boxes and people stop matching. On the randomized cells a true rig was so reported
//! 11° and 25 cm off, and a small overlap walked 89° away. So each step stays within the gate (a
//! trust region), a run whose correction moves the samples by more than the initial gate is
//! dropped (the association cannot follow that far from the rig's pose: it has fitted something
//! else), and a second run starts at the final gate, which stays at a pose the data already fit.
//! The run kept is the one with the lower [`robust_cost`] over all samples, which charges a
//! sample left in the space the principal camera sees through ten times one hidden behind its
//! surface: the slid pose put 3 600 samples there, the true one none; where the two runs end
//! within the final gate of each other and only one converged, that one (the same least, reached
//! slowly by the other). At the final gate a step that undoes the last is halved (the
//! association flipping between two sets of samples).
//!
//! **The robot.** A [`View`] may match a camera's samples against the robot's body rendered at
//! the rig's pose for that camera ([`PlanesOf::Robot`]): exact planes, so the normal test against
//! the sample's (noisy) normal is skipped, and a sample in front of the rendering costs what a
//! hidden one does (a person before the robot says nothing about the pose).
//!
//! **Observability.** A direction of `ξ` that the shared view does not constrain (a single plane
//! leaves three) has no information in `A`; the solve is a pseudo-inverse that leaves it
//! unchanged, and [`super::observability`] reports it to the verdict.

use glam::{DMat3, DVec3};

use crate::camera::{Intrinsics, Pose, pixel_index};

use super::eigen::symmetric_eigen;
use super::options::CalibrationOptions;
use super::surface::{LocalPlane, Sample, SurfacePlanes};

/// A 6-vector `(ω L, v)`.
pub type Twist = [f64; 6];
/// A symmetric 6×6 matrix, row-major.
pub type Mat6 = [[f64; 6]; 6];

/// The outcome of one registration.
#[derive(Clone, Debug, PartialEq)]
pub struct Registration {
    /// The correction `C` (principal camera frame): the true `principal_from_secondary` is
    /// estimated as `C ∘ principal_from_secondary`.
    pub correction: Pose,
    /// The secondary camera's samples (the first view) within their final gate at the final pose.
    pub inliers: usize,
    /// The samples of the [`PlanesOf::Robot`] views within their final gate at the final pose.
    pub robot_inliers: usize,
    /// Gauss-Newton iterations run.
    pub iterations: usize,
    /// Whether the last step moved every sample by less than [`CONVERGED_M`] with the gate at its
    /// floor.
    pub converged: bool,
    /// Median `|r|` over the samples within the initial gate, at the rig's pose and at the
    /// corrected one (metres; NaN when none).
    pub residual_before_m: f64,
    pub residual_after_m: f64,
    /// The normal matrix `A` at the final pose, and the part of it that noise in the normals
    /// alone would give ([`NormalEquations::noise`]).
    pub information: Mat6,
    pub normal_noise: Mat6,
    /// The twist's rotation scale `L` and linearisation centre `c` (principal frame, metres).
    pub scale_m: f64,
    pub centre: DVec3,
    /// `Σ wᵢ rᵢ² / (n − 6)` over the `n` samples of all views within their final gate, at the
    /// final pose: 1 when the noise model holds.
    pub chi2_per_dof: f64,
    /// [`robust_cost`] of every sample at the final gate, at the rig's pose and at the corrected
    /// one.
    pub cost_at_rig: f64,
    pub cost_corrected: f64,
}

/// A step below this displacement (metres, at distance `L` from the centre) ends the iteration.
pub const CONVERGED_M: f64 = 5e-4;

/// One direction of the registration: samples of one camera (principal frame) matched against
/// another camera's planes.
#[derive(Clone, Copy)]
pub struct View<'a> {
    /// The planes matched against, in their own camera's frame, and that camera's intrinsics.
    pub surface: &'a SurfacePlanes,
    pub intrinsics: &'a Intrinsics,
    /// The samples (principal camera frame).
    pub samples: &'a [Sample],
    /// Which side the correction moves.
    pub moves: Moves,
    /// What the planes are: a camera's measurement, or the robot's body rendered from its model.
    pub planes_of: PlanesOf,
}

/// What a [`View`]'s planes describe.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlanesOf {
    /// Another camera's measured surface: a sample in front of it lies in space that camera saw
    /// through.
    Camera,
    /// The robot's body rendered at the rig's pose for the checked camera: it shows where the
    /// robot is, nothing about what lies in front of it.
    Robot,
}

/// What the correction `C` moves in a [`View`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Moves {
    /// The samples (the checked camera's), matched against planes of a camera at
    /// `principal_from_surface` (the rig's; identity for the principal camera).
    Samples { principal_from_surface: Pose },
    /// The planes (the checked camera's, at `C ∘ principal_from_secondary`, the rig's pose),
    /// against another camera's samples.
    Planes { principal_from_secondary: Pose },
}

impl View<'_> {
    /// At `correction`: the pose from the samples' frame to the planes' camera frame, and from
    /// that frame to the principal one.
    fn frames(&self, correction: &Pose) -> (Pose, Pose) {
        match self.moves {
            Moves::Samples { principal_from_surface } => {
                (principal_from_surface.inverse().compose(correction), principal_from_surface)
            }
            Moves::Planes { principal_from_secondary } => {
                let secondary = correction.compose(&principal_from_secondary);
                (secondary.inverse(), secondary)
            }
        }
    }

    /// `+1` when the correction moves the samples, `−1` when it moves the planes.
    fn sign(&self) -> f64 {
        match self.moves {
            Moves::Samples { .. } => 1.0,
            Moves::Planes { .. } => -1.0,
        }
    }
}

/// A sample against the plane of the pixel it falls in.
struct Correspondence<'a> {
    plane: &'a LocalPlane,
    /// `n · (q − m)` in the planes' frame: positive toward their camera (metres).
    r: f64,
    /// Its standard deviation (metres).
    sigma: f64,
    /// Whether the sample's own normal agrees with the plane's.
    agrees: bool,
}

/// `sample` at `frames` ([`View::frames`]) against the plane of the pixel it projects into.
fn correspond<'a>(
    view: &View<'a>,
    surface_from_sample: &Pose,
    options: &CalibrationOptions,
    sample: &Sample,
) -> Option<Correspondence<'a>> {
    let p = surface_from_sample.transform_point(sample.point);
    if !(p.z > 0.0) {
        return None;
    }
    let q = view.intrinsics.depth_point_from_camera(p);
    let (x, y) = (pixel_index(q.px), pixel_index(q.py));
    if x < 0 || y < 0 || x >= view.surface.width as i64 || y >= view.surface.height as i64 {
        return None;
    }
    let plane = view.surface.plane(x as usize, y as usize)?;
    // A rendered body's normals are exact and what lies in front of or behind it is gated out;
    // a measured sample's normal on a link a few centimetres across is mostly noise at 3 m.
    let agrees = view.planes_of == PlanesOf::Robot
        || (surface_from_sample.rotation * sample.normal).dot(plane.normal) >= options.min_normal_cosine();
    Some(Correspondence {
        plane,
        r: plane.normal.dot(p - plane.point),
        sigma: (sample.sigma * sample.sigma + plane.sigma * plane.sigma).sqrt(),
        agrees,
    })
}

/// Tukey's biweight `(1 − u²)²` for `|u| < 1`, else 0.
fn biweight(u: f64) -> f64 {
    if u.abs() < 1.0 { (1.0 - u * u) * (1.0 - u * u) } else { 0.0 }
}

/// The gate of a sample with noise `sigma` at iteration gate `gate_m`.
fn gate(gate_m: f64, sigma: f64, options: &CalibrationOptions) -> f64 {
    gate_m.max((options.final_gate_sigmas * sigma).min(options.max_final_gate_m))
}

/// The normal equations at one pose.
struct NormalEquations {
    /// `A = Σ wᵢ Jᵢ Jᵢᵀ`.
    a: Mat6,
    /// `Σ wᵢ Jᵢ rᵢ`.
    b: Twist,
    /// The part of `A` that the normals' noise alone contributes, in expectation:
    /// `Σ wᵢ Gᵢ Σₙᵢ Gᵢᵀ`, with `Gᵢ = ([(p − c) / L]ₓ; I)` the Jacobian's derivative by the normal
    /// (`Jᵢ = Gᵢ nᵢ`) and `Σₙᵢ` the normal's covariance from its plane fit.
    noise: Mat6,
    /// `Σ wᵢ rᵢ²`.
    chi2: f64,
    /// Samples within their gate: of the first view, of the robot views, and of all.
    inliers: usize,
    robot_inliers: usize,
    all_inliers: usize,
}

/// What one registration matches: its views (the first the secondary camera's samples onto the
/// principal planes, the one the report's overlap and residuals describe).
#[derive(Clone, Copy)]
struct Problem<'a> {
    views: &'a [View<'a>],
    options: &'a CalibrationOptions,
}

/// The normal equations at `correction` with the iteration gate `gate_m`, linearised about
/// `centre` with rotation scale `scale_m`; the normals' noise part only `with_noise` (the
/// observability needs it at the final pose, the steps never).
fn normal_equations(
    problem: &Problem,
    correction: &Pose,
    gate_m: f64,
    centre: DVec3,
    scale_m: f64,
    with_noise: bool,
) -> NormalEquations {
    let options = problem.options;
    let mut e = NormalEquations {
        a: [[0.0; 6]; 6],
        b: [0.0; 6],
        noise: [[0.0; 6]; 6],
        chi2: 0.0,
        inliers: 0,
        robot_inliers: 0,
        all_inliers: 0,
    };
    for (v, view) in problem.views.iter().enumerate() {
        let (surface_from_sample, principal_from_surface) = view.frames(correction);
        let rotation = principal_from_surface.rotation;
        for s in view.samples {
            let Some(c) = correspond(view, &surface_from_sample, options, s) else { continue };
            let g = gate(gate_m, c.sigma, options);
            let w = if c.agrees { biweight(c.r / g) / (c.sigma * c.sigma) } else { 0.0 };
            if w == 0.0 {
                continue;
            }
            e.all_inliers += 1;
            if v == 0 {
                e.inliers += 1;
            }
            if view.planes_of == PlanesOf::Robot {
                e.robot_inliers += 1;
            }
            // The point on the plane and the plane's normal, principal frame: the sample itself
            // where the planes move (the offset along the normal drops out of the cross product).
            let p = match view.moves {
                Moves::Samples { .. } => correction.transform_point(s.point),
                Moves::Planes { .. } => s.point,
            };
            let n = rotation * c.plane.normal;
            let arm = (p - centre) / scale_m;
            let m = arm.cross(n) * view.sign();
            let n_signed = n * view.sign();
            let j = [m.x, m.y, m.z, n_signed.x, n_signed.y, n_signed.z];
            for i in 0..6 {
                for k in 0..6 {
                    e.a[i][k] += w * j[i] * j[k];
                }
                e.b[i] += w * j[i] * c.r;
            }
            e.chi2 += w * c.r * c.r;
            if with_noise {
                // G Σₙ Gᵀ for G = ([a]ₓ; I), a = (p − c) / L, in blocks (the sign squares away).
                let cross = DMat3::from_cols(
                    DVec3::new(0.0, arm.z, -arm.y),
                    DVec3::new(-arm.z, 0.0, arm.x),
                    DVec3::new(arm.y, -arm.x, 0.0),
                );
                let cov = rotation * c.plane.normal_covariance * rotation.transpose();
                let (rr, rt) = (cross * cov * cross.transpose(), cross * cov);
                for i in 0..6 {
                    for k in 0..6 {
                        e.noise[i][k] += w * match (i < 3, k < 3) {
                            (true, true) => rr.col(k)[i],
                            (true, false) => rt.col(k - 3)[i],
                            (false, true) => rt.col(i - 3)[k],
                            (false, false) => cov.col(k - 3)[i - 3],
                        };
                    }
                }
            }
        }
    }
    e
}

/// `x = −A⁺ b`, the pseudo-inverse leaving out directions with no information to rounding
/// error (below `1e-12` of the largest eigenvalue): a step there would be noise.
fn solve(e: &NormalEquations) -> Twist {
    let (values, vectors) = symmetric_eigen(e.a);
    let largest = values[5];
    let mut x = [0.0; 6];
    if !(largest > 0.0) {
        return x;
    }
    for k in 0..6 {
        if values[k] < 1e-12 * largest {
            continue;
        }
        let along: f64 = (0..6).map(|i| vectors[i][k] * e.b[i]).sum::<f64>() / values[k];
        for (xi, row) in x.iter_mut().zip(&vectors) {
            *xi -= along * row[k];
        }
    }
    x
}

/// The rigid motion `p ↦ c + exp(ω) (p − c) + v` of the twist `ξ = (ω L, v)`.
pub fn twist_pose(xi: &Twist, centre: DVec3, scale_m: f64) -> Pose {
    let omega = DVec3::new(xi[0], xi[1], xi[2]) / scale_m;
    let angle = omega.length();
    let rotation = if angle > 0.0 { DMat3::from_axis_angle(omega / angle, angle) } else { DMat3::IDENTITY };
    let v = DVec3::new(xi[3], xi[4], xi[5]);
    Pose { rotation, translation: centre - rotation * centre + v }
}

/// Median `|r|` over the first view's samples within the initial gate at `correction`.
fn median_abs_residual(problem: &Problem, correction: &Pose) -> f64 {
    let gate_m = problem.options.initial_gate_m;
    let view = &problem.views[0];
    let (surface_from_sample, _) = view.frames(correction);
    let mut v: Vec<f64> = view
        .samples
        .iter()
        .filter_map(|s| correspond(view, &surface_from_sample, problem.options, s))
        .filter(|c| c.agrees)
        .map(|c| c.r.abs())
        .filter(|r| *r <= gate_m)
        .collect();
    if v.is_empty() {
        return f64::NAN;
    }
    let mid = v.len() / 2;
    *v.select_nth_unstable_by(mid, f64::total_cmp).1
}

/// Gauss-Newton from the rig's pose with the iteration gate starting at `start_gate` and
/// shrinking to `floor_gate`: the correction, the iterations run, and whether it converged;
/// `None` when the correction leaves the range the association can follow (it moves the samples
/// by more than [`CalibrationOptions::initial_gate_m`]): then it has found another fit of part of
/// the samples (floor slid onto floor), not the rig's pose corrected.
fn iterate(
    problem: &Problem,
    centre: DVec3,
    scale_m: f64,
    start_gate: f64,
    floor_gate: f64,
) -> Option<(Pose, usize, bool)> {
    let options = problem.options;
    let mut correction = Pose::IDENTITY;
    let mut gate_m = start_gate;
    let mut iterations = 0;
    let (mut last, mut last_step, mut damping) = ([0.0; 6], 0.0, 1.0);
    while iterations < options.max_iterations {
        iterations += 1;
        // The linearisation centre moves with the samples it stands for.
        let moved_centre = correction.transform_point(centre);
        let e = normal_equations(problem, &correction, gate_m, moved_centre, scale_m, false);
        if e.all_inliers < 6 {
            break;
        }
        let mut xi = solve(&e);
        // A trust region: no step moves the samples by more than the gate within which their
        // correspondences mean anything. Without it a weakly determined direction can take a step
        // of metres on a small overlap and land the samples on other surfaces.
        let mut step = xi.iter().map(|x| x * x).sum::<f64>().sqrt();
        if step > gate_m {
            xi = xi.map(|x| x * gate_m / step);
            step = gate_m;
        }
        // At the final gate, a step that undoes the last one is the association flipping
        // between two sets of samples (seen on a 4 % overlap: a millimetre back and forth for 40
        // iterations); the least lies between them, so such steps are halved, each time again.
        // (While the gate shrinks, the objective changes between steps and a reversal is not that.)
        let reverses = gate_m <= floor_gate && (0..6).map(|i| xi[i] * last[i]).sum::<f64>() < -0.5 * step * last_step;
        if reverses {
            damping *= 0.5;
        }
        xi = xi.map(|x| x * damping);
        step *= damping;
        (last, last_step) = (xi, step);
        correction = twist_pose(&xi, moved_centre, scale_m).compose(&correction);
        if displacement(&correction, centre, scale_m) > options.initial_gate_m {
            return None;
        }
        if gate_m <= floor_gate && step < CONVERGED_M {
            return Some((correction, iterations, true));
        }
        gate_m = (gate_m * options.gate_shrink).max(floor_gate);
    }
    Some((correction, iterations, false))
}

/// How far `correction` moves the samples at most, about: the centre's displacement plus the
/// rotation angle times the samples' spread (metres).
fn displacement(correction: &Pose, centre: DVec3, scale_m: f64) -> f64 {
    let angle = glam::DQuat::from_mat3(&correction.rotation).to_axis_angle().1;
    (correction.transform_point(centre) - centre).length() + angle.abs() * scale_m
}

/// What a sample in the principal camera's free space costs the pose, against 1 for one
/// hidden behind the principal surface. The principal camera saw through that point, so the
/// pose contradicts it; at the true pose only motion between the cameras' exposures does that
/// (18 of 195 000 samples on the test cells), at a pose the wide gate wandered to thousands did
/// (3 600 of 215 000 on a view of the floor and a person, which the wide pose matched in 10 000
/// more samples by sliding hidden floor onto seen floor). Any weight from 3 to several hundred
/// picked the true pose there; 10 is the likelihood ratio of a rare event, e^-10 against 1.
const FREE_SPACE_COST: f64 = 10.0;

/// A sample counts as in the principal camera's free space this many gates in front of its
/// surface (along the principal normal): beyond the noise and a plane's curvature error.
const FREE_SPACE_GATES: f64 = 3.0;

/// How well `correction` explains every sample, lower is better: the biweight's loss
/// `1 − (1 − u²)³` of a matched sample (`u = r / g`, gate `g` at iteration gate `gate_m`), 1 for
/// a sample beyond its gate behind the principal surface or without a correspondence (what the
/// principal camera cannot see), [`FREE_SPACE_COST`] for one in front of it. Every sample counts,
/// so poses compare.
fn robust_cost(problem: &Problem, correction: &Pose, gate_m: f64) -> f64 {
    let options = problem.options;
    let mut cost = 0.0;
    for view in problem.views {
        let (surface_from_sample, _) = view.frames(correction);
        for s in view.samples {
            cost += match correspond(view, &surface_from_sample, options, s) {
                None => 1.0,
                Some(c) => {
                    let u = c.r / gate(gate_m, c.sigma, options);
                    if c.agrees && u.abs() < 1.0 {
                        1.0 - (1.0 - u * u).powi(3)
                    } else if u > FREE_SPACE_GATES && view.planes_of == PlanesOf::Camera {
                        FREE_SPACE_COST
                    } else {
                        1.0
                    }
                }
            };
        }
    }
    cost
}

/// Registers the checked camera of `views` from the rig's pose: `views[0]` is its samples onto
/// the principal planes (the report's overlap and residuals), the rest add their evidence (the
/// principal's samples onto its planes, the views of the secondaries that passed, its view of the
/// robot).
pub fn register(views: &[View], options: &CalibrationOptions) -> Registration {
    let problem = Problem { views, options };
    let all = || views.iter().flat_map(|v| v.samples);
    // Weighted by 1/σ² like the fit, so that far, noisy points do not set the scale.
    let weight = |s: &Sample| 1.0 / (s.sigma * s.sigma);
    let total = all().map(weight).sum::<f64>().max(f64::MIN_POSITIVE);
    let centre = all().map(|s| s.point * weight(s)).sum::<DVec3>() / total;
    let spread = (all().map(|s| (s.point - centre).length_squared() * weight(s)).sum::<f64>() / total).sqrt();
    let scale_m = if spread > 1e-3 { spread } else { 1.0 };
    // Below every sample's own gate (`final_gate_sigmas σ`, σ at least the noise floor), the
    // iteration gate no longer matters.
    let floor_gate = options.final_gate_sigmas * options.noise_floor_m;
    // Two starts at the rig's pose: the shrinking gate, which finds errors of centimetres and
    // degrees, and the final gate alone, which stays at a pose the data already fit. On a small
    // or symmetric overlap the wide gate's first steps can follow occluders to another pose that
    // fits a part of the samples; the one whose pose fits more of them wins.
    let wide = iterate(&problem, centre, scale_m, options.initial_gate_m, floor_gate);
    let local = iterate(&problem, centre, scale_m, floor_gate, floor_gate);
    // Each run with its robust cost, computed once: it chooses, and the verdict compares it with
    // the rig's pose.
    let cost = |run: Option<(Pose, usize, bool)>| run.map(|r| (robust_cost(&problem, &r.0, floor_gate), r));
    let ((cost_corrected, (correction, iterations, converged)), cost_at_rig) = match (cost(wide), cost(local)) {
        (Some(w), Some(l)) => {
            let (best, other) = if l.0 < w.0 { (l, w) } else { (w, l) };
            // Two runs that end within the final gate of each other found the same least; where
            // only one of them converged (the final gate alone creeps toward a pose degrees
            // away, 40 iterations on the bundled rig turned 2°), it is the one that says so.
            let same = displacement(&other.1.0.inverse().compose(&best.1.0), centre, scale_m) < floor_gate;
            let kept = if !best.1.2 && other.1.2 && same { other } else { best };
            (kept, robust_cost(&problem, &Pose::IDENTITY, floor_gate))
        }
        (Some(run), None) | (None, Some(run)) => (run, robust_cost(&problem, &Pose::IDENTITY, floor_gate)),
        (None, None) => {
            let at_rig = robust_cost(&problem, &Pose::IDENTITY, floor_gate);
            ((at_rig, (Pose::IDENTITY, options.max_iterations, false)), at_rig)
        }
    };
    let moved_centre = correction.transform_point(centre);
    let e = normal_equations(&problem, &correction, floor_gate, moved_centre, scale_m, true);
    Registration {
        correction,
        inliers: e.inliers,
        robot_inliers: e.robot_inliers,
        iterations,
        converged,
        residual_before_m: median_abs_residual(&problem, &Pose::IDENTITY),
        residual_after_m: median_abs_residual(&problem, &correction),
        information: e.a,
        normal_noise: e.noise,
        scale_m,
        centre: moved_centre,
        chi2_per_dof: if e.all_inliers > 6 { e.chi2 / (e.all_inliers - 6) as f64 } else { f64::NAN },
        cost_at_rig,
        cost_corrected,
    }
}
