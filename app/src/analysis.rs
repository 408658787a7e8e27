//! What the views draw, computed by the library: the evidence of a frame, the query results, grid
//! slices of cell states and the calibration check. Nothing here decides anything the library
//! does not: cell classes are [`CellState`]s sorted for colouring.

use std::sync::Arc;
use std::time::Duration;

use depthgrid::Engine;
use depthgrid::calibration::{CalibrationOptions, CalibrationReport, check_calibration};
use depthgrid::frame::{Evidence, Frame, RobotShadow};
use depthgrid::map::DepthGridMap;
use depthgrid::query::{CellState, ControlPoint, PointResult, PrincipalView, Query, QueryOptions, SecondaryVerdict};
use depthgrid::rig::Rig;

use crate::clock::Clock;

/// What the user chose that changes what the library computes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// The principal image row of the row slice (`gy`).
    pub row_gy: u32,
    /// The depth cell of the depth slice (`gd`).
    pub depth_gd: u32,
    /// Surveillance radius of every control point (metres).
    pub rho: f64,
    /// Secondary cameras switched off, bit `s` for the `s`-th secondary (rig order).
    pub disabled_secondaries: u64,
}

impl Settings {
    pub fn query_options(&self) -> QueryOptions {
        QueryOptions { disabled_secondaries: self.disabled_secondaries, ..QueryOptions::default() }
    }
}

/// A cell's state, sorted into the classes the slice views colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum CellClass {
    /// In front of what the principal pixel measured.
    Free,
    /// Holds the surface the principal pixel measured: an obstacle.
    Surface,
    /// Inside the robot's own extent behind a robot pixel.
    Robot,
    /// Gray area with no secondary camera asked (all switched off): an obstacle.
    GrayPrincipalOnly,
    /// Gray area that every secondary camera seeing all of it confirms: an obstacle.
    GrayConfirmed,
    /// Gray area no (switched-on) secondary camera sees all of: an obstacle.
    GrayNotSeen,
    /// Gray area that secondary camera `s` (rig order, principal excluded) sees free.
    ClearedBy(usize),
}

impl CellClass {
    pub fn of(state: &CellState) -> Self {
        match state.principal {
            PrincipalView::Free => CellClass::Free,
            PrincipalView::Surface => CellClass::Surface,
            PrincipalView::Robot => CellClass::Robot,
            PrincipalView::Gray => {
                if let Some(s) = state.verdicts.iter().position(|v| *v == Some(SecondaryVerdict::Clears)) {
                    CellClass::ClearedBy(s)
                } else if state.verdicts.iter().all(Option::is_none) {
                    CellClass::GrayPrincipalOnly
                } else if state.verdicts.contains(&Some(SecondaryVerdict::Confirms)) {
                    CellClass::GrayConfirmed
                } else {
                    CellClass::GrayNotSeen
                }
            }
        }
    }

    /// Gray area that counts as an obstacle.
    pub fn is_gray_obstacle(self) -> bool {
        matches!(self, CellClass::GrayPrincipalOnly | CellClass::GrayConfirmed | CellClass::GrayNotSeen)
    }
}

/// Which plane of the grid a slice shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SliceAxis {
    /// `gx × gd` at a fixed principal image row `gy` (the paper's Fig. 5).
    Row { gy: u32 },
    /// `gx × gy` at a fixed depth cell `gd`.
    Depth { gd: u32 },
}

/// A slice and the options it was computed with: equal keys, equal slices for one frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct SliceKey {
    pub axis: SliceAxis,
    pub disabled_secondaries: u64,
}

/// The classes of a plane of cells, row-major over `width × height`: for a row slice `width` is
/// the image width (`gx`) and `height` the cell count (`gd`, nearest first); for a depth slice
/// the image size.
#[derive(Clone, Debug, PartialEq)]
pub struct Slice {
    pub key: SliceKey,
    pub width: u32,
    pub height: u32,
    pub classes: Vec<CellClass>,
}

impl Slice {
    /// Classifies every cell of the plane with [`Query::cell_state`].
    pub fn compute(map: &DepthGridMap, evidence: &Evidence, key: SliceKey) -> Self {
        let query = Query::new(map);
        let options = QueryOptions { disabled_secondaries: key.disabled_secondaries, ..QueryOptions::default() };
        let i = map.rig().principal().intrinsics;
        let cells = map.grid().cells();
        let (width, height) = match key.axis {
            SliceAxis::Row { .. } => (i.width, cells),
            SliceAxis::Depth { .. } => (i.width, i.height),
        };
        let classes = (0..height)
            .flat_map(|v| (0..width).map(move |u| (u, v)))
            .map(|(u, v)| {
                let (gx, gy, gd) = Self::cell_at(key.axis, u, v);
                CellClass::of(&query.cell_state(evidence, gx, gy, gd, &options))
            })
            .collect();
        Slice { key, width, height, classes }
    }

    /// The cell `(gx, gy, gd)` drawn at `(u, v)` of a slice along `axis`.
    pub fn cell_at(axis: SliceAxis, u: u32, v: u32) -> (u32, u32, u32) {
        match axis {
            SliceAxis::Row { gy } => (u, gy, v),
            SliceAxis::Depth { gd } => (u, v, gd),
        }
    }

    pub fn class_at(&self, u: u32, v: u32) -> CellClass {
        self.classes[(v * self.width + u) as usize]
    }

    /// Cells of gray area that count as obstacles.
    pub fn gray_count(&self) -> usize {
        self.classes.iter().filter(|c| c.is_gray_obstacle()).count()
    }

    pub fn count(&self, class: CellClass) -> usize {
        self.classes.iter().filter(|c| **c == class).count()
    }
}

/// Everything the views draw for one frame and one set of settings.
#[derive(Clone, Debug)]
pub struct Analysis {
    /// Bumped for every new frame, so that textures know when to refresh.
    pub generation: u64,
    pub frame: Arc<Frame>,
    pub evidence: Arc<Evidence>,
    /// The control points as evaluated (`rho` from the settings).
    pub points: Vec<ControlPoint>,
    /// The settings `results` were computed with.
    pub settings: Settings,
    pub results: Vec<PointResult>,
    /// Wall time of [`Query::evaluate`] for all points, by the clock given.
    pub query_time: Duration,
    /// Shared, so that live mode's answers carry them cheaply.
    pub slices: Vec<Arc<Slice>>,
    pub calibration: Option<Calibration>,
}

/// The calibration check of a frame, or why it could not run.
pub type Calibration = Arc<Result<CalibrationReport, String>>;

/// The calibration check of `frame` (about half a second per secondary camera: run it off the UI
/// thread).
pub fn calibration_of(rig: &Rig, frame: &Frame) -> Calibration {
    Arc::new(check_calibration(rig, frame, &CalibrationOptions::default()).map_err(|e| e.to_string()))
}

/// The library's engine and which analysis' frame it holds.
pub struct Evaluator {
    pub engine: Engine,
    generation: Option<u64>,
}

impl Evaluator {
    pub fn new(engine: Engine) -> Self {
        Evaluator { engine, generation: None }
    }

    pub fn map(&self) -> &DepthGridMap {
        self.engine.map()
    }
}

impl Analysis {
    /// The evidence of `frame` and the query results with `settings`; slices and the calibration
    /// check are added on demand ([`Analysis::ensure_slice`], [`Analysis::ensure_calibration`]).
    pub fn new(
        evaluator: &mut Evaluator,
        frame: Arc<Frame>,
        points: &[ControlPoint],
        settings: Settings,
        generation: u64,
        clock: &dyn Clock,
    ) -> depthgrid::Result<Self> {
        evaluator.engine.new_frame(&frame, RobotShadow::default())?;
        evaluator.generation = Some(generation);
        // The CPU engine's evidence is the one shown; a GPU engine keeps its own on the device.
        let evidence = match evaluator.engine.evidence() {
            Some(evidence) => evidence,
            None => Arc::new(Evidence::new(evaluator.map().rig(), &frame, RobotShadow::default())),
        };
        let mut analysis = Analysis {
            generation,
            frame,
            evidence,
            points: Vec::new(),
            settings,
            results: Vec::new(),
            query_time: Duration::ZERO,
            slices: Vec::new(),
            calibration: None,
        };
        analysis.evaluate(evaluator, points, settings, clock)?;
        Ok(analysis)
    }

    /// Evaluates the control points with `settings` (rho, cameras switched off) on the engine,
    /// giving it this analysis' frame first if it holds another.
    pub fn evaluate(
        &mut self,
        evaluator: &mut Evaluator,
        points: &[ControlPoint],
        settings: Settings,
        clock: &dyn Clock,
    ) -> depthgrid::Result<()> {
        let points: Vec<ControlPoint> =
            points.iter().map(|p| ControlPoint { rho: settings.rho, ..p.clone() }).collect();
        if evaluator.generation != Some(self.generation) {
            evaluator.engine.new_frame(&self.frame, RobotShadow::default())?;
            evaluator.generation = Some(self.generation);
        }
        let start = clock.now();
        self.results = evaluator.engine.evaluate(&points, &settings.query_options())?;
        self.query_time = clock.now().saturating_sub(start);
        self.points = points;
        self.settings = settings;
        Ok(())
    }

    /// The analysis of a frame whose evidence was made elsewhere (live mode: the monitor's),
    /// without results until [`Analysis::set_results`].
    pub fn from_parts(frame: Arc<Frame>, evidence: Arc<Evidence>, generation: u64) -> Self {
        Analysis {
            generation,
            frame,
            evidence,
            points: Vec::new(),
            settings: Settings { row_gy: 0, depth_gd: 0, rho: 0.0, disabled_secondaries: 0 },
            results: Vec::new(),
            query_time: Duration::ZERO,
            slices: Vec::new(),
            calibration: None,
        }
    }

    /// Results computed elsewhere (the monitor's) for `points` with `settings`.
    pub fn set_results(
        &mut self,
        points: Vec<ControlPoint>,
        settings: Settings,
        results: Vec<PointResult>,
        query_time: Duration,
    ) {
        (self.points, self.settings, self.results, self.query_time) = (points, settings, results, query_time);
    }

    pub fn slice(&self, key: SliceKey) -> Option<&Slice> {
        self.slices.iter().find(|s| s.key == key).map(|s| &**s)
    }

    /// The slice for `key`, computed now if missing.
    pub fn ensure_slice(&mut self, map: &DepthGridMap, key: SliceKey) -> &Slice {
        if let Some(n) = self.slices.iter().position(|s| s.key == key) {
            return &self.slices[n];
        }
        // A few recent slices are kept so that toggling back and forth is instant.
        if self.slices.len() >= 8 {
            self.slices.remove(0);
        }
        self.slices.push(Arc::new(Slice::compute(map, &self.evidence, key)));
        self.slices.last().expect("just pushed")
    }

    /// The calibration check, computed here if missing (the live worker's way; the window runs
    /// it on a thread of its own, [`crate::state::Inspector::sync`]).
    pub fn ensure_calibration(&mut self, map: &DepthGridMap) -> Calibration {
        self.calibration.get_or_insert_with(|| calibration_of(map.rig(), &self.frame)).clone()
    }
}
