//! What the query answers per control point.

use glam::DVec3;

/// What happened for a control point. Every status but [`Status::Clear`] comes with a finite
/// distance: a point the grid cannot answer for reads as distance 0, never as "no obstacle".
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// An obstacle cell (observed, or gray area confirmed by every secondary camera that sees it)
    /// within `rho`.
    Obstacle,
    /// Nothing within `rho`, and all of the surveillance cube (inside the workspace) monitored.
    Clear,
    /// Space the principal camera's grid does not monitor (outside its image or depth range, and
    /// inside the workspace) lies within `rho`, nearer than any obstacle; `distance` is to it.
    Unmonitored,
    /// The point projects outside the principal image: distance 0.
    OutsideView,
    /// The point is behind, or on, the principal camera's plane: distance 0.
    BehindCamera,
    /// The point's depth is outside the grid's `[d_min, d_max)`: distance 0.
    OutsideGrid,
    /// Not evaluated: the data behind the answer is too old or absent (`crate::monitor`, whose
    /// answer says why): distance 0.
    Unknown,
}

impl Status {
    /// Whether the distance comes from a search of the grid around the point.
    pub fn is_evaluated(self) -> bool {
        matches!(self, Status::Obstacle | Status::Clear | Status::Unmonitored)
    }
}

/// The answer for one control point (world frame, metres). In JSON, vectors are `[x, y, z]` and
/// the infinite distance of a clear point is `null`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct PointResult {
    /// `D_min` of eq. (11) (metres); `inf` when [`Status::Clear`].
    #[serde(serialize_with = "finite_or_null")]
    pub distance: f64,
    /// `V_mean` of eq. (11): the mean of the unit vectors (eq. 10) toward each obstacle cell within
    /// `rho`, world frame; not normalized; zero when none. With [`crate::query::Mode::Min`], the
    /// unit vector toward the nearest cell.
    pub direction: DVec3,
    /// `N` of eq. (11): principal pixels with an obstacle cell within `rho` (each pixel counts
    /// its nearest cell, as the paper's per-pixel search does).
    pub count: u32,
    /// World position of the nearest obstacle cell point, or of the nearest unmonitored space.
    pub nearest: Option<DVec3>,
    pub status: Status,
}

fn finite_or_null<S: serde::Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    if v.is_finite() { s.serialize_f64(*v) } else { s.serialize_none() }
}
