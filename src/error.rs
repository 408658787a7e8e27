//! Errors at the library's boundary: every message names the file, camera and field involved.

use std::path::PathBuf;

/// Everything that can go wrong when loading or checking a user's input.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },

    #[error("{}: not valid TOML: {message}", path.display())]
    RigSyntax { path: PathBuf, message: String },

    /// A rig value out of range. `camera` is `None` for the `[grid]` and `[workspace]` tables.
    #[error("{}: {}field `{field}`: {message}", path.display(), camera_prefix(camera))]
    RigField { path: PathBuf, camera: Option<String>, field: String, message: String },

    #[error("{}: camera `{camera}`: {message}", path.display())]
    Frame { path: PathBuf, camera: String, message: String },

    #[error("{}: depth grid map: {message}", path.display())]
    Map { path: PathBuf, message: String },

    #[error("{}: line {line}: {message}", path.display())]
    Points { path: PathBuf, line: usize, message: String },

    /// A recorded avoidance run (`avoid.csv`, [`crate::scene::run_csv`]).
    #[error("{}: line {line}: {message}", path.display())]
    Recording { path: PathBuf, line: usize, message: String },

    /// The robot's model: its URDF (`path`), the link or joint involved and, for geometry, the
    /// mesh file in the message.
    #[error("{}: {}{message}", path.display(), robot_prefix(link, joint))]
    Robot { path: PathBuf, link: Option<String>, joint: Option<String>, message: String },

    /// Joint positions: a `joints.csv` (`path`, `line` where one line is at fault) or, for
    /// positions given through the API, the URDF they were checked against.
    #[error("{}: {}{}{message}", path.display(), line_prefix(line), robot_prefix(&None, joint))]
    Joints { path: PathBuf, line: Option<usize>, joint: Option<String>, message: String },

    /// The GPU path failed (boxed: a GPU error may carry an input error in turn).
    #[error(transparent)]
    Gpu(Box<crate::gpu::GpuError>),

    #[error("no frame given yet: call Engine::new_frame before evaluate")]
    NoFrame,

    /// The monitor refused a submission or a setting. `subject` names the camera, joint or
    /// setting: "camera `right`", "joint `elbow`", "joint state", "config `max_age`".
    #[error("monitor: {subject}: {message}")]
    Monitor { subject: String, message: String },

    /// The calibration check could not run (boxed: it may carry an input error in turn).
    #[cfg(feature = "calibration")]
    #[error(transparent)]
    Calibration(Box<crate::calibration::CalibrationError>),

    /// A command-line option out of range.
    #[error("--{option}: {message}")]
    Option { option: String, message: String },
}

#[cfg(feature = "calibration")]
impl From<crate::calibration::CalibrationError> for Error {
    fn from(e: crate::calibration::CalibrationError) -> Self {
        Error::Calibration(Box::new(e))
    }
}

impl From<crate::gpu::GpuError> for Error {
    fn from(e: crate::gpu::GpuError) -> Self {
        Error::Gpu(Box::new(e))
    }
}

fn camera_prefix(camera: &Option<String>) -> String {
    match camera {
        Some(name) => format!("camera `{name}`: "),
        None => String::new(),
    }
}

fn robot_prefix(link: &Option<String>, joint: &Option<String>) -> String {
    let mut s = String::new();
    if let Some(link) = link {
        s += &format!("link `{link}`: ");
    }
    if let Some(joint) = joint {
        s += &format!("joint `{joint}`: ");
    }
    s
}

fn line_prefix(line: &Option<usize>) -> String {
    line.map_or(String::new(), |l| format!("line {l}: "))
}

pub type Result<T, E = Error> = std::result::Result<T, E>;
