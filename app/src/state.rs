//! The inspector's state: plain data that the `ui` functions draw and change. Everything it shows
//! comes from the library through [`Analysis`].

use std::sync::Arc;
use std::time::Duration;

use depthgrid::Engine;
use depthgrid::engine::{GpuDevice, Target};
use depthgrid::map::{DepthGridMap, Footprint};
use depthgrid::query::{CellState, ControlPoint, Query};

use crate::analysis::{Analysis, Calibration, Evaluator, Settings, Slice, SliceAxis, SliceKey, calibration_of};
use crate::clock::{Clock, SystemClock};
use crate::inputs::{InputPaths, Inputs};
use crate::live::{Live, LiveRequest};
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
}

impl View {
    pub const ALL: [View; 4] = [View::Cameras, View::Slices, View::Principal, View::Calibration];

    pub fn name(self) -> &'static str {
        match self {
            View::Cameras => "cameras",
            View::Slices => "slices",
            View::Principal => "principal",
            View::Calibration => "calibration",
        }
    }

    pub fn title(self) -> &'static str {
        match self {
            View::Cameras => "Cameras",
            View::Slices => "Grid slices",
            View::Principal => "Control points",
            View::Calibration => "Calibration",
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
    /// Animation time at which live mode starts (seconds).
    pub live_start_t: f64,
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
            live_start_t: 0.0,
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

    /// Runs the query on `device` from now on (the CPU path stays for slices and hovering, which
    /// ask about single cells).
    pub fn use_gpu(&mut self, device: GpuDevice) {
        self.gpu_device = Some(device);
        self.attach_gpu();
    }

    /// The query's backend, for display.
    pub fn backend(&self) -> String {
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
    /// mode by taking the worker's latest frame and asking for the next, otherwise by computing
    /// here what is missing (the query takes milliseconds, a slice a few tens of them).
    pub fn sync(&mut self) {
        let Some(data) = &mut self.data else { return };
        if let Some(live) = &mut self.live {
            if let Some(frame) = live.receive(Duration::ZERO) {
                data.points = frame.points.clone();
                data.analysis = frame.analysis.clone();
                data.source = format!("bundled scene, live, t = {:.2} s", frame.t);
            }
            let request = || LiveRequest {
                settings: self.settings,
                slices: wanted(self.view, self.settings),
                calibration: self.view == View::Calibration,
            };
            live.request(request);
            // Slices drawn until the worker's next frame brings the new ones.
            if live.paused {
                for key in wanted(self.view, self.settings) {
                    data.analysis.ensure_slice(&data.map, key);
                }
            }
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

    /// Starts live mode on the bundled scene (loaded first if something else is shown); `wake`
    /// repaints the window when a frame is ready.
    pub fn start_live(&mut self, wake: Option<egui::Context>) {
        let bundled_rig = depthgrid::scene::bundled::rig();
        if self.data.as_ref().is_none_or(|d| *d.map.rig() != bundled_rig) {
            self.set_inputs(Ok(Inputs::bundled()));
        }
        let Some(data) = &self.data else { return };
        let generation = self.next_generation + 1_000_000;
        self.next_generation = generation;
        let wake: Box<dyn Fn() + Send> = match wake {
            Some(ctx) => Box::new(move || ctx.request_repaint()),
            None => Box::new(|| {}),
        };
        self.live = Some(Live::start(data.map.clone(), self.clock.clone(), self.live_start_t, generation, wake));
    }

    pub fn stop_live(&mut self) {
        self.live = None;
    }

    /// Blocks until the worker's frame in flight arrives (for tests and screenshots); `false` on
    /// timeout or when not live.
    pub fn wait_for_live_frame(&mut self, timeout: Duration) -> bool {
        let Some(live) = &mut self.live else { return false };
        if !live.in_flight {
            let (settings, view) = (self.settings, self.view);
            live.request_now(|| LiveRequest {
                settings,
                slices: wanted(view, settings),
                calibration: view == View::Calibration,
            });
        }
        let Some(frame) = live.receive(timeout) else { return false };
        let frame = frame.clone();
        if let Some(data) = &mut self.data {
            data.points = frame.points;
            data.analysis = frame.analysis;
            data.source = format!("bundled scene, live, t = {:.2} s", frame.t);
        }
        true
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
