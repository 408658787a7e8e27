//! Where the inspector's data comes from: a rig, a frame folder and control points given on the
//! command line or in the window, or the bundled synthetic scene.

use std::path::{Path, PathBuf};

use depthgrid::frame::{Frame, load_robot_pose};
use depthgrid::points::PointSet;
use depthgrid::query::ControlPoint;
use depthgrid::rig::Rig;
use depthgrid::scene::bundled;

/// Paths to load; every one empty means the bundled scene.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct InputPaths {
    pub rig: Option<PathBuf>,
    pub frames: Option<PathBuf>,
    pub points: Option<PathBuf>,
}

/// A rig, one frame of it and the control points to evaluate.
#[derive(Clone, Debug)]
pub struct Inputs {
    pub rig: Rig,
    pub frame: Frame,
    pub points: Vec<ControlPoint>,
    /// Where they came from, in words.
    pub source: String,
}

impl Inputs {
    /// The bundled scene (the paper's Figs. 8-9), rendered with the bundled noise and seeds: the
    /// same images as `assets/bundled/frame/`.
    pub fn bundled() -> Self {
        let (rig, scene, points) = bundled::scene();
        Inputs { frame: bundled::frame(&rig, &scene), rig, points, source: "bundled scene (static)".into() }
    }

    /// Loads what `paths` names, or the bundled scene when it names nothing. Errors are the
    /// library's (file, camera, field).
    pub fn load(paths: &InputPaths) -> depthgrid::Result<Self> {
        let missing = |option: &str| depthgrid::Error::Option {
            option: option.into(),
            message: "missing: give --rig, --frames and --points together, or none".into(),
        };
        let (rig_path, frames) = match (&paths.rig, &paths.frames, &paths.points) {
            (None, None, None) => return Ok(Inputs::bundled()),
            (Some(rig), Some(frames), _) => (rig, frames),
            (None, _, _) => return Err(missing("rig")),
            (Some(_), None, _) => return Err(missing("frames")),
        };
        let rig = Rig::load(rig_path)?;
        let robot = load_robot_pose(&rig, frames)?;
        let mut frame = Frame::load_images(&rig, frames)?;
        if let Some(posed) = &robot {
            frame = frame.with_robot_body(&rig, posed);
        }
        // Points on the robot's links follow its joints (`<frames>/joints.csv`).
        let points = match &paths.points {
            Some(p) => PointSet::load(p)?.resolve(robot.as_ref())?,
            None => Vec::new(),
        };
        Ok(Inputs { rig, frame, points, source: describe(rig_path, frames, paths.points.as_deref()) })
    }
}

fn describe(rig: &Path, frames: &Path, points: Option<&Path>) -> String {
    let points = points.map_or("no control points".to_string(), |p| p.display().to_string());
    format!("{}, {}, {}", rig.display(), frames.display(), points)
}
