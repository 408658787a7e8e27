//! The hook for other implementations of the on-line cycle (the GPU path): each is timed on the
//! same frames and points as the CPU [`crate::query::Query`], and gets its own rows with the same
//! ratios against the baselines.

use crate::frame::{Frame, RobotShadow};
use crate::map::DepthGridMap;
use crate::query::{ControlPoint, PointResult, QueryOptions};

pub trait CycleBackend {
    /// Names the rows, e.g. `gpu`.
    fn name(&self) -> &str;
    /// Once per rig, before its frames: the map built for it. Not timed.
    fn prepare(&mut self, map: &DepthGridMap) -> Result<(), String>;
    /// A new frame: the counterpart of [`crate::frame::Evidence::new`], timed as part of the
    /// new-frame row together with the first [`CycleBackend::cycle`].
    fn new_frame(&mut self, frame: &Frame, shadow: RobotShadow) -> Result<(), String>;
    /// One on-line cycle on the current frame, results in the order of `points`.
    fn cycle(&mut self, points: &[ControlPoint], options: &QueryOptions) -> Result<Vec<PointResult>, String>;
}
