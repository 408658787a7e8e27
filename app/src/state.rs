//! The inspector's state: plain data that the `ui` functions draw and change. Everything it shows
//! comes from the library through [`Analysis`].

use std::sync::Arc;
use std::time::Duration;

use depthgrid::Engine;
use depthgrid::engine::{GpuDevice, Target};
use depthgrid::map::{DepthGridMap, Footprint};
use depthgrid::query::{CellState, ControlPoint, Query};

use crate::analysis::{Analysis, Calibration, Evaluator, Settings, Slice, SliceAxis, SliceKey, calibration_of};
use crate::clock::{Clock, ManualClock, SystemClock};
use crate::inputs::{InputPaths, Inputs};
use crate::live::source::{last_tick_at_or_before, tick};
use crate::live::{AnimatedScene, Live, LiveAnswer, LiveConfig, LiveRequest};
use crate::textures::Textures;

/// The views, as `--view` names them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum View {
    /// Every camera's depth image.
    Cameras,
    /// The row slice and the depth slice of the grid, cells coloured by state.
    Slices,
    /// The principal image with the control points, their windows and nearest obstacles.
    Principal,
    /// The calibration check's residual images and verdicts.
    Calibration,
    /// A recorded avoidance run played back.
    Run,
}

impl View {
    pub const ALL: [View; 5] = [View::Cameras, View::Slices, View::Principal, View::Calibration, View::Run];

    pub fn name(self) -> &'static str {
        match self {
            View::Cameras => "cameras",
            View::Slices => "slices",
            View::Principal => "principal",
            View::Calibration => "calibration",
            View::Run => "run",
        }
    }

    pub fn title(self) -> &'static str {
        match self {
            View::Cameras => "Cameras",
            View::Slices => "Grid slices",
            View::Principal => "Control points",
            View::Calibration => "Calibration",
            View::Run => "Avoidance run",
        }
    }

    pub fn from_name(name: &str) -> Option<View> {
        View::ALL.into_iter().find(|v| v.name() == name)
    }
}

/// The data being inspected: a rig's map, the control points and the current frame's analysis.
pub struct Data {
    pub map: Arc<DepthGridMap>,
    /// As loaded (each with its own `rho`; the settings' `rho` replaces it when evaluating).
    pub points: Vec<ControlPoint>,
    pub source: String,
    pub analysis: Analysis,
    /// The engine the control points are evaluated on: the CPU, or the window's GPU
    /// ([`Inspector::use_gpu`]).
    pub evaluator: Evaluator,
}

impl Data {
    /// Evaluates the control points with `settings`; when the GPU fails, the CPU takes over and
    /// the message says so.
    fn evaluate(&mut self, settings: Settings, clock: &dyn Clock) -> Option<String> {
        let Err(e) = self.analysis.evaluate(&mut self.evaluator, &self.points, settings, clock) else { return None };
        if matches!(self.evaluator.engine.target(), Target::Cpu) {
            return Some(format!("query failed: {e}"));
        }
        self.evaluator = Evaluator::new(Engine::cpu(self.map.clone()));
        match self.analysis.evaluate(&mut self.evaluator, &self.points, settings, clock) {
            Ok(()) => Some(format!("GPU query failed, back on the CPU: {e}")),
            Err(cpu) => Some(format!("GPU query failed ({e}), and the CPU's too: {cpu}")),
        }
    }
}

/// A cell under the pointer and what the library says of it.
#[derive(Clone, Debug, PartialEq)]
pub struct HoveredCell {
    pub gx: u32,
    pub gy: u32,
    pub gd: u32,
    /// The cell's depth span in the principal camera (metres).
    pub near: f64,
    pub far: f64,
    pub state: CellState,
    /// Per secondary camera: the pixels that see the cell and its depth span there.
    pub footprints: Vec<Option<Footprint>>,
}

/// The text fields of the input panel.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct PathFields {
    pub rig: String,
    pub frames: String,
    pub points: String,
    /// Where the calibration view saves the refined rig.
    pub refined_rig: String,
    /// A recorded avoidance run (`avoid.csv`).
    pub run: String,
}

impl PathFields {
    pub fn to_paths(&self) -> InputPaths {
        let path = |s: &str| (!s.trim().is_empty()).then(|| s.trim().into());
        InputPaths { rig: path(&self.rig), frames: path(&self.frames), points: path(&self.points) }
    }
}

pub struct Inspector {
    pub view: View,
    pub settings: Settings,
    pub fields: PathFields,
    /// The last load's error, shown in the window.
    pub error: Option<String>,
    pub data: Option<Data>,
    pub clock: Arc<dyn Clock>,
    pub live: Option<Live>,
    /// A recorded avoidance run being played ([`View::Run`]).
    pub playback: Option<crate::playback::Playback>,
    /// The last recorded run that could not be read, and why.
    pub run_error: Option<String>,
    /// Animation time at which live mode starts (seconds).
    pub live_start_t: f64,
    /// Every camera's maximum age in live mode (the monitor's `max_age`).
    pub live_max_age: Duration,
    pub hovered: Option<HoveredCell>,
    /// The widest an image is drawn (points); smaller for small snapshots.
    pub max_image_width: f32,
    pub textures: Textures,
    /// Where the query runs: `None` on the CPU.
    pub gpu_device: Option<GpuDevice>,
    /// The calibration check running off the UI thread: the analysis generation it is for.
    calibration_job: Option<(u64, std::sync::mpsc::Receiver<Calibration>)>,
    next_generation: u64,
}

impl Inspector {
    /// An inspector of `inputs`, or of nothing with the error shown.
    pub fn new(inputs: depthgrid::Result<Inputs>, clock: Arc<dyn Clock>) -> Self {
        let mut inspector = Inspector {
            view: View::Principal,
            settings: Settings { row_gy: 0, depth_gd: 0, rho: depthgrid::scene::bundled::RHO, disabled_secondaries: 0 },
            fields: PathFields { refined_rig: "refined_rig.toml".into(), ..PathFields::default() },
            error: None,
            data: None,
            clock,
            live: None,
            playback: None,
            run_error: None,
            live_start_t: 0.0,
            live_max_age: depthgrid::monitor::DEFAULT_MAX_AGE,
            hovered: None,
            max_image_width: 640.0,
            textures: Textures::default(),
            gpu_device: None,
            calibration_job: None,
            next_generation: 0,
        };
        inspector.set_inputs(inputs);
        inspector
    }

    /// An inspector of the files `paths` names (the bundled scene when none), with the system clock.
    pub fn from_paths(paths: &InputPaths) -> Self {
        let mut inspector = Inspector::new(Inputs::load(paths), Arc::new(SystemClock::default()));
        let text = |p: &Option<std::path::PathBuf>| p.as_ref().map_or(String::new(), |p| p.display().to_string());
        inspector.fields = PathFields {
            rig: text(&paths.rig),
            frames: text(&paths.frames),
            points: text(&paths.points),
            ..inspector.fields
        };
        inspector
    }

    /// Replaces what is inspected; on error the old data goes and the message stays on screen.
    pub fn set_inputs(&mut self, inputs: depthgrid::Result<Inputs>) {
        self.live = None;
        self.hovered = None;
        match inputs {
            Ok(inputs) => {
                self.error = None;
                let map = Arc::new(DepthGridMap::build(&inputs.rig, &mut |_| {}));
                let i = inputs.rig.principal().intrinsics;
                self.settings.row_gy = self.settings.row_gy.min(i.height - 1);
                if self.data.is_none() {
                    self.settings.row_gy = i.height / 2;
                    self.settings.depth_gd = map.grid().cell_of_depth_clamped(2.5);
                    if let Some(p) = inputs.points.first() {
                        self.settings.rho = p.rho;
                    }
                }
                self.settings.depth_gd = self.settings.depth_gd.min(map.grid().cells() - 1);
                self.settings.disabled_secondaries = 0;
                let generation = self.bump();
                let mut evaluator = Evaluator::new(Engine::cpu(map.clone()));
                match Analysis::new(
                    &mut evaluator,
                    Arc::new(inputs.frame),
                    &inputs.points,
                    self.settings,
                    generation,
                    &*self.clock,
                ) {
                    Ok(analysis) => {
                        self.data =
                            Some(Data { map, points: inputs.points, source: inputs.source, analysis, evaluator });
                        self.attach_gpu();
                    }
                    Err(e) => {
                        self.error = Some(e.to_string());
                        self.data = None;
                    }
                }
            }
            Err(e) => {
                self.error = Some(e.to_string());
                self.data = None;
            }
        }
    }

    /// Reads the recorded run at `path` into the playback (its field shows the path); on an error,
    /// naming the file and line, the playback stays as it was and the error is kept for the panel.
    pub fn open_run(&mut self, path: &std::path::Path) -> Result<&mut crate::playback::Playback, String> {
        self.fields.run = path.display().to_string();
        match crate::playback::Playback::load(path) {
            Ok(playback) => {
                self.run_error = None;
                Ok(self.playback.insert(playback))
            }
            Err(e) => {
                self.run_error = Some(e.clone());
                Err(e)
            }
        }
    }

    /// Runs the query on `device` from now on (the CPU path stays for slices and hovering, which
    /// ask about single cells).
    pub fn use_gpu(&mut self, device: GpuDevice) {
        self.gpu_device = Some(device);
        self.attach_gpu();
    }

    /// The query's backend, for display.
    pub fn backend(&self) -> String {
        if self.live.is_some() {
            return "the monitor's cpu engines".into();
        }
        self.data.as_ref().map_or("cpu".into(), |d| d.evaluator.engine.target().describe())
    }

    fn attach_gpu(&mut self) {
        let (Some(device), Some(data)) = (&self.gpu_device, &mut self.data) else { return };
        match Target::Gpu(device.clone()).engine(data.map.clone()) {
            Ok(engine) => {
                data.evaluator = Evaluator::new(engine);
                if let Some(e) = data.evaluate(self.settings, &*self.clock) {
                    self.error = Some(e);
                }
            }
            Err(e) => self.error = Some(format!("GPU query unavailable, the CPU runs it: {e}")),
        }
    }

    fn bump(&mut self) -> u64 {
        self.next_generation += 1;
        self.next_generation
    }

    /// The row slice the settings select.
    pub fn row_key(&self) -> SliceKey {
        row_key(self.settings)
    }

    /// The depth slice the settings select.
    pub fn depth_key(&self) -> SliceKey {
        depth_key(self.settings)
    }

    pub fn secondary_enabled(&self, s: usize) -> bool {
        !self.settings.query_options().is_disabled(s)
    }

    /// Switches secondary camera `s` on or off (a rig has at most 64, one bit each).
    pub fn set_secondary_enabled(&mut self, s: usize, enabled: bool) {
        let Some(bit) = 1u64.checked_shl(s as u32) else { return };
        if enabled {
            self.settings.disabled_secondaries &= !bit;
        } else {
            self.settings.disabled_secondaries |= bit;
        }
    }

    /// Brings the analysis up to date with the settings and the view, before drawing: in live
    /// mode by taking the query thread's newest answer and asking for the next (never waiting),
    /// otherwise by computing here what is missing (the query takes milliseconds, a slice a few
    /// tens of them).
    pub fn sync(&mut self) {
        let Some(data) = &mut self.data else { return };
        if let Some(live) = &mut self.live {
            if let Some(answer) = live.receive() {
                take_live_answer(data, answer);
            }
            live.request(LiveRequest {
                settings: self.settings,
                slices: wanted(self.view, self.settings),
                calibration: self.view == View::Calibration,
            });
            return;
        }
        if data.analysis.settings != self.settings
            && let Some(e) = data.evaluate(self.settings, &*self.clock)
        {
            self.error = Some(e);
        }
        for key in wanted(self.view, self.settings) {
            data.analysis.ensure_slice(&data.map, key);
        }
        if self.view == View::Calibration && data.analysis.calibration.is_none() {
            let generation = data.analysis.generation;
            match &self.calibration_job {
                Some((g, rx)) if *g == generation => {
                    if let Ok(done) = rx.try_recv() {
                        data.analysis.calibration = Some(done);
                        self.calibration_job = None;
                    }
                }
                _ => {
                    let (tx, rx) = std::sync::mpsc::channel();
                    let (map, frame) = (data.map.clone(), data.analysis.frame.clone());
                    std::thread::spawn(move || tx.send(calibration_of(map.rig(), &frame)));
                    self.calibration_job = Some((generation, rx));
                }
            }
        }
    }

    /// Blocks until the calibration check of the current frame is done (tests, screenshots);
    /// `false` on timeout.
    pub fn wait_for_calibration(&mut self, timeout: Duration) -> bool {
        let start = std::time::Instant::now();
        loop {
            self.sync();
            if self.data.as_ref().is_some_and(|d| d.analysis.calibration.is_some()) {
                return true;
            }
            if start.elapsed() > timeout {
                return false;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Starts live mode on the monitor, playing the animated bundled scene (loaded first if
    /// something else is shown); `wake` repaints the window when an answer is ready.
    pub fn start_live(&mut self, wake: Option<egui::Context>) {
        let bundled_rig = depthgrid::scene::bundled::rig();
        if self.data.as_ref().is_none_or(|d| *d.map.rig() != bundled_rig) {
            self.set_inputs(Ok(Inputs::bundled()));
        }
        let Some(data) = &self.data else { return };
        let generation = self.next_generation + 1_000_000;
        // Frames are numbered from 1; a restart starts past every earlier generation.
        self.next_generation = generation + 1_000_000;
        let wake: Box<dyn Fn() + Send + Sync> = match wake {
            Some(ctx) => Box::new(move || ctx.request_repaint()),
            None => Box::new(|| {}),
        };
        let config =
            LiveConfig { max_age: self.live_max_age, t_offset: self.live_start_t, first_generation: generation };
        let source = Arc::new(AnimatedScene::new(data.map.rig().clone()));
        match Live::start(data.map.clone(), source, self.clock.clone(), config, wake) {
            Ok(live) => self.live = Some(live),
            Err(e) => self.error = Some(format!("live mode: {e}")),
        }
    }

    pub fn stop_live(&mut self) {
        self.live = None;
    }

    /// Takes answers until one satisfies `done` (tests and screenshots: this waits, the window
    /// never does); `false` on timeout or when not live.
    pub fn wait_for_live_answer(&mut self, timeout: Duration, done: impl Fn(&LiveAnswer) -> bool) -> bool {
        let start = std::time::Instant::now();
        while self.live.is_some() {
            self.sync();
            if self.live.as_ref().and_then(|l| l.latest.as_ref()).is_some_and(&done) {
                return true;
            }
            if start.elapsed() > timeout {
                return false;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        false
    }

    /// Steps `clock` (the inspector's, live mode just started on it) through each camera's
    /// first tick, secondaries first, with the joint state of the tick before each, and waits
    /// for the answer from the first frame: every camera's first image, the robot rendered in
    /// each. The same picture every time (tests, screenshots). `false` on timeout.
    pub fn step_live_to_first_frame(&mut self, clock: &ManualClock, timeout: Duration) -> bool {
        let deadline = std::time::Instant::now() + timeout;
        let Some(live) = &self.live else { return false };
        let wait = |done: &dyn Fn() -> bool| {
            while !done() {
                if std::time::Instant::now() > deadline {
                    return false;
                }
                std::thread::sleep(Duration::from_millis(1));
            }
            true
        };
        let start = live.start_time();
        let cameras = live.monitor().map().rig().cameras.len();
        let mut order: Vec<usize> = (0..cameras).collect();
        order.sort_by_key(|&k| (live.camera_phase(k), std::cmp::Reverse(k)));
        let joint_hz = live.source().joint_hz();
        for k in order {
            let phase = live.camera_phase(k);
            let joint_at = start + tick(joint_hz, Duration::ZERO, last_tick_at_or_before(joint_hz, phase));
            clock.set(joint_at);
            if !wait(&|| live.joint_activity().last_at >= Some(joint_at)) {
                return false;
            }
            clock.set(start + phase);
            if !wait(&|| live.camera_activity(k).submitted >= 1) {
                return false;
            }
        }
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        self.wait_for_live_answer(left, |a| {
            a.answer.frame.as_ref().is_some_and(|f| {
                f.cameras.iter().all(|c| c.seq == Some(1) && c.robot == depthgrid::monitor::RobotImage::Rendered)
            })
        })
    }

    /// What the library says of cell `(gx, gy, gd)` with the current settings.
    pub fn inspect_cell(&self, gx: u32, gy: u32, gd: u32) -> Option<HoveredCell> {
        let data = self.data.as_ref()?;
        let map = &data.map;
        let grid = map.grid();
        let state = Query::new(map).cell_state(&data.analysis.evidence, gx, gy, gd, &self.settings.query_options());
        let (near, far) = (grid.near(gd), grid.far(gd));
        let footprints = map.secondaries().iter().map(|s| s.footprint(gx, gy, near, far)).collect();
        Some(HoveredCell { gx, gy, gd, near, far, state, footprints })
    }

    /// The slice for `key` if computed.
    pub fn slice(&self, key: SliceKey) -> Option<&Slice> {
        self.data.as_ref()?.analysis.slice(key)
    }
}

/// Shows a live answer: its frame's analysis, once there is one.
fn take_live_answer(data: &mut Data, answer: &LiveAnswer) {
    if let Some(analysis) = &answer.analysis {
        data.analysis = analysis.clone();
        data.points = answer.points.clone();
    }
    data.source = format!("live: bundled scene, t = {:.2} s", answer.t);
}

fn row_key(settings: Settings) -> SliceKey {
    SliceKey { axis: SliceAxis::Row { gy: settings.row_gy }, disabled_secondaries: settings.disabled_secondaries }
}

fn depth_key(settings: Settings) -> SliceKey {
    SliceKey { axis: SliceAxis::Depth { gd: settings.depth_gd }, disabled_secondaries: settings.disabled_secondaries }
}

/// The slices `view` draws.
fn wanted(view: View, settings: Settings) -> Vec<SliceKey> {
    match view {
        View::Slices => vec![row_key(settings), depth_key(settings)],
        _ => Vec::new(),
    }
}
