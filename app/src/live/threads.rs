//! Live mode's threads: one per camera, one for the joints, one for the queries.

use std::sync::Arc;
use std::time::Duration;

use depthgrid::frame::{Evidence, RobotShadow};
use depthgrid::query::ControlPoint;

use super::source::{first_tick_at_or_after, last_tick_at_or_before, tick};
use super::{CameraActivity, LiveAnswer, Shared, lock};
use crate::analysis::Analysis;

pub(super) fn spawn(shared: &Arc<Shared>) -> depthgrid::Result<()> {
    let start = |name: String, run: Box<dyn FnOnce() + Send>| {
        std::thread::Builder::new().name(name).spawn(run).map(drop).map_err(|e| depthgrid::Error::Monitor {
            subject: "live mode".into(),
            message: format!("cannot start a thread: {e}"),
        })
    };
    for k in 0..shared.cameras.len() {
        let s = shared.clone();
        start(format!("live-camera-{k}"), Box::new(move || camera(&s, k)))?;
    }
    let s = shared.clone();
    start("live-joints".into(), Box::new(move || joints(&s)))?;
    let s = shared.clone();
    start("live-query".into(), Box::new(move || query(&s)))
}

/// Camera `k`'s phase: `(n - 1 - k) / n` of its period for `n` cameras.
pub(super) fn camera_phase(shared: &Shared, k: usize) -> Duration {
    let n = shared.cameras.len().max(1);
    let period = Duration::from_secs_f64(1.0 / shared.source.camera_hz(k));
    period.mul_f64(n.saturating_sub(1 + k) as f64 / n as f64)
}

/// Renders each image ahead, for the first tick its render (as long as the last) can still
/// make, and submits it at that tick, stamped with it: the image shows the source at its
/// timestamp. A render slower than the period skips ticks: the camera then delivers less often.
fn camera(shared: &Shared, k: usize) {
    let hz = shared.source.camera_hz(k);
    let phase = camera_phase(shared, k);
    let mut next = 0u64;
    let mut render = Duration::ZERO;
    while !shared.stopped() {
        if shared.paused.load(std::sync::atomic::Ordering::Relaxed) {
            std::thread::sleep(Duration::from_millis(5));
            continue;
        }
        let elapsed = shared.clock.now().saturating_sub(shared.start);
        let n = first_tick_at_or_after(hz, phase, elapsed + render).max(next);
        next = n + 1;
        let at = tick(hz, phase, n);
        let begin = shared.clock.now();
        let image = shared.source.image(k, shared.config.t_offset + at.as_secs_f64());
        render = shared.clock.now().saturating_sub(begin);
        lock(&shared.cameras[k]).render_time = Some(render);
        if !shared.wait_until(shared.start + at) {
            return;
        }
        if shared.paused.load(std::sync::atomic::Ordering::Relaxed) {
            continue;
        }
        let Some(image) = image else {
            lock(&shared.cameras[k]).error = Some(format!("no image at t = {:.3} s", at.as_secs_f64()));
            continue;
        };
        let stamp = shared.start + at;
        // Locked across the submission: an answer naming this image may come before
        // `submit_frame` returns, and the query thread looks its image up in `recent` (a record
        // made after the lock was taken again was missed under load, and the frame-to-answer
        // time with it).
        let mut activity = lock(&shared.cameras[k]);
        let result = shared.monitor.submit_frame(k, stamp, image);
        let submitted = shared.clock.now();
        match result {
            Ok(seq) => {
                activity.submitted += 1;
                activity.last_at = Some(stamp);
                if activity.recent.len() == CameraActivity::RECENT {
                    activity.recent.pop_front();
                }
                activity.recent.push_back((seq, stamp, submitted));
            }
            Err(e) => activity.error = Some(e.to_string()),
        }
    }
}

/// Submits the source's joint state at each tick of its rate (the newest tick only, when late).
fn joints(shared: &Shared) {
    let hz = shared.source.joint_hz();
    let mut last = None;
    while !shared.stopped() {
        let elapsed = shared.clock.now().saturating_sub(shared.start);
        let n = last_tick_at_or_before(hz, elapsed);
        if last != Some(n) {
            last = Some(n);
            let at = tick(hz, Duration::ZERO, n);
            if let Some(state) = shared.source.joints(shared.config.t_offset + at.as_secs_f64()) {
                let result = shared.monitor.submit_joints(shared.start + at, &state);
                let mut activity = lock(&shared.joints);
                match result {
                    Ok(()) => {
                        activity.submitted += 1;
                        activity.last_at = Some(shared.start + at);
                    }
                    Err(e) => activity.error = Some(e.to_string()),
                }
            }
        }
        if !shared.wait_until(shared.start + tick(hz, Duration::ZERO, n + 1)) {
            return;
        }
    }
}

/// Answers each request: the points at the clock's now, the monitor's answer, the analysis of
/// the frame it names (slices and the calibration check as asked, kept while the frame is the same).
fn query(shared: &Shared) {
    let rig = shared.monitor.map().rig().clone();
    let mut analysis: Option<Analysis> = None;
    let mut last_principal = 0u64;
    loop {
        let request = {
            let mut r = lock(&shared.requests);
            loop {
                if r.stop {
                    return;
                }
                if let Some(request) = r.pending.take() {
                    break request;
                }
                r = shared.bell.wait(r).unwrap_or_else(std::sync::PoisonError::into_inner);
            }
        };
        let t = shared.source_time(shared.clock.now());
        let live_points = shared.source.points(t);
        let points: Vec<ControlPoint> =
            live_points.iter().map(|p| ControlPoint { rho: request.settings.rho, ..p.point.clone() }).collect();
        let radii = live_points.iter().map(|p| p.radius).collect();
        let begin = shared.clock.now();
        let answer = match shared.monitor.query(&points, &request.settings.query_options()) {
            Ok(answer) => answer,
            Err(e) => {
                *lock(&shared.query_error) = Some(e.to_string());
                continue;
            }
        };
        let returned = shared.clock.now();
        let query_time = returned.saturating_sub(begin);
        let mut frame_to_answer = None;
        let generation = answer.frame.as_ref().map(|info| shared.config.first_generation + info.number);
        if let (Some(generation), Some(info)) = (generation, &answer.frame) {
            if analysis.as_ref().is_none_or(|a| a.generation != generation) {
                // Only this thread queries: the answer's frame is still the current one.
                analysis = shared.monitor.frame_of(&answer).map(|view| {
                    let evidence = view
                        .evidence
                        .unwrap_or_else(|| Arc::new(Evidence::new(&rig, &view.frame, RobotShadow::default())));
                    Analysis::from_parts(view.frame, evidence, generation)
                });
            }
            if let Some(seq) = info.cameras[0].seq
                && seq > last_principal
            {
                last_principal = seq;
                let activity = lock(&shared.cameras[0]);
                frame_to_answer = (activity.recent.iter().find(|r| r.0 == seq))
                    .map(|&(_, _, submitted)| returned.saturating_sub(submitted));
            }
        }
        let current = analysis.as_mut().filter(|a| Some(a.generation) == generation);
        if let Some(a) = current {
            a.set_results(points.clone(), request.settings, answer.points.clone(), query_time);
            for key in &request.slices {
                a.ensure_slice(shared.monitor.map(), *key);
            }
            if request.calibration {
                a.ensure_calibration(shared.monitor.map());
            }
        }
        let live = LiveAnswer {
            analysis: analysis.clone().filter(|a| Some(a.generation) == generation),
            answer,
            t,
            points,
            radii,
            query_time,
            frame_to_answer,
        };
        *lock(&shared.answer) = Some(live);
        (shared.wake)();
    }
}
