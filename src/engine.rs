//! [`Engine`]: the on-line phase with the life cycle every user has — built once from a map,
//! given each new frame, asked for the control points' distances as often as the controller
//! likes — on the CPU ([`Query`]), on a GPU ([`GpuQuery`]) or on the GPU path's CPU twins
//! ([`CpuTwin`]). Which one runs is decided here and nowhere else ([`Target::choose`]); the
//! command line, the bench, the inspector and the tests all ask an engine.

use std::sync::Arc;

use crate::error::{Error, Result};
use crate::frame::{Evidence, EvidenceBuffers, Frame, RobotShadow};
use crate::gpu::{AdapterPreference, CpuTwin, GpuContext, GpuQuery, describe_adapter};
use crate::map::DepthGridMap;
use crate::query::{ControlPoint, PointResult, Query, QueryOptions};

/// Where the user asks the query to run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Backend {
    /// A hardware GPU when there is one, otherwise the CPU path: on a software adapter
    /// (lavapipe) the CPU path is faster on the same cores.
    #[default]
    Auto,
    /// A GPU adapter, software (lavapipe) if no hardware one: an error when there is none.
    Gpu,
    /// The CPU path.
    Cpu,
}

impl std::str::FromStr for Backend {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "auto" => Ok(Backend::Auto),
            "gpu" => Ok(Backend::Gpu),
            "cpu" => Ok(Backend::Cpu),
            _ => Err(format!("unknown backend `{s}`: expected auto, gpu or cpu")),
        }
    }
}

/// A device engines run on: the CPU, a GPU (its handles are shared, so many maps can use one
/// device, and a host such as the inspector lends its own), or the GPU path's CPU twins.
#[derive(Clone, Debug)]
#[expect(clippy::large_enum_variant, reason = "made once per device, never moved in a loop")]
pub enum Target {
    Cpu,
    Gpu(GpuDevice),
    /// The WGSL passes run by their CPU twins: the GPU path's function without a GPU.
    Twin,
}

/// A wgpu device and queue with the adapter's description.
#[derive(Clone, Debug)]
pub struct GpuDevice {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
}

impl GpuDevice {
    /// Whether the adapter is a software one (lavapipe): the shaders run on the host's cores.
    pub fn is_software(&self) -> bool {
        self.info.device_type == wgpu::DeviceType::Cpu
    }
}

impl From<&GpuContext> for GpuDevice {
    fn from(c: &GpuContext) -> Self {
        GpuDevice { device: c.device.clone(), queue: c.queue.clone(), info: c.info.clone() }
    }
}

/// What [`Target::choose`] picked, and why, in words.
#[derive(Clone, Debug)]
pub struct Choice {
    pub target: Target,
    /// E.g. "backend auto: cpu: the only GPU adapter is llvmpipe (Cpu, Vulkan), a software one".
    pub reason: String,
}

impl Target {
    /// The one place where a [`Backend`] becomes a device. `Auto` takes a hardware GPU only and
    /// otherwise says what it found and why it was not used.
    pub fn choose(backend: Backend) -> Result<Choice> {
        let gpu = |preference| GpuContext::headless(preference).map(|c| Target::Gpu(GpuDevice::from(&c)));
        Ok(match backend {
            Backend::Cpu => Choice { target: Target::Cpu, reason: "backend cpu (asked for)".into() },
            Backend::Gpu => {
                let target = gpu(AdapterPreference::PreferHardware)?;
                let reason = match &target {
                    Target::Gpu(d) if d.is_software() => format!(
                        "backend {} (asked for; a software adapter: slower than the CPU path, and its driver \
                         ends an invocation's loops after 65,535 iterations, README \"What the distance guarantees\")",
                        target.describe()
                    ),
                    _ => format!("backend {} (asked for)", target.describe()),
                };
                Choice { reason, target }
            }
            Backend::Auto => match gpu(AdapterPreference::HardwareOnly) {
                Ok(target) => Choice { reason: format!("backend auto: {}", target.describe()), target },
                Err(e) => Choice { target: Target::Cpu, reason: format!("backend auto: cpu, {e}") },
            },
        })
    }

    /// [`Backend::Auto`]'s rule for a device a host already has (the inspector's window): a
    /// hardware GPU is used, a software one is not.
    pub fn auto_on(device: GpuDevice) -> Choice {
        let adapter = describe_adapter(&device.info);
        if device.is_software() {
            Choice {
                target: Target::Cpu,
                reason: format!(
                    "backend auto: cpu, the adapter {adapter} is software, slower than the CPU path on the same cores"
                ),
            }
        } else {
            Choice { target: Target::Gpu(device), reason: format!("backend auto: gpu on {adapter}") }
        }
    }

    /// The rows' name in reports: `cpu`, `twin` or `gpu (<adapter name>)`.
    pub fn name(&self) -> String {
        match self {
            Target::Cpu => "cpu".into(),
            Target::Twin => "twin".into(),
            Target::Gpu(d) => format!("gpu ({})", d.info.name),
        }
    }

    /// One line: `cpu`, `twin`, or `gpu on <adapter, type, backend, driver>`.
    pub fn describe(&self) -> String {
        match self {
            Target::Gpu(d) => format!("gpu on {}", describe_adapter(&d.info)),
            other => other.name(),
        }
    }

    /// An engine for `map` on this device (the GPU path builds the map's tables there).
    pub fn engine(&self, map: Arc<DepthGridMap>) -> Result<Engine> {
        let path = match self {
            Target::Cpu => {
                Path::Cpu { query: Query::shared(map.clone()), evidence: None, buffers: EvidenceBuffers::default() }
            }
            Target::Twin => Path::Twin(Box::new(CpuTwin::new(&map)?)),
            Target::Gpu(d) => Path::Gpu(Box::new(GpuQuery::new(&d.device, &d.queue, &map)?)),
        };
        Ok(Engine { target: self.clone(), path, map, frames: 0, ready: false })
    }
}

#[expect(clippy::large_enum_variant, reason = "one engine per map, never moved in a loop")]
enum Path {
    /// The CPU path: the query, the last frame's evidence and the buffers the next one is made
    /// in.
    Cpu {
        query: Query<'static>,
        evidence: Option<Arc<Evidence>>,
        buffers: EvidenceBuffers,
    },
    Gpu(Box<GpuQuery>),
    Twin(Box<CpuTwin>),
}

/// The on-line phase for one map on one [`Target`].
pub struct Engine {
    target: Target,
    path: Path,
    map: Arc<DepthGridMap>,
    frames: u64,
    /// Whether the last `new_frame` succeeded: after a refused frame no answer comes from the
    /// frame before it.
    ready: bool,
}

impl std::fmt::Debug for Engine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Engine").field("target", &self.target.describe()).field("frames", &self.frames).finish()
    }
}

impl Engine {
    /// An engine on the CPU.
    pub fn cpu(map: Arc<DepthGridMap>) -> Self {
        Engine {
            target: Target::Cpu,
            path: Path::Cpu { query: Query::shared(map.clone()), evidence: None, buffers: EvidenceBuffers::default() },
            map,
            frames: 0,
            ready: false,
        }
    }

    /// The device that runs it.
    pub fn target(&self) -> &Target {
        &self.target
    }

    pub fn map(&self) -> &DepthGridMap {
        &self.map
    }

    /// The CPU path's evidence of the current frame, shared, for a host that also shows it (the
    /// GPU paths keep theirs on the device: `None`).
    pub fn evidence(&self) -> Option<Arc<Evidence>> {
        match &self.path {
            Path::Cpu { evidence, .. } if self.ready => evidence.clone(),
            _ => None,
        }
    }

    /// Frames given so far.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Takes a new frame (metres, the map's rig): what its pixels say and the query's per-frame
    /// state, once per frame. A frame refused here leaves the engine with no frame: stale answers
    /// are never given.
    pub fn new_frame(&mut self, frame: &Frame, shadow: RobotShadow) -> Result<()> {
        self.ready = false;
        frame.check(self.map.rig(), std::path::Path::new("<frame>"))?;
        match &mut self.path {
            Path::Cpu { query, evidence, buffers } => {
                // The last frame's images are reused when nothing else holds them.
                if let Some(last) = evidence.take().and_then(|e| Arc::try_unwrap(e).ok()) {
                    last.recycle(buffers);
                }
                // The query's per-frame state is made here, once, not in the first cycle.
                let made = Arc::new(Evidence::new_in(self.map.rig(), frame, shadow, buffers));
                query.prepare_frame(&made)?;
                *evidence = Some(made);
            }
            Path::Gpu(gpu) => gpu.upload_frame(frame, shadow)?,
            Path::Twin(twin) => twin.upload_frame(frame, shadow)?,
        }
        self.frames += 1;
        self.ready = true;
        Ok(())
    }

    /// One query cycle on the last frame: every control point (validated first), results in
    /// the order of `points`.
    pub fn evaluate(&mut self, points: &[ControlPoint], options: &QueryOptions) -> Result<Vec<PointResult>> {
        if !self.ready {
            return Err(Error::NoFrame);
        }
        if options.capability_rule && !matches!(self.path, Path::Cpu { .. }) {
            return Err(Error::Option {
                option: "capability_rule".into(),
                message: "the GPU path and its CPU twins do not implement the detection-capability rule yet: use the CPU backend".into(),
            });
        }
        match &mut self.path {
            Path::Cpu { query, evidence, .. } => {
                query.evaluate(evidence.as_ref().ok_or(Error::NoFrame)?, points, options)
            }
            Path::Gpu(gpu) => Ok(gpu.evaluate(points, options)?),
            Path::Twin(twin) => Ok(twin.evaluate(points, options)?),
        }
    }
}
