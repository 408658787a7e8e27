//! Frames from the cameras' latest images: each image made safe once as the worker takes it,
//! the robot rendered for it at the joint state of its timestamp, and the engine's [`Frame`]
//! built from them.
//!
//! Pairing rule: a frame is built for each principal image the worker takes, from every
//! camera's newest image at that moment (a secondary's may be older or newer than the
//! principal's). Each camera's robot image is rendered at the joint state of *that camera's*
//! image timestamp, so a moving arm is where each camera saw it. A secondary camera with no
//! image yet stands in with an all-invalid one, which never clears anything, and abstains.

use std::path::Path;
use std::sync::Mutex;
use std::time::Duration;

use crate::error::{Error, Result};
use crate::frame::{CameraFrame, DepthImage, Frame};
use crate::rig::Rig;

use super::answer::{CameraInput, RobotImage, Warning};
use super::joints::{JointHistory, JointSample};
use super::robot::RobotRenderer;

/// Where monitor frames are named in errors.
pub const SOURCE: &str = "<monitor>";

/// A camera image as submitted.
#[derive(Debug)]
pub(super) struct Submission {
    pub seq: u64,
    pub at: Duration,
    pub depth: DepthImage,
}

/// The worker's newest image of one camera, on the virtual pinhole camera, invalid values
/// made `0`, with the robot's image for it.
#[derive(Debug)]
pub(super) struct CameraImage {
    pub seq: u64,
    pub at: Duration,
    pub depth: DepthImage,
    pub valid_fraction: f64,
    pub non_finite: u64,
    pub joints: Option<JointSample>,
    pub robot: Option<DepthImage>,
    pub robot_kind: RobotImage,
}

/// Makes every value that is not a finite positive depth `0` (invalid); counts the non-finite ones.
pub(super) fn sanitize(image: &mut DepthImage) -> u64 {
    let mut non_finite = 0;
    for v in &mut image.metres {
        if !v.is_finite() {
            non_finite += 1;
        }
        if !(v.is_finite() && *v > 0.0) {
            *v = 0.0;
        }
    }
    non_finite
}

impl CameraImage {
    /// Camera `k`'s submission, sanitized and remapped onto its virtual pinhole camera (raw
    /// cameras); the robot not rendered yet.
    pub fn new(rig: &Rig, k: usize, mut s: Submission) -> Result<Self> {
        let non_finite = sanitize(&mut s.depth);
        let camera = &rig.cameras[k];
        let depth = match rig.raw_camera(&camera.name) {
            None => s.depth,
            Some(raw) => {
                let raw_frame = CameraFrame { depth: s.depth, robot: None };
                raw.remap(&camera.intrinsics, &raw_frame)
                    .map_err(|message| Error::Frame { path: SOURCE.into(), camera: camera.name.clone(), message })?
                    .depth
            }
        };
        let valid_fraction = depth.valid_count() as f64 / depth.metres.len().max(1) as f64;
        Ok(CameraImage {
            seq: s.seq,
            at: s.at,
            depth,
            valid_fraction,
            non_finite,
            joints: None,
            robot: None,
            robot_kind: RobotImage::Withheld { reason: "not rendered yet".into() },
        })
    }

    /// Whether the robot's image should be (re)made: never made, or made from the nearest
    /// joint state when a later one may now bracket the timestamp.
    pub fn needs_robot(&self) -> bool {
        match &self.joints {
            None => true,
            Some(j) => matches!(j.source, super::joints::JointSource::Nearest { sample } if sample < self.at),
        }
    }

    /// Renders the robot for this image at the joint state of its timestamp. A missing, too
    /// distant or failed joint state or render withholds the robot: it then reads as an obstacle.
    pub fn render_robot(
        &mut self,
        rig: &Rig,
        k: usize,
        renderer: Option<&dyn RobotRenderer>,
        joints: &Mutex<JointHistory>,
        max_gap: Duration,
    ) {
        let Some(renderer) = renderer else {
            (self.joints, self.robot, self.robot_kind) = (None, None, RobotImage::NoRenderer);
            return;
        };
        let sample = joints.lock().unwrap_or_else(std::sync::PoisonError::into_inner).at(self.at);
        let withheld = |reason: String| (None, RobotImage::Withheld { reason });
        let (robot, kind) = match &sample {
            None => withheld("no joint state yet".into()),
            Some(s) if s.gap > max_gap => withheld(format!(
                "the joint state is known only within {:.1} ms of the image, more than {:.1} ms",
                s.gap.as_secs_f64() * 1e3,
                max_gap.as_secs_f64() * 1e3
            )),
            Some(s) => {
                let rendered = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| renderer.render(&s.state, k)));
                let i = rig.cameras[k].intrinsics;
                match rendered {
                    Err(_) => withheld("the robot renderer panicked".into()),
                    Ok(Err(e)) => withheld(format!("the robot renderer failed: {e}")),
                    Ok(Ok(None)) => (None, RobotImage::NotInView),
                    Ok(Ok(Some(img)))
                        if img.width != i.width || img.height != i.height || img.metres.len() != i.pixel_count() =>
                    {
                        withheld(format!(
                            "the robot renderer gave a {}x{} image, the camera is {}x{}",
                            img.width, img.height, i.width, i.height
                        ))
                    }
                    Ok(Ok(Some(mut img))) => {
                        sanitize(&mut img);
                        (Some(img), RobotImage::Rendered)
                    }
                }
            }
        };
        (self.joints, self.robot, self.robot_kind) = (sample, robot, kind);
    }
}

/// Camera `k`'s part of an engine frame: its depth (metres, on the virtual pinhole camera,
/// invalid `0`) and the robot's depth in it. The one place the monitor makes a [`CameraFrame`].
pub fn camera_frame(depth: &DepthImage, robot: Option<&DepthImage>) -> CameraFrame {
    CameraFrame { depth: depth.clone(), robot: robot.cloned() }
}

/// The engine's frame from each camera's newest image (`None`: none yet, an all-invalid image
/// stands in), what each camera contributed, and what was wrong with it.
pub(super) fn frame(
    rig: &Rig,
    images: &[Option<CameraImage>],
    min_valid_fraction: f64,
) -> Result<(Frame, Vec<CameraInput>, Vec<Warning>)> {
    let mut cameras = Vec::with_capacity(images.len());
    let mut inputs = Vec::with_capacity(images.len());
    let mut warnings = Vec::new();
    for (camera, image) in rig.cameras.iter().zip(images) {
        let name = camera.name.clone();
        match image {
            None => {
                let i = camera.intrinsics;
                let blank = DepthImage { width: i.width, height: i.height, metres: vec![0.0; i.pixel_count()] };
                cameras.push(camera_frame(&blank, None));
                inputs.push(CameraInput {
                    camera: name,
                    seq: None,
                    at: None,
                    valid_fraction: 0.0,
                    non_finite: 0,
                    joints: None,
                    robot: RobotImage::Withheld { reason: "no image".into() },
                });
            }
            Some(img) => {
                cameras.push(camera_frame(&img.depth, img.robot.as_ref()));
                if img.valid_fraction < min_valid_fraction {
                    warnings.push(Warning::FewValidPixels { camera: name.clone(), valid_fraction: img.valid_fraction });
                }
                if let RobotImage::Withheld { reason } = &img.robot_kind {
                    warnings.push(Warning::RobotWithheld { camera: name.clone(), reason: reason.clone() });
                }
                inputs.push(CameraInput {
                    camera: name,
                    seq: Some(img.seq),
                    at: Some(img.at),
                    valid_fraction: img.valid_fraction,
                    non_finite: img.non_finite,
                    joints: img.joints.clone(),
                    robot: img.robot_kind.clone(),
                });
            }
        }
    }
    let frame = Frame::new(rig, cameras, Path::new(SOURCE))?;
    Ok((frame, inputs, warnings))
}
