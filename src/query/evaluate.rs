//! Evaluating control points against a frame: cases i-iv of Secs. VI-VII with the corrections of
//! errata items 1-5 and 8, and eq. (11).
//!
//! For each principal pixel of the surveillance window, the depths within `rho` of the point lie
//! around `t*` on the pixel's eq. (5) ray (see [`ColumnRay`]). The pixel is free up to
//! `occupied_from`; from there on a cell is an obstacle when it holds the observed surface (case
//! ii) or when it is gray area (cases iii, iv, invalid pixels) confirmed by every secondary
//! camera that sees all of it. Because the distance grows with `|t - t*|`, the nearest obstacle
//! cell of the pixel is the first one found walking outward from `t*`; each pixel contributes
//! that one cell to eq. (11), like the paper's per-pixel search, which this generalizes: case i
//! is `occupied_from` beyond the range, case iii searches both ways from `t*` but never in front
//! of the observed surface (errata item 2), case iv starts behind the robot (item 5).

use std::ops::{Range, RangeInclusive};
use std::sync::{Arc, Mutex};

use glam::DVec3;

use crate::camera::Intrinsics;
use crate::camera::Pose;
use crate::error::Result;
use crate::frame::Evidence;
use crate::map::DepthGridMap;
use crate::query::confirm::{Cell, Judge};
use crate::query::frame_cache::{ColumnVerdicts, FrameCache, TILE, memoized};
use crate::query::monitored_volume::{MonitoredVolume, point_window, unmonitored_point};
use crate::query::point_cell_distance::{ColumnRay, direction};
use crate::query::probes::Probes;
use crate::query::result::PointResult;
use crate::query::tiles::{ColumnCells, NO_SURFACE, TileViews, block_depth_range};
use crate::query::window::PixelWindow;

use crate::query::control_point::ControlPoint;

/// Which cells of the surveillance cube are searched and what is reported.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Eq. (11): `D_min`, `V_mean` and `N` over every obstacle cell within `rho`.
    #[default]
    All,
    /// `D_min` only (the same value and nearest point as `All`); the search visits the window's
    /// tiles nearest the point's projection first and narrows as nearer cells are found.
    /// `direction` is the unit vector toward the nearest cell, `count` 1 or 0.
    Min,
    /// As `All`, but every pixel of the image is scanned instead of the window: the same answer,
    /// kept to check the window and to compare with the paper's whole-image evaluation.
    Image,
}

/// When a secondary camera confirms gray area.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Confirmation {
    /// Errata item 3: camera `k` confirms unless every footprint pixel sees beyond the cell's far
    /// side (`d_o > d_end`).
    #[default]
    Conservative,
    /// As printed (Sec. VI): camera `k` confirms only where a footprint pixel sees a surface in
    /// front of the whole cell (`d_o < d_start`). Reports free a cell that holds the surface `k`
    /// sees.
    Printed,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct QueryOptions {
    pub mode: Mode,
    pub confirmation: Confirmation,
    /// Ignore the secondary cameras: all gray area is obstacle (for comparison).
    pub principal_only: bool,
    /// Worker threads for [`Query::evaluate`]; 0 uses every core.
    pub threads: usize,
    /// Secondary cameras to ignore, bit `s` for the `s`-th secondary (rig order, principal
    /// excluded): an inspector switches cameras off to see the gray area grow.
    pub disabled_secondaries: u64,
    /// The detection-capability rule ([`crate::query::probes`], README deviation 17): a gray cell
    /// counts only where it may hold the centre of a ball of the rig's detection capability `c`
    /// that lies entirely in space no camera shows free, and reports its distance less `c/2`, as
    /// does unmonitored space. Off by default while the GPU path lacks it (an engine on the GPU
    /// refuses it).
    pub capability_rule: bool,
}

impl QueryOptions {
    /// Half the detection capability `c / 2` (metres) under the capability rule, else 0: how much
    /// nearer than its cell an object's surface may be.
    pub fn capability_margin(&self, probes: &Probes) -> f64 {
        if self.capability_rule { probes.half } else { 0.0 }
    }

    /// Whether secondary camera `s` (principal excluded) is switched off. A rig has at most
    /// [`crate::rig::MAX_SECONDARIES`] of them, one bit each.
    pub fn is_disabled(&self, s: usize) -> bool {
        s < 64 && self.disabled_secondaries >> s & 1 == 1
    }
}

/// What one secondary camera says of a gray cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SecondaryVerdict {
    /// The camera does not see all of the cell (outside its image or behind it): it abstains.
    NotSeen,
    /// Every footprint pixel sees beyond the cell: the camera shows it free.
    Clears,
    /// Some footprint pixel sees a surface at or in front of the cell, or is invalid.
    Confirms,
}

/// How the principal camera sees a cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PrincipalView {
    /// In front of what the pixel measured.
    Free,
    /// Holds the measured surface: an obstacle (case ii).
    Surface,
    /// Inside the robot's own extent behind a robot pixel.
    Robot,
    /// Behind what the pixel measured (or the whole ray, for an invalid pixel): unknown.
    Gray,
}

/// Everything the method says about one cell, for display.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CellState {
    pub principal: PrincipalView,
    /// Per secondary camera (rig order, principal excluded); `None` where disabled, or where the
    /// cell is not gray.
    pub verdicts: Vec<Option<SecondaryVerdict>>,
    /// Whether the cell counts as an obstacle with these options.
    pub obstacle: bool,
}

/// A control point made ready for the scan: its principal-frame position (metres), projection
/// (pixels), window and `rho` (metres), and whether the workspace may cut its cells.
struct Prepared {
    p: DVec3,
    px: f64,
    py: f64,
    window: PixelWindow,
    rho: f64,
    bounded: bool,
}

impl Prepared {
    /// The window's tile rows in bands of [`BAND_TILES`]; under [`Mode::Min`] one band, so
    /// that the reach one tile narrows serves the whole window.
    fn bands(&self, mode: Mode) -> impl Iterator<Item = Range<usize>> + use<> {
        let (first, last) = (self.window.y0 as usize / TILE, self.window.y1 as usize / TILE);
        let rows = if mode == Mode::Min { last + 1 - first } else { BAND_TILES };
        (first..=last).step_by(rows).map(move |b| b..(b + rows).min(last + 1))
    }
}

/// What [`Query::column_span`] gives: depths (metres) and cells of a column's scan.
struct ColumnSpan {
    a: f64,
    b: f64,
    surface: Option<u32>,
    g_lo: u32,
    g_hi: u32,
    g_c: u32,
}

/// A principal pixel: its column `(gx, gy)` and row-major index.
#[derive(Clone, Copy)]
struct Column {
    gx: u32,
    gy: u32,
    pixel: usize,
}

/// The eq. (5) rays of up to [`TILE`] pixels of one row and where each comes within `reach`
/// (metres) of the point: the operations of [`ColumnRay::along`], in the same order (so the
/// same bits), and the lateral distance the scan tests, but for the whole row at once,
/// in lanes the compiler pairs (the divisions and square roots were a fifth of a warm cycle,
/// BENCHMARKS.md, ninth session). Lanes past the row's pixels repeat its last one.
struct RowRays {
    reach: f64,
    ux: [f64; TILE],
    uy: f64,
    uu: [f64; TILE],
    t_star: [f64; TILE],
    h2: [f64; TILE],
    lo: [f64; TILE],
    hi: [f64; TILE],
}

impl RowRays {
    #[inline(always)]
    fn new(p: DVec3, uxs: &[f64], uy: f64, reach: f64) -> Self {
        let last = uxs.len() - 1;
        let mut r = RowRays {
            reach,
            ux: std::array::from_fn(|k| uxs[k.min(last)]),
            uy,
            uu: [0.0; TILE],
            t_star: [0.0; TILE],
            h2: [0.0; TILE],
            lo: [0.0; TILE],
            hi: [0.0; TILE],
        };
        for k in 0..TILE {
            let u = DVec3::new(r.ux[k], uy, 1.0);
            let (uu, pu) = (u.length_squared(), p.dot(u));
            let t_star = pu / uu;
            let h2 = (p - u * t_star).length_squared();
            // NaN where the ray misses the ball: such a lane is never read (the `h2` test first).
            let along = ((reach * reach - h2) / uu).sqrt();
            (r.uu[k], r.t_star[k], r.h2[k]) = (uu, t_star, h2);
            (r.lo[k], r.hi[k]) = (t_star - along, t_star + along);
        }
        r
    }

    /// Lane `k`'s ray.
    #[inline(always)]
    fn ray(&self, k: usize) -> ColumnRay {
        ColumnRay { u: DVec3::new(self.ux[k], self.uy, 1.0), uu: self.uu[k], t_star: self.t_star[k], h2: self.h2[k] }
    }
}

/// Tile rows per band of work.
const BAND_TILES: usize = 4;

/// Under [`Mode::Min`], the reach's margin above the nearest distance so far (relative): far
/// above the rounding of a pixel ray's range within the reach (about 1e-16).
const MIN_TIE_MARGIN: f64 = 1e-9;

/// The tiles `columns` × `rows` in square rings around the one nearest `(qx, qy)` (pixels),
/// each ring row by row: every tile once, and where each ring's tiles are (ring `r` at
/// Chebyshev distance `r` from the first tile).
// Out of line, as `beyond_ring_distance`: inlined into the scan, they cost `Mode::All` 3 % more
// instructions (BENCHMARKS.md, fourteenth session).
#[inline(never)]
fn tiles_in_rings(
    columns: RangeInclusive<usize>,
    rows: Range<usize>,
    (qx, qy): (f64, f64),
) -> (Vec<(usize, usize)>, Vec<Range<usize>>) {
    let (x0, x1, y0, y1) = (*columns.start(), *columns.end(), rows.start, rows.end - 1);
    let centre = |q: f64, lo: usize, hi: usize| (((q + 0.5) / TILE as f64).max(0.0) as usize).clamp(lo, hi);
    let (cx, cy) = (centre(qx, x0, x1), centre(qy, y0, y1));
    let mut tiles = Vec::with_capacity((x1 + 1 - x0) * (y1 + 1 - y0));
    let radius = (cx - x0).max(x1 - cx).max(cy - y0).max(y1 - cy);
    let mut rings = Vec::with_capacity(radius + 1);
    for r in 0..=radius {
        let start = tiles.len();
        let (rx0, rx1) = (cx.saturating_sub(r).max(x0), (cx + r).min(x1));
        for ty in cy.saturating_sub(r).max(y0)..=(cy + r).min(y1) {
            if ty.abs_diff(cy) == r {
                tiles.extend((rx0..=rx1).map(|tx| (tx, ty)));
            } else {
                // The ring's sides: its two columns, where they are inside.
                tiles.extend(
                    [cx.checked_sub(r), Some(cx + r)]
                        .into_iter()
                        .flatten()
                        .filter(|tx| (x0..=x1).contains(tx))
                        .map(|tx| (tx, ty)),
                );
            }
        }
        rings.push(start..tiles.len());
    }
    (tiles, rings)
}

/// A lower bound (metres) on the distance from `p` (principal frame) of every pixel ray the
/// scan takes in the tiles of `columns` × `rows` at ring `r >= 1` around tile `(cx, cy)` or
/// farther ([`tiles_in_rings`]). Such a tile lies beyond a side of ring `r - 1`: its pixels past
/// the column (or row) of normalized coordinate `m`, so its rays in the half-space `x >= m z`
/// (or `x <= m z`, or the same in `y`), whose distance from `p` is `(m p_z - p_x) / √(1 + m²)`
/// where positive. Sides past the tiles are left out.
#[inline(never)]
fn beyond_ring_distance(
    i: &Intrinsics,
    p: DVec3,
    (cx, cy): (usize, usize),
    r: usize,
    (columns, rows): (&RangeInclusive<usize>, &Range<usize>),
) -> f64 {
    // Distance of `p`'s `(q, z)` from the half-space past normalized coordinate `m`, `beyond` it
    // (greater) or not.
    let side = |m: f64, beyond: bool, q: f64| {
        let outside = if beyond { m * p.z - q } else { q - m * p.z };
        (outside / (1.0 + m * m).sqrt()).max(0.0)
    };
    // The left and top edges of the first pixel of tile `(tx, ty)`.
    let edges = |tx: usize, ty: usize| {
        let ((mx, _), (my, _)) = i.pixel_edges((tx * TILE) as u32, (ty * TILE) as u32);
        (mx, my)
    };
    let mut bound = f64::INFINITY;
    if cx + r <= *columns.end() {
        bound = bound.min(side(edges(cx + r, 0).0, true, p.x));
    }
    if cx >= *columns.start() + r {
        bound = bound.min(side(edges(cx + 1 - r, 0).0, false, p.x));
    }
    if cy + r < rows.end {
        bound = bound.min(side(edges(0, cy + r).1, true, p.y));
    }
    if cy >= rows.start + r {
        bound = bound.min(side(edges(0, cy + 1 - r).1, false, p.y));
    }
    bound
}

/// The order of pixel `(gx, gy)` in a scan that visits the tiles row by row, and each tile's
/// pixels row by row: what breaks a tie between equally near obstacles.
fn pixel_key(tiles_x: usize, gx: u32, gy: u32) -> u64 {
    let (x, y) = (gx as usize, gy as usize);
    let tile = (y / TILE * tiles_x + x / TILE) as u64;
    tile * (TILE * TILE) as u64 + (y % TILE * TILE + x % TILE) as u64
}

/// Eq. (11)'s accumulators over some pixels (principal frame): the nearest obstacle's distance
/// (metres) and point, the sum of unit vectors toward each pixel's nearest obstacle and their count.
/// Of equally near obstacles the nearest is the first pixel in raster order of the tiles
/// ([`pixel_key`]), whatever order the pixels were visited in.
#[derive(Clone, Copy, Debug)]
struct Scan {
    best: f64,
    nearest: DVec3,
    /// The [`pixel_key`] of the pixel `nearest` is on.
    key: u64,
    sum: DVec3,
    count: u32,
}

impl Scan {
    const EMPTY: Scan = Scan { best: f64::INFINITY, nearest: DVec3::ZERO, key: u64::MAX, sum: DVec3::ZERO, count: 0 };

    /// Whether an obstacle at distance `d` on the pixel of `key` is the nearest so far.
    fn is_nearer(&self, d: f64, key: u64) -> bool {
        d < self.best || (d == self.best && key < self.key)
    }

    /// Adds the pixels of `later`.
    fn merge(&mut self, later: &Scan) {
        if self.is_nearer(later.best, later.key) {
            self.best = later.best;
            self.nearest = later.nearest;
            self.key = later.key;
        }
        self.sum += later.sum;
        self.count += later.count;
    }
}

/// The on-line evaluator for one map. Cheap to build; holds what every query shares, and its
/// per-frame state ([`FrameCache`]) for the last evidence it was given.
#[derive(Debug)]
pub struct Query<'m> {
    map: MapRef<'m>,
    principal_from_world: Pose,
    volume: MonitoredVolume,
    tiles: Arc<TileViews>,
    inv_fx: f64,
    inv_fy: f64,
    probes: Probes,
    frame: Mutex<Option<Arc<FrameCache>>>,
}

/// A map borrowed, or shared by an owner that outlives any borrow ([`crate::Engine`]).
#[derive(Clone, Debug)]
enum MapRef<'m> {
    Borrowed(&'m DepthGridMap),
    Shared(Arc<DepthGridMap>),
}

impl std::ops::Deref for MapRef<'_> {
    type Target = DepthGridMap;
    fn deref(&self) -> &DepthGridMap {
        match self {
            MapRef::Borrowed(m) => m,
            MapRef::Shared(m) => m,
        }
    }
}

impl Clone for Query<'_> {
    /// The same query, with its own per-frame state (made again on its first cycle).
    fn clone(&self) -> Self {
        Query {
            map: self.map.clone(),
            principal_from_world: self.principal_from_world,
            volume: self.volume.clone(),
            tiles: self.tiles.clone(),
            inv_fx: self.inv_fx,
            inv_fy: self.inv_fy,
            probes: self.probes.clone(),
            frame: Mutex::new(None),
        }
    }
}

impl<'m> Query<'m> {
    pub fn new(map: &'m DepthGridMap) -> Self {
        Query::with(MapRef::Borrowed(map))
    }

    /// A query that keeps a share of `map`.
    pub fn shared(map: Arc<DepthGridMap>) -> Query<'static> {
        Query::with(MapRef::Shared(map))
    }

    fn with(map: MapRef<'m>) -> Self {
        let principal = map.rig().principal();
        let i = principal.intrinsics;
        Query {
            principal_from_world: principal.world_from_camera.inverse(),
            volume: MonitoredVolume::new(&map),
            tiles: Arc::new(TileViews::new(&map)),
            inv_fx: 1.0 / i.fx,
            inv_fy: 1.0 / i.fy,
            probes: Probes::new(&map),
            frame: Mutex::new(None),
            map,
        }
    }

    pub fn map(&self) -> &DepthGridMap {
        &self.map
    }

    /// The per-frame state for `evidence`: the last one if it was made from the same evidence,
    /// else a new one (the lock is held only to swap the handle, never during a scan).
    fn frame_cache(&self, evidence: &Evidence) -> Arc<FrameCache> {
        let mut slot = self.frame.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some(cache) = &mut *slot {
            if cache.evidence == evidence.id() {
                return cache.clone();
            }
            // No cycle holds the last one: made again in its allocations.
            if let Some(last) = Arc::get_mut(cache) {
                last.renew(evidence);
                return cache.clone();
            }
        }
        let cache = Arc::new(FrameCache::new(evidence, &self.map));
        *slot = Some(cache.clone());
        cache
    }

    /// Makes the per-frame state for `evidence` now (the secondary cameras' block minima, what
    /// each tile of principal pixels says), so that the first cycle on it need not; a cycle
    /// makes it itself when this was not called.
    pub fn prepare_frame(&self, evidence: &Evidence) -> Result<()> {
        self.check_evidence(evidence)?;
        self.frame_cache(evidence);
        Ok(())
    }

    /// Evaluates every control point (validated first).
    pub fn evaluate(
        &self,
        evidence: &Evidence,
        points: &[ControlPoint],
        options: &QueryOptions,
    ) -> Result<Vec<PointResult>> {
        crate::query::validate_points(points)?;
        self.check_evidence(evidence)?;
        let cache = self.frame_cache(evidence);
        let prepared: Vec<_> = points.iter().map(|p| self.prepare(p, options)).collect();
        // Work in bands of tile rows, merged in order: the same answer whatever the thread count,
        // and the two cores share out points whose windows cost ten times one another.
        let tasks: Vec<(usize, Range<usize>)> = prepared
            .iter()
            .enumerate()
            .filter_map(|(n, prep)| prep.as_ref().ok().map(|prep| (n, prep)))
            .flat_map(|(n, prep)| prep.bands(options.mode).map(move |band| (n, band)))
            .collect();
        let threads = match options.threads {
            0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
            n => n,
        }
        .min(tasks.len());
        let scan = |&(n, ref band): &(usize, Range<usize>)| {
            let prep = prepared[n].as_ref().expect("tasks are made of prepared points");
            self.scan(evidence, &cache, prep, band.clone(), options)
        };
        let scans: Vec<Scan> = if threads <= 1 {
            tasks.iter().map(scan).collect()
        } else {
            let next = std::sync::atomic::AtomicUsize::new(0);
            let mut scans = vec![Scan::EMPTY; tasks.len()];
            let work = || {
                let mut done = Vec::new();
                loop {
                    let t = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(task) = tasks.get(t) else { break done };
                    done.push((t, scan(task)));
                }
            };
            std::thread::scope(|scope| {
                // This thread is one of the workers: one spawn fewer per cycle.
                let workers: Vec<_> = (1..threads).map(|_| scope.spawn(work)).collect();
                let own = work();
                let others = workers.into_iter().flat_map(|w| w.join().expect("a query worker panicked"));
                for (t, s) in own.into_iter().chain(others) {
                    scans[t] = s;
                }
            });
            scans
        };
        let mut merged = vec![Scan::EMPTY; points.len()];
        for ((n, _), s) in tasks.iter().zip(&scans) {
            merged[*n].merge(s);
        }
        Ok(prepared
            .into_iter()
            .zip(merged)
            .map(|(prep, scan)| match prep {
                Ok(prep) => self.finish(&prep, &scan, options),
                Err(blind) => blind,
            })
            .collect())
    }

    /// Checks that `evidence` comes from a frame of this map's rig.
    pub fn check_evidence(&self, evidence: &Evidence) -> Result<()> {
        let rig = self.map.rig();
        let sizes_match = evidence.occupied_from().len() == rig.principal().intrinsics.pixel_count()
            && evidence.free_until().len() == rig.secondaries().len()
            && evidence.free_until().iter().zip(rig.secondaries()).all(|(f, c)| f.len() == c.intrinsics.pixel_count());
        if sizes_match {
            Ok(())
        } else {
            Err(crate::Error::Frame {
                path: "<evidence>".into(),
                camera: rig.principal().name.clone(),
                message: "the evidence was made from a frame of another rig".into(),
            })
        }
    }

    /// Evaluates one control point. The point must be valid (finite position, `rho > 0`).
    pub fn evaluate_point(&self, evidence: &Evidence, point: &ControlPoint, options: &QueryOptions) -> PointResult {
        match self.prepare(point, options) {
            Ok(prep) => {
                let cache = self.frame_cache(evidence);
                let mut scan = Scan::EMPTY;
                for band in prep.bands(options.mode) {
                    scan.merge(&self.scan(evidence, &cache, &prep, band, options));
                }
                self.finish(&prep, &scan, options)
            }
            Err(blind) => blind,
        }
    }

    /// The point in the principal frame and its window, or the answer for a point the grid
    /// cannot see.
    fn prepare(&self, point: &ControlPoint, options: &QueryOptions) -> std::result::Result<Prepared, PointResult> {
        let i = self.map.rig().principal().intrinsics;
        let grid = self.map.grid();
        let p = self.principal_from_world.transform_point(point.position);
        let blind = |status| PointResult {
            distance: 0.0,
            direction: DVec3::ZERO,
            count: 0,
            nearest: Some(point.position),
            status,
        };
        if let Some(status) = unmonitored_point(&i, grid, p) {
            return Err(blind(status));
        }
        let q = i.depth_point_from_camera(p);
        // Under the capability rule a gray cell up to `rho + c/2` away reports less than `rho`.
        let reach = point.rho + options.capability_margin(&self.probes);
        let window = point_window(&i, p, reach, options.mode);
        // Every cell a scan offers lies within `reach` of the point.
        let bounded = self.volume.may_cut(point.position, reach);
        Ok(Prepared { p, px: q.px, py: q.py, window, rho: point.rho, bounded })
    }

    fn finish(&self, prep: &Prepared, scan: &Scan, options: &QueryOptions) -> PointResult {
        let world = &self.map.rig().principal().world_from_camera;
        let margin = options.capability_margin(&self.probes);
        let accums = (scan.best, scan.nearest, scan.sum, scan.count);
        self.volume.finish(world, prep.p, prep.rho, accums, options.mode, margin)
    }

    /// Scans the window's pixels in the tile rows `tile_rows` (eq. (11)'s accumulators).
    fn scan(
        &self,
        evidence: &Evidence,
        cache: &FrameCache,
        prep: &Prepared,
        tile_rows: Range<usize>,
        options: &QueryOptions,
    ) -> Scan {
        let i = self.map.rig().principal().intrinsics;
        let (p, window) = (prep.p, prep.window);
        let (qx, qy) = (prep.px, prep.py);
        let mut limit = prep.rho;
        let mut acc = Scan::EMPTY;
        let width = i.width as usize;
        let mut judge = Judge::new(&self.map, evidence, cache, options);
        let (grid, memo) = (self.map.grid(), memoized(options));
        // Under the capability rule a gray cell reports `c/2` less: the search reaches that farther.
        let half = options.capability_margin(&self.probes);
        // Eq. (5)'s ray direction depends on the column alone along x and on the row along y.
        let ux: Vec<f64> = (window.x0..=window.x1)
            .map(|gx| (qx.clamp(gx as f64 - 0.5, gx as f64 + 0.5) - i.cx) * self.inv_fx)
            .collect();
        // Any cell within `reach` of the point is nearer than `p.z + reach` (case i beyond).
        let tiles_x = width.div_ceil(TILE);
        let columns = window.x0 as usize / TILE..=window.x1 as usize / TILE;
        let (tiles, rings) = match options.mode {
            // Nearest the point's projection first: the reach falls early, and most tiles are
            // then left at their first test. The answer does not depend on the order.
            Mode::Min => tiles_in_rings(columns.clone(), tile_rows.clone(), (qx, qy)),
            _ => {
                let tiles: Vec<_> = tile_rows.clone().flat_map(|ty| columns.clone().map(move |tx| (tx, ty))).collect();
                let all = std::iter::once(0..tiles.len()).collect();
                (tiles, all)
            }
        };
        for (r, ring) in rings.into_iter().enumerate() {
            // Past the ring where every farther ray passes beyond the reach, no tile can help.
            if r > 0 {
                let bound = beyond_ring_distance(&i, p, tiles[0], r, (&columns, &tile_rows));
                if bound >= (limit + half) * (1.0 + MIN_TIE_MARGIN) {
                    break;
                }
            }
            for &(tx, ty) in &tiles[ring] {
                let summary = cache.tiles.summary(evidence, grid, ty * tiles_x + tx);
                let reach = limit + half;
                if summary.min_occupied_from as f64 >= p.z + reach {
                    continue;
                }
                let (x0, x1) = (((tx * TILE) as u32).max(window.x0), (((tx + 1) * TILE - 1) as u32).min(window.x1));
                let (y0, y1) = (((ty * TILE) as u32).max(window.y0), (((ty + 1) * TILE - 1) as u32).min(window.y1));
                // The depths where the tile's pixels' rays come within `limit` of the point: none,
                // or in front of every pixel's `occupied_from`, and no pixel gives a cell.
                let (mx, my) = i.block_bounds((x0, x1), (y0, y1));
                let Some((za, zb)) = block_depth_range(p, reach, mx, my) else { continue };
                if summary.min_occupied_from as f64 >= zb {
                    continue;
                }
                if memo {
                    let (g0, g1) = (grid.cell_of_depth_clamped(za), grid.cell_of_depth_clamped(zb));
                    if judge.tile_cleared(&self.tiles, (tx, ty), summary, (g0, g1)) {
                        continue;
                    }
                }
                let memo_tile = memo.then(|| {
                    let cells = cache.tiles.columns(evidence, self.tiles.grid, grid, (tx, ty));
                    (cache.verdicts.tile(ty * tiles_x + tx), cells)
                });
                for gy in y0..=y1 {
                    let uy = (qy.clamp(gy as f64 - 0.5, gy as f64 + 0.5) - i.cy) * self.inv_fy;
                    let row = gy as usize * width;
                    let starts = &evidence.occupied_from()[row + x0 as usize..=row + x1 as usize];
                    let uxs = &ux[(x0 - window.x0) as usize..=(x1 - window.x0) as usize];
                    let mut rays = RowRays::new(p, uxs, uy, limit + half);
                    for (k, (gx, &start)) in (x0..=x1).zip(starts).enumerate() {
                        let start = start as f64;
                        let reach = limit + half;
                        if start >= p.z + reach {
                            continue;
                        }
                        // `Mode::Min` narrows the reach as it finds nearer cells.
                        if reach != rays.reach {
                            rays = RowRays::new(p, uxs, uy, reach);
                        }
                        // The lateral test: the ray passes within reach of the point.
                        if rays.h2[k] >= reach * reach {
                            continue;
                        }
                        let ray = rays.ray(k);
                        let (lo, hi) = (rays.lo[k], rays.hi[k]);
                        // Case i: free as far as the range goes.
                        if start >= hi {
                            continue;
                        }
                        let column = Column { gx, gy, pixel: row + gx as usize };
                        let nearest = match &memo_tile {
                            _ if options.capability_rule => self.nearest_obstacle_capability(
                                evidence,
                                cache,
                                column,
                                &ray,
                                (lo, hi),
                                options,
                                &mut judge,
                                prep.bounded,
                            ),
                            Some((tile, cells)) => {
                                let (x, y) = (gx as usize % TILE, gy as usize % TILE);
                                let known = (tile.column(x, y), cells[y * TILE + x]);
                                let nearest = self.nearest_obstacle_memoized(
                                    known,
                                    (gx, gy, start),
                                    &ray,
                                    lo,
                                    hi,
                                    &mut judge,
                                    prep.bounded,
                                );
                                nearest.map(|t| (t, ray.distance_at(t)))
                            }
                            None => {
                                let nearest = self.nearest_obstacle_depth(
                                    evidence,
                                    cache,
                                    column,
                                    &ray,
                                    lo,
                                    hi,
                                    options,
                                    &mut judge,
                                    prep.bounded,
                                );
                                nearest.map(|t| (t, ray.distance_at(t)))
                            }
                        };
                        let Some((t, d)) = nearest else { continue };
                        if d >= limit {
                            continue;
                        }
                        let o = ray.u * t;
                        acc.count += 1;
                        // Without the capability rule `d` is |o − p| (eq. (7)), so the unit
                        // vector costs no second root; under it `d` is reduced by `c/2`.
                        acc.sum += match options.capability_rule {
                            false if d > 0.0 => (o - p) / d,
                            _ => direction(p, o),
                        };
                        if d <= acc.best {
                            let key = pixel_key(tiles_x, gx, gy);
                            if acc.is_nearer(d, key) {
                                (acc.best, acc.nearest, acc.key) = (d, o, key);
                            }
                        }
                        if options.mode == Mode::Min {
                            // Nothing farther counts, but as near may still come first in raster
                            // order: the reach keeps a margin above `d` past the rounding of the
                            // ray's range, so that such a pixel is not left out.
                            limit = d + (d * MIN_TIE_MARGIN).max(1e-12);
                        }
                    }
                }
            }
        }
        acc
    }

    /// [`Query::nearest_obstacle_depth`] through the frame's verdict memo (the options it serves,
    /// [`memoized`]): the same walk, cells read from the memo's bits, those not judged yet judged
    /// in runs first.
    #[expect(clippy::too_many_arguments, reason = "the per-pixel state of the scan, kept flat for speed")]
    fn nearest_obstacle_memoized(
        &self,
        (m, cells): (ColumnVerdicts, ColumnCells),
        (gx, gy, start): (u32, u32, f64),
        ray: &ColumnRay,
        lo: f64,
        hi: f64,
        judge: &mut Judge,
        bounded: bool,
    ) -> Option<f64> {
        let grid = self.map.grid();
        let a = lo.max(start).max(grid.d_min());
        let b = hi.min(grid.d_max());
        if !(a < b) {
            return None;
        }
        let surface = (cells.surface != NO_SURFACE).then_some(cells.surface);
        // The cell of a depth is monotone in it: cell(max(x, y)) = max(cell(x), cell(y)), and
        // `cells.first` is the cell of `max(start, d_min)`; no lookup where that decides (the
        // lookups were a sixth of a warm cycle's instructions, BENCHMARKS.md, thirteenth session).
        let first_depth = start.max(grid.d_min());
        let g_lo = if lo <= first_depth { cells.first } else { grid.cell_of_depth_clamped(lo).max(cells.first) };
        let g_hi = grid.cell_of_depth_clamped(b);
        // The usual case near a point: every cell in range judged cleared, no surface there.
        if !surface.is_some_and(|s| (g_lo..=g_hi).contains(&s)) && m.next_open_up(g_lo, g_hi).is_none() {
            return None;
        }
        let g_c = if ray.t_star <= a {
            g_lo
        } else if ray.t_star >= b {
            g_hi
        } else {
            grid.cell_of_depth_clamped(ray.t_star).clamp(g_lo, g_hi)
        };
        // A cell is an obstacle when it is the surface's or judged confirmed, and in the workspace.
        let depth = |g: u32| ray.nearest_depth(grid.near(g).max(a), grid.far(g).min(b));
        let mut up = None;
        let mut g = g_c;
        while g <= g_hi {
            // The surface lies at or below `g_c`, so only this first step can meet it.
            if surface != Some(g) {
                match m.next_open_up(g, g_hi) {
                    Some(open) => g = open,
                    None => break,
                }
                // Read again: another worker may have judged it since.
                match m.get(g) {
                    None => {
                        let end = m.unknown_up(g, g_hi).unwrap_or(g);
                        judge.judge_toward(gx, gy, (g, end), true);
                        continue;
                    }
                    Some(false) => {
                        g += 1;
                        continue;
                    }
                    Some(true) => {}
                }
            }
            let t = depth(g);
            if self.in_workspace(bounded, ray.u * t, 0.0) {
                up = Some(t);
                break;
            }
            g += 1;
        }
        let limit_down = up.map_or(f64::INFINITY, |t| t - ray.t_star);
        let mut down = None;
        let mut g = g_c;
        while g > g_lo {
            g -= 1;
            if surface != Some(g) {
                // The observed surface is an obstacle whatever a verdict says.
                let surface_below = surface.filter(|&s| s >= g_lo && s <= g);
                match (m.next_open_down(g, g_lo), surface_below) {
                    (Some(open), Some(s)) => g = open.max(s),
                    (Some(open), None) => g = open,
                    (None, Some(s)) => g = s,
                    (None, None) => break,
                }
                if surface != Some(g) && ray.t_star - grid.far(g).min(b) < limit_down {
                    // Read again: another worker may have judged it since.
                    match m.get(g) {
                        None => {
                            // No deeper than the surface, nor where the cells are farther than `up`.
                            let beyond_up = grid.cell_of_depth_clamped(ray.t_star - limit_down);
                            let floor = g_lo.max(beyond_up).max(surface_below.map_or(0, |s| s + 1)).min(g);
                            let from = m.unknown_down(g, floor).unwrap_or(g);
                            judge.judge_toward(gx, gy, (from, g), false);
                            g += 1;
                            continue;
                        }
                        Some(false) => continue,
                        Some(true) => {}
                    }
                }
            }
            if ray.t_star - grid.far(g).min(b) >= limit_down {
                break;
            }
            let t = depth(g);
            if self.in_workspace(bounded, ray.u * t, 0.0) {
                down = Some(t);
                break;
            }
        }
        match (up, down) {
            (Some(u), Some(d)) => Some(if ray.t_star - d < u - ray.t_star { d } else { u }),
            (u, d) => u.or(d),
        }
    }

    /// The part of pixel `pixel`'s column a scan of `[lo, hi]` (metres) looks at: depths `[a, b]`
    /// from the first not-free depth on, clamped to the grid, its cells `g_lo..=g_hi`, the cell
    /// `g_c` of `t*`, and the observed surface's cell (an obstacle without confirmation, case
    /// ii; a surface in front of the grid leaves the whole column gray). `None`: nothing to scan.
    #[inline(always)]
    fn column_span(&self, evidence: &Evidence, pixel: usize, ray: &ColumnRay, lo: f64, hi: f64) -> Option<ColumnSpan> {
        let grid = self.map.grid();
        let start = evidence.occupied_from()[pixel] as f64;
        let a = lo.max(start).max(grid.d_min());
        let b = hi.min(grid.d_max());
        if !(a < b) {
            return None;
        }
        let surface = (evidence.observed()[pixel] && start >= grid.d_min()).then(|| grid.cell_of_depth_clamped(start));
        let (g_lo, g_hi) = (grid.cell_of_depth_clamped(a), grid.cell_of_depth_clamped(b));
        let g_c = grid.cell_of_depth_clamped(ray.t_star.clamp(a, b));
        Some(ColumnSpan { a, b, surface, g_lo, g_hi, g_c })
    }

    /// Under the capability rule: the depth (metres) of the obstacle point on `ray` within `[lo,
    /// hi]` that reports the least distance, and that distance: the observed surface's cell at
    /// its distance, a confirmed gray cell that no probe discounts at `max(0, d - c/2)`. Walks
    /// out from `t*` each way as far as a cell could still report less, past the cells the
    /// frame's memos know cleared or discounted.
    #[expect(clippy::too_many_arguments, reason = "the per-pixel state of the scan, kept flat for speed")]
    fn nearest_obstacle_capability(
        &self,
        evidence: &Evidence,
        cache: &FrameCache,
        Column { gx, gy, pixel }: Column,
        ray: &ColumnRay,
        (lo, hi): (f64, f64),
        options: &QueryOptions,
        judge: &mut Judge,
        bounded: bool,
    ) -> Option<(f64, f64)> {
        let grid = self.map.grid();
        let half = self.probes.half;
        let ColumnSpan { a, b, surface, g_lo, g_hi, g_c } = self.column_span(evidence, pixel, ray, lo, hi)?;
        // The surface's cell is the first not free: `g_lo` when in range.
        let surface = surface.filter(|&s| s == g_lo);
        // The column's verdicts and the probes' memo of it: the walks skip the cells either knows
        // hold nothing.
        let memos = memoized(options)
            .then(|| (cache.verdicts.column(gx as usize, gy as usize), cache.kept.column(gx as usize, gy as usize)));
        // Offers cell `g`; false once it, and every cell farther from `t*`, reports no less than `best`.
        let visit = |g: u32, best: &mut Option<(f64, f64)>, judge: &mut Judge| -> bool {
            let t = ray.nearest_depth(grid.near(g).max(a), grid.far(g).min(b));
            let d = ray.distance_at(t);
            let bound = best.map_or(f64::INFINITY, |(_, e)| e);
            if d - half >= bound {
                return false;
            }
            let reported = if surface == Some(g) {
                self.in_workspace(bounded, ray.u * t, 0.0).then_some(d)
            } else {
                let cell = Cell { gx, gy, gd: g };
                let kept = self.in_workspace(bounded, ray.u * t, half)
                    && Self::is_confirmed_cached(cache, cell, options, judge)
                    && !self.is_discounted_cached(evidence, cache, cell, options);
                kept.then_some((d - half).max(0.0))
            };
            if let Some(e) = reported.filter(|&e| e < bound) {
                *best = Some((t, e));
            }
            true
        };
        let mut best = None;
        let mut g = g_c;
        while g <= g_hi {
            if surface != Some(g)
                && let Some((m, k)) = &memos
            {
                match m.next_open_up_with(k, g, g_hi) {
                    Some(open) => g = open,
                    None => break,
                }
                if m.get(g).is_none() {
                    let end = m.unknown_up(g, g_hi).unwrap_or(g);
                    judge.judge_toward(gx, gy, (g, end), true);
                }
            }
            if !visit(g, &mut best, judge) {
                break;
            }
            g += 1;
        }
        let mut g = g_c;
        while g > g_lo {
            g -= 1;
            if surface != Some(g)
                && let Some((m, k)) = &memos
            {
                let floor = surface.map_or(g_lo, |s| s + 1);
                match (m.next_open_down_with(k, g, floor), surface) {
                    (Some(open), _) => g = open,
                    (None, Some(s)) => g = s,
                    (None, None) => break,
                }
                if surface != Some(g) && m.get(g).is_none() {
                    let from = m.unknown_down(g, floor).unwrap_or(g);
                    judge.judge_toward(gx, gy, (from, g), false);
                }
            }
            if !visit(g, &mut best, judge) {
                break;
            }
        }
        best
    }

    /// Whether gray `cell` is discounted by the capability rule's probes, through the frame's
    /// memo where it serves `options`.
    fn is_discounted_cached(
        &self,
        evidence: &Evidence,
        cache: &FrameCache,
        cell: Cell,
        options: &QueryOptions,
    ) -> bool {
        let Cell { gx, gy, gd } = cell;
        let memo = memoized(options);
        if memo && let Some(kept) = cache.kept.get(gx as usize, gy as usize, gd) {
            return !kept;
        }
        let grid = self.map.grid();
        let discounted = self.probes.discounted(evidence, cache, cell, (grid.near(gd), grid.far(gd)), options);
        if memo {
            cache.kept.set(gx as usize, gy as usize, gd, !discounted);
        }
        discounted
    }

    /// The depth (metres) of the nearest obstacle point on `ray` within `[lo, hi]`, if any: the
    /// nearest of the first obstacle cell up from `t*` and the first down, each cell judged
    /// alone (the options the frame's memo does not serve).
    #[expect(clippy::too_many_arguments, reason = "the per-pixel state of the scan, kept flat for speed")]
    fn nearest_obstacle_depth(
        &self,
        evidence: &Evidence,
        cache: &FrameCache,
        Column { gx, gy, pixel }: Column,
        ray: &ColumnRay,
        lo: f64,
        hi: f64,
        options: &QueryOptions,
        judge: &mut Judge,
        bounded: bool,
    ) -> Option<f64> {
        let grid = self.map.grid();
        let ColumnSpan { a, b, surface, g_lo, g_hi, g_c } = self.column_span(evidence, pixel, ray, lo, hi)?;
        let mut candidate = |g: u32| {
            let t = ray.nearest_depth(grid.near(g).max(a), grid.far(g).min(b));
            let obstacle = (surface == Some(g)
                || Self::is_confirmed_cached(cache, Cell { gx, gy, gd: g }, options, judge))
                && self.in_workspace(bounded, ray.u * t, 0.0);
            obstacle.then_some(t)
        };
        let up = (g_c..=g_hi).find_map(&mut candidate);
        let limit_down = up.map_or(f64::INFINITY, |t| t - ray.t_star);
        let down =
            (g_lo..g_c).rev().take_while(|&g| ray.t_star - grid.far(g).min(b) < limit_down).find_map(&mut candidate);
        match (up, down) {
            (Some(u), Some(d)) => Some(if ray.t_star - d < u - ray.t_star { d } else { u }),
            (u, d) => u.or(d),
        }
    }

    /// Whether gray cell `(gx, gy, gd)` is an obstacle: confirmed by every secondary camera that
    /// sees all of it (errata items 3, 4). A cell no secondary camera sees stays an obstacle.
    pub fn is_confirmed(&self, evidence: &Evidence, gx: u32, gy: u32, gd: u32, options: &QueryOptions) -> bool {
        let cache = self.frame_cache(evidence);
        let mut judge = Judge::new(&self.map, evidence, &cache, options);
        Self::is_confirmed_cached(&cache, Cell { gx, gy, gd }, options, &mut judge)
    }

    /// [`Query::is_confirmed`] through the frame's verdict memo where it serves `options`.
    fn is_confirmed_cached(cache: &FrameCache, cell: Cell, options: &QueryOptions, judge: &mut Judge) -> bool {
        let Cell { gx, gy, gd } = cell;
        if options.principal_only {
            return true;
        }
        let memo = memoized(options);
        if memo && let Some(verdict) = cache.verdicts.get(gx as usize, gy as usize, gd) {
            return verdict;
        }
        let confirmed = judge.confirmed(cell);
        if memo {
            cache.verdicts.set(gx as usize, gy as usize, gd, confirmed);
        }
        confirmed
    }

    /// Everything the method says about cell `(gx, gy, gd)` with these options.
    pub fn cell_state(&self, evidence: &Evidence, gx: u32, gy: u32, gd: u32, options: &QueryOptions) -> CellState {
        let grid = self.map.grid();
        let width = self.map.rig().principal().intrinsics.width as usize;
        let pixel = gy as usize * width + gx as usize;
        let start = evidence.occupied_from()[pixel] as f64;
        let (near, far) = (grid.near(gd), grid.far(gd));
        let robot = evidence.principal_robot_depth()[pixel] as f64;
        let principal = if far <= start {
            if robot > 0.0 && far > robot { PrincipalView::Robot } else { PrincipalView::Free }
        } else if evidence.observed()[pixel] && near <= start {
            PrincipalView::Surface
        } else {
            PrincipalView::Gray
        };
        let cache = self.frame_cache(evidence);
        let mut judge = Judge::new(&self.map, evidence, &cache, options);
        let verdicts: Vec<Option<SecondaryVerdict>> = (0..self.map.secondaries().len())
            .map(|s| {
                (principal == PrincipalView::Gray && !options.principal_only && !options.is_disabled(s))
                    .then(|| judge.verdict(s, Cell { gx, gy, gd }))
            })
            .collect();
        let obstacle = match principal {
            PrincipalView::Surface => true,
            PrincipalView::Free | PrincipalView::Robot => false,
            PrincipalView::Gray => {
                let cleared = verdicts.contains(&Some(SecondaryVerdict::Clears));
                let discounted = || {
                    options.capability_rule
                        && self.probes.discounted(evidence, &cache, Cell { gx, gy, gd }, (near, far), options)
                };
                !(cleared || discounted())
            }
        };
        CellState { principal, verdicts, obstacle }
    }

    /// Whether a point of a cell (principal frame) may be part of a cell in the workspace grown
    /// by `margin` (metres); true without a test when the scan is not `bounded` ([`Prepared`]).
    #[inline]
    fn in_workspace(&self, bounded: bool, o_principal: DVec3, margin: f64) -> bool {
        let Some((min, max)) = self.volume.workspace_grown.filter(|_| bounded) else { return true };
        let o = self.map.rig().principal().world_from_camera.transform_point(o_principal);
        o.cmpge(min - DVec3::splat(margin)).all() && o.cmple(max + DVec3::splat(margin)).all()
    }
}

#[cfg(all(test, feature = "scene"))]
mod tests {
    use super::*;
    use crate::scene::rng::SplitMix64;

    #[test]
    fn rings_hold_every_tile_once_nearest_ring_first() {
        let mut rng = SplitMix64::new(0x2195);
        for case in 0..500 {
            let (x0, y0) = (rng.below(30), rng.below(30));
            let (x1, y1) = (x0 + rng.below(12), y0 + 1 + rng.below(12));
            // Projections inside, outside and far outside the tiles (pixels).
            let q = |rng: &mut SplitMix64| rng.range(-100.0, 500.0);
            let (qx, qy) = (q(&mut rng), q(&mut rng));
            let (tiles, rings) = tiles_in_rings(x0..=x1, y0..y1, (qx, qy));
            let mut sorted = tiles.clone();
            sorted.sort_unstable();
            let every: Vec<_> = (x0..=x1).flat_map(|tx| (y0..y1).map(move |ty| (tx, ty))).collect();
            assert_eq!(sorted, every, "case {case}: {x0}..={x1} x {y0}..{y1}, ({qx}, {qy})");
            let (cx, cy) = tiles[0];
            let ring = |&(tx, ty): &(usize, usize)| tx.abs_diff(cx).max(ty.abs_diff(cy));
            for (r, range) in rings.into_iter().enumerate() {
                assert!(tiles[range].iter().all(|t| ring(t) == r), "case {case}: ring {r} holds another ring's tile");
            }
        }
    }
}
