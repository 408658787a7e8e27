//! What each camera's pixels say about space along their rays, for one frame.
//!
//! The principal camera: free up to `occupied_from` (metres), then either an observed surface
//! (an obstacle, eq. (7) case ii) or gray area that secondary cameras must confirm (case iii).
//! A secondary camera: free of obstacles up to `free_until` (metres); a cell is cleared by it when
//! the whole cell lies in front of that depth (errata item 3).

use std::sync::OnceLock;
use std::sync::atomic::{AtomicU64, Ordering};

use crate::frame::Frame;
use crate::rig::{Rig, RobotTolerance};

/// What lies behind a robot pixel (errata item 8).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case", tag = "policy")]
pub enum RobotShadow {
    /// The paper's practice: a robot pixel of a secondary camera never confirms, as if it saw
    /// free space to infinity. Risk: an obstacle hidden behind the robot from every camera is
    /// reported free.
    Free,
    /// Depths `[d_r, d_r + metres]` behind a robot pixel hold the robot; beyond is unknown.
    /// Safe wherever `metres` covers the robot's real extent along the ray.
    Thickness { metres: f64 },
}

impl Default for RobotShadow {
    fn default() -> Self {
        RobotShadow::Thickness { metres: 0.15 }
    }
}

/// How a pixel was read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum PixelKind {
    /// No valid measurement: unknown from the sensor on.
    Invalid = 0,
    /// A surface that is not the robot.
    Surface = 1,
    /// The robot, within tolerance of its own depth.
    Robot = 2,
}

/// Per-camera pixel evidence for one frame, row-major like the images.
#[derive(Clone, Debug)]
pub struct Evidence {
    /// Principal camera: depth where non-free space starts (metres); `0` for invalid pixels.
    pub occupied_from: Vec<f32>,
    /// Principal camera: whether `occupied_from` is an observed surface (`true`) or where gray
    /// area starts (`false`).
    pub observed: Vec<bool>,
    /// Per secondary camera (rig order, principal excluded): depth up to which the pixel shows
    /// no obstacle (metres); `0` for invalid pixels, `inf` under [`RobotShadow::Free`].
    pub free_until: Vec<Vec<f32>>,
    /// Per camera, every pixel's kind.
    pub kinds: Vec<Vec<PixelKind>>,
    /// Principal camera: the robot's depth at robot pixels (metres), `0` elsewhere.
    pub principal_robot_depth: Vec<f32>,
    /// Minimum of `occupied_from` over each `TILE × TILE` block of principal pixels, row-major
    /// over `ceil(width / TILE) × ceil(height / TILE)` blocks: whole blocks of free space are
    /// skipped with one comparison.
    pub tile_min_occupied_from: Vec<f32>,
    /// Verdicts of the secondary cameras on gray cells, filled as queries ask for them.
    pub verdicts: CellVerdicts,
}

impl PartialEq for Evidence {
    /// Equal evidence; the verdicts are a cache of it and do not take part.
    fn eq(&self, o: &Self) -> bool {
        self.occupied_from == o.occupied_from
            && self.observed == o.observed
            && self.free_until == o.free_until
            && self.kinds == o.kinds
    }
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

impl Clone for CellVerdicts {
    /// A fresh, empty memo: verdicts are recomputed on demand.
    fn clone(&self) -> Self {
        CellVerdicts::new(self.width, self.rows.len(), (self.words * 64) as u32)
    }
}

/// Side of the blocks of [`Evidence::tile_min_occupied_from`] (pixels).
pub const TILE: usize = 8;

/// Classifies one pixel: measured depth `m` and robot depth `r` (metres, `0` = none).
pub fn pixel_kind(m: f32, r: f32, tolerance: &RobotTolerance) -> PixelKind {
    if m <= 0.0 {
        PixelKind::Invalid
    } else if r > 0.0 && ((m - r).abs() as f64) <= tolerance.at(r as f64) {
        PixelKind::Robot
    } else {
        // In front of the robot: something else is there. Behind it: the robot is not where its
        // model says, and the measurement is what the sensor saw.
        PixelKind::Surface
    }
}

impl Evidence {
    pub fn new(rig: &Rig, frame: &Frame, shadow: RobotShadow) -> Self {
        let thickness = match shadow {
            RobotShadow::Free => None,
            RobotShadow::Thickness { metres } => Some(metres as f32),
        };
        let kinds: Vec<Vec<PixelKind>> = frame
            .cameras
            .iter()
            .map(|c| {
                let robot = c.robot.as_ref().map(|r| r.metres.as_slice());
                c.depth
                    .metres
                    .iter()
                    .enumerate()
                    .map(|(i, &m)| pixel_kind(m, robot.map_or(0.0, |r| r[i]), &rig.robot_tolerance))
                    .collect()
            })
            .collect();
        let robot_depth = |k: usize, i: usize| frame.cameras[k].robot.as_ref().map_or(0.0, |r| r.metres[i]);
        let principal = &frame.cameras[0].depth.metres;
        let mut occupied_from = Vec::with_capacity(principal.len());
        let mut observed = Vec::with_capacity(principal.len());
        for (i, &m) in principal.iter().enumerate() {
            let (from, seen) = match kinds[0][i] {
                PixelKind::Invalid => (0.0, false),
                PixelKind::Surface => (m, true),
                // Case iv: free up to the robot, the robot's own extent, then gray.
                PixelKind::Robot => (robot_depth(0, i) + thickness.unwrap_or(0.0), false),
            };
            occupied_from.push(from);
            observed.push(seen);
        }
        let free_until = (1..frame.cameras.len())
            .map(|k| {
                frame.cameras[k]
                    .depth
                    .metres
                    .iter()
                    .enumerate()
                    .map(|(i, &m)| match kinds[k][i] {
                        PixelKind::Invalid => 0.0,
                        PixelKind::Surface => m,
                        PixelKind::Robot => thickness.map_or(f32::INFINITY, |t| robot_depth(k, i) + t),
                    })
                    .collect()
            })
            .collect();
        let i = rig.principal().intrinsics;
        let tile_min_occupied_from = tile_minima(&occupied_from, i.width as usize, i.height as usize);
        let verdicts = CellVerdicts::new(i.width as usize, i.height as usize, rig.grid.cells);
        let principal_robot_depth = kinds[0]
            .iter()
            .enumerate()
            .map(|(i, k)| if *k == PixelKind::Robot { robot_depth(0, i) } else { 0.0 })
            .collect();
        Evidence { occupied_from, observed, free_until, kinds, principal_robot_depth, tile_min_occupied_from, verdicts }
    }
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
