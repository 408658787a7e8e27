//! What a query derives from one frame's [`Evidence`] and keeps for every later cycle on it: what
//! it knows of each tile of principal pixels ([`TileState`]), each secondary camera's block minima of
//! `free_until` ([`MinPyramid`]) and the principal's, the memo of the secondary cameras' verdicts
//! on gray cells and that of the detection-capability probes.
//! All are the query's own state, made on the first cycle that sees an evidence (by id) and never
//! written back into the evidence.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, OnceLock, PoisonError};

use crate::frame::Evidence;
use crate::map::DepthGridMap;
use crate::query::evaluate::{Confirmation, QueryOptions};
use crate::query::min_pyramid::MinPyramid;
use crate::query::tiles::{TileGrid, TileState};

pub use crate::query::tiles::TILE;

/// The query's per-frame state for one evidence.
#[derive(Debug)]
pub struct FrameCache {
    /// The [`Evidence::id`] it was made from.
    pub evidence: u64,
    /// What the frame says of each `TILE × TILE` block of principal pixels, row-major over
    /// `ceil(width / TILE) × ceil(height / TILE)` tiles.
    pub tiles: TileState,
    /// Per secondary camera (rig order, principal excluded), the block minima of `free_until`.
    pub free_minima: Vec<MinPyramid>,
    /// The block minima of the principal's `occupied_from` (where its free space ends), for the
    /// detection-capability probes ([`super::probes`]).
    /// Made on the probes' first use.
    principal_free: OnceLock<MinPyramid>,
    /// The principal image's size (pixels).
    size: (usize, usize),
    pub verdicts: CellVerdicts,
    /// The probes' memo (every camera): a cell's "confirmed" bit is set when no probe discounts
    /// it (it is kept).
    pub kept: CellVerdicts,
}

impl FrameCache {
    /// The state for `evidence`, a frame of `map`'s rig.
    pub fn new(evidence: &Evidence, map: &DepthGridMap) -> Self {
        let rig = map.rig();
        let i = rig.principal().intrinsics;
        let (width, height) = (i.width as usize, i.height as usize);
        let free_minima = (evidence.free_until().iter().zip(rig.secondaries()))
            .map(|(free, c)| MinPyramid::new(free, c.intrinsics.width as usize, c.intrinsics.height as usize))
            .collect();
        FrameCache {
            evidence: evidence.id(),
            tiles: TileState::new(TileGrid::new(width, height), map.grid()),
            free_minima,
            principal_free: OnceLock::new(),
            size: (width, height),
            verdicts: CellVerdicts::new(width, height, map.grid().cells()),
            kept: CellVerdicts::new(width, height, map.grid().cells()),
        }
    }
}

impl FrameCache {
    /// Makes this the state for `evidence` (a frame of the same rig), in the allocations of the
    /// last one's: a new frame then allocates almost nothing (BENCHMARKS.md, seventh session).
    pub fn renew(&mut self, evidence: &Evidence) {
        self.evidence = evidence.id();
        self.tiles.reset();
        for (minima, free) in self.free_minima.iter_mut().zip(evidence.free_until()) {
            minima.rebuild(free);
        }
        self.principal_free.take();
        self.verdicts.reset();
        self.kept.reset();
    }

    /// The block minima of the principal's `occupied_from`, made on first use; `evidence` must be
    /// the one the state was made from.
    pub fn principal_free_minima(&self, evidence: &Evidence) -> &MinPyramid {
        debug_assert_eq!(evidence.id(), self.evidence);
        self.principal_free.get_or_init(|| MinPyramid::new(evidence.occupied_from(), self.size.0, self.size.1))
    }
}

/// Whether the verdict memo (conservative test, every secondary camera) answers for `options`.
pub fn memoized(options: &QueryOptions) -> bool {
    !options.principal_only && options.confirmation == Confirmation::Conservative && options.disabled_secondaries == 0
}

/// A memo of whether each gray cell is confirmed (conservative test, all secondary cameras),
/// computed at most once per frame however many control points and cycles ask. Lock-free: two
/// bits per cell (known, confirmed) in atomics, allocated on first use per tile of
/// [`TILE`] × [`TILE`] columns (a frame's queries touch a few hundred of the tiles). A column's
/// words interleave, known then confirmed per 64 cells, so that the cells a scan reads lie in
/// one cache line or two.
#[derive(Debug)]
pub struct CellVerdicts {
    tiles_x: usize,
    words: usize,
    tiles: Vec<OnceLock<Box<[AtomicU64]>>>,
    /// Tiles' bits from before the last [`CellVerdicts::reset`], to be zeroed and used again.
    spare: Spare<Box<[AtomicU64]>>,
}

/// Allocations given back by a reset, taken by whichever tile is made next (a lock held only
/// to move one).
#[derive(Debug)]
pub struct Spare<T>(Mutex<Vec<T>>);

impl<T> Default for Spare<T> {
    fn default() -> Self {
        Spare(Mutex::new(Vec::new()))
    }
}

impl<T> Spare<T> {
    pub fn take(&self) -> Option<T> {
        self.0.lock().unwrap_or_else(PoisonError::into_inner).pop()
    }

    pub fn give(&mut self, items: impl Iterator<Item = T>) {
        self.0.get_mut().unwrap_or_else(PoisonError::into_inner).extend(items);
    }
}

impl CellVerdicts {
    pub fn new(width: usize, height: usize, cells: u32) -> Self {
        let tiles_x = width.div_ceil(TILE);
        CellVerdicts {
            tiles_x,
            words: (cells as usize).div_ceil(64),
            tiles: (0..tiles_x * height.div_ceil(TILE)).map(|_| OnceLock::new()).collect(),
            spare: Spare::default(),
        }
    }

    /// Forgets every verdict, keeping the tiles' allocations.
    pub fn reset(&mut self) {
        let Self { tiles, spare, .. } = self;
        spare.give(tiles.iter_mut().filter_map(OnceLock::take));
    }

    fn slot(&self, x: usize, y: usize, gd: u32) -> (ColumnVerdicts<'_>, usize, u64) {
        let tile = self.tile((y / TILE) * self.tiles_x + x / TILE);
        (tile.column(x % TILE, y % TILE), gd as usize / 64, 1u64 << (gd % 64))
    }

    /// The verdicts of the columns of tile `tile` (row-major over the tiles).
    pub fn tile(&self, tile: usize) -> TileVerdicts<'_> {
        let n = 2 * self.words;
        let bits = self.tiles[tile].get_or_init(|| match self.spare.take() {
            Some(mut bits) => {
                bits.iter_mut().for_each(|w| *w.get_mut() = 0);
                bits
            }
            None => (0..n * TILE * TILE).map(|_| AtomicU64::new(0)).collect(),
        });
        TileVerdicts { words: self.words, bits }
    }

    /// The verdicts of column `(x, y)`.
    pub fn column(&self, x: usize, y: usize) -> ColumnVerdicts<'_> {
        self.slot(x, y, 0).0
    }

    /// The stored verdict of cell `(x, y, gd)`, if computed.
    pub fn get(&self, x: usize, y: usize, gd: u32) -> Option<bool> {
        self.column(x, y).get(gd)
    }

    /// Marks cells `g0..=g1` of column `(x, y)` judged and cleared.
    pub fn set_cleared(&self, x: usize, y: usize, g0: u32, g1: u32) {
        let column = self.column(x, y);
        let (w0, w1) = (g0 as usize / 64, g1 as usize / 64);
        for w in w0..=w1 {
            let lo = if w == w0 { u64::MAX << (g0 % 64) } else { u64::MAX };
            let hi = if w == w1 { u64::MAX >> (63 - g1 % 64) } else { u64::MAX };
            column.known(w).fetch_or(lo & hi, Ordering::Release);
        }
    }

    pub fn set(&self, x: usize, y: usize, gd: u32, confirmed: bool) {
        let (column, w, bit) = self.slot(x, y, gd);
        if confirmed {
            column.confirmed(w).fetch_or(bit, Ordering::Relaxed);
        }
        column.known(w).fetch_or(bit, Ordering::Release);
    }
}

/// The verdict bits of the columns of one tile.
pub struct TileVerdicts<'a> {
    words: usize,
    bits: &'a [AtomicU64],
}

impl<'a> TileVerdicts<'a> {
    /// Column `(x, y)` of the tile (`x, y < TILE`).
    pub fn column(&self, x: usize, y: usize) -> ColumnVerdicts<'a> {
        let n = 2 * self.words;
        let at = n * (y * TILE + x);
        ColumnVerdicts { pairs: &self.bits[at..at + n] }
    }
}

/// One column's verdict bits: cell `gd` is bit `gd % 64` of word `gd / 64` of each kind, the
/// kinds interleaved (`known`, `confirmed`).
pub struct ColumnVerdicts<'a> {
    pairs: &'a [AtomicU64],
}

impl ColumnVerdicts<'_> {
    /// Word `w` of the cells judged.
    fn known(&self, w: usize) -> &AtomicU64 {
        &self.pairs[2 * w]
    }

    /// Word `w` of the cells judged confirmed.
    fn confirmed(&self, w: usize) -> &AtomicU64 {
        &self.pairs[2 * w + 1]
    }

    /// Bits of word `w` whose cells may hold an obstacle: not yet judged, or confirmed.
    fn open(&self, w: usize) -> u64 {
        !self.known(w).load(Ordering::Acquire) | self.confirmed(w).load(Ordering::Relaxed)
    }

    /// Cell `g`'s verdict (confirmed or not), if judged.
    pub fn get(&self, g: u32) -> Option<bool> {
        let (w, bit) = (g as usize / 64, 1u64 << (g % 64));
        // `known` is published after `confirmed` (Release), so an Acquire that sees it sees both.
        (self.known(w).load(Ordering::Acquire) & bit != 0).then(|| self.confirmed(w).load(Ordering::Relaxed) & bit != 0)
    }

    /// The last cell of `from..=to` such that none of `from..=it` was judged, if `from` was not.
    pub fn unknown_up(&self, from: u32, to: u32) -> Option<u32> {
        let (mut w, mut mask) = (from as usize / 64, u64::MAX << (from % 64));
        while w <= to as usize / 64 {
            let bits = self.known(w).load(Ordering::Acquire) & mask;
            if bits != 0 {
                let g = (w * 64) as u32 + bits.trailing_zeros();
                return (g > from).then(|| (g - 1).min(to));
            }
            (w, mask) = (w + 1, u64::MAX);
        }
        Some(to)
    }

    /// The first cell of `to..=from` (walking down) such that none of `it..=from` was judged,
    /// if `from` was not.
    pub fn unknown_down(&self, from: u32, to: u32) -> Option<u32> {
        let (mut w, mut mask) = (from as usize / 64, u64::MAX >> (63 - from % 64));
        loop {
            let bits = self.known(w).load(Ordering::Acquire) & mask;
            if bits != 0 {
                let g = (w * 64) as u32 + 63 - bits.leading_zeros();
                return (g < from).then(|| (g + 1).max(to));
            }
            if w == 0 || w - 1 < to as usize / 64 {
                return Some(to);
            }
            (w, mask) = (w - 1, u64::MAX);
        }
    }

    /// The first cell in `from..=to` not known to be cleared.
    // Inlined, with `first_up` and `last_down`, into the scan's walk, which calls it per pixel
    // (left out of line, the calls cost 6 % of a warm cycle, BENCHMARKS.md, fourteenth session).
    #[inline(always)]
    pub fn next_open_up(&self, from: u32, to: u32) -> Option<u32> {
        first_up(from, to, |w| self.open(w))
    }

    /// The last cell in `to..=from` not known to be cleared.
    #[inline(always)]
    pub fn next_open_down(&self, from: u32, to: u32) -> Option<u32> {
        last_down(from, to, |w| self.open(w))
    }

    /// The first cell in `from..=to` that may hold an obstacle by both memos: not known to be
    /// cleared here, nor known to be discounted in `kept` (the capability rule's memo).
    pub fn next_open_up_with(&self, kept: &ColumnVerdicts, from: u32, to: u32) -> Option<u32> {
        first_up(from, to, |w| self.open(w) & kept.open(w))
    }

    /// The last cell in `to..=from` that may hold an obstacle by both memos.
    pub fn next_open_down_with(&self, kept: &ColumnVerdicts, from: u32, to: u32) -> Option<u32> {
        last_down(from, to, |w| self.open(w) & kept.open(w))
    }
}

/// The first cell in `from..=to` whose bit is set in `bits(word)`.
#[inline(always)]
fn first_up(from: u32, to: u32, bits: impl Fn(usize) -> u64) -> Option<u32> {
    let mut mask = u64::MAX << (from % 64);
    for w in from as usize / 64..=to as usize / 64 {
        let set = bits(w) & mask;
        if set != 0 {
            let g = (w * 64) as u32 + set.trailing_zeros();
            return (g <= to).then_some(g);
        }
        mask = u64::MAX;
    }
    None
}

/// The last cell in `to..=from` whose bit is set in `bits(word)`.
#[inline(always)]
fn last_down(from: u32, to: u32, bits: impl Fn(usize) -> u64) -> Option<u32> {
    let (mut w, mut mask) = (from as usize / 64, u64::MAX >> (63 - from % 64));
    loop {
        let set = bits(w) & mask;
        if set != 0 {
            let g = (w * 64) as u32 + 63 - set.leading_zeros();
            return (g >= to).then_some(g);
        }
        if w == 0 || w - 1 < to as usize / 64 {
            return None;
        }
        (w, mask) = (w - 1, u64::MAX);
    }
}

#[cfg(all(test, feature = "scene"))]
mod tests {
    use super::*;
    use crate::scene::rng::SplitMix64;

    /// The memo's searches against a scan of the cells one by one, on random verdicts of a
    /// column of 343 cells (the bundled grid: six words, the last partial).
    #[test]
    fn open_cell_searches_match_a_cell_by_cell_scan() {
        let cells = 343u32;
        let mut rng = SplitMix64::new(0x0be7_ce11);
        for _ in 0..200 {
            let (verdicts, kept) = (CellVerdicts::new(1, 1, cells), CellVerdicts::new(1, 1, cells));
            // Sparse or dense known cells, so that runs of every length occur.
            let p_known = rng.uniform();
            for g in 0..cells {
                for memo in [&verdicts, &kept] {
                    if rng.uniform() < p_known {
                        memo.set(0, 0, g, rng.uniform() < 0.3);
                    }
                }
            }
            let (v, k) = (verdicts.column(0, 0), kept.column(0, 0));
            let open = |c: &ColumnVerdicts, g: u32| c.get(g) != Some(false);
            for _ in 0..20 {
                let (a, b) = ((rng.uniform() * cells as f64) as u32, (rng.uniform() * cells as f64) as u32);
                let (lo, hi) = (a.min(b), a.max(b));
                assert_eq!(v.next_open_up(lo, hi), (lo..=hi).find(|&g| open(&v, g)));
                assert_eq!(v.next_open_down(hi, lo), (lo..=hi).rev().find(|&g| open(&v, g)));
                let both = |g: u32| open(&v, g) && open(&k, g);
                assert_eq!(v.next_open_up_with(&k, lo, hi), (lo..=hi).find(|&g| both(g)));
                assert_eq!(v.next_open_down_with(&k, hi, lo), (lo..=hi).rev().find(|&g| both(g)));
            }
        }
    }
}
