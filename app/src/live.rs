//! Live mode: the bundled scene animated by [`scene_at`], rendered and evaluated on a worker thread
//! so that the window stays responsive; the UI sends a request and shows the latest answer.
//!
//! Every time reading goes through a [`Clock`], and only the worker reads it. The worker runs the
//! query on its own CPU engine.

use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender, channel};
use std::thread::JoinHandle;
use std::time::Duration;

use depthgrid::Engine;
use depthgrid::map::DepthGridMap;
use depthgrid::query::ControlPoint;
use depthgrid::scene::bundled::scene_at;

use crate::analysis::{Analysis, Evaluator, Settings, SliceKey};
use crate::clock::Clock;

/// What the UI asks of the worker: one frame of the animation.
#[derive(Clone, Debug)]
pub struct LiveRequest {
    pub settings: Settings,
    /// Slices the visible view draws.
    pub slices: Vec<SliceKey>,
    pub calibration: bool,
}

/// One animation frame, evaluated.
#[derive(Clone, Debug)]
pub struct LiveFrame {
    /// Animation time (seconds).
    pub t: f64,
    /// The control points at `t`, as the scene gives them (before the settings' `rho`).
    pub points: Vec<ControlPoint>,
    pub analysis: Analysis,
    /// Wall time of the whole frame: render, evidence, query, slices.
    pub frame_time: Duration,
}

/// The worker and the UI's side of its channels.
pub struct Live {
    requests: Option<Sender<LiveRequest>>,
    frames: Receiver<LiveFrame>,
    worker: Option<JoinHandle<()>>,
    /// A request is out and its frame not yet back.
    pub in_flight: bool,
    /// No new request is sent while paused; the last frame stays.
    pub paused: bool,
    pub latest: Option<LiveFrame>,
    /// Query cycles per second over the recent frames (the library's `evaluate` alone).
    pub query_rate: RateMeter,
}

/// A running mean over the last few durations.
#[derive(Clone, Debug, Default)]
pub struct RateMeter {
    recent: Vec<Duration>,
}

impl RateMeter {
    const WINDOW: usize = 30;

    pub fn push(&mut self, d: Duration) {
        if self.recent.len() == Self::WINDOW {
            self.recent.remove(0);
        }
        self.recent.push(d);
    }

    /// Events per second; `None` before the first, or when no time was measured.
    pub fn per_second(&self) -> Option<f64> {
        let total: Duration = self.recent.iter().sum();
        (!self.recent.is_empty() && !total.is_zero()).then(|| self.recent.len() as f64 / total.as_secs_f64())
    }

    pub fn mean(&self) -> Option<Duration> {
        (!self.recent.is_empty()).then(|| self.recent.iter().sum::<Duration>() / self.recent.len() as u32)
    }
}

impl Live {
    /// Starts the worker. Animation time is `t_offset` plus the clock's time since the start.
    /// `wake` is called when a frame is ready (the window's repaint).
    pub fn start(
        map: Arc<DepthGridMap>,
        clock: Arc<dyn Clock>,
        t_offset: f64,
        first_generation: u64,
        wake: Box<dyn Fn() + Send>,
    ) -> Self {
        let (requests, inbox) = channel::<LiveRequest>();
        let (outbox, frames) = channel();
        let worker = std::thread::Builder::new()
            .name("depthgrid-live".into())
            .spawn(move || {
                let mut evaluator = Evaluator::new(Engine::cpu(map.clone()));
                let started = clock.now();
                let mut generation = first_generation;
                while let Ok(request) = inbox.recv() {
                    let begin = clock.now();
                    let t = t_offset + begin.saturating_sub(started).as_secs_f64();
                    let (scene, points) = scene_at(t);
                    let frame = depthgrid::scene::bundled::frame(map.rig(), &scene);
                    generation += 1;
                    let Ok(mut analysis) = Analysis::new(
                        &mut evaluator,
                        Arc::new(frame),
                        &points,
                        request.settings,
                        generation,
                        clock.as_ref(),
                    ) else {
                        // The scene renders the rig's own cameras and its points are valid.
                        unreachable!("the CPU engine evaluates the bundled scene")
                    };
                    for key in &request.slices {
                        analysis.ensure_slice(&map, *key);
                    }
                    if request.calibration {
                        analysis.ensure_calibration(&map);
                    }
                    let frame_time = clock.now().saturating_sub(begin);
                    if outbox.send(LiveFrame { t, points, analysis, frame_time }).is_err() {
                        break;
                    }
                    wake();
                }
            })
            .expect("the live worker thread starts");
        Live {
            requests: Some(requests),
            frames,
            worker: Some(worker),
            in_flight: false,
            paused: false,
            latest: None,
            query_rate: RateMeter::default(),
        }
    }

    /// Sends a request unless one is out or the animation is paused.
    pub fn request(&mut self, request: impl FnOnce() -> LiveRequest) {
        if !self.paused {
            self.request_now(request);
        }
    }

    /// Sends a request unless one is out, paused or not (a single step).
    pub fn request_now(&mut self, request: impl FnOnce() -> LiveRequest) {
        if self.in_flight {
            return;
        }
        if let Some(tx) = &self.requests
            && tx.send(request()).is_ok()
        {
            self.in_flight = true;
        }
    }

    /// Takes a finished frame, if any, waiting at most `timeout`.
    pub fn receive(&mut self, timeout: Duration) -> Option<&LiveFrame> {
        let frame =
            if timeout.is_zero() { self.frames.try_recv().ok() } else { self.frames.recv_timeout(timeout).ok() }?;
        self.in_flight = false;
        self.query_rate.push(frame.analysis.query_time);
        self.latest = Some(frame);
        self.latest.as_ref()
    }
}

impl Drop for Live {
    fn drop(&mut self) {
        // Closing the request channel ends the worker's loop after its current frame.
        self.requests = None;
        if let Some(worker) = self.worker.take() {
            let _ = worker.join();
        }
    }
}
