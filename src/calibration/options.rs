//! The check's settings, each default with where it comes from.

use super::error::CalibrationError;

/// Settings of the calibration check.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct CalibrationOptions {
    /// The largest rotation error of a passed camera (degrees). Default 0.5°: at the 3 m a cell
    /// camera sees its centre from, 0.5° moves a surface by 2.6 cm, two 1 cm depth cells
    /// (the bundled grid's `Δd`) and about twice the Kinect noise there; the issue asks for it.
    pub max_rotation_deg: f64,
    /// The largest camera-centre error of a passed camera (metres). Default 1 cm: one depth cell
    /// of the bundled grid; the issue asks for it.
    pub max_translation_m: f64,
    /// `k` of the depth noise `σ(z) = k z²` (metres per metre²). Default `1.5e-3`, a Kinect v1
    /// (Khoshelham & Elberink 2012; [`crate::scene::NoiseModel::kinect`]).
    pub noise_per_m2: f64,
    /// The noise floor (metres), added in quadrature. Default 1 mm: the step of 16-bit
    /// millimetre depth images.
    pub noise_floor_m: f64,
    /// The first correspondence gate (metres). Default 0.3 m: above the largest surface
    /// displacement of the errors the check is meant to measure (2° at 4 m is 0.14 m, plus 5 cm),
    /// below the depth gap behind most occluders (a person before a wall or table).
    pub initial_gate_m: f64,
    /// Factor by which the gate shrinks per iteration. Default 0.7: from 0.3 m to the noise
    /// floor in 12 iterations, each small enough for projective association to follow.
    pub gate_shrink: f64,
    /// The final gate in standard deviations of a sample's noise. Default 4: Tukey's biweight
    /// with `c = 4σ` keeps about 90 % of the efficiency of least squares on gaussian noise
    /// (95 % at 4.685σ) while cutting the one-sided occlusion residuals beyond it.
    pub final_gate_sigmas: f64,
    /// The largest final gate (metres). Default 3 cm: beyond about 4.5 m the Kinect's `4σ` grows
    /// past the gap between most occluders and what they hide (a cabinet before a wall), and
    /// those one-sided residuals would bias the fit; the noise's tails cut symmetrically do not.
    pub max_final_gate_m: f64,
    /// Gauss-Newton iterations at most. Default 40: the gate reaches its floor after 12; the
    /// rest is for convergence, which takes 3 to 10 more on the test rigs.
    pub max_iterations: usize,
    /// Every `sample_stride`-th pixel of each camera in each direction is registered. Default 1:
    /// every surface pixel (about 200 000 of a VGA image per camera); the information on a
    /// weakly seen direction grows with the samples.
    pub sample_stride: usize,
    /// Half-side of the window a principal plane is fitted to (pixels). Default 5 (11×11): at 3 m
    /// the Kinect noise (13.5 mm) is twice the pixel spacing, and a smaller window gives normals
    /// too noisy to tell a plane from a scene.
    pub normal_window_px: usize,
    /// The largest angle between the two cameras' normals of a matched pair (degrees). Default
    /// 30°: the 11×11 fits agree on one surface's normal to a few degrees at 3 m (about 10° at
    /// 6 m), while an occluder's face and the surface behind it are mostly far apart (a box side
    /// and the floor at 90°).
    pub max_normal_angle_deg: f64,
    /// Fewer samples within the final gate and the check cannot say (undecided). Default 2000:
    /// about a 90×90-pixel patch at stride 2, below which a few edges or occluder rims weigh as
    /// much as the shared surface.
    pub min_overlap_points: usize,
    /// `c`: a direction of the pose counts as determined when `c σ` of the estimate along it
    /// is within its threshold, and a camera fails only when its error exceeds a threshold by
    /// more than `c σ` (the `verdict` module). Default 4: `σ` comes from the noise model, which
    /// ignores correlated errors (neighbouring samples share their plane fits); on the 14
    /// randomized cells of `tests/calibration.rs` the true rigs' estimates were off by at most
    /// 4.7 mm and 0.06° (about 5σ where σ was smallest, 0.5-0.9 mm), within half the
    /// thresholds; a true rig fails only beyond a threshold plus `c σ`, which such errors do not
    /// reach.
    pub confidence_sigmas: f64,
}

impl Default for CalibrationOptions {
    fn default() -> Self {
        CalibrationOptions {
            max_rotation_deg: 0.5,
            max_translation_m: 0.01,
            noise_per_m2: 1.5e-3,
            noise_floor_m: 1e-3,
            initial_gate_m: 0.3,
            gate_shrink: 0.7,
            final_gate_sigmas: 4.0,
            max_final_gate_m: 0.03,
            max_iterations: 40,
            sample_stride: 1,
            normal_window_px: 5,
            max_normal_angle_deg: 30.0,
            min_overlap_points: 2000,
            confidence_sigmas: 4.0,
        }
    }
}

impl CalibrationOptions {
    /// `cos(max_normal_angle_deg)`.
    pub fn min_normal_cosine(&self) -> f64 {
        self.max_normal_angle_deg.to_radians().cos()
    }

    /// Checks that every value is in range.
    pub fn validate(&self) -> Result<(), CalibrationError> {
        let positive = [
            ("max_rotation_deg", self.max_rotation_deg),
            ("max_translation_m", self.max_translation_m),
            ("noise_floor_m", self.noise_floor_m),
            ("initial_gate_m", self.initial_gate_m),
            ("final_gate_sigmas", self.final_gate_sigmas),
            ("confidence_sigmas", self.confidence_sigmas),
            ("max_final_gate_m", self.max_final_gate_m),
            ("max_normal_angle_deg", self.max_normal_angle_deg),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(CalibrationError::Options { field, message: format!("must be finite and > 0, got {v}") });
            }
        }
        if !(self.noise_per_m2.is_finite() && self.noise_per_m2 >= 0.0) {
            let message = format!("must be finite and >= 0, got {}", self.noise_per_m2);
            return Err(CalibrationError::Options { field: "noise_per_m2", message });
        }
        if !(self.gate_shrink > 0.0 && self.gate_shrink < 1.0) {
            let message = format!("must be in (0, 1), got {}", self.gate_shrink);
            return Err(CalibrationError::Options { field: "gate_shrink", message });
        }
        for (field, v) in [
            ("max_iterations", self.max_iterations),
            ("sample_stride", self.sample_stride),
            ("normal_window_px", self.normal_window_px),
            ("min_overlap_points", self.min_overlap_points),
        ] {
            if v == 0 {
                return Err(CalibrationError::Options { field, message: "must be at least 1".into() });
            }
        }
        if self.normal_window_px > 64 {
            let message = format!("at most 64 pixels, got {}", self.normal_window_px);
            return Err(CalibrationError::Options { field: "normal_window_px", message });
        }
        Ok(())
    }
}
