//! [`CpuTwin`]: the GPU path run on the CPU, pass by pass through the twins in [`super::cpu`],
//! with the same host steps ([`Plan`]) as [`super::GpuQuery`]. Its results are what the GPU's
//! must equal exactly; the core CPU query ([`crate::query::Query`]) is the f64 reference.

use std::sync::atomic::AtomicU32;

use crate::frame::{Frame, RobotShadow};
use crate::map::DepthGridMap;
use crate::query::{ControlPoint, PointResult, QueryOptions};

use super::cpu;
use super::error::GpuError;
use super::layout::{Accum, PointJob, QueryParams, QuerySecondaries, memo_words};
use super::plan::{FrameU16, FrameWords, Plan, PreparedPoint};
use super::principal_occupied::PrincipalOccupied;

#[derive(Debug)]
pub struct CpuTwin {
    pub plan: Plan,
    pub rays: Vec<[f32; 4]>,
    pub visible: Vec<[f32; 2]>,
    /// The evidence images, then the secondaries' square minima.
    pub evidence_depth: Vec<f32>,
    pub observed: Vec<u32>,
    /// `query.wgsl`'s per-frame verdict memo, cleared with each frame.
    pub verdicts: Vec<AtomicU32>,
    secondaries: QuerySecondaries,
    frame_ready: bool,
    words: FrameWords,
    jobs: Vec<PointJob>,
    tiles: Vec<[u32; 2]>,
    /// The frame's principal `occupied_from`, for the host's tile tests.
    occupied: PrincipalOccupied,
    prepared: Vec<PreparedPoint>,
    partials: Vec<Accum>,
    accums: Vec<Accum>,
}

impl CpuTwin {
    /// Builds the map with the `map_build` twins.
    pub fn new(map: &DepthGridMap) -> Result<Self, GpuError> {
        let plan = Plan::new(map)?;
        let s = plan.secondaries.len();
        let mut rays = vec![[0.0; 4]; s * plan.corners as usize];
        let mut visible = vec![[0.0; 2]; s * plan.pixels() as usize];
        for params in &plan.map_params {
            cpu::corner_rays(params, &mut rays);
            cpu::visible_intervals(params, &rays, &mut visible);
        }
        let evidence_depth = vec![0.0; plan.evidence_words as usize];
        let observed = vec![0; plan.pixels() as usize];
        let verdicts =
            (0..plan.pixels() as usize * memo_words(plan.grid.cells()) as usize).map(|_| AtomicU32::new(0)).collect();
        let occupied = PrincipalOccupied::new(&plan.principal);
        Ok(CpuTwin {
            secondaries: plan.query_secondaries(),
            plan,
            rays,
            visible,
            evidence_depth,
            observed,
            verdicts,
            frame_ready: false,
            words: FrameWords::default(),
            jobs: Vec::new(),
            tiles: Vec::new(),
            occupied,
            prepared: Vec::new(),
            partials: Vec::new(),
            accums: Vec::new(),
        })
    }

    pub fn upload_frame(&mut self, frame: &Frame, shadow: RobotShadow) -> Result<(), GpuError> {
        self.frame_ready = false;
        self.words.pack(&self.plan, frame)?;
        self.run_evidence(shadow);
        Ok(())
    }

    pub fn upload_frame_u16(&mut self, frame: FrameU16, shadow: RobotShadow) -> Result<(), GpuError> {
        self.frame_ready = false;
        self.words.pack_u16(&self.plan, frame)?;
        self.run_evidence(shadow);
        Ok(())
    }

    fn run_evidence(&mut self, shadow: RobotShadow) {
        let params = self.words.params(&self.plan, shadow);
        cpu::frame_evidence(
            &params,
            &self.words.depth,
            &self.words.robot,
            &mut self.evidence_depth,
            &mut self.observed,
        );
        for level in &self.plan.minima {
            cpu::free_minima(level, &mut self.evidence_depth);
        }
        self.verdicts.iter_mut().for_each(|v| *v.get_mut() = 0);
        // The principal's `occupied_from` leads `evidence_depth`.
        self.occupied.set(&self.evidence_depth[..self.plan.pixels() as usize]);
        self.frame_ready = true;
    }

    /// The per-point accumulators, as `query_reduce` leaves them.
    pub fn evaluate_accums(&mut self, points: &[ControlPoint], options: &QueryOptions) -> Result<&[Accum], GpuError> {
        crate::query::validate_points(points)?;
        if !self.frame_ready {
            return Err(GpuError::NoFrame);
        }
        let job_count = self.plan.prepare_points(
            points,
            options.mode,
            &self.occupied,
            &mut self.jobs,
            &mut self.tiles,
            &mut self.prepared,
        );
        let params = self.plan.query_params(options, job_count, points.len() as u32);
        // Out of `self` while the bindings borrow it.
        let mut partials = std::mem::take(&mut self.partials);
        partials.clear();
        partials.resize(job_count as usize, Accum::POISON);
        cpu::query(&self.bindings(&params, &self.jobs, &self.tiles), &mut partials);
        self.accums.clear();
        self.accums.resize(points.len(), Accum::POISON);
        cpu::query_reduce(&params, &self.jobs, &partials, &mut self.accums);
        self.partials = partials;
        Ok(&self.accums)
    }

    /// Whether cell `(gx, gy, gd)` is confirmed on the uploaded frame with `options` by its own
    /// test alone (`query.wgsl`'s `confirmed` without the memo and without runs): the verdict
    /// every verdict of the memo, runs included, must equal.
    pub fn is_confirmed(&self, options: &QueryOptions, gx: u32, gy: u32, gd: u32) -> bool {
        let params = self.plan.query_params(options, 0, 0);
        self.bindings(&params, &[], &[]).is_confirmed(gx, gy, gd)
    }

    /// The buffers `query.wgsl` binds, for a cycle with `params` and `points`.
    fn bindings<'a>(
        &'a self,
        params: &'a QueryParams,
        points: &'a [PointJob],
        tiles: &'a [[u32; 2]],
    ) -> cpu::QueryBindings<'a> {
        cpu::QueryBindings {
            params,
            boundaries: &self.plan.boundaries,
            secondaries: &self.secondaries,
            rays: &self.rays,
            visible: &self.visible,
            evidence_depth: &self.evidence_depth,
            observed: &self.observed,
            points,
            tiles,
            verdicts: &self.verdicts,
        }
    }

    pub fn evaluate(&mut self, points: &[ControlPoint], options: &QueryOptions) -> Result<Vec<PointResult>, GpuError> {
        self.evaluate_accums(points, options)?;
        let mut out = Vec::with_capacity(points.len());
        self.plan.finish_all(points, &self.prepared, &self.accums, options.mode, &mut out);
        Ok(out)
    }
}
