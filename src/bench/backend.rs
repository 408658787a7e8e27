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

/// The GPU path ([`crate::gpu::GpuQuery`]) on a device of `context`.
pub struct GpuCycle<'d> {
    context: &'d crate::gpu::GpuContext,
    query: Option<crate::gpu::GpuQuery>,
    name: String,
}

impl<'d> GpuCycle<'d> {
    pub fn new(context: &'d crate::gpu::GpuContext) -> Self {
        GpuCycle { context, query: None, name: format!("gpu ({})", context.info.name) }
    }

    fn query(&mut self) -> Result<&mut crate::gpu::GpuQuery, String> {
        self.query.as_mut().ok_or_else(|| "the GPU backend was given no map".to_string())
    }
}

impl CycleBackend for GpuCycle<'_> {
    fn name(&self) -> &str {
        &self.name
    }

    fn prepare(&mut self, map: &DepthGridMap) -> Result<(), String> {
        let query =
            crate::gpu::GpuQuery::new(&self.context.device, &self.context.queue, map).map_err(|e| e.to_string())?;
        self.query = Some(query);
        Ok(())
    }

    fn new_frame(&mut self, frame: &Frame, shadow: RobotShadow) -> Result<(), String> {
        self.query()?.upload_frame(frame, shadow).map_err(|e| e.to_string())
    }

    fn cycle(&mut self, points: &[ControlPoint], options: &QueryOptions) -> Result<Vec<PointResult>, String> {
        self.query()?.evaluate(points, options).map_err(|e| e.to_string())
    }
}
