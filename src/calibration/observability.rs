//! How well the shared view determines each direction of the pose correction.
//!
//! The registration's normal matrix `A` is the information on the twist `ξ`. In the units the
//! verdict judges, `u = (ω / θ_max, Δ / t_max)` (the rotation and the camera-centre displacement
//! over their thresholds), `ξ = K u` with `K = (L θ_max I, 0; θ_max [s − c]ₓ, t_max I)` (`s` the
//! camera centre, `c` the linearisation centre, `L` the rotation scale, principal frame, from
//! `Δ = ω × (s − c) + v`), so the information on `u` is `Kᵀ A K` and its covariance
//! `ŝ² (Kᵀ A K)⁻¹`, `ŝ² = max(χ²/dof, 1)`.
//!
//! Noisy normals make `A` look better than the geometry is: a plane seen alone constrains three
//! directions, but the scatter of its fitted normals adds information to the other three that
//! only says which way the noise leaned. [`Registration::normal_noise`] is that part's
//! expectation; it is subtracted [`NOISE_MARGIN`] times over before judging, so that a plane
//! leaves its three directions with no information instead of a little.

use glam::DVec3;

use super::eigen::symmetric_eigen;
use super::icp::{Mat6, Registration};
use super::options::CalibrationOptions;

/// How many times the normals' expected noise information is subtracted: twice, a margin for
/// the slope-variance model (it ignores the correlation of neighbouring windows' noise).
pub const NOISE_MARGIN: f64 = 1.5;

/// Uncertainty of the estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observability {
    /// Standard deviation of the worst-determined direction, in units of the thresholds
    /// (infinite when a direction has no information).
    pub worst_sigma: f64,
    /// That direction in `u` (rotation part, camera-centre part; principal frame, unit).
    pub worst_direction: [f64; 6],
    /// Whether every direction is determined (`confidence_sigmas σ ≤ 1` threshold).
    pub all_determined: bool,
    /// Standard deviations of the rotation (radians) and camera centre (metres) over the
    /// determined directions.
    pub rotation_sigma: f64,
    pub translation_sigma: f64,
    /// The estimate projected on the determined directions: its rotation and camera-centre
    /// parts over their thresholds. Above 1, what the view does determine already shows an
    /// error beyond a threshold, whatever the other directions hold.
    pub determined_rotation: f64,
    pub determined_translation: f64,
}

/// The uncertainty of `reg`'s estimate `u` (rotation vector over `θ_max`, camera-centre
/// displacement over `t_max`, principal frame) for the camera centred at `camera_centre`
/// (principal frame, corrected).
pub fn observability(
    reg: &Registration,
    camera_centre: DVec3,
    u: [f64; 6],
    options: &CalibrationOptions,
) -> Observability {
    let theta = options.max_rotation_deg.to_radians();
    let t = options.max_translation_m;
    let arm = camera_centre - reg.centre;
    let cross = [[0.0, -arm.z, arm.y], [arm.z, 0.0, -arm.x], [-arm.y, arm.x, 0.0]];
    let mut k: Mat6 = [[0.0; 6]; 6];
    for i in 0..3 {
        k[i][i] = reg.scale_m * theta;
        k[i + 3][i + 3] = t;
        for j in 0..3 {
            k[i + 3][j] = theta * cross[i][j];
        }
    }
    let a: Mat6 =
        std::array::from_fn(|i| std::array::from_fn(|j| reg.information[i][j] - NOISE_MARGIN * reg.normal_noise[i][j]));
    // Kᵀ A K.
    let ak: Mat6 = std::array::from_fn(|i| std::array::from_fn(|j| (0..6).map(|m| a[i][m] * k[m][j]).sum()));
    let info: Mat6 = std::array::from_fn(|i| std::array::from_fn(|j| (0..6).map(|m| k[m][i] * ak[m][j]).sum()));
    let (values, vectors) = symmetric_eigen(info);
    let s2 = if reg.chi2_per_dof.is_finite() { reg.chi2_per_dof.max(1.0) } else { 1.0 };
    let worst_sigma = if values[0] > 0.0 { (s2 / values[0]).sqrt() } else { f64::INFINITY };
    let (mut rotation, mut translation) = (0.0, 0.0);
    let mut projected = [0.0; 6];
    for (kk, &value) in values.iter().enumerate() {
        // Determined: confidence_sigmas σ = c sqrt(s² / λ) ≤ 1.
        if !(value > 0.0 && options.confidence_sigmas * (s2 / value).sqrt() <= 1.0) {
            continue;
        }
        let v: [f64; 6] = std::array::from_fn(|i| vectors[i][kk]);
        rotation += s2 / value * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        translation += s2 / value * (v[3] * v[3] + v[4] * v[4] + v[5] * v[5]);
        let along: f64 = (0..6).map(|i| v[i] * u[i]).sum();
        for (p, vi) in projected.iter_mut().zip(v) {
            *p += along * vi;
        }
    }
    let norm = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>().sqrt();
    Observability {
        worst_sigma,
        worst_direction: std::array::from_fn(|i| vectors[i][0]),
        all_determined: options.confidence_sigmas * worst_sigma <= 1.0,
        rotation_sigma: theta * rotation.sqrt(),
        translation_sigma: t * translation.sqrt(),
        determined_rotation: norm(&projected[..3]),
        determined_translation: norm(&projected[3..]),
    }
}
