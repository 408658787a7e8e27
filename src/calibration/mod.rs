//! The calibration check: for each secondary camera, the rigid correction that best aligns its
//! surfaces with the principal camera's, and a verdict on it.
//!
//! A statistic of reprojection residuals cannot tell a good rig from a bad one once occlusions
//! dominate the shared view: where a person or the robot hides from one camera what the other
//! sees, residuals are large in a correct rig too. Estimating the pose error itself can: a
//! robust registration (`icp.rs`) leaves the occluded parts out and finds the correction that the
//! parts both cameras see agree on; the verdict (`verdict.rs`) compares it with thresholds in
//! degrees and metres, and says `undecided` when the shared view is too small or does not
//! constrain every direction. Refine (`refine.rs`) writes the corrected rig.
//!
//! Convention: [`PoseCorrection`], about the camera centre in the world frame:
//! `R' = rotation · R`, `t' = t + translation` for `world_from_camera = (R, t)`.
//!
//! Entry points: [`check_calibration`] (the report, serializable as `{"cameras": [...]}`),
//! [`CalibrationReport::table`] (the text), [`refined_rig_toml`] and [`refined_rig`].

mod correction;
mod eigen;
mod error;
mod icp;
mod observability;
mod options;
mod refine;
mod report;
mod residual;
mod surface;
mod verdict;

pub use correction::PoseCorrection;
pub use error::CalibrationError;
pub use options::CalibrationOptions;
pub use refine::{refined_rig, refined_rig_toml};
pub use report::{CalibrationReport, CameraCheck, Verdict};
pub use residual::ResidualImage;
pub use verdict::check_calibration;
