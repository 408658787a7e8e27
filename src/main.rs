//! `depthgrid`: the command line. With no arguments it runs `depthgrid demo`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use std::sync::Arc;

use clap::{Parser, Subcommand, ValueEnum};
use depthgrid::bench::timing::{Repeat, measure};
use depthgrid::engine::{Backend, Engine, Target};
use depthgrid::frame::load_robot_pose;
use depthgrid::frame::{Frame, RobotShadow};
use depthgrid::map::DepthGridMap;
use depthgrid::points::{Anchor, PointSet, PointSpec};
use depthgrid::query::{Confirmation, ControlPoint, Mode, PointResult, QueryOptions, Status};
use depthgrid::rig::Rig;
use depthgrid::{Error, Result};

#[derive(Parser)]
#[command(
    name = "depthgrid",
    version,
    about = "Distances from robot control points to obstacles seen by several depth cameras"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Evaluate the bundled scene (the paper's setup) and print a table per control point.
    Demo {
        /// Folder holding rig.toml, frame/ and points.csv.
        #[arg(long, default_value_os_t = bundled_dir())]
        scene: PathBuf,
        /// Where the query runs: a hardware GPU if there is one (auto), a GPU adapter, or the CPU.
        #[arg(long, default_value = "auto")]
        backend: Backend,
        /// The paper's experiment simulated instead (Sec. VIII, Fig. 15): the bundled arm's end
        /// effector follows a hexagon at 0.4 m/s under a 500 Hz loop, a person walks in and
        /// reaches toward it, both cameras capture at 30 Hz, the distances come from the monitor
        /// at every tick; writes avoid.png and avoid.csv to --out.
        #[arg(long)]
        avoid: bool,
        /// With --avoid: the shortened run (6.5 s, the test's) instead of the full one (16 s).
        #[arg(long, requires = "avoid")]
        short: bool,
        /// With --avoid: the folder for avoid.png and avoid.csv.
        #[arg(long, default_value = "avoid", requires = "avoid")]
        out: PathBuf,
        /// With --avoid: the distances under the capability rule (see `eval --capability-rule`).
        #[arg(long, requires = "avoid")]
        capability_rule: bool,
        /// With --avoid: what lies behind the arm's pixels (see `eval --robot-shadow`). `free` is
        /// the paper's practice: an obstacle hidden behind the arm from both cameras is missed.
        /// (Measured: the arm does not do its task under any policy; README.)
        #[arg(long, value_enum, default_value_t = ShadowArg::Geometry, requires = "avoid")]
        robot_shadow: ShadowArg,
        /// With --avoid and `--robot-shadow thickness`: the thickness (metres).
        #[arg(long, default_value_t = 0.15, requires = "avoid")]
        thickness: f64,
        /// With --avoid: exact distances from the scene's solids instead of the monitor's (no
        /// camera, no unseen space): the reference run the monitor's is judged against.
        #[arg(long, requires = "avoid")]
        exact: bool,
        /// With --avoid: a third camera behind the arm (`bundled::BACK_EYE`), which the paper's
        /// two-camera experiment does not have (README: what it changes).
        #[arg(long, requires = "avoid")]
        third_camera: bool,
    },
    /// Evaluate control points against one frame.
    Eval(EvalArgs),
    /// The offline depth grid map.
    Map {
        #[command(subcommand)]
        command: MapCommand,
    },
    /// Synthetic scenes.
    Scene {
        #[command(subcommand)]
        command: SceneCommand,
    },
    /// Check the rig's calibration on a frame: each secondary camera's pose error, estimated.
    Calibration {
        #[command(subcommand)]
        command: CalibrationCommand,
    },
    /// Benchmark the on-line cycle against a voxel grid and a k-d tree on the bundled scene.
    Bench {
        /// Few repetitions, for CI smoke runs.
        #[arg(long)]
        quick: bool,
        /// Print JSON instead of the markdown tables.
        #[arg(long)]
        json: bool,
        /// Folder for bench.md, bench.json and scaling.png.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Adds GPU rows: auto when there is a hardware GPU, gpu for any adapter (lavapipe too).
        #[arg(long, default_value = "auto")]
        backend: Backend,
        /// Only the stream run (the monitor fed by camera threads at 30 Hz while a controller
        /// queries), on the CPU: 10 s, 2 s with --quick; with --out, stream.md and stream.json.
        #[arg(long)]
        stream_only: bool,
    },
}

#[derive(clap::Args)]
struct EvalArgs {
    #[arg(long)]
    rig: PathBuf,
    /// Folder with `<camera>.png|exr`, and `joints.csv` when the rig names a robot URDF (else
    /// optional `<camera>.robot.png|exr`).
    #[arg(long)]
    frames: PathBuf,
    /// CSV with header `id,x,y,z,rho` (world frame, metres), optionally with `link` (then x,y,z
    /// is the offset in that link's frame) and `radius` (results add `clearance`).
    #[arg(long)]
    points: PathBuf,
    /// A saved map (`depthgrid map build`); built from the rig when absent.
    #[arg(long)]
    map: Option<PathBuf>,
    #[arg(long)]
    json: bool,
    #[arg(long)]
    principal_only: bool,
    #[arg(long, value_enum, default_value_t = ModeArg::All)]
    mode: ModeArg,
    #[arg(long, value_enum, default_value_t = ConfirmationArg::Conservative)]
    confirmation: ConfirmationArg,
    /// What lies behind a robot pixel: the robot's geometry (its URDF; with robot images only,
    /// nothing behind their surface), nothing (`surface`), a `thickness`, or free space (`free`).
    #[arg(long, value_enum, default_value_t = ShadowArg::Geometry)]
    robot_shadow: ShadowArg,
    /// Robot thickness behind a robot pixel for `--robot-shadow thickness` (metres).
    #[arg(long, default_value_t = 0.15)]
    thickness: f64,
    /// Unseen space counts only where a ball of the rig's detection capability fits (README,
    /// deviation 17): points next to the robot stop reading the sliver behind their own link.
    /// CPU only for now: `auto` then runs on the CPU, `gpu` is an error.
    #[arg(long)]
    capability_rule: bool,
    /// Where the query runs: a hardware GPU if there is one (auto), a GPU adapter, or the CPU.
    #[arg(long, default_value = "auto")]
    backend: Backend,
}

#[derive(Subcommand)]
enum MapCommand {
    /// Build the depth grid map of a rig and save it.
    Build {
        rig: PathBuf,
        #[arg(short, long)]
        output: PathBuf,
    },
}

#[derive(Subcommand)]
enum CalibrationCommand {
    /// Estimate each secondary camera's pose error; exit status 0 only when every camera passed.
    Check {
        #[command(flatten)]
        input: CalibrationArgs,
        /// Print JSON (`{"cameras": [...]}`) instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Write the rig with each failed camera's pose corrected by its estimate.
    Refine {
        #[command(flatten)]
        input: CalibrationArgs,
        #[arg(short, long)]
        output: PathBuf,
    },
}

#[derive(clap::Args)]
struct CalibrationArgs {
    #[arg(long)]
    rig: PathBuf,
    /// Folder with `<camera>.png|exr` and optional `<camera>.robot.png|exr`.
    #[arg(long)]
    frames: PathBuf,
    /// Largest rotation error that passes (degrees).
    #[arg(long)]
    max_rotation_deg: Option<f64>,
    /// Largest translation error that passes (metres).
    #[arg(long)]
    max_translation_m: Option<f64>,
}

#[derive(Subcommand)]
enum SceneCommand {
    /// Regenerate the bundled scene's files (rig.toml, frame/, points.csv) into a folder.
    Write { dir: PathBuf },
}

#[derive(Clone, Copy, ValueEnum)]
enum ModeArg {
    All,
    Min,
    Image,
}

#[derive(Clone, Copy, ValueEnum)]
enum ConfirmationArg {
    Conservative,
    Printed,
}

#[derive(Clone, Copy, ValueEnum)]
enum ShadowArg {
    Geometry,
    Surface,
    Thickness,
    Free,
}

fn bundled_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets").join("bundled")
}

fn main() -> ExitCode {
    quiet_vulkan_layers();
    let cli = Cli::parse();
    let default = Command::Demo {
        scene: bundled_dir(),
        backend: Backend::Auto,
        avoid: false,
        short: false,
        out: PathBuf::from("avoid"),
        capability_rule: false,
        robot_shadow: ShadowArg::Geometry,
        thickness: 0.15,
        exact: false,
        third_camera: false,
    };
    let result = match cli.command.unwrap_or(default) {
        Command::Demo {
            avoid: true,
            short,
            out,
            backend,
            capability_rule,
            robot_shadow: shadow,
            thickness,
            exact,
            third_camera,
            ..
        } => robot_shadow(shadow, thickness).and_then(|shadow| {
            let source =
                if exact { AvoidSource::Exact } else { AvoidSource::Monitor { backend, capability_rule, shadow } };
            demo_avoid(&out, short, third_camera, source)
        }),
        Command::Demo { scene, backend, .. } => demo(&scene, backend),
        Command::Eval(args) => eval(&args),
        Command::Map { command: MapCommand::Build { rig, output } } => map_build(&rig, &output),
        Command::Scene { command: SceneCommand::Write { dir } } => {
            depthgrid::scene::bundled::write_assets(&dir).map_err(|source| Error::Io { path: dir.clone(), source })
        }
        Command::Calibration { command: CalibrationCommand::Check { input, json } } => {
            match calibration_check(&input, json) {
                Ok(true) => Ok(()),
                Ok(false) => return ExitCode::FAILURE,
                Err(e) => Err(e),
            }
        }
        Command::Calibration { command: CalibrationCommand::Refine { input, output } } => {
            calibration_refine(&input, &output)
        }
        Command::Bench { stream_only: true, quick, json, out, .. } => bench_stream(quick, json, out.as_deref()),
        Command::Bench { quick, json, out, backend, .. } => depthgrid::bench::run(quick, json, out.as_deref(), backend),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("depthgrid: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Mesa's device-select Vulkan layer asks Wayland for the display's GPU, and in a shell without
/// `XDG_RUNTIME_DIR` libwayland prints two errors at the first GPU probe. The engine picks its own
/// adapter, so without a display session the layer is turned off (`NODEVICE_SELECT`).
fn quiet_vulkan_layers() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() && std::env::var_os("NODEVICE_SELECT").is_none() {
        // SAFETY: the first thing `main` does, before any thread exists.
        unsafe { std::env::set_var("NODEVICE_SELECT", "1") };
    }
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn calibration_report(args: &CalibrationArgs) -> Result<(Rig, depthgrid::calibration::CalibrationReport)> {
    let rig = Rig::load(&args.rig)?;
    let frame = Frame::load_dir(&rig, &args.frames)?;
    let defaults = depthgrid::calibration::CalibrationOptions::default();
    let options = depthgrid::calibration::CalibrationOptions {
        max_rotation_deg: args.max_rotation_deg.unwrap_or(defaults.max_rotation_deg),
        max_translation_m: args.max_translation_m.unwrap_or(defaults.max_translation_m),
        ..defaults
    };
    let report = depthgrid::calibration::check_calibration(&rig, &frame, &options)?;
    Ok((rig, report))
}

/// Whether every secondary camera passed.
fn calibration_check(args: &CalibrationArgs, json: bool) -> Result<bool> {
    let (_, report) = calibration_report(args)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&report).expect("plain data serializes"));
    } else {
        print!("{}", report.table());
    }
    if !report.passed() {
        eprintln!("depthgrid: calibration check: {}", report.summary());
    }
    Ok(report.passed())
}

fn calibration_refine(args: &CalibrationArgs, output: &Path) -> Result<()> {
    let (_, report) = calibration_report(args)?;
    let text = std::fs::read_to_string(&args.rig).map_err(|source| Error::Io { path: args.rig.clone(), source })?;
    let refined = depthgrid::calibration::refined_rig_toml(&text, &args.rig, &report)?;
    std::fs::write(output, refined).map_err(|source| Error::Io { path: output.into(), source })?;
    print!("{}", report.table());
    println!("wrote the refined rig to {}", output.display());
    Ok(())
}

/// `depthgrid bench --stream-only`: the JSON is `{"stream": {...}}`, as in the full report.
fn bench_stream(quick: bool, json: bool, out: Option<&Path>) -> Result<()> {
    use depthgrid::bench::stream::{StreamConfig, run};
    let report = run(&StreamConfig::bundled(if quick { 2.0 } else { 10.0 }), &Target::Cpu)?;
    let json_text =
        serde_json::to_string_pretty(&serde_json::json!({ "stream": report })).expect("plain data serializes");
    let markdown = report.markdown();
    println!("{}", if json { &json_text } else { &markdown });
    if let Some(dir) = out {
        let write = |name: &str, text: &str| {
            let path = dir.join(name);
            std::fs::write(&path, text).map_err(|source| Error::Io { path, source })
        };
        std::fs::create_dir_all(dir).map_err(|source| Error::Io { path: dir.into(), source })?;
        write("stream.md", &markdown)?;
        write("stream.json", &json_text)?;
    }
    Ok(())
}

fn map_build(rig_path: &Path, output: &Path) -> Result<()> {
    let rig = Rig::load(rig_path)?;
    let bar = indicatif::ProgressBar::new(1000);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {percent}% {elapsed}").expect("a valid template"),
    );
    bar.set_message("building depth grid map");
    let start = Instant::now();
    let map = DepthGridMap::build(&rig, &mut |f| bar.set_position((f * 1000.0) as u64));
    bar.finish_and_clear();
    let built = start.elapsed();
    map.save(output)?;
    println!(
        "built the depth grid map of {} ({} secondary cameras) in {:.1} ms, {:.1} MB in memory; saved to {}",
        rig_path.display(),
        rig.secondaries().len(),
        ms(built),
        map.memory_bytes() as f64 / 1e6,
        output.display()
    );
    Ok(())
}

struct Loaded {
    map: Arc<DepthGridMap>,
    map_ms: f64,
    map_loaded: bool,
    frame: Frame,
    decode_ms: f64,
    /// Posing the robot and rendering its body in every camera.
    robot_ms: Option<f64>,
    point_set: PointSet,
    points: Vec<ControlPoint>,
}

impl Loaded {
    fn rig(&self) -> &Rig {
        self.map.rig()
    }
}

fn load(rig: &Path, frames: &Path, points: &Path, map: Option<&Path>) -> Result<Loaded> {
    let rig = Rig::load(rig)?;
    let t = Instant::now();
    let (map, map_loaded) = match map {
        Some(path) => (DepthGridMap::load(path, &rig)?, true),
        None => (DepthGridMap::build(&rig, &mut |_| {}), false),
    };
    let map_ms = ms(t.elapsed());
    let t = Instant::now();
    let frame = Frame::load_images(&rig, frames)?;
    let decode_ms = ms(t.elapsed());
    let point_set = PointSet::load(points)?;
    let t = Instant::now();
    let robot = load_robot_pose(&rig, frames)?;
    let (frame, robot_ms) = match &robot {
        Some(posed) => (frame.with_robot_body(&rig, posed), Some(ms(t.elapsed()))),
        None => (frame, None),
    };
    let points = point_set.resolve(robot.as_ref())?;
    Ok(Loaded { map: Arc::new(map), map_ms, map_loaded, frame, decode_ms, robot_ms, point_set, points })
}

/// An engine on the device `backend` picks, saying on stderr which and why.
/// The backend to run on: the capability rule is the CPU path's alone for now, so `auto` runs it
/// on the CPU (an explicit `gpu` is refused by the engine, with the reason).
fn backend_for(backend: Backend, capability_rule: bool) -> Backend {
    if capability_rule && backend == Backend::Auto { Backend::Cpu } else { backend }
}

fn engine(map: &Arc<DepthGridMap>, backend: Backend) -> Result<Engine> {
    let choice = Target::choose(backend)?;
    eprintln!("depthgrid: {}", choice.reason);
    choice.target.engine(map.clone())
}

#[derive(serde::Serialize)]
struct EvalJson<'a> {
    rig: &'a Path,
    frames: &'a Path,
    backend: String,
    options: OptionsJson,
    timing_ms: TimingJson,
    points: Vec<PointJson<'a>>,
}

#[derive(serde::Serialize)]
struct OptionsJson {
    mode: Mode,
    confirmation: Confirmation,
    principal_only: bool,
    /// Whether unseen space counts only where a ball of `detection_capability` fits.
    capability_rule: bool,
    robot_shadow: RobotShadow,
    /// Per camera, its depth noise `sigma(z) = a + b z^2` and the margin `k sigma`.
    sensors: Vec<SensorJson>,
    /// The smallest object the rig must detect (metres).
    detection_capability: f64,
}

#[derive(serde::Serialize)]
struct SensorJson {
    camera: String,
    a: f64,
    b: f64,
    k: f64,
}

#[derive(serde::Serialize)]
struct TimingJson {
    map: f64,
    map_source: &'static str,
    /// Reading and decoding the image files.
    frame_decode: f64,
    /// Posing the robot from its URDF and rendering its body in every camera.
    #[serde(skip_serializing_if = "Option::is_none")]
    robot_body: Option<f64>,
    /// Classifying pixels, once per frame.
    frame_evidence: f64,
    /// Evaluating every control point.
    query: f64,
}

#[derive(serde::Serialize)]
struct PointJson<'a> {
    id: &'a str,
    /// The link the point is on, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    link: Option<&'a str>,
    /// The point's own radius (metres), if given.
    #[serde(skip_serializing_if = "Option::is_none")]
    radius: Option<f64>,
    /// `distance - radius` (metres), when a radius is given.
    #[serde(skip_serializing_if = "Option::is_none")]
    clearance: Option<f64>,
    #[serde(flatten)]
    result: &'a PointResult,
}

impl<'a> PointJson<'a> {
    fn new(spec: &'a PointSpec, result: &'a PointResult) -> Self {
        let link = match &spec.anchor {
            Anchor::Link { link, .. } => Some(link.as_str()),
            Anchor::World(_) => None,
        };
        let clearance = spec.radius.map(|r| result.distance - r);
        PointJson { id: &spec.id, link, radius: spec.radius, clearance, result }
    }
}

/// The policy `--robot-shadow` names, with `--thickness` (metres) for `thickness`.
fn robot_shadow(arg: ShadowArg, thickness: f64) -> Result<RobotShadow> {
    Ok(match arg {
        ShadowArg::Geometry => RobotShadow::Geometry,
        ShadowArg::Surface => RobotShadow::Surface,
        ShadowArg::Free => RobotShadow::Free,
        ShadowArg::Thickness => {
            if !(thickness.is_finite() && thickness >= 0.0) {
                return Err(Error::Option {
                    option: "thickness".into(),
                    message: format!("must be finite and >= 0 m, got {thickness}"),
                });
            }
            RobotShadow::Thickness { metres: thickness }
        }
    })
}

fn eval(args: &EvalArgs) -> Result<()> {
    let l = load(&args.rig, &args.frames, &args.points, args.map.as_deref())?;
    let shadow = robot_shadow(args.robot_shadow, args.thickness)?;
    let options = QueryOptions {
        mode: match args.mode {
            ModeArg::All => Mode::All,
            ModeArg::Min => Mode::Min,
            ModeArg::Image => Mode::Image,
        },
        confirmation: match args.confirmation {
            ConfirmationArg::Conservative => Confirmation::Conservative,
            ConfirmationArg::Printed => Confirmation::Printed,
        },
        principal_only: args.principal_only,
        capability_rule: args.capability_rule,
        ..QueryOptions::default()
    };
    let mut engine = engine(&l.map, backend_for(args.backend, args.capability_rule))?;
    let t = Instant::now();
    engine.new_frame(&l.frame, shadow)?;
    let evidence_ms = ms(t.elapsed());
    let t = Instant::now();
    let results = engine.evaluate(&l.points, &options)?;
    let query_ms = ms(t.elapsed());
    if args.json {
        let out = EvalJson {
            rig: &args.rig,
            frames: &args.frames,
            backend: engine.target().describe(),
            options: OptionsJson {
                mode: options.mode,
                confirmation: options.confirmation,
                principal_only: options.principal_only,
                capability_rule: options.capability_rule,
                robot_shadow: shadow,
                sensors: l
                    .rig()
                    .cameras
                    .iter()
                    .zip(&l.rig().noise)
                    .map(|(c, n)| SensorJson { camera: c.name.clone(), a: n.a, b: n.b, k: n.k })
                    .collect(),
                detection_capability: l.rig().detection_capability,
            },
            timing_ms: TimingJson {
                map: l.map_ms,
                map_source: if l.map_loaded { "loaded" } else { "built" },
                frame_decode: l.decode_ms,
                robot_body: l.robot_ms,
                frame_evidence: evidence_ms,
                query: query_ms,
            },
            points: l.point_set.points.iter().zip(&results).map(|(p, result)| PointJson::new(p, result)).collect(),
        };
        println!("{}", serde_json::to_string_pretty(&out).expect("plain data serializes"));
    } else {
        println!("{:<8} {:<13} {:>10} {:>10} {:>6}  direction", "id", "status", "distance", "clearance", "count");
        for (p, r) in l.point_set.points.iter().zip(&results) {
            let clearance = match p.radius {
                Some(radius) if r.distance.is_finite() => format!("{:.3} m", r.distance - radius),
                _ => "-".into(),
            };
            println!(
                "{:<8} {:<13} {:>10} {:>10} {:>6}  {}",
                p.id,
                status_name(r.status),
                distance_text(r),
                clearance,
                r.count,
                vec_text(r.direction)
            );
        }
        println!(
            "map {} in {:.1} ms, frame decode {:.1} ms, evidence {:.2} ms, query {:.3} ms",
            if l.map_loaded { "loaded" } else { "built" },
            l.map_ms,
            l.decode_ms,
            evidence_ms,
            query_ms
        );
    }
    Ok(())
}

fn status_name(status: Status) -> String {
    serde_json::to_value(status).ok().and_then(|v| v.as_str().map(str::to_owned)).unwrap_or_default()
}

fn distance_text(r: &PointResult) -> String {
    if r.distance.is_finite() { format!("{:.3} m", r.distance) } else { "-".into() }
}

fn vec_text(v: glam::DVec3) -> String {
    format!("({:+.2}, {:+.2}, {:+.2})", v.x, v.y, v.z)
}

fn demo(scene: &Path, backend: Backend) -> Result<()> {
    let l = load(&scene.join("rig.toml"), &scene.join("frame"), &scene.join("points.csv"), None)?;
    let mut engine = engine(&l.map, backend)?;
    let robot = match &l.rig().robot {
        Some(r) => format!("robot {} ({} triangles) at frame/joints.csv", r.urdf.display(), r.model.triangle_count()),
        None => "robot images".into(),
    };
    println!(
        "depthgrid demo: {} ({} cameras, principal `{}`, grid {}x{}x{}, {robot}), backend: {}",
        scene.display(),
        l.rig().cameras.len(),
        l.rig().principal().name,
        l.rig().principal().intrinsics.width,
        l.rig().principal().intrinsics.height,
        l.rig().grid.cells,
        engine.target().describe()
    );
    println!(
        "map built in {:.1} ms ({:.1} MB), frame decoded in {:.1} ms, robot body in {:.1} ms\n",
        l.map_ms,
        l.map.memory_bytes() as f64 / 1e6,
        l.decode_ms,
        l.robot_ms.unwrap_or(0.0)
    );
    let all = QueryOptions::default();
    let principal = QueryOptions { principal_only: true, ..all };
    // The paper's single-camera practice (Sec. VII): robot pixels removed, the rest of the ray free.
    let removed = RobotShadow::Thickness { metres: f64::INFINITY };
    let thickness = RobotShadow::Thickness { metres: 0.15 };
    let policies = [RobotShadow::Geometry, RobotShadow::Surface, thickness, RobotShadow::Free];
    // Figs. 8-9 on the scene as an ideal sensor sees it; the bundled frame's Kinect noise,
    // dropouts and black spots come after.
    let (_, scene_model, _) = depthgrid::scene::bundled::scene();
    let clean_frame = scene_model.frame(l.rig(), |_, _| {});
    let mut run = |shadow: RobotShadow, o: &QueryOptions| {
        engine.new_frame(&clean_frame, shadow)?;
        engine.evaluate(&l.points, o)
    };
    let one = run(removed, &principal)?;
    let by_policy = policies.map(|p| run(p, &all));
    let [geometry, surface, thick, free] = by_policy;
    let (geometry, surface, thick, free) = (geometry?, surface?, thick?, free?);
    println!("The scene rendered without noise; distance (m) and count per policy for what lies behind the robot:\n");
    println!(
        "{:<5} {:>6} | {:<16} | {:<16} | {:<16} | {:<16} | {:<16}",
        "", "radius", "principal only,", "geometry (URDF,", "surface", "thickness", "free"
    );
    println!(
        "{:<5} {:>6} | {:<16} | {:<16} | {:<16} | {:<16} | {:<16}",
        "id", "m", "robot removed", "default)", "(nothing behind)", "0.15 m", "(the paper's)"
    );
    let cell = |r: &PointResult| format!("{:>9} {:>6}", distance_text(r), r.count);
    for (i, p) in l.point_set.points.iter().enumerate() {
        println!(
            "{:<5} {:>6} | {} | {} | {} | {} | {}",
            p.id,
            p.radius.map_or("-".into(), |r| format!("{r:.3}")),
            cell(&one[i]),
            cell(&geometry[i]),
            cell(&surface[i]),
            cell(&thick[i]),
            cell(&free[i]),
        );
    }
    println!(
        "\nOne camera with the robot removed sees the person's shadow as an obstacle (Fig. 8) and misses what\n\
         the robot hides (Fig. 9); with both cameras the shadow is cleared and the hidden hand found. The\n\
         default takes the robot's extent along every ray from its URDF: the points on the links read the\n\
         nearest space no camera shows free, a few centimetres away. `surface` assumes nothing behind the\n\
         robot (safe, but a point on a link reads its own shadow); a `thickness` claims space the link does\n\
         not fill (unsafe near its silhouette and just behind it); `free` (the paper's practice) also clears\n\
         an obstacle hidden behind the robot from every camera."
    );
    engine.new_frame(&l.frame, RobotShadow::Geometry)?;
    let noisy = engine.evaluate(&l.points, &all)?;
    let c = l.rig().detection_capability;
    let n = l.rig().noise_of(0);
    println!(
        "\nThe bundled frame (Kinect noise, dropouts, black spots) beside the render without noise, all\n\
         cameras, the robot's geometry (sigma(z) = {} + {} z^2 m, k = {}, detection capability {c} m):\n",
        n.a, n.b, n.k
    );
    let cell = |r: &PointResult| format!("{:>9} {:<10} {:>4}", distance_text(r), status_name(r.status), r.count);
    println!("{:<6} | {:<25} | {:<25} | noisy - clean", "id", "without noise", "Kinect noise");
    for (i, p) in l.points.iter().enumerate() {
        let diff = match (geometry[i].status, noisy[i].status) {
            (Status::Obstacle, Status::Obstacle) => format!("{:+.3} m", noisy[i].distance - geometry[i].distance),
            _ => "-".into(),
        };
        println!("{:<6} | {} | {} | {diff}", p.id, cell(&geometry[i]), cell(&noisy[i]));
    }
    let t = Instant::now();
    engine.new_frame(&l.frame, RobotShadow::Geometry)?;
    let first = engine.evaluate(&l.points, &all)?;
    let first_ms = ms(t.elapsed());
    let mut same = true;
    let repeat = Repeat { min_runs: 21, max_runs: 201, budget: Duration::from_secs(1) };
    let cycle = measure(repeat, || same &= engine.evaluate(&l.points, &all).is_ok_and(|r| r == first));
    assert!(same, "the query gave different answers on the same frame");
    println!(
        "\nquery cycle ({} points, all cameras, {}): median {:.3} ms = {:.0} cycles/s; a new frame and its first cycle: {:.1} ms",
        l.points.len(),
        engine.target().describe(),
        cycle.median_ms,
        1e3 / cycle.median_ms,
        first_ms
    );
    Ok(())
}

/// Where `demo --avoid` takes its distances from.
enum AvoidSource {
    Monitor { backend: Backend, capability_rule: bool, shadow: RobotShadow },
    Exact,
}

/// `depthgrid demo --avoid`: the simulated experiment on the bundled scene, its summary printed,
/// its plot and CSV written to `out`.
fn demo_avoid(out: &Path, short: bool, third_camera: bool, source: AvoidSource) -> Result<()> {
    use depthgrid::scene::avoid::{ExactSource, MonitorSource, Scenario, Timeline, run};
    use depthgrid::scene::bundled;
    let rig = if third_camera { bundled::three_camera_rig() } else { bundled::rig() };
    let scenario = Scenario::bundled(if short { Timeline::SHORT } else { Timeline::FULL });
    let header = |what: &str| {
        println!(
            "depthgrid demo --avoid: {:.1} s simulated, control every {} ms, {} cameras every {:.1} ms on their \
             own clocks, {what}",
            scenario.timeline.end,
            scenario.control_dt * 1e3,
            rig.cameras.len(),
            scenario.camera_dt * 1e3,
        )
    };

    let started = Instant::now();
    let (result, mut frame_ms, unknown_answers) = match source {
        AvoidSource::Monitor { backend, capability_rule, shadow } => {
            let map = Arc::new(DepthGridMap::build(&rig, &mut |_| {}));
            let choice = Target::choose(backend_for(backend, capability_rule))?;
            header(&format!(
                "the distances from the monitor on {}{}, behind the arm's pixels: {shadow:?}",
                choice.target.describe(),
                if capability_rule { ", under the capability rule" } else { "" }
            ));
            let options = QueryOptions { capability_rule, ..QueryOptions::default() };
            let mut source = MonitorSource::new(&rig, map, choice.target, options, shadow)?;
            let result = run(&scenario, &rig, &mut source)?;
            (result, source.frame_ms, source.unknown_answers)
        }
        AvoidSource::Exact => {
            header("exact distances from the scene's solids (the reference run)");
            (run(&scenario, &rig, &mut ExactSource::new(&scenario))?, Vec::new(), 0)
        }
    };
    let deadline_ms = scenario.control_dt * 1e3;
    let s = result.summary(deadline_ms);
    frame_ms.sort_by(f64::total_cmp);
    let frame_median = match frame_ms.get(frame_ms.len() / 2) {
        Some(ms) => format!("median {ms:.1} ms"),
        None => "none (no camera)".into(),
    };
    println!(
        "{} ticks, {} principal frames, in {:.1} s of wall clock (rendering the scene: {:.1} s)\n\
         loop rate of the queries: {:.0} Hz (median {:.3} ms, p99 {:.3} ms, max {:.3} ms)\n\
         ticks within their {deadline_ms} ms deadline: {:.1} %\n\
         a frame, submitted to ready in the monitor: {frame_median}\n\
         answers unknown (stale or no frame): {}\n\
         closest approach of the arm's surface to the person's: {:.3} m at {:.2} s\n\
         largest repulsive speed {:.2} m/s; ticks stopped {}",
        s.ticks,
        s.frames,
        started.elapsed().as_secs_f64(),
        result.render_s,
        s.loop_rate_hz,
        s.query_median_ms,
        s.query_p99_ms,
        s.query_max_ms,
        s.met_deadline * 100.0,
        unknown_answers,
        s.min_surface_distance,
        s.min_surface_t,
        s.max_repulsion,
        s.stopped_ticks
    );
    std::fs::create_dir_all(out).map_err(|source| Error::Io { path: out.into(), source })?;
    let write = |name: &str, bytes: &[u8]| {
        let path = out.join(name);
        std::fs::write(&path, bytes).map_err(|source| Error::Io { path, source })
    };
    write("avoid.csv", result.to_csv().as_bytes())?;
    write("avoid.png", &depthgrid::bench::avoid_plot::avoid_png(&result, depthgrid::scene::bundled::RHO))?;
    println!("wrote avoid.csv and avoid.png to {}", out.display());
    Ok(())
}
