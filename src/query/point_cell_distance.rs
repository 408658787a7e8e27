//! Distance from a control point to a depth grid cell, eqs. (5)-(7), and its direction, eq. (10).
//!
//! All in the principal camera's frame (metres) and image (pixels, centres at integers, errata
//! item 7: pixel `o` spans `[o - 0.5, o + 0.5]`).
//!
//! Eq. (5) picks the point of the pixel nearest to `(p_x, p_y)`; its ray is
//! `t u` with `u = ((ô_x - c_x)/f_x, (ô_y - c_y)/f_y, 1)`. Eq. (6) as printed then takes
//! `ô_d = d_p` clamped to the cell's depths. Along that ray the squared distance to `P` is
//! `|u|² (t - t*)² + h²`, with `t* = P·u / |u|²` and `h² = |P|² - |u|² t*²`, so the nearest
//! point of the cell on the ray is at `ô_d = clamp(t*, d_1, d_2)`: that is what the query uses
//! (never farther than the printed form, and equal on the point's own pixel). Both are a point
//! of the cell, so both are upper bounds of the exact point-to-cell distance; the test
//! `item6_eqs_5_7_are_upper_bounds_of_the_exact_distance_with_measured_error` (`tests/errata.rs`)
//! measures by how much.

use glam::DVec3;

use crate::camera::Intrinsics;

/// The ray of eq. (5) for column `(ox, oy)` and the point `p` (principal frame, metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ColumnRay {
    /// Direction with `z = 1` through the pixel point nearest to `p`'s projection.
    pub u: DVec3,
    /// `|u|²`.
    pub uu: f64,
    /// Depth of the ray point nearest to `p` (metres).
    pub t_star: f64,
    /// Squared distance from `p` to the ray's line (metres²).
    pub h2: f64,
}

impl ColumnRay {
    /// Eq. (5): `ô = clamp(p, o - 0.5, o + 0.5)` per image axis, where `(px, py)` is `p`'s
    /// projection (pixels).
    pub fn new(i: &Intrinsics, p: DVec3, px: f64, py: f64, ox: u32, oy: u32) -> Self {
        let hx = px.clamp(ox as f64 - 0.5, ox as f64 + 0.5);
        let hy = py.clamp(oy as f64 - 0.5, oy as f64 + 0.5);
        Self::along(p, i.ray_camera(hx, hy))
    }

    /// The ray `t u` (`u.z = 1`) and the point `p` (principal frame, metres).
    pub fn along(p: DVec3, u: DVec3) -> Self {
        let uu = u.length_squared();
        let t_star = p.dot(u) / uu;
        // Directly, not as |P|² - |u|² t*²: that difference cancels when P is on the ray.
        let h2 = (p - u * t_star).length_squared();
        ColumnRay { u, uu, t_star, h2 }
    }

    /// Eq. (7) for the ray point at depth `t` (metres): the distance to `p`.
    pub fn distance_at(&self, t: f64) -> f64 {
        let dt = t - self.t_star;
        (self.uu * dt * dt + self.h2).sqrt()
    }

    /// The depth in `[d1, d2]` nearest to `p` along the ray: eq. (6) with `t*` for `d_p`.
    pub fn nearest_depth(&self, d1: f64, d2: f64) -> f64 {
        self.t_star.clamp(d1, d2)
    }
}

/// Eqs. (5)-(7) as printed (with pixel centres at integers): the distance (metres) from `p`
/// (principal frame, metres, projecting to `(px, py)`) to cell `(ox, oy)` between depths `d1`
/// and `d2`, with `ô_d = clamp(d_p, d1, d2)`, and the point `Ô` used.
#[expect(clippy::too_many_arguments, reason = "the paper's symbols, one by one")]
pub fn point_cell_distance_printed(
    i: &Intrinsics,
    p: DVec3,
    px: f64,
    py: f64,
    ox: u32,
    oy: u32,
    d1: f64,
    d2: f64,
) -> (f64, DVec3) {
    let hx = px.clamp(ox as f64 - 0.5, ox as f64 + 0.5);
    let hy = py.clamp(oy as f64 - 0.5, oy as f64 + 0.5);
    let od = p.z.clamp(d1, d2);
    let o = DVec3::new((hx - i.cx) * od / i.fx, (hy - i.cy) * od / i.fy, od);
    ((o - p).length(), o)
}

/// Eq. (10): the unit vector from `p` toward `o` (zero when they coincide).
pub fn direction(p: DVec3, o: DVec3) -> DVec3 {
    (o - p).normalize_or_zero()
}
