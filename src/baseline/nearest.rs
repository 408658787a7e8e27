//! The answer of a baseline for one control point.

use glam::DVec3;

/// The nearest obstacle within the search radius: its distance (metres) and the nearest point of
/// it (world frame, metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Nearest {
    pub distance: f64,
    pub point: DVec3,
}
