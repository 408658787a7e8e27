//! Errors of the calibration check and refine.

/// What can go wrong checking or refining a rig.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CalibrationError {
    /// The frame does not match the rig.
    #[error("frame: camera `{camera}`: {message}")]
    Frame { camera: String, message: String },

    /// An option out of range.
    #[error("calibration option `{field}`: {message}")]
    Options { field: &'static str, message: String },

    /// The rig text could not be read, or the refined rig would not load.
    #[error(transparent)]
    Rig(#[from] crate::error::Error),

    /// The report names a camera that the rig text does not have.
    #[error("{}: the report's camera `{camera}` is not in the rig file", path.display())]
    UnknownCamera { path: std::path::PathBuf, camera: String },
}
