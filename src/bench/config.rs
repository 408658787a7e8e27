//! What a bench run measures and how often.

use std::time::Duration;

use super::stream::StreamConfig;
use super::timing::Repeat;

/// The sweeps (each varies one parameter from the bundled setup: 2 cameras at
/// `resolutions[0]`, the 9 bundled control points, `rho` 0.4 m) and the repetitions.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchConfig {
    pub name: String,
    /// Image sizes; the first is the base one. Intrinsics are scaled from the bundled 640x480.
    pub resolutions: Vec<(u32, u32)>,
    /// Camera counts: the bundled "right" and "left", then "back" and "front" around the robot.
    pub cameras: Vec<usize>,
    /// Control point counts, sampled near the robot's links from `seed`.
    pub points: Vec<usize>,
    /// Surveillance radii (metres) for the bundled points.
    pub rhos: Vec<f64>,
    /// Voxel sides (metres) of the voxel-grid baseline.
    pub voxel_sizes: Vec<f64>,
    /// Measure the baselines on every rig; else only on the base rig (2 cameras, base size).
    pub baselines_on_every_rig: bool,
    /// The depth grid's warm cycle (same frame again).
    pub cycle: Repeat,
    /// A new frame: the depth grid's evidence + first cycle, and the baselines' build and query.
    pub frame: Repeat,
    /// The offline map build.
    pub map: Repeat,
    pub seed: u64,
    /// The monitor fed by camera threads while a controller queries (`None`: not run).
    pub stream: Option<StreamConfig>,
    /// The robot's body for every camera of the bundled rig, at 640x480 (`None`: not run).
    pub robot_body: Option<Repeat>,
}

fn repeat(min_runs: usize, max_runs: usize, budget_ms: u64) -> Repeat {
    Repeat { min_runs, max_runs, budget: Duration::from_millis(budget_ms) }
}

impl BenchConfig {
    /// Every sweep of issue 5, medians of many runs (a few minutes on 2 cores).
    pub fn full() -> Self {
        BenchConfig {
            name: "full".into(),
            resolutions: vec![(640, 480), (1280, 720)],
            cameras: vec![1, 2, 3, 4],
            points: vec![1, 9, 100, 1_000, 10_000],
            rhos: vec![0.2, 0.4, 0.6, 0.8],
            voxel_sizes: vec![0.02, 0.01],
            baselines_on_every_rig: true,
            cycle: repeat(3, 201, 1_000),
            frame: repeat(3, 31, 2_000),
            map: repeat(3, 5, 3_000),
            seed: 0x6465_7074_6867_7264,
            stream: Some(StreamConfig::bundled(10.0)),
            robot_body: Some(repeat(5, 201, 1_000)),
        }
    }

    /// Fewer points of each sweep and few runs, the baselines on the base rig only, for CI (well
    /// under a minute on 2 cores).
    pub fn quick() -> Self {
        BenchConfig {
            name: "quick".into(),
            cameras: vec![1, 2, 4],
            points: vec![1, 9, 100, 1_000],
            rhos: vec![0.2, 0.4, 0.8],
            baselines_on_every_rig: false,
            cycle: repeat(3, 31, 100),
            frame: repeat(1, 3, 0),
            map: repeat(1, 1, 0),
            stream: Some(StreamConfig::bundled(2.0)),
            robot_body: Some(repeat(3, 31, 100)),
            ..BenchConfig::full()
        }
    }

    /// Tiny images and one run each: every row of the report, in a debug-build test.
    pub fn smoke() -> Self {
        BenchConfig {
            name: "smoke".into(),
            resolutions: vec![(64, 48), (96, 72)],
            cameras: vec![1, 2, 3],
            points: vec![1, 9, 30],
            rhos: vec![0.2, 0.4],
            voxel_sizes: vec![0.04, 0.02],
            cycle: repeat(1, 1, 0),
            frame: repeat(1, 1, 0),
            map: repeat(1, 1, 0),
            stream: Some(StreamConfig {
                size: (64, 48),
                duration: std::time::Duration::from_millis(500),
                ..StreamConfig::bundled(0.5)
            }),
            robot_body: Some(repeat(1, 1, 0)),
            ..BenchConfig::full()
        }
    }
}
