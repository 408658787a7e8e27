//! Whether gray cells are obstacles (errata items 3, 4): what each secondary camera says of a
//! cell, and runs of cells of one column judged at once.
//!
//! A secondary camera clears a cell when every pixel of the cell's footprint sees beyond the
//! cell's far side. For a run of cells of one column, the run's footprint holds each cell's
//! and its far side is the farthest ([`SecondaryMap::run_footprint`]): when every pixel of it
//! sees beyond that, the camera clears each cell of the run, which is what the cell-by-cell test
//! would have said. Otherwise the run is cut in two, down to single cells, which get the exact
//! test. Most gray cells near a control point are cleared (the secondary cameras see past what
//! hides them from the principal), so a run of tens of cells costs a few tests.

use crate::frame::Evidence;
use crate::map::{DepthGridMap, Footprint, SecondaryMap, SliceBounds};
use crate::query::evaluate::{Confirmation, QueryOptions, SecondaryVerdict};
use crate::query::frame_cache::FrameCache;
use crate::query::min_pyramid::{Beyond, Rect};
use crate::query::tiles::{TileSummary, TileViews};

/// A cell of the grid: principal pixel `(gx, gy)`, depth index `gd`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Cell {
    pub gx: u32,
    pub gy: u32,
    pub gd: u32,
}

/// Slots per secondary camera of [`Judge`]'s cache of projected cell boundaries.
const SLICE_SLOTS: usize = 8;

/// Gray-cell confirmation against one frame with one set of options; keeps the projections of
/// the last cell boundaries of the column it was last asked about.
pub struct Judge<'a> {
    map: &'a DepthGridMap,
    free_until: &'a [Vec<f32>],
    cache: &'a FrameCache,
    confirmation: Confirmation,
    options: QueryOptions,
    column: (u32, u32),
    /// Whether the last run [`Judge::judge_toward`] judged had its first cell confirmed.
    first_confirmed: bool,
    /// Per secondary camera, `SLICE_SLOTS` entries keyed by boundary index modulo the slots.
    slices: Vec<(u32, Option<SliceBounds>)>,
}

impl<'a> Judge<'a> {
    pub fn new(map: &'a DepthGridMap, evidence: &'a Evidence, cache: &'a FrameCache, options: &QueryOptions) -> Self {
        Judge {
            map,
            free_until: evidence.free_until(),
            cache,
            confirmation: options.confirmation,
            options: *options,
            column: (u32::MAX, u32::MAX),
            first_confirmed: false,
            slices: vec![(u32::MAX, None); SLICE_SLOTS * map.secondaries().len()],
        }
    }

    /// Where boundary `b` (depth `near(b)`) of column `(gx, gy)` falls in secondary `s`.
    fn slice(&mut self, s: usize, gx: u32, gy: u32, b: u32) -> Option<SliceBounds> {
        if self.column != (gx, gy) {
            self.column = (gx, gy);
            self.slices.iter_mut().for_each(|e| e.0 = u32::MAX);
        }
        let entry = &mut self.slices[s * SLICE_SLOTS + b as usize % SLICE_SLOTS];
        if entry.0 != b {
            *entry = (b, self.map.secondaries()[s].slice(gx, gy, self.map.grid().near(b)));
        }
        entry.1
    }

    /// Whether every pixel of `fp` in secondary `s` sees beyond `depth` (strictly for the
    /// conservative test).
    fn sees_beyond(&self, s: usize, fp: &Footprint, depth: f64) -> bool {
        let rect = Rect { x0: fp.x0, y0: fp.y0, x1: fp.x1, y1: fp.y1 };
        let strict = self.confirmation == Confirmation::Conservative;
        self.cache.free_minima[s].all_beyond(&self.free_until[s], rect, Beyond { depth, strict })
    }

    /// What secondary camera `s` (principal excluded) says of `cell`.
    pub fn verdict(&mut self, s: usize, Cell { gx, gy, gd }: Cell) -> SecondaryVerdict {
        let grid = self.map.grid();
        let secondary: &SecondaryMap = &self.map.secondaries()[s];
        if !secondary.may_see(gx, gy, grid.near(gd), grid.far(gd)) {
            return SecondaryVerdict::NotSeen;
        }
        let (Some(a), Some(b)) = (self.slice(s, gx, gy, gd), self.slice(s, gx, gy, gd + 1)) else {
            return SecondaryVerdict::NotSeen;
        };
        let Some(fp) = self.map.secondaries()[s].footprint_of(a, b) else { return SecondaryVerdict::NotSeen };
        let depth = match self.confirmation {
            Confirmation::Conservative => fp.d_end,
            Confirmation::Printed => fp.d_start,
        };
        if self.sees_beyond(s, &fp, depth) { SecondaryVerdict::Clears } else { SecondaryVerdict::Confirms }
    }

    /// Whether gray `cell` is an obstacle: no enabled secondary camera clears it (a cell no
    /// secondary camera sees stays an obstacle).
    pub fn confirmed(&mut self, cell: Cell) -> bool {
        (0..self.map.secondaries().len())
            .all(|s| self.options.is_disabled(s) || self.verdict(s, cell) != SecondaryVerdict::Clears)
    }

    /// Whether secondary `s` clears every cell `g0..=g1` of column `(gx, gy)`, shown at once.
    fn clears_run(&mut self, s: usize, gx: u32, gy: u32, g0: u32, g1: u32) -> bool {
        let (Some(a), Some(b)) = (self.slice(s, gx, gy, g0), self.slice(s, gx, gy, g1 + 1)) else { return false };
        let visible = self.map.secondaries()[s].visible(gx, gy);
        self.clears_block(s, visible, (g0, g1), a, b)
    }

    /// Whether secondary `s` clears every cell `g0..=g1` of the columns whose slices at the two
    /// ends are `a`, `b` and whose visible intervals meet in `visible`.
    fn clears_block(&self, s: usize, visible: [f32; 2], (g0, g1): (u32, u32), a: SliceBounds, b: SliceBounds) -> bool {
        let grid = self.map.grid();
        match self.map.secondaries()[s].run_footprint(visible, (grid.near(g0), grid.far(g1)), a, b) {
            // Past the far side of the run is past every cell's near and far side.
            Some(fp) => self.sees_beyond(s, &fp, fp.d_end),
            None => false,
        }
    }

    /// Whether tile `(tx, ty)` has no obstacle cell within `g0..=g1` (no observed surface, and
    /// gray space some secondary camera clears in blocks), judged once per block and frame into
    /// the frame's tile state (which serves the memoized options only).
    pub fn tile_cleared(
        &mut self,
        views: &TileViews,
        (tx, ty): (usize, usize),
        summary: &TileSummary,
        (g0, g1): (u32, u32),
    ) -> bool {
        let tiles = &self.cache.tiles;
        let tile = ty * views.grid.tiles_x + tx;
        let (b0, b1) = match tiles.blocks_to_clear(summary, g0, g1) {
            Ok(blocks) => blocks,
            Err(skippable) => return skippable,
        };
        loop {
            if let Some(cleared) = tiles.cleared(tile, b0, b1) {
                return cleared;
            }
            let Some(b) = tiles.next_unknown(tile, b0, b1) else { continue };
            let end = (b..=b1).take_while(|&e| tiles.next_unknown(tile, e, e).is_some()).last().unwrap_or(b);
            self.judge_blocks(views, (tx, ty), summary, (b, end));
        }
    }

    /// Judges blocks `b0..=b1` of tile `(tx, ty)`: cleared as a whole, or halved down to single
    /// blocks.
    fn judge_blocks(
        &mut self,
        views: &TileViews,
        (tx, ty): (usize, usize),
        summary: &TileSummary,
        (b0, b1): (u32, u32),
    ) {
        let tiles = &self.cache.tiles;
        let tile = ty * views.grid.tiles_x + tx;
        let region = views.grid.region(tx, ty);
        let (g0, g1) = tiles.block_cells(summary, (b0, b1), self.map.grid().cells());
        let grid = self.map.grid();
        for s in 0..self.map.secondaries().len() {
            let secondary = &self.map.secondaries()[s];
            let (Some(a), Some(b)) =
                (secondary.region_slice(region, grid.near(g0)), secondary.region_slice(region, grid.far(g1)))
            else {
                continue;
            };
            if !self.options.is_disabled(s) && self.clears_block(s, views.visible(s, tile), (g0, g1), a, b) {
                tiles.set(tile, b0, b1, true);
                return;
            }
        }
        if b0 == b1 {
            tiles.set(tile, b0, b1, false);
            return;
        }
        let mid = b0 + (b1 - b0) / 2;
        self.judge_blocks(views, (tx, ty), summary, (b0, mid));
        self.judge_blocks(views, (tx, ty), summary, (mid + 1, b1));
    }

    /// Judges cells of `g0..=g1` in column `(gx, gy)`, none judged yet this frame, into the
    /// frame's verdict memo (which must serve these options, [`super::frame_cache::memoized`]):
    /// from `g0` up (`upward`) or from `g1` down, as far as the first confirmed one. Whether one
    /// was found.
    pub fn judge_toward(&mut self, gx: u32, gy: u32, (g0, g1): (u32, u32), upward: bool) -> bool {
        if g0 == g1 {
            return self.judge_cell(gx, gy, g0);
        }
        let (first, rest) = if upward { (g0, (g0 + 1, g1)) } else { (g1, (g0, g1 - 1)) };
        // After a run whose first cell was confirmed the next one's most often is too (a
        // column beside it, behind the same occluder: 87 % on the bundled frame, BENCHMARKS.md,
        // fourteenth session): that cell alone first, then the rest. Only the order of the
        // tests changes, not a verdict.
        if self.first_confirmed {
            self.first_confirmed = self.judge_cell(gx, gy, first);
            return self.first_confirmed || self.judge_run(gx, gy, rest, upward);
        }
        if self.cleared_whole(gx, gy, (g0, g1)) {
            return false;
        }
        // A run that holds a confirmed cell most often has it first, next to where the walk
        // stands (3 in 4 on the bundled frame, BENCHMARKS.md): judge that one alone, then the
        // rest in halves.
        self.first_confirmed = self.judge_cell(gx, gy, first);
        self.first_confirmed || self.judge_halves(gx, gy, rest, upward)
    }

    /// Judges cell `g` of column `(gx, gy)` into the memo: whether it is confirmed.
    fn judge_cell(&mut self, gx: u32, gy: u32, g: u32) -> bool {
        let confirmed = self.confirmed(Cell { gx, gy, gd: g });
        self.cache.verdicts.set(gx as usize, gy as usize, g, confirmed);
        confirmed
    }

    /// Whether some enabled secondary camera clears every cell of `g0..=g1` at once; if so, they
    /// are recorded cleared.
    fn cleared_whole(&mut self, gx: u32, gy: u32, (g0, g1): (u32, u32)) -> bool {
        let cleared = (0..self.map.secondaries().len())
            .any(|s| !self.options.is_disabled(s) && self.clears_run(s, gx, gy, g0, g1));
        if cleared {
            self.cache.verdicts.set_cleared(gx as usize, gy as usize, g0, g1);
        }
        cleared
    }

    /// Judges each half of `g0..=g1` as a run, the one nearer where the walk stands first.
    fn judge_halves(&mut self, gx: u32, gy: u32, (g0, g1): (u32, u32), upward: bool) -> bool {
        if g0 == g1 {
            return self.judge_cell(gx, gy, g0);
        }
        let mid = g0 + (g1 - g0) / 2;
        let (first, second) = if upward { ((g0, mid), (mid + 1, g1)) } else { ((mid + 1, g1), (g0, mid)) };
        self.judge_run(gx, gy, first, upward) || self.judge_run(gx, gy, second, upward)
    }

    /// A run of [`Judge::judge_halves`]: a single cell, cleared as a whole, or halved.
    fn judge_run(&mut self, gx: u32, gy: u32, run: (u32, u32), upward: bool) -> bool {
        if run.0 == run.1 {
            return self.judge_cell(gx, gy, run.0);
        }
        !self.cleared_whole(gx, gy, run) && self.judge_halves(gx, gy, run, upward)
    }
}
