//! The `stream` run of `depthgrid bench`: the monitor ([`crate::monitor`]) fed as on a robot.
//! Each camera submits the bundled rendered frame at its rate on its own thread (stamped on
//! submission), a joint thread submits the static joint state at 1 kHz, and a controller
//! thread queries the bundled points as fast as it can. Reported: the controller's cycles per
//! second and cycle time percentiles, and per image the time from its submission to the first
//! answer that uses it.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::engine::Target;
use crate::error::Result;
use crate::frame::DepthImage;
use crate::map::DepthGridMap;
use crate::monitor::{JointState, Monitor, MonitorConfig, RobotRenderer};
use crate::query::QueryOptions;
use crate::scene::bundled::STATIC_JOINTS;

use super::inputs::{Frames, bundled_points, rig};
use super::report::Goal;

/// What the stream run does.
#[derive(Clone, Debug, PartialEq)]
pub struct StreamConfig {
    /// Cameras of the bench rig (the bundled "right" and "left" first).
    pub cameras: usize,
    pub size: (u32, u32),
    /// Each camera's frame rate (Hz).
    pub camera_hz: f64,
    /// How long the controller queries, after the first frame is answered.
    pub duration: Duration,
    /// Every camera's maximum age: generous, so that a loaded machine still measures answers
    /// (ages are reported in the frame-to-answer times, not enforced here).
    pub max_age: Duration,
}

impl StreamConfig {
    /// The setup: the bundled scene, 2 cameras at 30 Hz, 640x480, for `seconds`.
    pub fn bundled(seconds: f64) -> Self {
        StreamConfig {
            cameras: 2,
            size: (640, 480),
            camera_hz: 30.0,
            duration: Duration::from_secs_f64(seconds),
            max_age: Duration::from_secs(1),
        }
    }
}

/// Median, 99th percentile and maximum (ms), and how many samples.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Percentiles {
    pub median: f64,
    pub p99: f64,
    pub max: f64,
    pub count: usize,
}

impl Percentiles {
    /// Of durations in ms (nearest-rank percentiles); zeros when empty.
    pub fn of(mut ms: Vec<f64>) -> Self {
        if ms.is_empty() {
            return Percentiles::default();
        }
        ms.sort_by(f64::total_cmp);
        let rank = |p: f64| ms[((p * ms.len() as f64).ceil() as usize).clamp(1, ms.len()) - 1];
        Percentiles { median: rank(0.5), p99: rank(0.99), max: ms[ms.len() - 1], count: ms.len() }
    }
}

/// The stream run's results.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StreamReport {
    pub cameras: usize,
    pub width: u32,
    pub height: u32,
    pub camera_hz: f64,
    pub points: usize,
    /// The engines' device.
    pub backend: String,
    pub seconds: f64,
    /// Controller cycles (queries answered from a frame) per second over the run; the cycle
    /// times are theirs.
    pub cycles_per_s: f64,
    pub cycle_median_ms: f64,
    pub cycle_p99_ms: f64,
    pub cycle_max_ms: f64,
    /// Principal images (each makes a frame): from `submit_frame` to the return of the first
    /// query whose answer names it.
    pub frame_to_answer_ms: Percentiles,
    /// Secondary images: they enter the next frame a principal image makes, so this includes
    /// waiting for it.
    pub secondary_frame_to_answer_ms: Percentiles,
    /// Images submitted, and frames the monitor built.
    pub images_submitted: u64,
    pub frames_built: u64,
    /// Answers that were not evaluated (a principal older than `max_age`), not counted as cycles.
    pub unknown_answers: usize,
    pub goals: Vec<Goal>,
}

/// Runs the stream on `target`'s engines.
pub fn run(config: &StreamConfig, target: &Target) -> Result<StreamReport> {
    let rig = rig(config.cameras, config.size.0, config.size.1);
    let map = Arc::new(DepthGridMap::build(&rig, &mut |_| {}));
    let frame = Frames::new().frame(&rig);
    let depth: Vec<DepthImage> = frame.cameras.iter().map(|c| c.depth.clone()).collect();
    // The bundled robot stands still: its image at the static joint state is the rendered one.
    let robot: Vec<Option<DepthImage>> = frame.cameras.iter().map(|c| c.robot.clone()).collect();
    let renderer: Arc<dyn RobotRenderer> = Arc::new(move |_: &JointState, k: usize| Ok(robot[k].clone()));
    let mut monitor_config = MonitorConfig::new(&rig);
    monitor_config.max_age = vec![config.max_age; config.cameras];
    let monitor = Monitor::builder(map).target(target.clone()).renderer(renderer).config(monitor_config).start()?;
    let backend = target.describe();
    let points = bundled_points(0.4);
    let options = QueryOptions { threads: 1, ..QueryOptions::default() };
    let joints: JointState = STATIC_JOINTS.iter().enumerate().map(|(i, q)| (format!("q{i}"), *q)).collect();
    let period = Duration::from_secs_f64(1.0 / config.camera_hz);
    // Per camera, each accepted image's sequence number and when it was submitted.
    let submitted: Vec<Mutex<Vec<(u64, Instant)>>> = (0..config.cameras).map(|_| Mutex::new(Vec::new())).collect();
    let first_answer = Mutex::new(None::<Instant>);
    let done = std::sync::atomic::AtomicBool::new(false);
    let stopped = || done.load(std::sync::atomic::Ordering::Relaxed);

    let (cycles, used, unknown, elapsed) = std::thread::scope(|s| -> Result<_> {
        for (k, image) in depth.iter().enumerate() {
            let (monitor, submitted, stopped) = (&monitor, &submitted, &stopped);
            s.spawn(move || {
                // Cameras start a little apart, as unsynchronized cameras do.
                let start = Instant::now() + period.mul_f64(k as f64 / config.cameras as f64);
                let mut n = 0u32;
                while !stopped() {
                    let tick = start + period * n;
                    n += 1;
                    std::thread::sleep(tick.saturating_duration_since(Instant::now()));
                    let image = image.clone();
                    let at = Instant::now();
                    if let Ok(seq) = monitor.submit_frame(k, monitor.now(), image) {
                        submitted[k].lock().unwrap_or_else(std::sync::PoisonError::into_inner).push((seq, at));
                    }
                }
            });
        }
        {
            let (monitor, joints, stopped) = (&monitor, &joints, &stopped);
            s.spawn(move || {
                while !stopped() {
                    let _ = monitor.submit_joints(monitor.now(), joints);
                    std::thread::sleep(Duration::from_millis(1));
                }
            });
        }
        let controller = s.spawn(|| -> Result<_> {
            // Wait for the first frame, then query flat out for the run's duration.
            while monitor.query(&points, &options)?.frame.is_none() {
                std::thread::sleep(Duration::from_micros(100));
            }
            *first_answer.lock().unwrap_or_else(std::sync::PoisonError::into_inner) = Some(Instant::now());
            let start = Instant::now();
            let mut cycles = Vec::new();
            // Per camera: (sequence number, when first answered), in order.
            let mut used: Vec<Vec<(u64, Instant)>> = vec![Vec::new(); config.cameras];
            let mut unknown = 0;
            while start.elapsed() < config.duration {
                let t = Instant::now();
                let answer = monitor.query(&points, &options)?;
                let end = Instant::now();
                if answer.unknown.is_some() {
                    unknown += 1;
                    continue;
                }
                cycles.push((end - t).as_secs_f64() * 1e3);
                let frame = answer.frame.as_ref().expect("a frame once answered");
                for (k, c) in frame.cameras.iter().enumerate() {
                    if let Some(seq) = c.seq
                        && used[k].last().is_none_or(|&(last, _)| seq > last)
                    {
                        used[k].push((seq, end));
                    }
                }
            }
            let elapsed = start.elapsed();
            done.store(true, std::sync::atomic::Ordering::Relaxed);
            Ok((cycles, used, unknown, elapsed))
        });
        let result = controller.join().expect("the controller thread");
        done.store(true, std::sync::atomic::Ordering::Relaxed);
        result
    })?;

    let first = first_answer.into_inner().unwrap_or_else(std::sync::PoisonError::into_inner);
    let latency = |k: usize| {
        let submitted = submitted[k].lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        let ms: Vec<f64> = used[k]
            .iter()
            .filter_map(|&(seq, answered)| {
                let (_, at) = submitted.iter().find(|(s, _)| *s == seq)?;
                // Images submitted before the controller started measuring are not counted.
                (first.is_some_and(|f| *at >= f)).then(|| (answered - *at).as_secs_f64() * 1e3)
            })
            .collect();
        ms
    };
    let frame_to_answer = Percentiles::of(latency(0));
    let secondary = Percentiles::of((1..config.cameras).flat_map(latency).collect());
    let cycle = Percentiles::of(cycles.clone());
    let cycles_per_s = cycles.len() as f64 / elapsed.as_secs_f64();
    let health = monitor.health();
    let goal = |name: &str, target: &str, measured: String, met: bool| Goal {
        name: name.into(),
        target: target.into(),
        measured,
        met: Some(met),
    };
    let goals = vec![
        goal("stream: cycles per second sustained", ">= 3000", format!("{cycles_per_s:.0}"), cycles_per_s >= 3000.0),
        goal("stream: p99 cycle", "<= 1 ms", format!("{:.3} ms", cycle.p99), cycle.p99 <= 1.0),
        goal(
            "stream: median frame to answer",
            "<= 5 ms",
            format!("{:.2} ms", frame_to_answer.median),
            frame_to_answer.count > 0 && frame_to_answer.median <= 5.0,
        ),
    ];
    Ok(StreamReport {
        cameras: config.cameras,
        width: config.size.0,
        height: config.size.1,
        camera_hz: config.camera_hz,
        points: points.len(),
        backend,
        seconds: elapsed.as_secs_f64(),
        cycles_per_s,
        cycle_median_ms: cycle.median,
        cycle_p99_ms: cycle.p99,
        cycle_max_ms: cycle.max,
        frame_to_answer_ms: frame_to_answer,
        secondary_frame_to_answer_ms: secondary,
        images_submitted: health.accepted.iter().sum(),
        frames_built: health.frames,
        unknown_answers: unknown,
        goals,
    })
}

impl StreamReport {
    /// The markdown section.
    pub fn markdown(&self) -> String {
        let mut s = format!(
            "\nStream (the monitor): {} cameras at {}x{} submitting at {} Hz on their own threads, joints at 1 kHz, \
             a controller querying {} points flat out for {:.1} s on {} (one query thread). Cycles are the \
             answers evaluated on a frame; frame to answer is from an image's submission to the first answer \
             that names it:\n\n",
            self.cameras, self.width, self.height, self.camera_hz, self.points, self.seconds, self.backend
        );
        s += "| cycles/s | cycle median ms | cycle p99 ms | cycle max ms | frame to answer median ms | p99 ms | secondary image to answer median ms | frames built | unknown answers |\n";
        s += "|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
        s += &format!(
            "| {:.0} | {:.4} | {:.3} | {:.2} | {:.2} | {:.2} | {:.2} | {} | {} |\n",
            self.cycles_per_s,
            self.cycle_median_ms,
            self.cycle_p99_ms,
            self.cycle_max_ms,
            self.frame_to_answer_ms.median,
            self.frame_to_answer_ms.p99,
            self.secondary_frame_to_answer_ms.median,
            self.frames_built,
            self.unknown_answers
        );
        s += "\n| stream goal | wanted | measured | met |\n|---|---|---|---|\n";
        for g in &self.goals {
            let met = if g.met == Some(true) { "yes" } else { "**no**" };
            s += &format!("| {} | {} | {} | {met} |\n", g.name, g.target, g.measured);
        }
        s
    }
}
