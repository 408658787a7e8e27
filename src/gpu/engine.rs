//! [`GpuQuery`]: the depth grid map in storage buffers and every control point evaluated in one
//! dispatch per cycle, on a device the host lends (or [`super::GpuContext`]'s own).
//!
//! Per cycle: the points' jobs go up (`write_buffer`), `query` runs one workgroup per window
//! tile, `query_reduce` one invocation per point, the accumulators come back, and the host
//! finishes each point in f64 ([`Plan::finish`]). Buffers grow to the largest cycle seen and are
//! reused: nothing is allocated per frame once sized.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use crate::frame::{Frame, RobotShadow};
use crate::map::DepthGridMap;
use crate::query::{ControlPoint, PointResult, QueryOptions};

use super::context::{read_back, scoped};
use super::error::GpuError;
use super::layout::*;
use super::pipelines::Pipelines;
use super::plan::{Plan, PreparedPoint};

const STORAGE: wgpu::BufferUsages =
    wgpu::BufferUsages::STORAGE.union(wgpu::BufferUsages::COPY_DST).union(wgpu::BufferUsages::COPY_SRC);
const UNIFORM: wgpu::BufferUsages = wgpu::BufferUsages::UNIFORM.union(wgpu::BufferUsages::COPY_DST);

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
    /// Principal `occupied_from`, then each secondary's `free_until`, at [`Plan::cameras`]'s offsets.
    pub depth: Vec<f32>,
    /// Principal `observed` (1 or 0).
    pub observed: Vec<u32>,
}

struct QueryBuffers {
    point_capacity: u32,
    job_capacity: u32,
    points: wgpu::Buffer,
    partials: wgpu::Buffer,
    accums: wgpu::Buffer,
    staging: wgpu::Buffer,
    query: wgpu::BindGroup,
    reduce: wgpu::BindGroup,
}

/// The GPU query engine for one map, on the caller's device: it keeps handles to the
/// `wgpu::Device` and `Queue` it is given (they are shared, like `Arc`s), so a host application,
/// the inspector, hands it its own.
pub struct GpuQuery {
    device: wgpu::Device,
    queue: wgpu::Queue,
    plan: Plan,
    pipelines: Pipelines,
    limits: wgpu::Limits,
    rays: wgpu::Buffer,
    visible: wgpu::Buffer,
    boundaries: wgpu::Buffer,
    secondaries: wgpu::Buffer,
    evidence_uniform: wgpu::Buffer,
    depth_in: wgpu::Buffer,
    robot_in: wgpu::Buffer,
    evidence_depth: wgpu::Buffer,
    observed: wgpu::Buffer,
    evidence_bind: wgpu::BindGroup,
    query_uniform: wgpu::Buffer,
    buffers: Option<QueryBuffers>,
    frame_ready: bool,
    jobs: Vec<PointJob>,
    prepared: Vec<PreparedPoint>,
    accums: Vec<Accum>,
    depth_words: Vec<u32>,
    robot_words: Vec<u32>,
    has_robot: Vec<bool>,
    poison_values: Vec<Accum>,
    lost: Option<Arc<Mutex<Option<String>>>>,
    /// Fill the result buffers with [`Accum::POISON`] before each cycle, so that a result the
    /// shaders leave unwritten cannot pass for one (tests turn it on; it costs an upload).
    pub poison: bool,
    /// How long a readback may wait for the GPU.
    pub timeout: Duration,
}

fn dispatch_grid(workgroups: u32, limits: &wgpu::Limits) -> Result<(u32, u32), GpuError> {
    let max = limits.max_compute_workgroups_per_dimension;
    let x = workgroups.min(max).max(1);
    let y = workgroups.div_ceil(x);
    if y > max {
        return Err(GpuError::Limit { what: "workgroups per dimension", needed: y as u64, limit: max as u64 });
    }
    Ok((x, y))
}

impl GpuQuery {
    /// Builds the map of `map`'s rig on the GPU (`map_build.wgsl`) and the pipelines.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, map: &DepthGridMap) -> Result<Self, GpuError> {
        let plan = Plan::new(map)?;
        let limits = device.limits();
        if limits.max_storage_buffers_per_shader_stage < 8 {
            return Err(GpuError::Limit {
                what: "storage buffers per shader stage",
                needed: 8,
                limit: limits.max_storage_buffers_per_shader_stage as u64,
            });
        }
        let s = plan.secondaries.len().max(1) as u64;
        let check = |binding: &'static str, needed: u64| {
            if needed > limits.max_storage_buffer_binding_size || needed > limits.max_buffer_size {
                Err(GpuError::BindingTooLarge {
                    binding,
                    needed,
                    limit: limits.max_storage_buffer_binding_size.min(limits.max_buffer_size),
                })
            } else {
                Ok(needed)
            }
        };
        let rays_size = check("the map's corner rays", s * plan.corners as u64 * 16)?;
        let visible_size = check("the map's visible intervals", s * plan.pixels() as u64 * 8)?;
        let frame_size = check("the frame's depth images", plan.total_pixels as u64 * 4)?;
        let device_ref = device;
        let engine = scoped(device, "building the pipelines and the map", || -> Result<Self, GpuError> {
            let pipelines = Pipelines::new(device);
            let buffer = |label: &'static str, size: u64, usage| {
                device_ref.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(label),
                    size: size.max(16),
                    usage,
                    mapped_at_creation: false,
                })
            };
            let rays = buffer("map corner rays", rays_size, STORAGE);
            let visible = buffer("map visible intervals", visible_size, STORAGE);
            let boundaries = buffer("grid boundaries", plan.boundaries.len() as u64 * 4, STORAGE);
            queue.write_buffer(&boundaries, 0, bytemuck::cast_slice(&plan.boundaries));
            let secondaries =
                buffer("secondary cameras", (plan.secondaries.len().max(1) * size_of::<Secondary>()) as u64, STORAGE);
            queue.write_buffer(&secondaries, 0, bytemuck::cast_slice(&plan.secondaries));
            let mut encoder =
                device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("map build") });
            let mut uniforms = Vec::new();
            for params in &plan.map_params {
                let u = buffer("map build params", size_of::<MapParams>() as u64, UNIFORM);
                queue.write_buffer(&u, 0, bytemuck::bytes_of(params));
                let corners_bind = pipelines.corner_rays.bind(device, &[&u, &rays]);
                let visible_bind = pipelines.visible_intervals.bind(device, &[&u, &rays, &visible]);
                let corners = dispatch_grid(plan.corners.div_ceil(WG_LINEAR), &limits)?;
                let pixels = dispatch_grid(plan.pixels().div_ceil(WG_LINEAR), &limits)?;
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("corner_rays"),
                    timestamp_writes: None,
                });
                pass.set_pipeline(&pipelines.corner_rays.pipeline);
                pass.set_bind_group(0, &corners_bind, &[]);
                pass.dispatch_workgroups(corners.0, corners.1, 1);
                drop(pass);
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("visible_intervals"),
                    timestamp_writes: None,
                });
                pass.set_pipeline(&pipelines.visible_intervals.pipeline);
                pass.set_bind_group(0, &visible_bind, &[]);
                pass.dispatch_workgroups(pixels.0, pixels.1, 1);
                drop(pass);
                uniforms.push(u);
            }
            queue.submit([encoder.finish()]);
            let evidence_uniform = buffer("evidence params", size_of::<EvidenceParams>() as u64, UNIFORM);
            let depth_in = buffer("depth images", frame_size, STORAGE);
            let robot_in = buffer("robot depth images", frame_size, STORAGE);
            let evidence_depth = buffer("evidence depth", frame_size, STORAGE);
            let observed = buffer("principal observed", plan.pixels() as u64 * 4, STORAGE);
            let evidence_bind = pipelines
                .frame_evidence
                .bind(device, &[&evidence_uniform, &depth_in, &robot_in, &evidence_depth, &observed]);
            let query_uniform = buffer("query params", size_of::<QueryParams>() as u64, UNIFORM);
            Ok(GpuQuery {
                device: device.clone(),
                queue: queue.clone(),
                plan: plan.clone(),
                pipelines,
                limits: limits.clone(),
                rays,
                visible,
                boundaries,
                secondaries,
                evidence_uniform,
                depth_in,
                robot_in,
                evidence_depth,
                observed,
                evidence_bind,
                query_uniform,
                buffers: None,
                frame_ready: false,
                jobs: Vec::new(),
                prepared: Vec::new(),
                accums: Vec::new(),
                depth_words: Vec::new(),
                robot_words: Vec::new(),
                has_robot: Vec::new(),
                poison_values: Vec::new(),
                lost: None,
                poison: false,
                timeout: Duration::from_secs(10),
            })
        })??;
        Ok(engine)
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
        let (mut depth, mut robot, mut has_robot) = (
            std::mem::take(&mut self.depth_words),
            std::mem::take(&mut self.robot_words),
            std::mem::take(&mut self.has_robot),
        );
        let packed = self.plan.pack_frame(frame, &mut depth, &mut robot, &mut has_robot);
        let result = packed.and_then(|()| self.run_evidence(&depth, &robot, &has_robot, shadow, UNITS_METRES));
        (self.depth_words, self.robot_words, self.has_robot) = (depth, robot, has_robot);
        result
    }

    /// Uploads 16-bit frames (units of each camera's `depth_scale`, 0 = invalid), one slice per
    /// camera in rig order, and computes their evidence.
    pub fn upload_frame_u16(
        &mut self,
        depth: &[&[u16]],
        robot: Option<&[&[u16]]>,
        shadow: RobotShadow,
    ) -> Result<(), GpuError> {
        let (mut d, mut r, mut has_robot) = (
            std::mem::take(&mut self.depth_words),
            std::mem::take(&mut self.robot_words),
            std::mem::take(&mut self.has_robot),
        );
        let packed = self.plan.pack_frame_u16(depth, robot, &mut d, &mut r, &mut has_robot);
        let result = packed.and_then(|()| self.run_evidence(&d, &r, &has_robot, shadow, UNITS_U16));
        (self.depth_words, self.robot_words, self.has_robot) = (d, r, has_robot);
        result
    }

    fn run_evidence(
        &mut self,
        depth: &[u32],
        robot: &[u32],
        has_robot: &[bool],
        shadow: RobotShadow,
        units: u32,
    ) -> Result<(), GpuError> {
        self.check_lost()?;
        self.frame_ready = false;
        let params = self.plan.evidence_params(shadow, units, has_robot);
        let groups = dispatch_grid(self.plan.total_pixels.div_ceil(WG_LINEAR), &self.limits)?;
        scoped(&self.device, "uploading a frame", || {
            self.queue.write_buffer(&self.evidence_uniform, 0, bytemuck::bytes_of(&params));
            self.queue.write_buffer(&self.depth_in, 0, bytemuck::cast_slice(depth));
            if has_robot.iter().any(|&r| r) {
                self.queue.write_buffer(&self.robot_in, 0, bytemuck::cast_slice(robot));
            }
            let mut encoder =
                self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("frame_evidence") });
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("frame_evidence"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.pipelines.frame_evidence.pipeline);
            pass.set_bind_group(0, &self.evidence_bind, &[]);
            pass.dispatch_workgroups(groups.0, groups.1, 1);
            drop(pass);
            self.queue.submit([encoder.finish()]);
        })?;
        self.frame_ready = true;
        Ok(())
    }

    fn ensure_capacity(&mut self, points: u32, jobs: u32) -> Result<(), GpuError> {
        if let Some(b) = &self.buffers
            && b.point_capacity >= points
            && b.job_capacity >= jobs
        {
            return Ok(());
        }
        let (old_points, old_jobs) = self.buffers.as_ref().map_or((0, 0), |b| (b.point_capacity, b.job_capacity));
        let point_capacity = points.max(old_points).max(16).next_power_of_two();
        let job_capacity = jobs.max(old_jobs).max(64).next_power_of_two();
        let limit = self.limits.max_storage_buffer_binding_size.min(self.limits.max_buffer_size);
        let accum = size_of::<Accum>() as u64;
        let max_jobs = (limit / accum).min(u32::MAX as u64) as u32;
        if jobs > max_jobs {
            return Err(GpuError::BindingTooLarge {
                binding: "the query's per-tile partials",
                needed: jobs as u64 * accum,
                limit,
            });
        }
        let job_capacity = job_capacity.min(max_jobs);
        let device = &self.device;
        let buffers = scoped(device, "sizing the query buffers", || {
            let buffer = |label: &'static str, size: u64, usage| {
                device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(label),
                    size,
                    usage,
                    mapped_at_creation: false,
                })
            };
            let points = buffer("control point jobs", point_capacity as u64 * size_of::<PointJob>() as u64, STORAGE);
            let partials = buffer("query partials", job_capacity as u64 * accum, STORAGE);
            let accums = buffer("query results", point_capacity as u64 * accum, STORAGE);
            let staging = buffer(
                "query readback",
                point_capacity as u64 * accum,
                wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            );
            let q = &self.pipelines.query;
            let query = q.bind(
                device,
                &[
                    &self.query_uniform,
                    &self.boundaries,
                    &self.secondaries,
                    &self.rays,
                    &self.visible,
                    &self.evidence_depth,
                    &self.observed,
                    &points,
                    &partials,
                ],
            );
            let reduce = self.pipelines.query_reduce.bind(device, &[&self.query_uniform, &points, &partials, &accums]);
            QueryBuffers { point_capacity, job_capacity, points, partials, accums, staging, query, reduce }
        })?;
        self.buffers = Some(buffers);
        self.poison_values = vec![Accum::POISON; point_capacity.max(job_capacity) as usize];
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
        out.clear();
        out.extend(
            points
                .iter()
                .zip(&self.prepared)
                .zip(&self.accums)
                .map(|((point, prepared), accum)| self.plan.finish(point, prepared, accum, options.mode)),
        );
        Ok(())
    }

    /// The cycle up to the per-point accumulators (principal frame, f32), as `query_reduce`
    /// wrote them; [`Plan::finish`] turns them into results.
    pub fn evaluate_accums(&mut self, points: &[ControlPoint], options: &QueryOptions) -> Result<&[Accum], GpuError> {
        for (n, p) in points.iter().enumerate() {
            p.validate(std::path::Path::new("<control points>"), n + 1)?;
        }
        self.check_lost()?;
        if !self.frame_ready {
            return Err(GpuError::NoFrame);
        }
        let n = u32::try_from(points.len()).map_err(|_| GpuError::Limit {
            what: "control points",
            needed: points.len() as u64,
            limit: u32::MAX as u64,
        })?;
        let job_count = self.plan.prepare_points(points, options.mode, &mut self.jobs, &mut self.prepared);
        self.ensure_capacity(n, job_count)?;
        self.accums.resize(points.len(), Accum::default());
        if n == 0 {
            return Ok(&self.accums);
        }
        let params = self.plan.query_params(options, job_count, n);
        let query_groups = dispatch_grid(job_count, &self.limits)?;
        let reduce_groups = dispatch_grid(n.div_ceil(WG_LINEAR), &self.limits)?;
        let b = self.buffers.as_ref().expect("sized above");
        let accum_bytes = n as u64 * size_of::<Accum>() as u64;
        let submission = scoped(&self.device, "a query cycle", || {
            self.queue.write_buffer(&self.query_uniform, 0, bytemuck::bytes_of(&params));
            self.queue.write_buffer(&b.points, 0, bytemuck::cast_slice(&self.jobs));
            if self.poison {
                self.queue.write_buffer(&b.accums, 0, bytemuck::cast_slice(&self.poison_values[..n as usize]));
                if job_count > 0 {
                    self.queue.write_buffer(
                        &b.partials,
                        0,
                        bytemuck::cast_slice(&self.poison_values[..job_count as usize]),
                    );
                }
            }
            let mut encoder =
                self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("query cycle") });
            if job_count > 0 {
                let mut pass = encoder
                    .begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("query"), timestamp_writes: None });
                pass.set_pipeline(&self.pipelines.query.pipeline);
                pass.set_bind_group(0, &b.query, &[]);
                pass.dispatch_workgroups(query_groups.0, query_groups.1, 1);
            }
            {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("query_reduce"),
                    timestamp_writes: None,
                });
                pass.set_pipeline(&self.pipelines.query_reduce.pipeline);
                pass.set_bind_group(0, &b.reduce, &[]);
                pass.dispatch_workgroups(reduce_groups.0, reduce_groups.1, 1);
            }
            encoder.copy_buffer_to_buffer(&b.accums, 0, &b.staging, 0, accum_bytes);
            self.queue.submit([encoder.finish()])
        })?;
        let result = read_back(
            &self.device,
            &b.staging,
            submission,
            &mut self.accums,
            self.timeout,
            "reading the query results back",
        );
        self.check_lost()?;
        result?;
        Ok(&self.accums)
    }

    /// Reads the map's tables back (tests, inspection).
    pub fn read_map(&self) -> Result<GpuMapTables, GpuError> {
        let s = self.plan.secondaries.len();
        let mut corner_rays = vec![[0.0f32; 4]; s * self.plan.corners as usize];
        let mut visible = vec![[0.0f32; 2]; s * self.plan.pixels() as usize];
        self.read_buffer(&self.rays, &mut corner_rays)?;
        self.read_buffer(&self.visible, &mut visible)?;
        Ok(GpuMapTables { corner_rays, visible })
    }

    /// Reads the uploaded frame's evidence back (tests, inspection).
    pub fn read_evidence(&self) -> Result<GpuEvidence, GpuError> {
        if !self.frame_ready {
            return Err(GpuError::NoFrame);
        }
        let mut depth = vec![0.0f32; self.plan.total_pixels as usize];
        let mut observed = vec![0u32; self.plan.pixels() as usize];
        self.read_buffer(&self.evidence_depth, &mut depth)?;
        self.read_buffer(&self.observed, &mut observed)?;
        Ok(GpuEvidence { depth, observed })
    }

    /// Copies the start of `buffer` into `out` through a staging buffer made for it.
    fn read_buffer<T: bytemuck::Pod>(&self, buffer: &wgpu::Buffer, out: &mut [T]) -> Result<(), GpuError> {
        let bytes = std::mem::size_of_val(out) as u64;
        if bytes == 0 {
            return Ok(());
        }
        let (staging, submission) = scoped(&self.device, "reading a buffer back", || {
            let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("readback"),
                size: bytes,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let mut encoder =
                self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("readback") });
            encoder.copy_buffer_to_buffer(buffer, 0, &staging, 0, bytes);
            let submission = self.queue.submit([encoder.finish()]);
            (staging, submission)
        })?;
        read_back(&self.device, &staging, submission, out, self.timeout, "reading a buffer back")
    }
}
