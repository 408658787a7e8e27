//! What a query derives from one frame's [`Evidence`] and keeps for every later cycle on it: the
//! tile minima its scan skips free space with, each secondary camera's block minima of
//! `free_until` ([`MinPyramid`]) and the memo of the secondary cameras' verdicts on gray cells.
//! All are the query's own state, made on the first cycle that sees an evidence (by id) and never
//! written back into the evidence.

use std::sync::OnceLock;
use std::sync::atomic::{AtomicU64, Ordering};

use crate::frame::Evidence;
use crate::map::DepthGridMap;
use crate::query::evaluate::{Confirmation, QueryOptions};
use crate::query::min_pyramid::MinPyramid;

/// Side of the scan's tiles of principal pixels: a tile whose pixels are all free nearer than a
/// point's reach is skipped with one comparison, and tiles set the order ties are broken in.
pub const TILE: usize = 8;

/// The query's per-frame state for one evidence.
#[derive(Debug)]
pub struct FrameCache {
    /// The [`Evidence::id`] it was made from.
    pub evidence: u64,
    /// Minimum of `occupied_from` over each `TILE × TILE` block of principal pixels, row-major
    /// over `ceil(width / TILE) × ceil(height / TILE)` blocks (metres).
    pub tile_min_occupied_from: Vec<f32>,
    /// Per secondary camera (rig order, principal excluded), the block minima of `free_until`.
    pub free_minima: Vec<MinPyramid>,
    pub verdicts: CellVerdicts,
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
            tile_min_occupied_from: tile_minima(evidence.occupied_from(), width, height),
            free_minima,
            verdicts: CellVerdicts::new(width, height, map.grid().cells()),
        }
    }
}

/// Whether the verdict memo (conservative test, every secondary camera) answers for `options`.
pub fn memoized(options: &QueryOptions) -> bool {
    !options.principal_only && options.confirmation == Confirmation::Conservative && options.disabled_secondaries == 0
}

fn tile_minima(values: &[f32], width: usize, height: usize) -> Vec<f32> {
    let tiles_x = width.div_ceil(TILE);
    let mut minima = vec![f32::INFINITY; tiles_x * height.div_ceil(TILE)];
    for (y, row) in values.chunks_exact(width).enumerate() {
        let tiles = &mut minima[(y / TILE) * tiles_x..][..tiles_x];
        for (x, &v) in row.iter().enumerate() {
            let m = &mut tiles[x / TILE];
            *m = m.min(v);
        }
    }
    minima
}

/// A memo of whether each gray cell is confirmed (conservative test, all secondary cameras),
/// computed at most once per frame however many control points and cycles ask. Lock-free: two
/// bits per cell (known, confirmed) in atomics; rows of the image are allocated on first use.
#[derive(Debug)]
pub struct CellVerdicts {
    width: usize,
    words: usize,
    rows: Vec<OnceLock<Box<[AtomicU64]>>>,
}

impl CellVerdicts {
    pub fn new(width: usize, height: usize, cells: u32) -> Self {
        CellVerdicts {
            width,
            words: (cells as usize).div_ceil(64),
            rows: (0..height).map(|_| OnceLock::new()).collect(),
        }
    }

    fn slot(&self, x: usize, y: usize, gd: u32) -> (&[AtomicU64], usize, u64) {
        let row = self.rows[y].get_or_init(|| (0..2 * self.words * self.width).map(|_| AtomicU64::new(0)).collect());
        (&row[2 * self.words * x..][..2 * self.words], gd as usize / 64, 1u64 << (gd % 64))
    }

    /// The verdicts of column `(x, y)`.
    pub fn column(&self, x: usize, y: usize) -> ColumnVerdicts<'_> {
        let (words, _, _) = self.slot(x, y, 0);
        let (known, confirmed) = words.split_at(self.words);
        ColumnVerdicts { known, confirmed }
    }

    /// The stored verdict of cell `(x, y, gd)`, if computed.
    pub fn get(&self, x: usize, y: usize, gd: u32) -> Option<bool> {
        let (words, w, bit) = self.slot(x, y, gd);
        // `known` is published after `confirmed` (Release), so an Acquire that sees it sees both.
        (words[w].load(Ordering::Acquire) & bit != 0).then(|| words[self.words + w].load(Ordering::Relaxed) & bit != 0)
    }

    /// Marks cells `g0..=g1` of column `(x, y)` judged and cleared.
    pub fn set_cleared(&self, x: usize, y: usize, g0: u32, g1: u32) {
        let (words, _, _) = self.slot(x, y, 0);
        let (w0, w1) = (g0 as usize / 64, g1 as usize / 64);
        for w in w0..=w1 {
            let lo = if w == w0 { u64::MAX << (g0 % 64) } else { u64::MAX };
            let hi = if w == w1 { u64::MAX >> (63 - g1 % 64) } else { u64::MAX };
            words[w].fetch_or(lo & hi, Ordering::Release);
        }
    }

    pub fn set(&self, x: usize, y: usize, gd: u32, confirmed: bool) {
        let (words, w, bit) = self.slot(x, y, gd);
        if confirmed {
            words[self.words + w].fetch_or(bit, Ordering::Relaxed);
        }
        words[w].fetch_or(bit, Ordering::Release);
    }
}

/// One column's verdict bits: cell `gd` is bit `gd % 64` of word `gd / 64`.
pub struct ColumnVerdicts<'a> {
    known: &'a [AtomicU64],
    confirmed: &'a [AtomicU64],
}

impl ColumnVerdicts<'_> {
    /// Bits of word `w` whose cells may hold an obstacle: not yet judged, or confirmed.
    fn open(&self, w: usize) -> u64 {
        !self.known[w].load(Ordering::Acquire) | self.confirmed[w].load(Ordering::Relaxed)
    }

    /// Whether cell `g` was judged.
    pub fn is_known(&self, g: u32) -> bool {
        self.known[g as usize / 64].load(Ordering::Acquire) >> (g % 64) & 1 == 1
    }

    /// The last cell of `from..=to` such that none of `from..=it` was judged, if `from` was not.
    pub fn unknown_up(&self, from: u32, to: u32) -> Option<u32> {
        let (mut w, mut mask) = (from as usize / 64, u64::MAX << (from % 64));
        while w <= to as usize / 64 {
            let bits = self.known[w].load(Ordering::Acquire) & mask;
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
            let bits = self.known[w].load(Ordering::Acquire) & mask;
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
    pub fn next_open_up(&self, from: u32, to: u32) -> Option<u32> {
        let (mut w, mut mask) = (from as usize / 64, u64::MAX << (from % 64));
        while w <= to as usize / 64 {
            let bits = self.open(w) & mask;
            if bits != 0 {
                let g = (w * 64) as u32 + bits.trailing_zeros();
                return (g <= to).then_some(g);
            }
            (w, mask) = (w + 1, u64::MAX);
        }
        None
    }

    /// The last cell in `to..=from` not known to be cleared.
    pub fn next_open_down(&self, from: u32, to: u32) -> Option<u32> {
        let (mut w, mut mask) = (from as usize / 64, u64::MAX >> (63 - from % 64));
        loop {
            let bits = self.open(w) & mask;
            if bits != 0 {
                let g = (w * 64) as u32 + 63 - bits.leading_zeros();
                return (g >= to).then_some(g);
            }
            if w == 0 || w - 1 < to as usize / 64 {
                return None;
            }
            (w, mask) = (w - 1, u64::MAX);
        }
    }
}
