//! What the monitor answers: the control points' results and everything they were computed
//! from, with ages on the monitor's clock.

use std::sync::Arc;
use std::time::Duration;

use crate::frame::{Evidence, Frame};
use crate::query::PointResult;

use super::joints::JointSample;

/// Durations as seconds (`f64`) in JSON.
pub mod seconds {
    use std::time::Duration;

    pub fn serialize<S: serde::Serializer>(d: &Duration, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_f64(d.as_secs_f64())
    }

    /// `Option<Duration>` as seconds or `null`.
    pub mod option {
        use std::time::Duration;

        pub fn serialize<S: serde::Serializer>(d: &Option<Duration>, s: S) -> Result<S::Ok, S::Error> {
            match d {
                Some(d) => s.serialize_f64(d.as_secs_f64()),
                None => s.serialize_none(),
            }
        }
    }
}

/// One query's answer.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Answer {
    /// When it was asked (the monitor's clock); every age is at this instant.
    #[serde(with = "seconds")]
    pub at: Duration,
    /// Per control point, in the order asked. Every one is [`crate::query::Status::Unknown`]
    /// at distance 0 when `unknown` says why.
    pub points: Vec<PointResult>,
    pub unknown: Option<Unknown>,
    /// The frame answered from (`None` before the first).
    pub frame: Option<Arc<FrameInfo>>,
    /// Per rig camera, how old its image is now and what the answer made of it.
    pub cameras: Vec<CameraStatus>,
    pub warnings: Vec<Warning>,
}

/// Why no point was evaluated.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case", tag = "reason")]
pub enum Unknown {
    /// No frame has been processed yet.
    NoFrame,
    /// The principal camera's image is older than its maximum age.
    PrincipalStale {
        #[serde(with = "seconds")]
        age: Duration,
        #[serde(with = "seconds")]
        max_age: Duration,
    },
}

/// A camera's image at the time of a query.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CameraState {
    /// Within its maximum age: used.
    Fresh,
    /// Older than its maximum age: a principal makes the answer unknown, a secondary abstains.
    Stale,
    /// No image from this camera yet (a secondary): it abstains.
    Missing,
}

/// Per camera, at the time of a query.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct CameraStatus {
    pub state: CameraState,
    /// The image's age (`None`: missing).
    #[serde(with = "seconds::option")]
    pub age: Option<Duration>,
    #[serde(with = "seconds")]
    pub max_age: Duration,
    /// The age of the newest joint state the robot's image for it was rendered from.
    #[serde(with = "seconds::option")]
    pub joints_age: Option<Duration>,
}

/// A frame as the worker built it: per camera, which image and which joint state.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FrameInfo {
    /// Frames built so far, this one included (1, 2, ...).
    pub number: u64,
    pub cameras: Vec<CameraInput>,
    /// What was wrong with the inputs, found as the frame was built.
    pub warnings: Vec<Warning>,
}

/// The frame an answer was computed from, as [`super::Monitor::frame_of`] gives it.
#[derive(Clone, Debug)]
pub struct FrameView {
    /// What the answer's `frame` names (the same `Arc`).
    pub info: Arc<FrameInfo>,
    /// The engine's frame: each camera's depth on its virtual pinhole camera (metres, invalid
    /// `0`; an all-invalid image for a camera with none yet) and the robot's images as rendered
    /// for it.
    pub frame: Arc<Frame>,
    /// What each pixel says, as the engine computed it: on a CPU engine; `None` on a GPU, whose
    /// evidence stays on the device.
    pub evidence: Option<Arc<Evidence>>,
}

/// One camera's part of a frame.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CameraInput {
    pub camera: String,
    /// The image's sequence number (per camera, from 1, as `submit_frame` returned it);
    /// `None`: no image yet, an all-invalid one stands in.
    pub seq: Option<u64>,
    /// The image's timestamp.
    #[serde(with = "seconds::option")]
    pub at: Option<Duration>,
    /// Share of pixels with a valid depth.
    pub valid_fraction: f64,
    /// Pixels submitted as NaN or infinite (made invalid).
    pub non_finite: u64,
    /// The joint state at the image's timestamp, if the robot was rendered or tried.
    pub joints: Option<JointSample>,
    pub robot: RobotImage,
}

/// The robot's depth image in a camera's part of a frame.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case", tag = "robot")]
pub enum RobotImage {
    /// Rendered at `joints`.
    Rendered,
    /// The renderer says the robot is not in view.
    NotInView,
    /// The monitor has no renderer.
    NoRenderer,
    /// Not rendered (no joint state, too old a joint state, or the renderer failed): the robot
    /// reads as an obstacle in this camera.
    Withheld { reason: String },
}

/// Something an answer's user should know.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case", tag = "warning")]
pub enum Warning {
    /// A secondary camera that is stale or missing: its gray cells are neither cleared nor
    /// confirmed by it.
    SecondaryAbstains { camera: String, state: CameraState },
    /// Fewer valid pixels than the configured share.
    FewValidPixels { camera: String, valid_fraction: f64 },
    /// The robot's image was withheld in this camera (see [`RobotImage::Withheld`]).
    RobotWithheld { camera: String, reason: String },
    /// The worker that processes frames has stopped: no new frame will come.
    WorkerStopped,
}
