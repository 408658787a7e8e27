//! Medians of repeated runs.

use std::time::{Duration, Instant};

/// How many times a measurement runs: at least `min_runs`, at most `max_runs`, and otherwise as
/// many as fit in `budget` (judged from one untimed warm-up run).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Repeat {
    pub min_runs: usize,
    pub max_runs: usize,
    pub budget: Duration,
}

/// A median duration and the runs it was taken over.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Timing {
    pub median_ms: f64,
    pub runs: usize,
}

impl Timing {
    pub fn per_second(&self) -> f64 {
        1e3 / self.median_ms
    }
}

/// Runs `f` once to warm up, then `repeat`'s number of times; the median wall time. Where one
/// run is enough (`min_runs <= 1`) and the warm-up alone took the whole budget, the warm-up is
/// the sample.
pub fn measure(repeat: Repeat, mut f: impl FnMut()) -> Timing {
    let t = Instant::now();
    f();
    let warm_up = t.elapsed();
    if repeat.min_runs <= 1 && warm_up >= repeat.budget {
        return Timing { median_ms: warm_up.as_secs_f64() * 1e3, runs: 1 };
    }
    let fit = (repeat.budget.as_secs_f64() / warm_up.as_secs_f64().max(1e-9)) as usize;
    let runs = fit.clamp(repeat.min_runs.max(1), repeat.max_runs.max(repeat.min_runs).max(1));
    let mut times: Vec<Duration> = (0..runs)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed()
        })
        .collect();
    times.sort();
    let mid = if runs % 2 == 1 { times[runs / 2] } else { (times[runs / 2 - 1] + times[runs / 2]) / 2 };
    Timing { median_ms: mid.as_secs_f64() * 1e3, runs }
}

/// As [`measure`], but each run first calls `setup` on `state`, untimed, and times `f` alone:
/// a stage that needs a fresh input every run (the first cycle of a new frame).
pub fn measure_after<T>(
    repeat: Repeat,
    state: &mut T,
    mut setup: impl FnMut(&mut T),
    mut f: impl FnMut(&mut T),
) -> Timing {
    let mut run = || {
        setup(state);
        let t = Instant::now();
        f(state);
        t.elapsed()
    };
    let warm_up = run();
    if repeat.min_runs <= 1 && warm_up >= repeat.budget {
        return Timing { median_ms: warm_up.as_secs_f64() * 1e3, runs: 1 };
    }
    let fit = (repeat.budget.as_secs_f64() / warm_up.as_secs_f64().max(1e-9)) as usize;
    let runs = fit.clamp(repeat.min_runs.max(1), repeat.max_runs.max(repeat.min_runs).max(1));
    let mut times: Vec<Duration> = (0..runs).map(|_| run()).collect();
    times.sort();
    let mid = if runs % 2 == 1 { times[runs / 2] } else { (times[runs / 2 - 1] + times[runs / 2]) / 2 };
    Timing { median_ms: mid.as_secs_f64() * 1e3, runs }
}
