//! Tiles of [`TILE`] × [`TILE`] principal pixels, judged as a whole before their pixels.
//!
//! A pixel can only give a control point an obstacle within `limit` in a cell that meets the
//! depth slab `[p_z - limit, p_z + limit]` and is not free in the principal camera (not in
//! front of `occupied_from`). A tile whose pixels show no observed surface there, and whose gray
//! space there some secondary camera clears as a whole, gives nothing: it is skipped without
//! touching its pixels. The clearing is the run test of [`super::confirm`] applied to the block
//! of the tile's columns between two depths (a convex piece of the principal frustum, whose 8
//! corners bound every cell's footprint). Per frame and tile, the result is kept per block of
//! cells, so that points whose slabs overlap share it.

use std::sync::OnceLock;
use std::sync::atomic::{AtomicU64, Ordering};

use glam::DVec3;

use crate::frame::Evidence;
use crate::grid::DepthGrid;
use crate::map::DepthGridMap;
use crate::query::frame_cache::Spare;

/// Side of the scan's tiles of principal pixels: a tile whose pixels are all free nearer than a
/// point's reach is skipped with one comparison, and tiles set the order ties are broken in.
pub const TILE: usize = 8;

/// The tiles of one principal image: `tiles_x` per row, `width × height` pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TileGrid {
    pub width: usize,
    pub height: usize,
    pub tiles_x: usize,
    pub tiles_y: usize,
}

impl TileGrid {
    pub fn new(width: usize, height: usize) -> Self {
        TileGrid { width, height, tiles_x: width.div_ceil(TILE), tiles_y: height.div_ceil(TILE) }
    }

    pub fn count(&self) -> usize {
        self.tiles_x * self.tiles_y
    }

    /// The pixels `(x0, y0, x1, y1)` (inclusive) of tile `(tx, ty)`.
    pub fn region(&self, tx: usize, ty: usize) -> (u32, u32, u32, u32) {
        let (x0, y0) = (tx * TILE, ty * TILE);
        let (x1, y1) = ((x0 + TILE).min(self.width) - 1, (y0 + TILE).min(self.height) - 1);
        (x0 as u32, y0 as u32, x1 as u32, y1 as u32)
    }
}

/// Per secondary camera and tile, the principal depths where all of the tile's columns are
/// inside the camera's image: the intersection of their visible intervals (from the map).
#[derive(Clone, Debug, PartialEq)]
pub struct TileViews {
    pub grid: TileGrid,
    visible: Vec<Vec<[f32; 2]>>,
}

impl TileViews {
    pub fn new(map: &DepthGridMap) -> Self {
        let i = map.rig().principal().intrinsics;
        let grid = TileGrid::new(i.width as usize, i.height as usize);
        let visible = map
            .secondaries()
            .iter()
            .map(|s| {
                let mut tiles = vec![[f32::NEG_INFINITY, f32::INFINITY]; grid.count()];
                for gy in 0..grid.height {
                    for gx in 0..grid.width {
                        let [lo, hi] = s.visible(gx as u32, gy as u32);
                        let t = &mut tiles[(gy / TILE) * grid.tiles_x + gx / TILE];
                        *t = [t[0].max(lo), t[1].min(hi)];
                    }
                }
                tiles
            })
            .collect();
        TileViews { grid, visible }
    }

    /// Secondary `s`'s interval for `tile`.
    pub fn visible(&self, s: usize, tile: usize) -> [f32; 2] {
        self.visible[s][tile]
    }
}

/// What one frame says of each tile as a whole (made when a scan first asks, from the
/// evidence it is given, always the frame's), and which of its blocks of cells some secondary
/// camera clears (conservative test, every secondary camera), judged on demand.
#[derive(Debug)]
pub struct TileState {
    tiles: TileGrid,
    summaries: Vec<OnceLock<TileSummary>>,
    /// Cells per block: at most 64 blocks per tile.
    block_cells: u32,
    /// Per tile, bit `b`: block `b` judged; block `b` cleared.
    known: Vec<AtomicU64>,
    cleared: Vec<AtomicU64>,
    /// Per tile, its columns' cells, made when a scan first reads them.
    columns: Vec<OnceLock<Box<[ColumnCells; TILE * TILE]>>>,
    /// Columns' allocations from before the last [`TileState::reset`].
    spare: Spare<Box<[ColumnCells; TILE * TILE]>>,
}

/// One tile's pixels as a whole.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TileSummary {
    /// The least `occupied_from` (metres).
    pub min_occupied_from: f32,
    /// Cells `[first, last]` that hold the observed surfaces of its pixels (`first > last` when
    /// none).
    surface_cells: [u32; 2],
    /// The first cell not free for every pixel (the cell of the least `occupied_from`).
    first_gray: u32,
}

/// What a scan needs of one column before any point: the cell where it stops being free
/// (`cell(max(occupied_from, d_min))`) and its observed surface's cell, [`NO_SURFACE`] if none.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ColumnCells {
    pub first: u32,
    pub surface: u32,
}

/// [`ColumnCells::surface`] of a column with no observed surface in the grid.
pub const NO_SURFACE: u32 = u32::MAX;

impl TileState {
    pub fn new(tiles: TileGrid, grid: &DepthGrid) -> Self {
        let n = tiles.count();
        TileState {
            tiles,
            summaries: (0..n).map(|_| OnceLock::new()).collect(),
            block_cells: grid.cells().div_ceil(64).max(1),
            known: (0..n).map(|_| AtomicU64::new(0)).collect(),
            cleared: (0..n).map(|_| AtomicU64::new(0)).collect(),
            columns: (0..n).map(|_| OnceLock::new()).collect(),
            spare: Spare::default(),
        }
    }

    /// Forgets what was made of the last frame, keeping the allocations.
    pub fn reset(&mut self) {
        self.summaries.iter_mut().for_each(|s| {
            s.take();
        });
        self.known.iter_mut().chain(&mut self.cleared).for_each(|w| *w.get_mut() = 0);
        let Self { columns, spare, .. } = self;
        spare.give(columns.iter_mut().filter_map(OnceLock::take));
    }

    /// Tile `tile`'s summary (`evidence` is the frame's).
    pub fn summary(&self, evidence: &Evidence, grid: &DepthGrid, tile: usize) -> &TileSummary {
        self.summaries[tile].get_or_init(|| {
            let (x0, y0, x1, y1) = self.tiles.region(tile % self.tiles.tiles_x, tile / self.tiles.tiles_x);
            let (mut least, mut lo, mut hi) = (f32::INFINITY, f32::INFINITY, f32::NEG_INFINITY);
            let d_min = grid.d_min();
            for y in y0 as usize..=y1 as usize {
                let row = y * self.tiles.width;
                let range = row + x0 as usize..=row + x1 as usize;
                for (&start, &seen) in evidence.occupied_from()[range.clone()].iter().zip(&evidence.observed()[range]) {
                    // As `f32::min`: a NaN is passed over.
                    if start < least {
                        least = start;
                    }
                    if seen && start as f64 >= d_min {
                        lo = lo.min(start);
                        hi = hi.max(start);
                    }
                }
            }
            let cell = |d: f32| grid.cell_of_depth_clamped(d as f64);
            // The cell of a depth is monotone in it: the extremes' cells bound every pixel's.
            TileSummary {
                min_occupied_from: least,
                surface_cells: if lo <= hi { [cell(lo), cell(hi)] } else { [1, 0] },
                first_gray: cell(least),
            }
        })
    }

    /// The gray cells of `tile` within `g0..=g1` that must be cleared for it to be skipped, as
    /// blocks `(b0, b1)`; `Err(skippable)` when the answer needs no judging.
    pub fn blocks_to_clear(&self, summary: &TileSummary, g0: u32, g1: u32) -> Result<(u32, u32), bool> {
        let g0 = g0.max(summary.first_gray);
        if g0 > g1 {
            return Err(true);
        }
        let [s0, s1] = summary.surface_cells;
        if s0 <= g1 && g0 <= s1 {
            return Err(false);
        }
        Ok((g0 / self.block_cells, g1 / self.block_cells))
    }

    /// The cells of blocks `b0..=b1` of a tile that are not free for every pixel.
    pub fn block_cells(&self, summary: &TileSummary, (b0, b1): (u32, u32), cells: u32) -> (u32, u32) {
        ((b0 * self.block_cells).max(summary.first_gray), ((b1 + 1) * self.block_cells).min(cells) - 1)
    }

    fn mask(b0: u32, b1: u32) -> u64 {
        (u64::MAX << b0) & (u64::MAX >> (63 - b1))
    }

    /// Whether every block of `b0..=b1` was judged cleared; `None` if some was not judged.
    pub fn cleared(&self, tile: usize, b0: u32, b1: u32) -> Option<bool> {
        let mask = Self::mask(b0, b1);
        let known = self.known[tile].load(Ordering::Acquire);
        let cleared = self.cleared[tile].load(Ordering::Relaxed);
        if cleared & mask == mask {
            Some(true)
        } else if known & !cleared & mask != 0 {
            Some(false)
        } else {
            None
        }
    }

    /// The first block of `b0..=b1` of `tile` not judged yet.
    pub fn next_unknown(&self, tile: usize, b0: u32, b1: u32) -> Option<u32> {
        let bits = !self.known[tile].load(Ordering::Acquire) & Self::mask(b0, b1);
        (bits != 0).then(|| bits.trailing_zeros())
    }

    /// Records blocks `b0..=b1` of `tile` judged, cleared or not.
    pub fn set(&self, tile: usize, b0: u32, b1: u32, cleared: bool) {
        let mask = Self::mask(b0, b1);
        if cleared {
            self.cleared[tile].fetch_or(mask, Ordering::Relaxed);
        }
        self.known[tile].fetch_or(mask, Ordering::Release);
    }

    /// The [`ColumnCells`] of tile `(tx, ty)`'s columns, row-major within the tile (those past
    /// the image's edge left default).
    pub fn columns(
        &self,
        evidence: &Evidence,
        tiles: TileGrid,
        grid: &DepthGrid,
        (tx, ty): (usize, usize),
    ) -> &[ColumnCells] {
        self.columns[ty * tiles.tiles_x + tx]
            .get_or_init(|| {
                let (x0, y0, x1, y1) = tiles.region(tx, ty);
                let mut cells = self.spare.take().unwrap_or_else(|| Box::new([ColumnCells::default(); TILE * TILE]));
                // Every column is written below, those past the image's edge left default.
                cells.fill(ColumnCells::default());
                for y in y0..=y1 {
                    for x in x0..=x1 {
                        let pixel = y as usize * tiles.width + x as usize;
                        let start = evidence.occupied_from()[pixel] as f64;
                        let seen = evidence.observed()[pixel] && start >= grid.d_min();
                        cells[(y - y0) as usize * TILE + (x - x0) as usize] = ColumnCells {
                            first: grid.cell_of_depth_clamped(start.max(grid.d_min())),
                            surface: if seen { grid.cell_of_depth_clamped(start) } else { NO_SURFACE },
                        };
                    }
                }
                cells
            })
            .as_slice()
    }
}

/// The principal depths `[z_a, z_b]` (metres) of the points of the pyramid of rays `z (mx, my,
/// 1)`, `z > 0`, `(mx, my)` in the rectangle `mx0..=mx1` × `my0..=my1` of normalized image
/// coordinates (a block of pixels), that lie within `radius` of `p` (principal frame, metres):
/// `None` when none does. Grown by a rounding margin, so that it holds every such depth.
///
/// At depth `z` the squared distance from `p` to the pyramid's cross-section is `f(z) = (z -
/// p_z)² + dx(z)² + dy(z)²`, with `dx(z) = max(0, mx0 z - p_x, p_x - mx1 z)` and `dy` alike:
/// convex, and quadratic between the depths where `dx` or `dy` changes form. The depths with
/// `f(z) < radius²` are found piece by piece.
pub fn block_depth_range(p: DVec3, radius: f64, (mx0, mx1): (f64, f64), (my0, my1): (f64, f64)) -> Option<(f64, f64)> {
    // A radius a little larger: an interval that rounding would make empty is not lost.
    let radius = radius * (1.0 + 1e-9);
    let r2 = radius * radius;
    // f(z) >= (z - p_z)²: only depths within the radius of p_z, pieces cut where dx or dy
    // changes form (m z = p for an edge m of the rectangle), in increasing order.
    let (z0, z1) = ((p.z - radius).max(0.0), p.z + radius);
    if !(z0 < z1) {
        return None;
    }
    let mut cuts = [z1; 5];
    let mut n = 0;
    for (m, q) in [(mx0, p.x), (mx1, p.x), (my0, p.y), (my1, p.y)] {
        let z = q / m;
        if z > z0 && z < z1 {
            let mut k = n;
            while k > 0 && cuts[k - 1] > z {
                cuts[k] = cuts[k - 1];
                k -= 1;
            }
            cuts[k] = z;
            n += 1;
        }
    }
    cuts[n] = z1;
    let (mut za, mut zb) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut s = z0;
    for &e in &cuts[..=n] {
        if e > s {
            // dx = ax z + bx on (s, e): the form at the piece's middle.
            let z = 0.5 * (s + e);
            let axis = |lo: f64, hi: f64, q: f64| {
                if lo * z - q > 0.0 {
                    (lo, -q)
                } else if q - hi * z > 0.0 {
                    (-hi, q)
                } else {
                    (0.0, 0.0)
                }
            };
            let ((ax, bx), (ay, by)) = (axis(mx0, mx1, p.x), axis(my0, my1, p.y));
            // f(z) = A z² + B z + C < r².
            let a = 1.0 + ax * ax + ay * ay;
            let b = 2.0 * (ax * bx + ay * by - p.z);
            let c = p.z * p.z + bx * bx + by * by - r2;
            let disc = b * b - 4.0 * a * c;
            if disc > 0.0 {
                let root = disc.sqrt();
                let (r1, r2) = ((-b - root) / (2.0 * a), (-b + root) / (2.0 * a));
                let (lo, hi) = (r1.max(s), r2.min(e));
                if lo <= hi {
                    za = za.min(lo);
                    zb = zb.max(hi);
                }
            }
        }
        s = e;
    }
    // Rounding: relative to the depths and the radius, far beyond the few ulps of the roots.
    let pad = 1e-9 * (radius + p.length()) + 1e-12;
    (za <= zb).then(|| ((za - pad).max(0.0), zb + pad))
}

#[cfg(all(test, feature = "scene"))]
mod tests {
    use super::*;
    use crate::scene::rng::SplitMix64;

    #[test]
    fn block_depth_range_holds_every_depth_within_the_radius_and_is_tight() {
        let mut rng = SplitMix64::new(0x7469);
        let (mut tight, mut empty) = (0, 0);
        for case in 0..3000 {
            let p = DVec3::new(rng.range(-1.5, 1.5), rng.range(-1.5, 1.5), rng.range(-0.3, 4.0));
            let radius = rng.range(0.01, 0.9);
            // Rectangles around the point's direction, some beside it, some holding it.
            let (w, h) = (rng.range(1e-4, 0.1), rng.range(1e-4, 0.1));
            let spread = 1.5 * radius / p.z.abs().max(0.3);
            let cx = p.x / p.z.abs().max(0.3) + rng.range(-spread, spread) - w / 2.0;
            let cy = p.y / p.z.abs().max(0.3) + rng.range(-spread, spread) - h / 2.0;
            let (mx, my) = ((cx, cx + w), (cy, cy + h));
            let range = block_depth_range(p, radius, mx, my);
            let mut seen = (f64::INFINITY, f64::NEG_INFINITY);
            for _ in 0..400 {
                let (u, v) = (rng.range(mx.0, mx.1), rng.range(my.0, my.1));
                // Depths near the point's, where the ball is.
                let z = (p.z + rng.range(-1.05, 1.05) * radius).max(1e-6);
                if (DVec3::new(u * z, v * z, z) - p).length() < radius {
                    seen = (seen.0.min(z), seen.1.max(z));
                }
            }
            match range {
                Some((za, zb)) => {
                    assert!(za <= seen.0 && seen.1 <= zb, "case {case}: {seen:?} outside {za}..{zb}");
                    if seen.0 <= seen.1 && seen.1 - seen.0 > 0.8 * (zb - za) {
                        tight += 1;
                    }
                }
                None => {
                    assert!(seen.0 > seen.1, "case {case}: depths {seen:?} within the radius, none found");
                    empty += 1;
                }
            }
        }
        // Both answers occur, and the range is seldom much wider than what sampling finds.
        assert!(empty > 500 && tight > 1200, "{empty} empty, {tight} tight");
    }
}
