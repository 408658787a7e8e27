//! Live mode on the library's monitor (`depthgrid::monitor`), fed as on a robot: a thread per
//! camera renders its source's images at the camera's frame rate on its own clock and submits
//! them, a joint thread submits the robot's joint state (500 Hz for the bundled arm), and a
//! query thread asks the monitor once per request the UI makes as it draws, then hands back
//! the answer with the frame it was computed from ([`depthgrid::monitor::Monitor::frame_of`]):
//! the views draw that frame's images and evidence, so the slices and the table are of the
//! frame the answer names. The UI thread only moves requests and answers in and out of slots:
//! it never waits for the monitor, a render or a slice.
//!
//! Pausing stops the cameras submitting; the joints and the queries go on, so that the
//! monitor's staleness rule shows: once the principal image is older than its maximum age,
//! every point is unknown.
//!
//! Time is the inspector's [`Clock`]: the monitor's clock, the cameras' and joints' timestamps
//! and every measured duration.

pub mod source;
mod threads;

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError};
use std::time::Duration;

use depthgrid::map::DepthGridMap;
use depthgrid::monitor::{Answer, Monitor, MonitorConfig, RobotRenderer, UrdfRenderer};
use depthgrid::query::ControlPoint;

use crate::analysis::{Analysis, Settings, SliceKey};
use crate::clock::Clock;

pub use source::{AnimatedScene, LivePoint, LiveSource};

/// What the UI asks for as it draws: an answer with these settings, and the analysis views it shows.
#[derive(Clone, Debug, PartialEq)]
pub struct LiveRequest {
    pub settings: Settings,
    /// Slices the visible view draws.
    pub slices: Vec<SliceKey>,
    pub calibration: bool,
}

/// One query's answer, with what the views draw of it.
#[derive(Clone, Debug)]
pub struct LiveAnswer {
    /// The monitor's answer: per point results, why unknown, the frame, per camera the ages.
    pub answer: Answer,
    /// Source time of the control points (seconds).
    pub t: f64,
    /// The points asked (the settings' `rho`) and their own radii.
    pub points: Vec<ControlPoint>,
    pub radii: Vec<Option<f64>>,
    /// The frame the answer was computed from, its evidence and the answer's results (`None`
    /// before the monitor's first frame).
    pub analysis: Option<Analysis>,
    /// How long the monitor's `query` took.
    pub query_time: Duration,
    /// When this is the first answer from a new principal image: from its submission to the
    /// return of this query.
    pub frame_to_answer: Option<Duration>,
}

/// Configures live mode.
#[derive(Clone, Debug, PartialEq)]
pub struct LiveConfig {
    /// Every camera's maximum age (the monitor's `max_age`).
    pub max_age: Duration,
    /// Source time at the start (seconds).
    pub t_offset: f64,
    /// Generations of the analyses start after this one (textures refresh on a new one).
    pub first_generation: u64,
}

/// What a camera thread has done, for the panel.
#[derive(Clone, Debug, Default)]
pub struct CameraActivity {
    /// Images the monitor accepted.
    pub submitted: u64,
    /// The last accepted image's timestamp (the monitor's clock).
    pub last_at: Option<Duration>,
    /// The last render's duration.
    pub render_time: Option<Duration>,
    /// Recent accepted images: sequence number, timestamp, when submitted.
    pub recent: VecDeque<(u64, Duration, Duration)>,
    /// The last refusal or missing image, in words.
    pub error: Option<String>,
}

impl CameraActivity {
    const RECENT: usize = 64;

    /// Images per second over the recent timestamps.
    pub fn rate(&self) -> Option<f64> {
        let (first, last) = (self.recent.front()?, self.recent.back()?);
        let span = last.1.checked_sub(first.1)?;
        (!span.is_zero()).then(|| (self.recent.len() - 1) as f64 / span.as_secs_f64())
    }
}

/// What the joint thread has done.
#[derive(Clone, Debug, Default)]
pub struct JointActivity {
    pub submitted: u64,
    pub last_at: Option<Duration>,
    pub error: Option<String>,
}

/// The request slot between the UI and the query thread.
#[derive(Default)]
struct Requests {
    pending: Option<LiveRequest>,
    stop: bool,
}

/// What the threads and the UI share: every lock is held only to move a value.
struct Shared {
    monitor: Monitor,
    source: Arc<dyn LiveSource>,
    clock: Arc<dyn Clock>,
    /// The clock's time at the start: source time `t_offset` then.
    start: Duration,
    config: LiveConfig,
    stop: AtomicBool,
    paused: AtomicBool,
    cameras: Vec<Mutex<CameraActivity>>,
    joints: Mutex<JointActivity>,
    requests: Mutex<Requests>,
    bell: Condvar,
    answer: Mutex<Option<LiveAnswer>>,
    /// The last query the monitor refused, in words.
    query_error: Mutex<Option<String>>,
    wake: Box<dyn Fn() + Send + Sync>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

impl Shared {
    fn stopped(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    /// Source time at clock time `now`.
    fn source_time(&self, now: Duration) -> f64 {
        self.config.t_offset + now.saturating_sub(self.start).as_secs_f64()
    }

    /// Waits (polling, so that a manual clock works) until the clock reads `deadline`; `false`
    /// when stopped first.
    fn wait_until(&self, deadline: Duration) -> bool {
        loop {
            if self.stopped() {
                return false;
            }
            let now = self.clock.now();
            if now >= deadline {
                return true;
            }
            std::thread::sleep((deadline - now).min(Duration::from_millis(2)));
        }
    }
}

/// A running mean over the last few durations.
#[derive(Clone, Debug, Default)]
pub struct RateMeter {
    recent: VecDeque<Duration>,
}

impl RateMeter {
    const WINDOW: usize = 30;

    pub fn push(&mut self, d: Duration) {
        if self.recent.len() == Self::WINDOW {
            self.recent.pop_front();
        }
        self.recent.push_back(d);
    }

    /// Events per second if each took its duration; `None` before the first, or when no time
    /// was measured.
    pub fn per_second(&self) -> Option<f64> {
        let total: Duration = self.recent.iter().sum();
        (!self.recent.is_empty() && !total.is_zero()).then(|| self.recent.len() as f64 / total.as_secs_f64())
    }

    pub fn mean(&self) -> Option<Duration> {
        (!self.recent.is_empty()).then(|| self.recent.iter().sum::<Duration>() / self.recent.len() as u32)
    }

    pub fn median(&self) -> Option<Duration> {
        let mut sorted: Vec<Duration> = self.recent.iter().copied().collect();
        sorted.sort();
        sorted.get(sorted.len().checked_sub(1)? / 2).copied()
    }

    pub fn len(&self) -> usize {
        self.recent.len()
    }

    pub fn is_empty(&self) -> bool {
        self.recent.is_empty()
    }
}

/// Live mode: the monitor, its feeding threads and the UI's side of the slots.
pub struct Live {
    shared: Arc<Shared>,
    /// The newest answer taken.
    pub latest: Option<LiveAnswer>,
    /// Answers taken so far.
    pub answers: u64,
    /// The monitor's query time over the recent answers.
    pub query_time: RateMeter,
    /// Clock time between the recent answers.
    pub answer_interval: RateMeter,
    /// Frame-to-answer times of the recent principal images.
    pub frame_to_answer: RateMeter,
}

impl Live {
    /// Starts the monitor on `map` (on the CPU, with the rig's URDF renderer when it names one)
    /// and the threads playing `source`. `wake` is called when an answer is ready (the window's
    /// repaint).
    pub fn start(
        map: Arc<DepthGridMap>,
        source: Arc<dyn LiveSource>,
        clock: Arc<dyn Clock>,
        config: LiveConfig,
        wake: Box<dyn Fn() + Send + Sync>,
    ) -> depthgrid::Result<Self> {
        let rig = map.rig().clone();
        let mut monitor_config = MonitorConfig::new(&rig);
        monitor_config.max_age = vec![config.max_age; rig.cameras.len()];
        let mut builder = Monitor::builder(map).config(monitor_config).clock(clock.clone());
        if let Some(renderer) = UrdfRenderer::new(&rig) {
            builder = builder.renderer(Arc::new(renderer) as Arc<dyn RobotRenderer>);
        }
        let monitor = builder.start()?;
        let start = clock.now();
        let shared = Arc::new(Shared {
            monitor,
            source,
            clock,
            start,
            config,
            stop: AtomicBool::new(false),
            paused: AtomicBool::new(false),
            cameras: rig.cameras.iter().map(|_| Mutex::new(CameraActivity::default())).collect(),
            joints: Mutex::new(JointActivity::default()),
            requests: Mutex::new(Requests::default()),
            bell: Condvar::new(),
            answer: Mutex::new(None),
            query_error: Mutex::new(None),
            wake,
        });
        threads::spawn(&shared)?;
        Ok(Live {
            shared,
            latest: None,
            answers: 0,
            query_time: RateMeter::default(),
            answer_interval: RateMeter::default(),
            frame_to_answer: RateMeter::default(),
        })
    }

    pub fn monitor(&self) -> &Monitor {
        &self.shared.monitor
    }

    pub fn source(&self) -> &dyn LiveSource {
        &*self.shared.source
    }

    pub fn config(&self) -> &LiveConfig {
        &self.shared.config
    }

    /// The clock's time at the start (source time `t_offset`).
    pub fn start_time(&self) -> Duration {
        self.shared.start
    }

    /// Camera `k`'s phase: cameras are not synchronized; the principal's first image comes
    /// last, so that its first frame has every secondary camera's first image.
    pub fn camera_phase(&self, k: usize) -> Duration {
        threads::camera_phase(&self.shared, k)
    }

    pub fn paused(&self) -> bool {
        self.shared.paused.load(Ordering::Relaxed)
    }

    /// Pausing stops the cameras submitting (the joints and the queries go on).
    pub fn set_paused(&self, paused: bool) {
        self.shared.paused.store(paused, Ordering::Relaxed);
    }

    pub fn camera_activity(&self, k: usize) -> CameraActivity {
        self.shared.cameras.get(k).map(|c| lock(c).clone()).unwrap_or_default()
    }

    pub fn joint_activity(&self) -> JointActivity {
        lock(&self.shared.joints).clone()
    }

    /// The last query the monitor refused (the points or options were bad), in words.
    pub fn query_error(&self) -> Option<String> {
        lock(&self.shared.query_error).clone()
    }

    /// Asks for an answer with `request` (replacing one not yet taken). Never waits.
    pub fn request(&self, request: LiveRequest) {
        lock(&self.shared.requests).pending = Some(request);
        self.shared.bell.notify_one();
    }

    /// Takes the newest answer, if a new one came. Never waits.
    pub fn receive(&mut self) -> Option<&LiveAnswer> {
        let answer = lock(&self.shared.answer).take()?;
        self.query_time.push(answer.query_time);
        if let Some(previous) = &self.latest {
            self.answer_interval.push(answer.answer.at.saturating_sub(previous.answer.at));
        }
        if let Some(d) = answer.frame_to_answer {
            self.frame_to_answer.push(d);
        }
        self.answers += 1;
        self.latest = Some(answer);
        self.latest.as_ref()
    }
}

impl Drop for Live {
    /// Stops the threads without waiting for them: a camera thread in a render ends after it.
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        lock(&self.shared.requests).stop = true;
        self.shared.bell.notify_all();
    }
}
