//! The bench runner behind `depthgrid bench`.

use std::collections::BTreeMap;
use std::hint::black_box;
use std::path::Path;

use std::sync::Arc;

use crate::baseline::{PointCloud, PointCloudTree, VoxelGrid};
use crate::engine::{Backend, Engine, Target};
use crate::error::Error;
use crate::frame::{Evidence, EvidenceBuffers, Frame, RobotShadow};
use crate::map::DepthGridMap;
use crate::query::{ControlPoint, PointResult, Query, QueryOptions, Status};
use crate::rig::Rig;

use super::config::BenchConfig;
use super::inputs::{Frames, bundled_points, rig, sampled_points};
use super::machine::Machine;
use super::plot::scaling_png;
use super::report::{BaselineBuild, BaselineTiming, CaseResult, CycleTiming, Report, RigResult, StageTiming, Sweep};
use super::timing::{measure, measure_after};

/// `depthgrid bench [--quick] [--json] [--out DIR]`: runs the full (or quick) bench on the CPU
/// and, when `backend` picks one, a GPU; prints the markdown tables (or the JSON), and with `out`
/// writes `bench.md`, `bench.json` and `scaling.png` there.
pub fn run(quick: bool, json: bool, out: Option<&Path>, backend: Backend) -> Result<(), Error> {
    let config = if quick { BenchConfig::quick() } else { BenchConfig::full() };
    let choice = Target::choose(backend)?;
    eprintln!("depthgrid: {}", choice.reason);
    let mut targets = vec![Target::Cpu];
    if let Target::Gpu(_) = choice.target {
        targets.push(choice.target);
    }
    let report = run_config(&config, &targets)?;
    let (markdown, json_text) = (report.markdown(), report.to_json());
    println!("{}", if json { &json_text } else { &markdown });
    if let Some(dir) = out {
        let write = |name: &str, bytes: &[u8]| {
            let path = dir.join(name);
            std::fs::write(&path, bytes).map_err(|source| Error::Io { path, source })
        };
        std::fs::create_dir_all(dir).map_err(|source| Error::Io { path: dir.into(), source })?;
        write("bench.md", markdown.as_bytes())?;
        write("bench.json", json_text.as_bytes())?;
        write("scaling.png", &scaling_png(&report))?;
        eprintln!("bench: wrote bench.md, bench.json and scaling.png to {}", dir.display());
    }
    Ok(())
}

/// What a case asks: a rig, a set of points and a radius.
#[derive(Clone, Debug, PartialEq)]
struct CaseSpec {
    sweep: Sweep,
    cameras: usize,
    size: (u32, u32),
    /// `None`: the 9 bundled points; `Some(n)`: `n` sampled points.
    sampled: Option<usize>,
    rho: f64,
}

impl CaseSpec {
    fn points(&self, seed: u64) -> Vec<ControlPoint> {
        match self.sampled {
            None => bundled_points(self.rho),
            Some(n) => sampled_points(n, self.rho, seed),
        }
    }
}

fn cases(config: &BenchConfig) -> Vec<CaseSpec> {
    let base = config.resolutions[0];
    let case = |sweep, cameras, size, sampled, rho| CaseSpec { sweep, cameras, size, sampled, rho };
    let mut cases: Vec<CaseSpec> = config.cameras.iter().map(|&k| case(Sweep::Cameras, k, base, None, 0.4)).collect();
    cases.extend(config.points.iter().map(|&n| case(Sweep::Points, 2, base, Some(n), 0.4)));
    cases.extend(config.rhos.iter().map(|&r| case(Sweep::Rho, 2, base, None, r)));
    cases.extend(config.resolutions.iter().map(|&s| case(Sweep::Resolution, 2, s, None, 0.4)));
    cases
}

const KD_TREE: &str = "k-d tree";

fn voxel_name(side: f64) -> String {
    format!("voxel {} cm", side * 100.0)
}

/// The most control points the bench gives a software GPU adapter (lavapipe), as the criterion
/// bench does: its 1,000-point cycle took over 10 s, the readback's limit.
pub const SOFTWARE_GPU_MAX_POINTS: usize = 100;

/// Runs `config`: an engine on each of `targets` (rows named by [`Target::name`]) and the
/// baselines on every case. Every input (rigs, frames, points) is made before the first timing.
///
/// # Panics
/// If `config` has no image size or `targets` is empty (a bench configuration is the bench's
/// own, never user input).
pub fn run_config(config: &BenchConfig, targets: &[Target]) -> Result<Report, Error> {
    assert!(!config.resolutions.is_empty(), "bench config {} has no image size", config.name);
    assert!(!targets.is_empty(), "the bench needs at least one target");
    let cases = cases(config);
    let mut rigs_wanted: Vec<(usize, (u32, u32))> = Vec::new();
    for c in &cases {
        if !rigs_wanted.contains(&(c.cameras, c.size)) {
            rigs_wanted.push((c.cameras, c.size));
        }
    }
    eprintln!("bench ({}): rendering {} rigs' frames", config.name, rigs_wanted.len());
    let mut frames = Frames::new();
    let inputs: Vec<_> = rigs_wanted
        .iter()
        .map(|&(k, (w, h))| {
            let rig = rig(k, w, h);
            let frame = frames.frame(&rig);
            (rig, frame)
        })
        .collect();
    let points: Vec<Vec<ControlPoint>> = cases.iter().map(|c| c.points(config.seed)).collect();
    let shadow = RobotShadow::default();
    let options = QueryOptions::default();
    let mut case_results: Vec<Option<CaseResult>> = vec![None; cases.len()];
    let mut rig_results = Vec::new();
    for ((cameras, (width, height)), (rig, frame)) in rigs_wanted.iter().copied().zip(&inputs) {
        eprintln!("bench: {cameras} cameras at {width}x{height}: map build");
        let mut built = None;
        let map_build = measure(config.map, || built = Some(DepthGridMap::build(rig, &mut |_| {})));
        let map = Arc::new(built.expect("measure runs at least once"));
        let mut engines = targets.iter().map(|t| t.engine(map.clone())).collect::<Result<Vec<_>, _>>()?;
        let workspace = rig.workspace.expect("the bench rigs have a workspace");
        let with_baselines = config.baselines_on_every_rig || (cameras, (width, height)) == (2, config.resolutions[0]);
        eprintln!("bench: {cameras} cameras at {width}x{height}: baselines");
        let mut grids = Vec::new();
        let mut builds = Vec::new();
        let voxel_sizes = if with_baselines { config.voxel_sizes.as_slice() } else { &[] };
        for &side in voxel_sizes {
            let mut grid = VoxelGrid::new(workspace, side);
            let build = measure(config.frame, || {
                grid.clear();
                grid.insert_frame(rig, frame, shadow, 0);
            });
            let elements = grid.dims().iter().product();
            builds.push(BaselineBuild { name: voxel_name(side), build, memory_bytes: grid.memory_bytes(), elements });
            grids.push(grid);
        }
        let mut tree = None;
        if with_baselines {
            let mut built = None;
            let build = measure(config.frame, || {
                built = Some(PointCloudTree::build(PointCloud::from_frame(rig, frame, Some(workspace))))
            });
            let t = built.expect("measure runs at least once");
            builds.push(BaselineBuild {
                name: KD_TREE.into(),
                build,
                memory_bytes: t.len() * size_of::<[f32; 3]>(),
                elements: t.len(),
            });
            tree = Some((t, build));
        }

        for (n, case) in cases.iter().enumerate() {
            if (case.cameras, case.size) != (cameras, (width, height)) {
                continue;
            }
            // A case repeated in several sweeps is measured once.
            if let Some(same) = cases[..n].iter().position(|o| {
                (o.cameras, o.size, o.sampled, o.rho) == (case.cameras, case.size, case.sampled, case.rho)
            }) {
                let mut copy = case_results[same].clone().expect("measured above");
                copy.sweep = case.sweep;
                case_results[n] = Some(copy);
                continue;
            }
            let points = &points[n];
            let mut within_rho = BTreeMap::new();
            let hits = |r: &[PointResult]| r.iter().filter(|r| r.status != Status::Clear).count();
            let mut cycles = Vec::new();
            for engine in &mut engines {
                let name = engine.target().name();
                let software = matches!(engine.target(), Target::Gpu(d) if d.is_software());
                if software && points.len() > SOFTWARE_GPU_MAX_POINTS {
                    eprintln!(
                        "bench: {} points: no {name} row (a software adapter; a cycle of 1,000 points there passes the 10 s readback limit)",
                        points.len()
                    );
                    continue;
                }
                engine.new_frame(frame, shadow)?;
                within_rho.insert(name.clone(), hits(&engine.evaluate(points, &options)?));
                let mut failed = None;
                let warm = measure(config.cycle, || {
                    if let Err(e) = engine.evaluate(points, &options) {
                        failed = Some(e);
                    }
                });
                let new_frame = measure(config.cycle, || {
                    if let Err(e) = engine.new_frame(frame, shadow).and_then(|()| engine.evaluate(points, &options)) {
                        failed = Some(e);
                    }
                });
                if let Some(e) = failed {
                    return Err(e);
                }
                let stages = match engine.target() {
                    Target::Cpu => cpu_stages(config, rig, &map, frame, points, &options)?,
                    _ => engine_stages(config, engine, frame, points, &options)?,
                };
                cycles.push(CycleTiming { backend: name, warm, new_frame, stages });
            }
            let mut baselines = Vec::new();
            for (grid, build) in grids.iter().zip(&builds) {
                within_rho.insert(build.name.clone(), grid.nearest_all(points, 0).iter().flatten().count());
                let query = measure(config.frame, || {
                    black_box(grid.nearest_all(points, 0));
                });
                baselines.push(BaselineTiming {
                    name: build.name.clone(),
                    build: build.build,
                    query,
                    total_ms: build.build.median_ms + query.median_ms,
                });
            }
            if let Some((tree, build)) = &tree {
                within_rho.insert(KD_TREE.into(), tree.nearest_all(points, 0).iter().flatten().count());
                let query = measure(config.frame, || {
                    black_box(tree.nearest_all(points, 0));
                });
                baselines.push(BaselineTiming {
                    name: KD_TREE.into(),
                    build: *build,
                    query,
                    total_ms: build.median_ms + query.median_ms,
                });
            }
            eprintln!(
                "bench: {:?} {cameras} cameras {width}x{height} {} points rho {}: {} warm {:.3} ms, new frame {:.3} ms",
                case.sweep,
                points.len(),
                case.rho,
                cycles[0].backend,
                cycles[0].warm.median_ms,
                cycles[0].new_frame.median_ms
            );
            case_results[n] = Some(CaseResult {
                sweep: case.sweep,
                cameras,
                width,
                height,
                points: points.len(),
                points_source: if case.sampled.is_some() { "sampled" } else { "bundled" }.into(),
                rho: case.rho,
                cycles,
                baselines,
                within_rho,
            });
        }
        rig_results.push(RigResult {
            cameras,
            width,
            height,
            cells: rig.grid.cells,
            map_build,
            map_memory_bytes: map.memory_bytes(),
            baselines: builds,
        });
    }
    let stream = config.stream.as_ref().map(|s| super::stream::run(s, &targets[0])).transpose()?;
    let robot_body = match config.robot_body {
        Some(repeat) => super::robot_body::run(repeat, targets)?,
        None => Vec::new(),
    };
    let report = Report {
        config: config.name.clone(),
        machine: Machine::detect(),
        cases: case_results.into_iter().map(|c| c.expect("every case measured")).collect(),
        rigs: rig_results,
        targets: Vec::new(),
        stream,
        robot_body,
        frame_targets: Vec::new(),
    };
    Ok(report.with_targets())
}

fn stage(name: &str, timing: crate::bench::timing::Timing) -> StageTiming {
    StageTiming { name: name.into(), timing }
}

/// The CPU path's new frame stage by stage (the same calls `Engine::new_frame` and the first
/// `Engine::evaluate` make), each on a fresh evidence.
fn cpu_stages(
    config: &BenchConfig,
    rig: &Rig,
    map: &Arc<DepthGridMap>,
    frame: &Frame,
    points: &[ControlPoint],
    options: &QueryOptions,
) -> Result<Vec<StageTiming>, Error> {
    let shadow = RobotShadow::default();
    let query = Query::shared(map.clone());
    // In reused buffers, as the engine makes it.
    let mut buffers = EvidenceBuffers::default();
    let evidence = measure(config.cycle, || {
        let made = Evidence::new_in(rig, frame, shadow, &mut buffers);
        black_box(&made);
        made.recycle(&mut buffers);
    });
    // (the evidence of the run, the first error met)
    let mut state: (Evidence, Option<Error>) = (Evidence::new(rig, frame, shadow), None);
    let fresh = |(e, _): &mut (Evidence, Option<Error>)| *e = Evidence::new(rig, frame, shadow);
    let per_frame = measure_after(config.cycle, &mut state, fresh, |(e, failed)| {
        if let Err(err) = query.prepare_frame(e) {
            *failed = Some(err);
        }
    });
    let prepared = |(e, failed): &mut (Evidence, Option<Error>)| {
        *e = Evidence::new(rig, frame, shadow);
        if let Err(err) = query.prepare_frame(e) {
            *failed = Some(err);
        }
    };
    let first = measure_after(config.cycle, &mut state, prepared, |(e, failed)| {
        if let Err(err) = query.evaluate(e, points, options) {
            *failed = Some(err);
        }
    });
    match state.1 {
        Some(e) => Err(e),
        None => {
            Ok(vec![stage("evidence", evidence), stage("per-frame state", per_frame), stage("first answer", first)])
        }
    }
}

/// A GPU or twin engine's new frame in its two stages, each on a fresh upload.
fn engine_stages(
    config: &BenchConfig,
    engine: &mut Engine,
    frame: &Frame,
    points: &[ControlPoint],
    options: &QueryOptions,
) -> Result<Vec<StageTiming>, Error> {
    let shadow = RobotShadow::default();
    let mut failed = None;
    let upload = measure(config.cycle, || {
        if let Err(e) = engine.new_frame(frame, shadow) {
            failed = Some(e);
        }
    });
    let mut state = (engine, None);
    let first = measure_after(
        config.cycle,
        &mut state,
        |(engine, failed)| {
            if let Err(e) = engine.new_frame(frame, shadow) {
                *failed = Some(e);
            }
        },
        |(engine, failed)| {
            if let Err(e) = engine.evaluate(points, options) {
                *failed = Some(e);
            }
        },
    );
    match failed.or(state.1) {
        Some(e) => Err(e),
        None => Ok(vec![stage("upload + evidence", upload), stage("first answer", first)]),
    }
}
