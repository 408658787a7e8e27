//! The detection-capability rule (README, deviation 17): unknown space counts as an obstacle only
//! where it may hold the centre of a ball of diameter `c` (the rig's detection capability) that
//! lies entirely in space no camera shows free.
//!
//! A gray cell that the secondary cameras leave confirmed is *discounted* when, for some camera
//! `j` (the principal included) and some probe direction `e` of [`PROBES`] (`j`'s `+x`, `-x`,
//! `+y`, `-y`, `-z` and their diagonals), the cell translated by `s e` is entirely shown free by
//! `j`, under the test a secondary's confirmation uses: the translated cell's 8 corners project
//! inside `j`'s image, in front of it, and every pixel of their bounding box sees beyond their
//! farthest depth (strictly, with the sensor's `k sigma` margin already in the evidence; an
//! invalid pixel shows free only up to the hole rule's fill; a robot pixel to where the robot
//! ends, so a probe inside the robot discounts: the ball cannot overlap it). The shift is
//! `s = c/2 - w_j`, `w_j` the diagonal of one of `j`'s pixels at the cell's farthest depth in `j`.
//!
//! **Why it is safe.** Let `B` be a closed ball of diameter `c`, centre `x`, that lies entirely in
//! space no camera shows free. Each probe point `y = x + s e` lies in `B` at least `w_j` inside
//! its surface, so the centre ray of the pixel of `j` that holds `y` (within half a diagonal of
//! `y` across the ray) passes through `B` and meets it, or something in front, no deeper than
//! `y`: that pixel does not see beyond `y`. A cell that holds `x`, translated by `s e`, holds `y`:
//! the translated cell is not entirely shown free by `j`, for every `j` and `e`, and the cell is
//! kept. So every possible ball centre in a gray cell is in a kept cell, and a kept cell reports
//! `max(0, d - c/2)` (`d` the point-to-cell distance of eqs. (5)-(7)): the ball's surface may be
//! up to `c/2` nearer than its centre. (With `s = c/2` the probe point lies on the ball's surface,
//! within a pixel of its silhouette, where the pixel's centre ray may miss the ball: the ball tests
//! of `tests/reference.rs` then missed balls of exactly `c`.) What the principal measures as a
//! surface is not discounted and keeps its distance. A footprint partly outside `j`'s image or
//! behind it shows nothing free, so the grid's and images' borders never discount; a centre
//! outside the grid is the unmonitored space's, reported `c/2` nearer as well, and a cell up to
//! `c/2` outside the workspace still counts.
//!
//! What this gives up: parts of objects thinner than `c` (a cube's corners beyond its inscribed
//! ball, a finger next to a hand) may sit in discounted cells; a camera whose pixel diagonal
//! nears `c/2` at a cell's depth discounts nothing there.

use glam::DVec3;

use crate::camera::{Intrinsics, Pose};
use crate::frame::Evidence;
use crate::map::{DepthGridMap, MIN_DEPTH_K, RUN_PAD_PX};
use crate::query::confirm::Cell;
use crate::query::evaluate::QueryOptions;
use crate::query::frame_cache::FrameCache;
use crate::query::min_pyramid::{Beyond, Rect};

/// One camera as the probes see it: the transform from the principal frame and its intrinsics.
#[derive(Clone, Debug, PartialEq)]
struct ProbeCamera {
    from_principal: Pose,
    intrinsics: Intrinsics,
}

/// The probes of one rig: every camera (rig order, principal first) and half the detection
/// capability (metres).
#[derive(Clone, Debug, PartialEq)]
pub struct Probes {
    cameras: Vec<ProbeCamera>,
    principal: Intrinsics,
    /// `c / 2` (metres).
    pub half: f64,
}

impl Probes {
    pub fn new(map: &DepthGridMap) -> Self {
        let rig = map.rig();
        let world_from_principal = rig.principal().world_from_camera;
        let cameras = rig
            .cameras
            .iter()
            .map(|c| ProbeCamera {
                from_principal: c.world_from_camera.inverse().compose(&world_from_principal),
                intrinsics: c.intrinsics,
            })
            .collect();
        Probes { cameras, principal: rig.principal().intrinsics, half: 0.5 * rig.detection_capability }
    }

    /// Whether gray `cell` (between principal depths `near` and `far`, metres) is discounted:
    /// some camera `options` lets speak shows one of its translations entirely free.
    pub fn discounted(
        &self,
        evidence: &Evidence,
        cache: &FrameCache,
        cell: Cell,
        (near, far): (f64, f64),
        options: &QueryOptions,
    ) -> bool {
        let i = &self.principal;
        let Cell { gx, gy, .. } = cell;
        let ((x0, x1), (y0, y1)) = i.block_bounds((gx, gx), (gy, gy));
        let mut corners = [DVec3::ZERO; 8];
        for (n, c) in corners.iter_mut().enumerate() {
            let z = if n & 4 == 0 { near } else { far };
            *c = DVec3::new(if n & 1 == 0 { x0 } else { x1 } * z, if n & 2 == 0 { y0 } else { y1 } * z, z);
        }
        self.cameras.iter().enumerate().any(|(j, camera)| {
            if j > 0 && (options.principal_only || options.is_disabled(j - 1)) {
                return false;
            }
            let (free, minima) = match j {
                0 => (evidence.occupied_from(), cache.principal_free_minima(evidence)),
                _ => (evidence.free_until()[j - 1].as_slice(), &cache.free_minima[j - 1]),
            };
            let base = corners.map(|c| camera.from_principal.transform_point(c));
            // A pixel shows its whole area free from its centre ray's depth: a probe point within
            // a pixel of the ball's silhouette could read free. One pixel diagonal shorter, the
            // probe point's pixel sees the ball (or nearer) wherever the ball is seen.
            let ci = &camera.intrinsics;
            let z = base.iter().fold(0.0f64, |m, c| m.max(c.z));
            let h = self.half - z * (1.0 / (ci.fx * ci.fx) + 1.0 / (ci.fy * ci.fy)).sqrt();
            if !(h > 0.0) {
                return false;
            }
            PROBES.iter().any(|&e| {
                let Some((rect, d_end)) = footprint(ci, base.map(|c| c + e * h)) else { return false };
                minima.all_beyond(free, rect, Beyond { depth: d_end, strict: true })
            })
        })
    }
}

/// The probe directions in a camera's frame (unit vectors): lateral (its plane of constant `z`)
/// and toward it, axes first, then their diagonals. Never away from the camera: there lies the
/// shadow, which no camera shows free.
const PROBES: [DVec3; 13] = {
    const D: f64 = std::f64::consts::FRAC_1_SQRT_2;
    [
        DVec3::new(1.0, 0.0, 0.0),
        DVec3::new(-1.0, 0.0, 0.0),
        DVec3::new(0.0, 1.0, 0.0),
        DVec3::new(0.0, -1.0, 0.0),
        DVec3::new(0.0, 0.0, -1.0),
        DVec3::new(D, D, 0.0),
        DVec3::new(D, -D, 0.0),
        DVec3::new(-D, D, 0.0),
        DVec3::new(-D, -D, 0.0),
        DVec3::new(D, 0.0, -D),
        DVec3::new(-D, 0.0, -D),
        DVec3::new(0.0, D, -D),
        DVec3::new(0.0, -D, -D),
    ]
};

/// The pixels of the bounding box of `corners` (camera frame, metres) and their farthest depth,
/// or `None` when a corner is not in front of the camera or the box leaves the image. The box is
/// grown by [`RUN_PAD_PX`] against rounding.
fn footprint(i: &Intrinsics, corners: [DVec3; 8]) -> Option<(Rect, f64)> {
    let (mut umin, mut umax, mut vmin, mut vmax, mut zmax) =
        (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
    for c in corners {
        if !(c.z > MIN_DEPTH_K) {
            return None;
        }
        let (u, v) = (c.x * i.fx / c.z + i.cx, c.y * i.fy / c.z + i.cy);
        (umin, umax, vmin, vmax, zmax) = (umin.min(u), umax.max(u), vmin.min(v), vmax.max(v), zmax.max(c.z));
    }
    let (umin, vmin, umax, vmax) = (umin - RUN_PAD_PX, vmin - RUN_PAD_PX, umax + RUN_PAD_PX, vmax + RUN_PAD_PX);
    if !(i.contains(umin, vmin) && i.contains(umax, vmax)) {
        return None;
    }
    // Inside the image `u + 0.5 >= 0`: truncation is `pixel_index`'s floor.
    let pixel = |u: f64| (u + 0.5) as u32;
    Some((Rect { x0: pixel(umin), y0: pixel(vmin), x1: pixel(umax), y1: pixel(vmax) }, zmax))
}
