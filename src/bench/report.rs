//! A bench run's results: the markdown tables, the JSON, and the performance goals checked.

use std::collections::BTreeMap;
use std::fmt::Write;

use super::machine::Machine;
use super::timing::Timing;

/// The paper's rate for the whole on-line algorithm (Sec. VIII: "around 300 Hz", 3.3 ms).
pub const PAPER_HZ: f64 = 300.0;

/// Which parameter a case varies from the base setup.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Sweep {
    Cameras,
    Points,
    Rho,
    Resolution,
}

impl Sweep {
    pub const ALL: [Sweep; 4] = [Sweep::Cameras, Sweep::Points, Sweep::Rho, Sweep::Resolution];

    pub fn name(self) -> &'static str {
        match self {
            Sweep::Cameras => "cameras",
            Sweep::Points => "points",
            Sweep::Rho => "rho",
            Sweep::Resolution => "resolution",
        }
    }
}

/// One implementation of the on-line cycle on one case.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CycleTiming {
    /// The engine's [`crate::engine::Target::name`]: `cpu`, `twin` or `gpu (<adapter>)`.
    pub backend: String,
    /// `Query::evaluate` on a frame already evaluated once (its verdicts memoized).
    pub warm: Timing,
    /// A new frame: `Engine::new_frame` (evidence and the per-frame state) and the first
    /// `Engine::evaluate`.
    pub new_frame: Timing,
    /// The new frame stage by stage, each on a fresh frame: for the CPU `evidence`
    /// (`Evidence::new`), `per-frame state` (`Query::prepare_frame`: block minima, tiles) and
    /// `first answer` (the first cycle, judging the gray cells it needs); for a GPU or the twin
    /// `upload + evidence` and `first answer`.
    pub stages: Vec<StageTiming>,
}

/// One stage of a new frame.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StageTiming {
    pub name: String,
    pub timing: Timing,
}

/// A baseline on one case: its per-frame build and the query of the case's points.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct BaselineTiming {
    pub name: String,
    pub build: Timing,
    pub query: Timing,
    /// `build + query` medians (ms): the baseline's cost per frame.
    pub total_ms: f64,
}

/// One configuration: every implementation on the same frame and points.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CaseResult {
    pub sweep: Sweep,
    pub cameras: usize,
    pub width: u32,
    pub height: u32,
    pub points: usize,
    /// `bundled` (the scene's 9 points) or `sampled` (near the links, from the seed).
    pub points_source: String,
    pub rho: f64,
    pub cycles: Vec<CycleTiming>,
    pub baselines: Vec<BaselineTiming>,
    /// Per implementation, how many points have an obstacle within `rho` (a fairness check, not
    /// a timing).
    pub within_rho: BTreeMap<String, usize>,
}

impl CaseResult {
    /// Per-frame speed-up of `cycles[backend]` over `baselines[baseline]`: baseline build + query
    /// over the new-frame cycle.
    pub fn ratio(&self, backend: usize, baseline: usize) -> f64 {
        self.baselines[baseline].total_ms / self.cycles[backend].new_frame.median_ms
    }

    pub fn baseline(&self, name: &str) -> Option<usize> {
        self.baselines.iter().position(|b| b.name == name)
    }

    /// A table row's first cells: sweep, cameras, image, points, rho.
    fn row_cells(&self) -> String {
        let (c, points) = (self, format!("{} {}", self.points, self.points_source));
        format!("| {} | {} | {}x{} | {points} | {:.1} |", c.sweep.name(), c.cameras, c.width, c.height, c.rho)
    }

    fn is_base(&self) -> bool {
        self.sweep == Sweep::Cameras && self.cameras == 2
    }
}

/// A baseline's build on one rig's frame.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct BaselineBuild {
    pub name: String,
    pub build: Timing,
    /// Voxel states or cloud points held (bytes).
    pub memory_bytes: usize,
    /// Voxels of the grid, or points of the cloud.
    pub elements: usize,
}

/// One rig (camera count and image size): its depth grid map build and the baselines' builds.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RigResult {
    pub cameras: usize,
    pub width: u32,
    pub height: u32,
    pub cells: u32,
    pub map_build: Timing,
    pub map_memory_bytes: usize,
    pub baselines: Vec<BaselineBuild>,
}

impl RigResult {
    pub fn secondaries(&self) -> usize {
        self.cameras - 1
    }

    pub fn map_ms_per_secondary(&self) -> Option<f64> {
        (self.cameras > 1).then(|| self.map_build.median_ms / self.secondaries() as f64)
    }

    pub fn map_mb_per_secondary(&self) -> Option<f64> {
        (self.cameras > 1).then(|| self.map_memory_bytes as f64 / 1e6 / self.secondaries() as f64)
    }
}

/// A performance goal (`BENCHMARKS.md`): reported, never asserted.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Goal {
    pub name: String,
    pub target: String,
    pub measured: String,
    /// `None` when this run did not measure it.
    pub met: Option<bool>,
}

#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Report {
    pub config: String,
    pub machine: Machine,
    pub cases: Vec<CaseResult>,
    pub rigs: Vec<RigResult>,
    /// The goals of the benchmark issue (cycle rate, baselines, map).
    pub targets: Vec<Goal>,
    /// The stream run ([`super::stream`]), with its own goals.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stream: Option<super::stream::StreamReport>,
    /// The robot's body for every camera ([`super::robot_body`]).
    pub robot_body: Vec<RobotBodyTiming>,
    /// The goals of the per-frame performance issue: a new frame's cost, its scaling, the GPU
    /// path against the CPU path.
    pub frame_targets: Vec<Goal>,
}

/// One robot's body for every camera of the bundled rig on one backend: the median of frames
/// rendered by a renderer kept from frame to frame.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RobotBodyTiming {
    pub robot: String,
    pub triangles: usize,
    pub cameras: usize,
    pub width: u32,
    pub height: u32,
    pub backend: String,
    pub median_ms: f64,
}

fn ms(v: f64) -> String {
    if v < 0.1 {
        format!("{v:.4}")
    } else if v < 10.0 {
        format!("{v:.3}")
    } else if v < 1000.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.0}")
    }
}

fn rate(per_second: f64) -> String {
    if per_second >= 100.0 { format!("{per_second:.0}") } else { format!("{per_second:.1}") }
}

fn times(r: f64) -> String {
    if r >= 10.0 { format!("{r:.0}x") } else { format!("{r:.2}x") }
}

impl Report {
    /// Checks the performance goals against the measured cases and rigs.
    pub fn with_targets(mut self) -> Self {
        let mut targets = Vec::new();
        let base = self.cases.iter().find(|c| c.is_base());
        let cpu = |c: &CaseResult| c.cycles.iter().position(|t| t.backend == "cpu");
        let check = |name: &str, target: &str, value: Option<(f64, String)>, ok: &dyn Fn(f64) -> bool| Goal {
            name: name.into(),
            target: target.into(),
            measured: value.as_ref().map_or("not measured".into(), |v| v.1.clone()),
            met: value.map(|v| ok(v.0)),
        };
        let base_cpu = base.and_then(|c| cpu(c).map(|k| (c, k)));
        let warm = base_cpu.map(|(c, k)| {
            let r = c.cycles[k].warm.per_second();
            (
                r,
                format!(
                    "{} cycles/s warm ({} ms); new frame {} /s",
                    rate(r),
                    ms(c.cycles[k].warm.median_ms),
                    rate(c.cycles[k].new_frame.per_second())
                ),
            )
        });
        targets.push(check(
            "CPU cycle, bundled scene (2 cameras, 9 points, rho 0.4 m)",
            ">= 3000 cycles/s",
            warm,
            &|r| r >= 3000.0,
        ));
        for (baseline, min) in [("voxel 2 cm", 100.0), ("k-d tree", 20.0)] {
            let value = base_cpu.and_then(|(c, k)| {
                c.baseline(baseline).map(|b| {
                    let r = c.ratio(k, b);
                    (
                        r,
                        format!(
                            "{} ({} ms vs new frame {} ms)",
                            times(r),
                            ms(c.baselines[b].total_ms),
                            ms(c.cycles[k].new_frame.median_ms)
                        ),
                    )
                })
            });
            targets.push(check(&format!("faster per frame than {baseline}"), &format!(">= {min:.0}x"), value, &|r| {
                r >= min
            }));
        }
        let base_rig = self
            .cases
            .iter()
            .find(|c| c.is_base())
            .and_then(|c| self.rigs.iter().find(|r| r.cameras == 2 && (r.width, r.height) == (c.width, c.height)));
        let map_ms = base_rig.and_then(|r| r.map_ms_per_secondary().map(|v| (v, format!("{} ms", ms(v)))));
        targets.push(check("map build time per secondary (base image, 343 cells)", "<= 1000 ms", map_ms, &|v| {
            v <= 1000.0
        }));
        let map_mb = base_rig.and_then(|r| r.map_mb_per_secondary().map(|v| (v, format!("{v:.1} MB"))));
        targets.push(check("map memory per secondary (base image, 343 cells)", "<= 64 MB", map_mb, &|v| v <= 64.0));
        let warm_of = |n: usize| {
            self.cases
                .iter()
                .find(|c| c.sweep == Sweep::Cameras && c.cameras == n)
                .and_then(|c| cpu(c).map(|k| &c.cycles[k]))
        };
        let growth = match (warm_of(2), warm_of(4)) {
            (Some(a), Some(b)) => {
                let r = b.warm.median_ms / a.warm.median_ms;
                let nf = b.new_frame.median_ms / a.new_frame.median_ms;
                Some((
                    r,
                    format!(
                        "{r:.2}x warm ({} -> {} ms); new frame {nf:.2}x",
                        ms(a.warm.median_ms),
                        ms(b.warm.median_ms)
                    ),
                ))
            }
            _ => None,
        };
        targets.push(check("cycle time from 2 to 4 cameras", "<= 1.3x", growth, &|r| r <= 1.3));
        for (robot, wanted) in [("bundled arm", 2.0), ("mesh arm (STL)", 5.0)] {
            let row = self.robot_body.iter().find(|r| r.robot == robot && r.backend == "cpu");
            let value = row.map(|r| (r.median_ms, format!("{} ms ({} triangles)", ms(r.median_ms), r.triangles)));
            targets.push(check(
                &format!("robot body, {robot}, every camera, CPU"),
                &format!("<= {wanted} ms"),
                value,
                &|v| v <= wanted,
            ));
        }
        self.targets = targets;
        self.frame_targets = self.frame_goals();
        self
    }

    /// The per-frame goals, from the CPU rows (and the GPU rows where there are some).
    fn frame_goals(&self) -> Vec<Goal> {
        fn cpu(c: &CaseResult) -> Option<(&CaseResult, usize)> {
            c.cycles.iter().position(|t| t.backend == "cpu").map(|k| (c, k))
        }
        let check = |name: &str, target: &str, value: Option<(f64, String)>, ok: &dyn Fn(f64) -> bool| Goal {
            name: name.into(),
            target: target.into(),
            measured: value.as_ref().map_or("not measured".into(), |v| v.1.clone()),
            met: value.map(|v| ok(v.0)),
        };
        let base = self.cases.iter().find(|c| c.is_base()).and_then(cpu);
        let new_frame = |(c, k): (&CaseResult, usize)| c.cycles[k].new_frame.median_ms;
        let mut goals = vec![check(
            "new frame (evidence, per-frame state, first answer), bundled scene",
            "<= 5 ms",
            base.map(|b| (new_frame(b), format!("{} ms", ms(new_frame(b))))),
            &|v| v <= 5.0,
        )];
        let warm = base
            .map(|(c, k)| (c.cycles[k].warm.per_second(), format!("{} cycles/s", rate(c.cycles[k].warm.per_second()))));
        goals.push(check("warm cycle, bundled scene", ">= 3000 cycles/s", warm, &|r| r >= 3000.0));
        for (baseline, min) in [("k-d tree", 3.0), ("voxel 2 cm", 100.0)] {
            let value = base.and_then(|(c, k)| {
                c.baseline(baseline)
                    .map(|b| (c.ratio(k, b), format!("{} ({} ms)", times(c.ratio(k, b)), ms(c.baselines[b].total_ms))))
            });
            goals.push(check(&format!("new frame faster than {baseline}"), &format!(">= {min:.0}x"), value, &|r| {
                r >= min
            }));
        }
        for (n, limit) in [(100, 10.0), (1000, 40.0)] {
            let case = self.cases.iter().find(|c| c.sweep == Sweep::Points && c.points == n).and_then(cpu);
            let value = case.map(|b| (new_frame(b), format!("{} ms", ms(new_frame(b)))));
            goals.push(check(&format!("{n} points, new frame"), &format!("<= {limit:.0} ms"), value, &|v| v <= limit));
        }
        let cameras = |n: usize| self.cases.iter().find(|c| c.sweep == Sweep::Cameras && c.cameras == n).and_then(cpu);
        let growth = cameras(2).zip(cameras(4)).map(|(a, b)| {
            let r = new_frame(b) / new_frame(a);
            (r, format!("{r:.2}x ({} -> {} ms)", ms(new_frame(a)), ms(new_frame(b))))
        });
        goals.push(check("new frame from 2 to 4 cameras", "<= 1.3x", growth, &|r| r <= 1.3));
        let gpu = self.cases.iter().find(|c| c.is_base()).and_then(|c| {
            let (k, g) = (cpu(c)?.1, c.cycles.iter().position(|t| t.backend.starts_with("gpu"))?);
            let (warm, new) = (
                c.cycles[g].warm.median_ms / c.cycles[k].warm.median_ms,
                c.cycles[g].new_frame.median_ms / c.cycles[k].new_frame.median_ms,
            );
            Some((warm.max(new), format!("{}: {} warm, {} new frame", c.cycles[g].backend, times(warm), times(new))))
        });
        goals.push(check("GPU path against the CPU path, bundled scene (time ratio)", "<= 5x", gpu, &|r| r <= 5.0));
        goals
    }

    /// Every baseline measured in some case, in the order first met.
    pub fn baseline_names(&self) -> Vec<String> {
        let mut names: Vec<String> = Vec::new();
        for b in self.cases.iter().flat_map(|c| &c.baselines) {
            if !names.contains(&b.name) {
                names.push(b.name.clone());
            }
        }
        names
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a report is plain data")
    }

    /// The markdown tables: cycles and ratios, baseline queries, rigs, targets.
    pub fn markdown(&self) -> String {
        let mut s = String::new();
        let m = &self.machine;
        let memory = m.memory_gib.map_or("unknown memory".into(), |g| format!("{g:.1} GiB"));
        let _ = writeln!(
            s,
            "`depthgrid bench` ({} config), {}, {} cores, {memory}, {}.\n",
            self.config, m.cpu, m.cores, m.date
        );
        let names = self.baseline_names();
        let _ = writeln!(
            s,
            "Medians in ms. *warm*: `Query::evaluate` on a frame already evaluated; *new frame*: \
             `Engine::new_frame` (evidence, per-frame state) + first `evaluate`. A baseline's time is its per-frame build + query; its \
             ratio is that over the new-frame time. *vs 300 Hz*: warm cycles/s over the paper's rate.\n"
        );
        let mut header = "| sweep | cameras | image | points | rho m | backend | warm ms | cycles/s | vs 300 Hz | new frame ms | frames/s |".to_string();
        let mut rule = "|---|---:|---|---:|---:|---|---:|---:|---:|---:|---:|".to_string();
        for n in &names {
            let _ = write!(header, " {n} ms | ratio |");
            rule += "---:|---:|";
        }
        let _ = writeln!(s, "{header}\n{rule}");
        for c in &self.cases {
            for (k, t) in c.cycles.iter().enumerate() {
                let _ = write!(
                    s,
                    "{} {} | {} | {} | {} | {} | {} |",
                    c.row_cells(),
                    t.backend,
                    ms(t.warm.median_ms),
                    rate(t.warm.per_second()),
                    times(t.warm.per_second() / PAPER_HZ),
                    ms(t.new_frame.median_ms),
                    rate(t.new_frame.per_second())
                );
                for name in &names {
                    match c.baseline(name) {
                        Some(b) => write!(s, " {} | {} |", ms(c.baselines[b].total_ms), times(c.ratio(k, b))),
                        None => write!(s, " - | - |"),
                    }
                    .expect("writing to a String");
                }
                s.push('\n');
            }
        }
        let _ = writeln!(s, "\nBaseline queries alone (ms), and how many points have an obstacle within rho:\n");
        let mut header = "| sweep | cameras | image | points | rho m |".to_string();
        let mut rule = "|---|---:|---|---:|---:|".to_string();
        for n in &names {
            let _ = write!(header, " {n} query ms |");
            rule += "---:|";
        }
        let mut within: Vec<String> = self.cases.iter().flat_map(|c| c.within_rho.keys().cloned()).collect();
        within.sort();
        within.dedup();
        for n in &within {
            let _ = write!(header, " within rho: {n} |");
            rule += "---:|";
        }
        let _ = writeln!(s, "{header}\n{rule}");
        for c in &self.cases {
            s.push_str(&c.row_cells());
            for name in &names {
                let _ = write!(s, " {} |", c.baseline(name).map_or("-".into(), |b| ms(c.baselines[b].query.median_ms)));
            }
            for n in &within {
                let _ = write!(s, " {} |", c.within_rho.get(n).map_or("-".into(), |v| v.to_string()));
            }
            s.push('\n');
        }
        let _ = writeln!(s, "\nPer rig: the offline depth grid map, and the baselines' per-frame build (ms):\n");
        let build_names = names.clone();
        let mut header =
            "| cameras | image | cells | map build ms | map MB | ms per secondary | MB per secondary |".to_string();
        let mut rule = "|---:|---|---:|---:|---:|---:|---:|".to_string();
        for n in &build_names {
            let _ = write!(header, " {n} build ms | {n} size |");
            rule += "---:|---:|";
        }
        let _ = writeln!(s, "{header}\n{rule}");
        for r in &self.rigs {
            let opt = |v: Option<f64>, f: &dyn Fn(f64) -> String| v.map_or("-".into(), f);
            let _ = write!(
                s,
                "| {} | {}x{} | {} | {} | {:.1} | {} | {} |",
                r.cameras,
                r.width,
                r.height,
                r.cells,
                ms(r.map_build.median_ms),
                r.map_memory_bytes as f64 / 1e6,
                opt(r.map_ms_per_secondary(), &ms),
                opt(r.map_mb_per_secondary(), &|v| format!("{v:.1}"))
            );
            for name in &build_names {
                let Some(b) = r.baselines.iter().find(|b| &b.name == name) else {
                    s += " - | - |";
                    continue;
                };
                let size = if b.name.starts_with("voxel") {
                    format!("{:.1} MB", b.memory_bytes as f64 / 1e6)
                } else {
                    format!("{} pts", b.elements)
                };
                let _ = write!(s, " {} | {size} |", ms(b.build.median_ms));
            }
            s.push('\n');
        }
        let _ = writeln!(s, "\nA new frame by stage (ms), each stage on a fresh frame:\n");
        let _ = writeln!(s, "| case | backend | stages (ms) | new frame ms |\n|---|---|---|---:|");
        for c in &self.cases {
            let case = format!(
                "{} sweep: {} cameras, {}x{}, {} {} points, rho {:.1}",
                c.sweep.name(),
                c.cameras,
                c.width,
                c.height,
                c.points,
                c.points_source,
                c.rho
            );
            for t in &c.cycles {
                let stages: Vec<String> =
                    t.stages.iter().map(|st| format!("{} {}", st.name, ms(st.timing.median_ms))).collect();
                let _ =
                    writeln!(s, "| {case} | {} | {} | {} |", t.backend, stages.join(", "), ms(t.new_frame.median_ms));
            }
        }
        for (title, goals) in [("Performance goals", &self.targets), ("Per-frame goals", &self.frame_targets)] {
            let _ = writeln!(s, "\n{title}:\n\n| target | wanted | measured | met |\n|---|---|---|---|");
            for t in goals {
                let met = match t.met {
                    Some(true) => "yes",
                    Some(false) => "**no**",
                    None => "-",
                };
                let _ = writeln!(s, "| {} | {} | {} | {met} |", t.name, t.target, t.measured);
            }
        }
        if let Some(stream) = &self.stream {
            s += &stream.markdown();
        }
        if !self.robot_body.is_empty() {
            s += "\nThe robot's body (entry and exit along every pixel ray) for every camera, a renderer kept from \
                  frame to frame:\n\n| robot | triangles | cameras | image | backend | median ms |\n|---|---:|---:|---|---|---:|\n";
            for r in &self.robot_body {
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {}x{} | {} | {} |",
                    r.robot,
                    r.triangles,
                    r.cameras,
                    r.width,
                    r.height,
                    r.backend,
                    ms(r.median_ms)
                );
            }
        }
        s
    }
}
