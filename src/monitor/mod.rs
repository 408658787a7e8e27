//! The monitor: cameras' frames and the robot's joint states submitted from any thread with
//! their timestamps, and distances asked for by a controller at its own rate, against the
//! latest consistent state, without either side waiting for the other.
//!
//! - **Submitting** ([`Monitor::submit_frame`], [`Monitor::submit_joints`]) checks the input
//!   (camera, size, timestamp) and moves it into a slot: a camera thread never waits for a
//!   frame's processing or a query. A camera's newer image replaces one not taken yet.
//! - **A worker thread** takes each principal image with every camera's newest one (the
//!   pairing rule of [`assemble`]), renders the robot in each at the joint state interpolated at
//!   that image's timestamp ([`RobotRenderer`], [`JointHistory::at`]), and prepares a frame on
//!   an [`Engine`] of its own, while the queries keep answering from the previous one; then it
//!   hands the engine over ([`exchange::Exchange`]).
//! - **A query** ([`Monitor::query`]) takes the newest prepared engine, if a new one is ready,
//!   and evaluates on it. Its answer names, per camera, the image (sequence number, timestamp)
//!   and joint state used, with their ages at the query. A principal image older than its
//!   maximum age makes every point [`Status::Unknown`] at distance 0; a stale or missing
//!   secondary camera abstains: its gray cells are neither cleared nor confirmed by it
//!   ([`QueryOptions::disabled_secondaries`], with which a cell is an obstacle unless a camera
//!   still counted clears it).
//!
//! **Time** is a [`Duration`] since an epoch the caller chooses, read from the monitor's
//! [`Clock`] (a [`SystemClock`] by default, whose epoch is the monitor's start: stamp with
//! [`Monitor::now`] or [`SystemClock::at`]; tests inject a [`ManualClock`]). A timestamp is
//! when the image was taken or the joints measured; each camera's and the joints' must
//! increase, and none may lie beyond the clock's now by more than
//! [`MonitorConfig::future_tolerance`], as it would never age.

pub mod answer;
pub mod assemble;
pub mod clock;
pub mod config;
pub mod exchange;
pub mod joints;
pub mod robot;
mod worker;

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;
use std::time::Duration;

use crate::engine::{Engine, Target};
use crate::error::{Error, Result};
use crate::frame::DepthImage;
use crate::map::DepthGridMap;
use crate::query::{ControlPoint, PointResult, QueryOptions, Status, validate_points};

pub use answer::{Answer, CameraInput, CameraState, CameraStatus, FrameInfo, FrameView, RobotImage, Unknown, Warning};
pub use assemble::camera_frame;
pub use clock::{Clock, ManualClock, SystemClock};
pub use config::{DEFAULT_MAX_AGE, MonitorConfig};
pub use joints::{JointHistory, JointSample, JointSource, JointState};
pub use robot::{RobotRenderer, UrdfRenderer};

use assemble::Submission;
use exchange::{Exchange, Inbox, Refusal};
use worker::Prepared;

/// Engines per monitor: one answering, one ready, one being prepared.
const ENGINES: usize = 3;

/// The last query's points and options, for the worker's warm-up cycle.
type Warm = Arc<(Vec<ControlPoint>, QueryOptions)>;

/// What the worker and the queries share.
struct Shared {
    map: Arc<DepthGridMap>,
    target: Target,
    config: MonitorConfig,
    clock: Arc<dyn Clock>,
    renderer: Option<Arc<dyn RobotRenderer>>,
    inbox: Inbox<Submission>,
    joints: Mutex<JointHistory>,
    exchange: Exchange<Prepared>,
    warm: Mutex<Option<Warm>>,
    frames: AtomicU64,
    failures: AtomicU64,
    last_failure: Mutex<Option<String>>,
}

impl Shared {
    fn record_failure(&self, message: String) {
        self.failures.fetch_add(1, Ordering::Relaxed);
        *lock(&self.last_failure) = Some(message);
    }

    /// One more engine, when every one is in use (after one was lost to a panic).
    fn new_engine(&self) -> Option<Prepared> {
        match self.target.engine(self.map.clone()) {
            Ok(engine) => Some(Prepared { engine, info: None, frame: None }),
            Err(e) => {
                self.record_failure(format!("a new engine: {e}"));
                None
            }
        }
    }
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// The query side's own state: only queries lock it.
struct QuerySide {
    current: Option<Prepared>,
    warm: Option<Warm>,
}

/// What the monitor has done so far.
#[derive(Clone, Debug, PartialEq)]
pub struct Health {
    /// Per camera, images accepted by `submit_frame`.
    pub accepted: Vec<u64>,
    /// Per camera, accepted images replaced by a newer one before the worker took them.
    pub dropped: Vec<u64>,
    /// Frames prepared and handed to the queries.
    pub frames: u64,
    /// Images, frames or warm-up cycles the worker could not process, and the last reason.
    pub failures: u64,
    pub last_failure: Option<String>,
    pub worker_running: bool,
}

/// Sets up a [`Monitor`]: the map, and optionally the device, the configuration, the robot
/// renderer and the clock.
pub struct MonitorBuilder {
    map: Arc<DepthGridMap>,
    target: Target,
    config: Option<MonitorConfig>,
    renderer: Option<Arc<dyn RobotRenderer>>,
    clock: Arc<dyn Clock>,
}

impl MonitorBuilder {
    /// The device its engines run on (the CPU by default).
    pub fn target(mut self, target: Target) -> Self {
        self.target = target;
        self
    }

    pub fn config(mut self, config: MonitorConfig) -> Self {
        self.config = Some(config);
        self
    }

    /// The robot model that renders the robot's depth per camera. Without one, frames carry no
    /// robot image: the robot reads as an obstacle.
    pub fn renderer(mut self, renderer: Arc<dyn RobotRenderer>) -> Self {
        self.renderer = Some(renderer);
        self
    }

    pub fn clock(mut self, clock: Arc<dyn Clock>) -> Self {
        self.clock = clock;
        self
    }

    /// Builds the engines (errors from the device come here) and starts the worker.
    pub fn start(self) -> Result<Monitor> {
        let rig = self.map.rig();
        let config = self.config.unwrap_or_else(|| MonitorConfig::new(rig));
        config.validate(rig)?;
        let engines = (0..ENGINES)
            .map(|_| self.target.engine(self.map.clone()).map(|engine| Prepared { engine, info: None, frame: None }))
            .collect::<Result<Vec<_>>>()?;
        let shared = Arc::new(Shared {
            inbox: Inbox::new(rig.cameras.len()),
            joints: Mutex::new(JointHistory::new(config.joint_history)),
            exchange: Exchange::new(engines),
            map: self.map,
            target: self.target,
            config,
            clock: self.clock,
            renderer: self.renderer,
            warm: Mutex::new(None),
            frames: AtomicU64::new(0),
            failures: AtomicU64::new(0),
            last_failure: Mutex::new(None),
        });
        let worker_shared = shared.clone();
        let worker = std::thread::Builder::new()
            .name("depthgrid-monitor".into())
            .spawn(move || worker::run(worker_shared))
            .map_err(|e| Error::Monitor { subject: "worker".into(), message: format!("cannot start: {e}") })?;
        Ok(Monitor { shared, query: Mutex::new(QuerySide { current: None, warm: None }), worker: Some(worker) })
    }
}

/// See the [module](self) documentation.
pub struct Monitor {
    shared: Arc<Shared>,
    query: Mutex<QuerySide>,
    worker: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for Monitor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Monitor").field("target", &self.shared.target.describe()).finish_non_exhaustive()
    }
}

impl Monitor {
    /// A monitor of `map`'s rig, on the CPU, with [`MonitorConfig::new`], no robot renderer and
    /// a [`SystemClock`], until set otherwise.
    pub fn builder(map: Arc<DepthGridMap>) -> MonitorBuilder {
        MonitorBuilder { map, target: Target::Cpu, config: None, renderer: None, clock: Arc::new(SystemClock::new()) }
    }

    /// Now on the monitor's clock.
    pub fn now(&self) -> Duration {
        self.shared.clock.now()
    }

    pub fn map(&self) -> &DepthGridMap {
        &self.shared.map
    }

    pub fn config(&self) -> &MonitorConfig {
        &self.shared.config
    }

    /// The rig index of camera `name`.
    pub fn camera(&self, name: &str) -> Option<usize> {
        self.shared.map.rig().cameras.iter().position(|c| c.name == name)
    }

    /// Submits camera `camera`'s (rig index) depth image taken at `at`: metres, the camera's
    /// raw image (remapped by the worker where the rig says so), its size the rig's; NaN,
    /// infinite and non-positive values are invalid. Returns the image's sequence number for
    /// this camera (1, 2, ...), as answers name it. Never waits for a frame's processing or a
    /// query.
    pub fn submit_frame(&self, camera: usize, at: Duration, depth: DepthImage) -> Result<u64> {
        let rig = self.shared.map.rig();
        let Some(c) = rig.cameras.get(camera) else {
            return Err(Error::Monitor {
                subject: format!("camera #{camera}"),
                message: format!("the rig has {} cameras", rig.cameras.len()),
            });
        };
        let i = c.intrinsics;
        if depth.width != i.width || depth.height != i.height || depth.metres.len() != i.pixel_count() {
            return Err(Error::Frame {
                path: assemble::SOURCE.into(),
                camera: c.name.clone(),
                message: format!(
                    "depth image is {}x{} with {} values, the rig says {}x{}",
                    depth.width,
                    depth.height,
                    depth.metres.len(),
                    i.width,
                    i.height
                ),
            });
        }
        let subject = || format!("camera `{}`", c.name);
        self.check_not_future(at, subject)?;
        self.shared
            .inbox
            .submit(camera, at, |seq| Submission { seq, at, depth })
            .map_err(|r| Error::Monitor { subject: subject(), message: refusal(r, at) })
    }

    /// Submits the robot's joint state measured at `at`. Every state has the joints of the
    /// first, finite; timestamps increase.
    pub fn submit_joints(&self, at: Duration, joints: &JointState) -> Result<()> {
        self.check_not_future(at, || "joint state".into())?;
        lock(&self.shared.joints).push(at, joints)
    }

    fn check_not_future(&self, at: Duration, subject: impl Fn() -> String) -> Result<()> {
        let now = self.now();
        if at > now.saturating_add(self.shared.config.future_tolerance) {
            return Err(Error::Monitor {
                subject: subject(),
                message: format!(
                    "timestamp {:.6} s is {:.3} ms after the monitor's clock ({:.6} s): it would never age",
                    at.as_secs_f64(),
                    at.saturating_sub(now).as_secs_f64() * 1e3,
                    now.as_secs_f64()
                ),
            });
        }
        Ok(())
    }

    /// The distances of `points` (validated first) on the newest prepared frame, with
    /// `options` (the secondary cameras it disables stay disabled; stale and missing ones are
    /// disabled too). Queries from several threads take turns; camera and joint threads never
    /// wait for one.
    pub fn query(&self, points: &[ControlPoint], options: &QueryOptions) -> Result<Answer> {
        validate_points(points)?;
        let mut q = lock(&self.query);
        let q = &mut *q;
        self.shared.exchange.swap(&mut q.current);
        if q.warm.as_ref().is_none_or(|w| w.0 != points || w.1 != *options) {
            let warm = Arc::new((points.to_vec(), *options));
            q.warm = Some(warm.clone());
            *lock(&self.shared.warm) = Some(warm);
        }
        // Read after the swap: ages are those of the frame actually answered from.
        let at = self.now();
        let config = &self.shared.config;
        let mut warnings = Vec::new();
        if self.worker.as_ref().is_none_or(|w| w.is_finished()) {
            warnings.push(Warning::WorkerStopped);
        }
        let unknown = |reason, frame, cameras, warnings| Answer {
            at,
            points: vec![unknown_point(); points.len()],
            unknown: Some(reason),
            frame,
            cameras,
            warnings,
        };
        let Some(current) = &mut q.current else {
            let cameras = (config.max_age.iter())
                .map(|&max_age| CameraStatus { state: CameraState::Missing, age: None, max_age, joints_age: None })
                .collect();
            return Ok(unknown(Unknown::NoFrame, None, cameras, warnings));
        };
        let info = current.info.clone().expect("a published engine has its frame");
        let cameras: Vec<CameraStatus> = info
            .cameras
            .iter()
            .zip(&config.max_age)
            .map(|(c, &max_age)| {
                let age = c.at.map(|t| at.saturating_sub(t));
                let state = match age {
                    None => CameraState::Missing,
                    Some(a) if a > max_age => CameraState::Stale,
                    Some(_) => CameraState::Fresh,
                };
                let joints_age = c.joints.as_ref().map(|j| at.saturating_sub(j.newest()));
                CameraStatus { state, age, max_age, joints_age }
            })
            .collect();
        warnings.extend(info.warnings.iter().cloned());
        if cameras[0].state != CameraState::Fresh {
            let reason =
                Unknown::PrincipalStale { age: cameras[0].age.unwrap_or(Duration::MAX), max_age: cameras[0].max_age };
            return Ok(unknown(reason, Some(info), cameras, warnings));
        }
        let mut options = *options;
        for (s, (c, input)) in cameras.iter().zip(&info.cameras).enumerate().skip(1) {
            if c.state != CameraState::Fresh {
                options.disabled_secondaries |= 1 << (s - 1);
                warnings.push(Warning::SecondaryAbstains { camera: input.camera.clone(), state: c.state });
            }
        }
        let points = current.engine.evaluate(points, &options)?;
        Ok(Answer { at, points, unknown: None, frame: Some(info), cameras, warnings })
    }

    /// The frame `answer` was computed from, with the engine's evidence of it, for a host that
    /// also shows what the cameras saw (the inspector's live mode). `None` for an answer with
    /// no frame, or once a later query has taken a newer frame. It locks the query side only,
    /// so it waits for a query running on another thread but never holds up a submitter or the
    /// worker, and it never takes a newer frame itself.
    pub fn frame_of(&self, answer: &Answer) -> Option<FrameView> {
        let named = answer.frame.as_ref()?;
        let q = lock(&self.query);
        let current = q.current.as_ref()?;
        let info = current.info.as_ref().filter(|info| Arc::ptr_eq(info, named))?;
        Some(FrameView { info: info.clone(), frame: current.frame.clone()?, evidence: current.engine.evidence() })
    }

    /// Counts of what was submitted, processed and refused.
    pub fn health(&self) -> Health {
        let (accepted, dropped) = self.shared.inbox.counts();
        Health {
            accepted,
            dropped,
            frames: self.shared.frames.load(Ordering::Relaxed),
            failures: self.shared.failures.load(Ordering::Relaxed),
            last_failure: lock(&self.shared.last_failure).clone(),
            worker_running: self.worker.as_ref().is_some_and(|w| !w.is_finished()),
        }
    }
}

impl Drop for Monitor {
    fn drop(&mut self) {
        self.shared.inbox.close();
        if let Some(worker) = self.worker.take() {
            let _ = worker.join();
        }
    }
}

fn unknown_point() -> PointResult {
    PointResult { distance: 0.0, direction: glam::DVec3::ZERO, count: 0, nearest: None, status: Status::Unknown }
}

fn refusal(r: Refusal, at: Duration) -> String {
    match r {
        Refusal::NotAfter(last) => format!(
            "timestamp {:.6} s is not after the camera's last one, {:.6} s: timestamps must increase",
            at.as_secs_f64(),
            last.as_secs_f64()
        ),
        Refusal::Closed => "the monitor is shutting down".into(),
    }
}

#[allow(dead_code, reason = "compile-time checks")]
fn assert_send_sync() {
    fn send<T: Send>() {}
    fn sync<T: Sync>() {}
    send::<Engine>();
    sync::<Monitor>();
    send::<Monitor>();
}
