//! What the check reports, as the CLI prints it (`{"cameras": [...]}` in JSON, or a table).

use std::fmt::Write;

use serde::Serialize;

use super::correction::PoseCorrection;
use super::options::CalibrationOptions;
use super::residual::ResidualImage;

/// The verdict on one secondary camera.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// The estimated correction is within both thresholds.
    Passed,
    /// The estimated correction exceeds a threshold: the pose is off.
    Failed,
    /// The shared view cannot tell (too small, degenerate, or no convergence); `reason` says why.
    Undecided,
}

/// The check of one secondary camera against the principal one. Angles in degrees, lengths in
/// metres, vectors in the world frame; the fields after `verdict` are NaN (JSON `null`) when
/// nothing was registered.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CameraCheck {
    /// Index of the camera in the rig.
    #[serde(skip)]
    pub camera: usize,
    pub name: String,
    pub verdict: Verdict,
    /// The verdict in a sentence, with the numbers behind it.
    pub reason: String,
    /// Angle of the estimated rotation correction (degrees).
    pub rotation_error_deg: f64,
    /// Its unit axis (world frame).
    pub rotation_axis: [f64; 3],
    /// Length of the estimated camera-centre correction (metres).
    pub translation_error_m: f64,
    /// The camera-centre correction (world frame, metres).
    pub translation: [f64; 3],
    /// Share (0 to 1) of the sampled surface pixels that the registration matched.
    pub overlap: f64,
    /// Sampled surface pixels matched (within the final gate).
    pub overlap_points: usize,
    /// Surface pixels sampled (every `sample_stride`-th).
    pub sampled_points: usize,
    /// Median `|point-to-plane residual|` over the samples within the initial gate, at the rig's
    /// pose and at the corrected one (metres); the samples are the secondary's fitted points, so
    /// this is below the raw depth noise.
    pub residual_before_m: f64,
    pub residual_after_m: f64,
    /// Whether the shared view determines every direction of the pose (see `uncertainty`).
    pub determined: bool,
    /// `confidence_sigmas` standard deviations of the worst-determined direction of the pose,
    /// over its threshold: above 1 the view does not constrain it and the verdict is undecided.
    pub uncertainty: f64,
    /// Standard deviations of the estimate from the noise model (degrees, metres): a lower bound,
    /// since real noise is spatially correlated.
    pub rotation_sigma_deg: f64,
    pub translation_sigma_m: f64,
    /// Gauss-Newton iterations run.
    pub iterations: usize,
    /// The estimated correction ([`PoseCorrection`]'s convention).
    #[serde(skip)]
    pub correction: PoseCorrection,
    /// The residual image at the rig's pose and at the corrected pose.
    #[serde(skip)]
    pub residual_before: ResidualImage,
    #[serde(skip)]
    pub residual_after: ResidualImage,
}

impl CameraCheck {
    /// The correction refine applies: the estimate of a failed camera. A passed camera's estimate
    /// is within the thresholds, and an undecided one's is not to be trusted.
    pub fn refinement(&self) -> Option<PoseCorrection> {
        (self.verdict == Verdict::Failed).then_some(self.correction)
    }
}

/// The check of every secondary camera.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CalibrationReport {
    pub cameras: Vec<CameraCheck>,
    #[serde(skip)]
    pub options: CalibrationOptions,
}

impl CalibrationReport {
    /// Whether every secondary camera passed (a rig without secondary cameras passes): the CLI's
    /// exit status 0.
    pub fn passed(&self) -> bool {
        self.cameras.iter().all(|c| c.verdict == Verdict::Passed)
    }

    /// The whole rig's verdict in a sentence.
    pub fn summary(&self) -> String {
        if self.cameras.is_empty() {
            return "Nothing to check: the rig has no secondary camera.".into();
        }
        let named = |v: Verdict| -> Vec<&str> {
            self.cameras.iter().filter(|c| c.verdict == v).map(|c| c.name.as_str()).collect()
        };
        let (failed, undecided) = (named(Verdict::Failed), named(Verdict::Undecided));
        if failed.is_empty() && undecided.is_empty() {
            format!(
                "Calibration check passed: every secondary camera is within {}° and {} mm of where the principal \
                 camera's view puts it.",
                self.options.max_rotation_deg,
                self.options.max_translation_m * 1e3
            )
        } else if failed.is_empty() {
            format!("Calibration check undecided for {}: see the reasons.", undecided.join(", "))
        } else {
            format!(
                "Calibration check failed for {}: recalibrate or refine before trusting the gray area.",
                failed.join(", ")
            )
        }
    }

    /// A plain-text table, one row per secondary camera, then each camera's reason and the
    /// summary.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{:<12} {:<9} {:>9} {:>22} {:>9} {:>8} {:>12} {:>12}",
            "camera", "verdict", "rot [°]", "axis (world)", "trans [mm]", "overlap", "before [mm]", "after [mm]"
        );
        for c in &self.cameras {
            let verdict = match c.verdict {
                Verdict::Passed => "passed",
                Verdict::Failed => "failed",
                Verdict::Undecided => "undecided",
            };
            let [x, y, z] = c.rotation_axis;
            let _ = writeln!(
                s,
                "{:<12} {:<9} {:>9.3} {:>22} {:>9.1} {:>7.1}% {:>12.2} {:>12.2}",
                c.name,
                verdict,
                c.rotation_error_deg,
                format!("({x:+.2}, {y:+.2}, {z:+.2})"),
                c.translation_error_m * 1e3,
                c.overlap * 100.0,
                c.residual_before_m * 1e3,
                c.residual_after_m * 1e3
            );
        }
        for c in &self.cameras {
            let _ = writeln!(s, "{}: {}", c.name, c.reason);
        }
        let _ = writeln!(s, "{}", self.summary());
        s
    }
}
