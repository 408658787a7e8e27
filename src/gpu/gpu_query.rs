//! [`GpuQuery`]: the depth grid map in storage buffers and every control point evaluated in one
//! dispatch per cycle, on a device the host lends (or [`super::GpuContext`]'s own).
//!
//! Per frame: the depth words go up, `frame_evidence` computes what each pixel says,
//! `free_minima` the secondaries' square minima of it, and the query's verdict memo is cleared.
//! Per cycle: the points' jobs go up (`write_buffer`), `query` runs one workgroup per window tile
//! (judging each gray cell once per frame into the memo, runs of cells at once), `query_reduce`
//! one invocation per point, the accumulators come back, and the host
//! finishes each point in f64 ([`Plan::finish`]). Each pass is a type of [`super::pass`]; buffers
//! grow to the largest cycle seen and are reused: nothing is allocated per frame once sized.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use crate::frame::{Frame, RobotShadow};
use crate::map::DepthGridMap;
use crate::query::{ControlPoint, PointResult, QueryOptions};

use super::bindings::storage_bindings_needed;
use super::context::{read_back, scoped};
use super::error::GpuError;
use super::layout::Accum;
use super::pass::{FrameEvidencePass, FreeMinimaPass, MapBuildPass, QueryPass, QueryReducePass, READBACK, buffer};
use super::plan::{FrameU16, FrameWords, Plan, PreparedPoint};
use super::principal_occupied::PrincipalOccupied;

/// The map's tables as the GPU built them (for comparison with the CPU map).
#[derive(Clone, Debug, PartialEq)]
pub struct GpuMapTables {
    /// `a` of every principal pixel corner, per secondary camera in turn (`w` unused).
    pub corner_rays: Vec<[f32; 4]>,
    /// Per secondary camera in turn, per principal pixel, `[lo, hi]` (metres).
    pub visible: Vec<[f32; 2]>,
}

/// The frame evidence as the GPU computed it.
#[derive(Clone, Debug, PartialEq)]
pub struct GpuEvidence {
    /// Principal `occupied_from`, then each secondary's `free_until`, at [`Plan::cameras`]'s
    /// offsets; then the secondaries' square minima ([`Plan::minima`]).
    pub depth: Vec<f32>,
    /// Principal `observed` (1 or 0).
    pub observed: Vec<u32>,
}

/// The GPU query engine for one map, on the caller's device: it keeps handles to the
/// `wgpu::Device` and `Queue` it is given (they are shared, like `Arc`s), so a host application,
/// the inspector, hands it its own.
pub struct GpuQuery {
    device: wgpu::Device,
    queue: wgpu::Queue,
    limits: wgpu::Limits,
    plan: Plan,
    map: MapBuildPass,
    evidence: FrameEvidencePass,
    minima: FreeMinimaPass,
    query: QueryPass,
    reduce: QueryReducePass,
    /// The principal part of `evidence_depth`, copied for the host's tile tests.
    occupied_staging: wgpu::Buffer,
    /// The frame's principal `occupied_from`, read back for the host's tile tests.
    occupied: PrincipalOccupied,
    frame_ready: bool,
    scratch: Scratch,
    lost: Option<Arc<Mutex<Option<String>>>>,
    /// Fill the result buffers with [`Accum::POISON`] before each cycle, so that a result the
    /// shaders leave unwritten cannot pass for one (tests turn it on; it costs an upload).
    pub poison: bool,
    /// How long a readback may wait for the GPU.
    pub timeout: Duration,
}

/// Host-side vectors reused cycle after cycle.
#[derive(Default)]
struct Scratch {
    words: FrameWords,
    jobs: Vec<super::layout::PointJob>,
    tiles: Vec<[u32; 2]>,
    prepared: Vec<PreparedPoint>,
    accums: Vec<Accum>,
    poison: Vec<Accum>,
}

impl GpuQuery {
    /// Builds the map of `map`'s rig on the GPU (`map_build.wgsl`) and the pipelines.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, map: &DepthGridMap) -> Result<Self, GpuError> {
        let plan = Plan::new(map)?;
        let limits = device.limits();
        let needed = storage_bindings_needed();
        if limits.max_storage_buffers_per_shader_stage < needed {
            return Err(GpuError::Limit {
                what: "storage buffers per shader stage",
                needed: needed as u64,
                limit: limits.max_storage_buffers_per_shader_stage as u64,
            });
        }
        scoped(device, "building the pipelines and the map", || -> Result<Self, GpuError> {
            let map = MapBuildPass::new(device, queue, &plan, &limits)?;
            let mut encoder =
                device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("map build") });
            map.record(&mut encoder);
            queue.submit([encoder.finish()]);
            let evidence = FrameEvidencePass::new(device, &plan, &limits)?;
            let minima = FreeMinimaPass::new(device, queue, &plan, &evidence, &limits)?;
            let query = QueryPass::new(device, queue, &plan, (&map, &evidence), (16, 64), &limits)?;
            let reduce = QueryReducePass::new(device, &query);
            let occupied_staging = buffer(device, "occupied_from readback", plan.pixels() as u64 * 4, READBACK);
            let occupied = PrincipalOccupied::new(&plan.principal);
            Ok(GpuQuery {
                device: device.clone(),
                queue: queue.clone(),
                limits,
                plan,
                map,
                evidence,
                minima,
                query,
                reduce,
                occupied_staging,
                occupied,
                frame_ready: false,
                scratch: Scratch::default(),
                lost: None,
                poison: false,
                timeout: Duration::from_secs(10),
            })
        })?
    }

    /// Reports a lost device as [`GpuError::DeviceLost`], from a flag that the device's lost
    /// callback sets (see [`super::GpuContext::lost_flag`]).
    pub fn watch_device_lost(&mut self, flag: Arc<Mutex<Option<String>>>) {
        self.lost = Some(flag);
    }

    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    fn check_lost(&self) -> Result<(), GpuError> {
        match self.lost.as_ref().and_then(|l| l.lock().ok().and_then(|s| s.clone())) {
            Some(reason) => Err(GpuError::DeviceLost { reason }),
            None => Ok(()),
        }
    }

    /// Uploads a frame (metres) and computes its evidence (`frame_evidence.wgsl`).
    pub fn upload_frame(&mut self, frame: &Frame, shadow: RobotShadow) -> Result<(), GpuError> {
        self.frame_ready = false;
        self.scratch.words.pack(&self.plan, frame)?;
        self.run_evidence(shadow)
    }

    /// Uploads 16-bit frames (units of each camera's `depth_scale`, 0 = invalid), one slice per
    /// camera in rig order, and computes their evidence.
    pub fn upload_frame_u16(&mut self, frame: FrameU16, shadow: RobotShadow) -> Result<(), GpuError> {
        self.frame_ready = false;
        self.scratch.words.pack_u16(&self.plan, frame)?;
        self.run_evidence(shadow)
    }

    /// The frame's passes, then the principal's `occupied_from` read back for the host's tile
    /// tests ([`PrincipalOccupied`]): the one wait of an upload (1.2 MB at VGA).
    fn run_evidence(&mut self, shadow: RobotShadow) -> Result<(), GpuError> {
        self.check_lost()?;
        let s = &mut self.scratch;
        let params = s.words.params(&self.plan, shadow);
        let bytes = self.plan.pixels() as u64 * 4;
        let submission = scoped(&self.device, "uploading a frame", || {
            self.evidence.upload(&self.queue, &params, &s.words.depth, s.words.robot());
            let mut encoder =
                self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("frame_evidence") });
            self.evidence.record(&mut encoder);
            self.minima.record(&mut encoder);
            self.query.clear_memo(&mut encoder);
            // The principal's `occupied_from` leads `evidence_depth`.
            encoder.copy_buffer_to_buffer(&self.evidence.evidence_depth, 0, &self.occupied_staging, 0, bytes);
            self.queue.submit([encoder.finish()])
        })?;
        let (device, staging, timeout) = (&self.device, &self.occupied_staging, self.timeout);
        self.occupied.update(|from| {
            read_back(device, staging, submission, from, timeout, "reading the frame's evidence back")
        })?;
        self.frame_ready = true;
        Ok(())
    }

    /// Evaluates every control point against the uploaded frame: one query cycle.
    pub fn evaluate(&mut self, points: &[ControlPoint], options: &QueryOptions) -> Result<Vec<PointResult>, GpuError> {
        let mut out = Vec::with_capacity(points.len());
        self.evaluate_into(points, options, &mut out)?;
        Ok(out)
    }

    /// [`GpuQuery::evaluate`] into `out` (cleared first), allocation-free once sized.
    pub fn evaluate_into(
        &mut self,
        points: &[ControlPoint],
        options: &QueryOptions,
        out: &mut Vec<PointResult>,
    ) -> Result<(), GpuError> {
        self.evaluate_accums(points, options)?;
        let s = &self.scratch;
        self.plan.finish_all(points, &s.prepared, &s.accums, options.mode, out);
        Ok(())
    }

    /// The cycle up to the per-point accumulators (principal frame, f32), as `query_reduce`
    /// wrote them; [`Plan::finish`] turns them into results.
    pub fn evaluate_accums(&mut self, points: &[ControlPoint], options: &QueryOptions) -> Result<&[Accum], GpuError> {
        crate::query::validate_points(points)?;
        self.check_lost()?;
        if !self.frame_ready {
            return Err(GpuError::NoFrame);
        }
        let n = u32::try_from(points.len()).map_err(|_| GpuError::Limit {
            what: "control points",
            needed: points.len() as u64,
            limit: u32::MAX as u64,
        })?;
        let s = &mut self.scratch;
        let job_count =
            self.plan.prepare_points(points, options.mode, &self.occupied, &mut s.jobs, &mut s.tiles, &mut s.prepared);
        let grown = scoped(&self.device, "sizing the query buffers", || {
            self.query.reserve(&self.device, &self.limits, (&self.map, &self.evidence), n, job_count)
        })??;
        if grown {
            self.reduce.resize(&self.device, &self.query);
        }
        s.accums.resize(points.len(), Accum::default());
        if n == 0 {
            return Ok(&self.scratch.accums);
        }
        s.poison.resize(self.query.point_capacity.max(self.query.job_capacity) as usize, Accum::POISON);
        let params = self.plan.query_params(options, job_count, n);
        let submission = scoped(&self.device, "a query cycle", || -> Result<_, GpuError> {
            self.query.upload(&self.queue, &params, &s.jobs, &s.tiles);
            if self.poison {
                self.queue.write_buffer(&self.reduce.accums, 0, bytemuck::cast_slice(&s.poison[..n as usize]));
                if job_count > 0 {
                    self.queue.write_buffer(
                        &self.query.partials,
                        0,
                        bytemuck::cast_slice(&s.poison[..job_count as usize]),
                    );
                }
            }
            let mut encoder =
                self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("query cycle") });
            self.query.record(&mut encoder, job_count, &self.limits)?;
            self.reduce.record(&mut encoder, n, &self.limits)?;
            Ok(self.queue.submit([encoder.finish()]))
        })??;
        let result = read_back(
            &self.device,
            &self.reduce.staging,
            submission,
            &mut s.accums,
            self.timeout,
            "reading the query results back",
        );
        self.check_lost()?;
        result?;
        Ok(&self.scratch.accums)
    }

    /// Reads the frame's verdict memo back (tests, inspection): per principal pixel,
    /// [`super::layout::memo_words`] words of 2-bit verdicts.
    pub fn read_verdicts(&self) -> Result<Vec<u32>, GpuError> {
        let mut v =
            vec![0u32; self.plan.pixels() as usize * super::layout::memo_words(self.plan.grid.cells()) as usize];
        self.read_buffer(&self.query.verdicts, &mut v)?;
        Ok(v)
    }

    /// Reads the map's tables back (tests, inspection).
    pub fn read_map(&self) -> Result<GpuMapTables, GpuError> {
        let s = self.plan.secondaries.len();
        let mut corner_rays = vec![[0.0f32; 4]; s * self.plan.corners as usize];
        let mut visible = vec![[0.0f32; 2]; s * self.plan.pixels() as usize];
        self.read_buffer(&self.map.rays, &mut corner_rays)?;
        self.read_buffer(&self.map.visible, &mut visible)?;
        Ok(GpuMapTables { corner_rays, visible })
    }

    /// Reads the uploaded frame's evidence back (tests, inspection).
    pub fn read_evidence(&self) -> Result<GpuEvidence, GpuError> {
        if !self.frame_ready {
            return Err(GpuError::NoFrame);
        }
        let mut depth = vec![0.0f32; self.plan.evidence_words as usize];
        let mut observed = vec![0u32; self.plan.pixels() as usize];
        self.read_buffer(&self.evidence.evidence_depth, &mut depth)?;
        self.read_buffer(&self.evidence.observed, &mut observed)?;
        Ok(GpuEvidence { depth, observed })
    }

    /// Copies the start of `buffer` into `out` through a staging buffer made for it.
    fn read_buffer<T: bytemuck::Pod>(&self, buffer: &wgpu::Buffer, out: &mut [T]) -> Result<(), GpuError> {
        let bytes = std::mem::size_of_val(out) as u64;
        if bytes == 0 {
            return Ok(());
        }
        let (staging, submission) = scoped(&self.device, "reading a buffer back", || {
            let staging = super::pass::buffer(&self.device, "readback", bytes, READBACK);
            let mut encoder =
                self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("readback") });
            encoder.copy_buffer_to_buffer(buffer, 0, &staging, 0, bytes);
            let submission = self.queue.submit([encoder.finish()]);
            (staging, submission)
        })?;
        read_back(&self.device, &staging, submission, out, self.timeout, "reading a buffer back")
    }
}
