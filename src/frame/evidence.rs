//! What each camera's pixels say about space along their rays, for one frame.
//!
//! The principal camera: free up to `occupied_from` (metres), then either an observed surface
//! (an obstacle, eq. (7) case ii) or gray area that secondary cameras must confirm (case iii).
//! A secondary camera: free of obstacles up to `free_until` (metres); a cell is cleared by it when
//! the whole cell lies in front of that depth (errata item 3).
//!
//! Both sides allow for the camera's depth noise ([`crate::rig::DepthNoise`]): a measurement `m`
//! shows free space up to `m - k sigma(m)` only. An invalid pixel of a region the hole rule fills
//! ([`crate::frame::holes`]) shows free space up to its fill depth and, in the principal camera,
//! gray area beyond; other invalid pixels are unknown from the sensor on.

use std::sync::atomic::{AtomicU64, Ordering};

use crate::frame::Frame;
use crate::frame::holes::{Fill, HoleRule, HoleScratch};
use crate::rig::{Rig, RobotTolerance};

/// What lies behind a robot pixel (errata item 8, corrected): the space between where a pixel's
/// ray enters the robot and where it leaves it again is the robot, never an obstacle, in every
/// camera; beyond is unknown unless a camera shows it free.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case", tag = "policy")]
pub enum RobotShadow {
    /// The robot's own extent along each ray, from its geometry (the frame's `robot_exit`,
    /// [`crate::robot`]). Where a camera has a robot depth image but no exit depth, nothing is
    /// assumed behind the robot's surface ([`RobotShadow::Surface`]).
    #[default]
    Geometry,
    /// Nothing is assumed behind the robot's surface: a robot pixel shows free space up to the
    /// robot and unknown space from there on. Safe; a control point on the robot reads near 0
    /// wherever no other camera shows the space behind the robot free.
    Surface,
    /// Depths `[d_r, d_r + metres]` behind a robot pixel hold the robot; beyond is unknown.
    /// Risk: unsafe wherever the robot is thinner than `metres` along the ray (near a link's
    /// silhouette, or just behind its far side where a hand may be that no camera sees).
    Thickness { metres: f64 },
    /// The paper's practice: a robot pixel of a secondary camera never confirms, as if it saw
    /// free space to infinity, and the principal's gray area starts at the robot's surface.
    /// Risk: an obstacle hidden behind the robot from every secondary camera is reported free.
    Free,
}

impl RobotShadow {
    /// Where the robot ends along a robot pixel's ray (metres), for the principal (`principal`)
    /// or a secondary camera, from its entry depth `entry` and exit depth `exit` (`0` = unknown).
    pub fn robot_end(self, entry: f32, exit: f32, principal: bool) -> f32 {
        match self {
            RobotShadow::Geometry => exit.max(entry),
            RobotShadow::Surface => entry,
            RobotShadow::Thickness { metres } => entry + metres as f32,
            RobotShadow::Free if principal => entry,
            RobotShadow::Free => f32::INFINITY,
        }
    }

    /// The name the CLI and the JSON options give the policy.
    pub fn name(self) -> &'static str {
        match self {
            RobotShadow::Geometry => "geometry",
            RobotShadow::Surface => "surface",
            RobotShadow::Thickness { .. } => "thickness",
            RobotShadow::Free => "free",
        }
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

/// Per-camera pixel evidence for one frame, row-major like the images. Immutable once made:
/// what a query derives from it is the query's own (`crate::query`), keyed by [`Evidence::id`].
#[derive(Clone, Debug)]
pub struct Evidence {
    id: u64,
    occupied_from: Vec<f32>,
    observed: Vec<bool>,
    free_until: Vec<Vec<f32>>,
    kinds: Vec<Vec<PixelKind>>,
    principal_robot_depth: Vec<f32>,
}

impl PartialEq for Evidence {
    /// Equal evidence, whichever frame it was made from.
    fn eq(&self, o: &Self) -> bool {
        self.occupied_from == o.occupied_from
            && self.observed == o.observed
            && self.free_until == o.free_until
            && self.kinds == o.kinds
            && self.principal_robot_depth == o.principal_robot_depth
    }
}

/// Evidence ids: unique within the process, so a cache keyed by one is never stale.
static NEXT_ID: AtomicU64 = AtomicU64::new(0);

/// Per camera of `frame`, what the hole rule makes of each pixel ([`hole_fill`]).
pub fn hole_fills(rig: &Rig, frame: &Frame) -> Vec<Vec<Fill>> {
    let (rule, mut scratch) = (HoleRule::new(rig), HoleScratch::default());
    let fill = |k: usize| {
        let mut fill = Vec::new();
        camera_fill_into(&rule, frame, k, &mut scratch, &mut fill);
        fill
    };
    (0..frame.cameras.len()).map(fill).collect()
}

/// Camera `k`'s fill under `rule` into `fill`, whose allocation is reused.
fn camera_fill_into(rule: &HoleRule, frame: &Frame, k: usize, scratch: &mut HoleScratch, fill: &mut Vec<Fill>) {
    let f = &frame.cameras[k];
    rule.fill_into(k, &f.depth.metres, f.robot.as_ref().map(|r| r.metres.as_slice()), scratch, fill);
}

/// Buffers that make evidence: kept between frames ([`Evidence::new_in`], [`Evidence::recycle`])
/// so that a new frame allocates nothing once the sizes settle. Freshly allocated, the few MB
/// per camera a frame needs cost page faults that doubled the evidence stage when other work ran
/// between frames (BENCHMARKS.md, seventh session).
#[derive(Debug, Default)]
pub struct EvidenceBuffers {
    cameras: Vec<CameraBuffers>,
}

/// One camera's share of [`EvidenceBuffers`]: the hole rule's scratch (its filled pixels too),
/// zeros for a missing robot image, and the [`CameraEvidence`] an evidence gave back.
#[derive(Debug, Default)]
struct CameraBuffers {
    scratch: HoleScratch,
    zeros: Vec<f32>,
    out: CameraEvidence,
}

/// Camera `k`'s pixels after the hole rule's `fill`.
#[derive(Debug, Default)]
struct CameraEvidence {
    kinds: Vec<PixelKind>,
    /// The principal's `occupied_from`, a secondary's `free_until` (metres).
    depth: Vec<f32>,
    /// Principal only (empty for a secondary): whether `depth` is an observed surface, and the
    /// robot's depth at robot pixels (metres, `0` elsewhere).
    seen: Vec<bool>,
    robot_depth: Vec<f32>,
}

/// Camera `k`'s [`CameraEvidence`], in the buffers' allocations. `shadow` says where the robot
/// ends behind a robot pixel.
fn camera_evidence(
    rig: &Rig,
    frame: &Frame,
    rule: &HoleRule,
    k: usize,
    shadow: RobotShadow,
    buffers: &mut CameraBuffers,
) -> CameraEvidence {
    let camera = &frame.cameras[k];
    let noise = rig.noise_of(k);
    let n = camera.depth.metres.len();
    let principal = k == 0;
    let CameraBuffers { scratch, zeros, out } = buffers;
    // Every element is written below: the resizes only set the lengths (and zero what is new).
    let mut out = std::mem::take(out);
    out.kinds.resize(n, PixelKind::Invalid);
    out.depth.resize(n, 0.0);
    out.seen.resize(if principal { n } else { 0 }, false);
    out.robot_depth.resize(if principal { n } else { 0 }, 0.0);
    // Plain slices, zeros where there is no robot image: a chained iterator or a push per pixel
    // cost more than the classification.
    zeros.resize(if camera.robot.is_none() || camera.robot_exit.is_none() { n } else { 0 }, 0.0);
    let robot = camera.robot.as_ref().map_or(zeros.as_slice(), |r| r.metres.as_slice());
    let exit = camera.robot_exit.as_ref().map_or(zeros.as_slice(), |r| r.metres.as_slice());
    let tolerance = &rig.robot_tolerance;
    // Every slice `n` long, so that the loop's indexing needs no checks.
    let (metres, robot, exit) = (&camera.depth.metres[..n], &robot[..n], &exit[..n]);
    let (kinds, depth) = (&mut out.kinds[..n], &mut out.depth[..n]);
    // One pixel: its kind, and the depth that `depth` holds for it; an invalid pixel is free up
    // to `free` (its hole's fill, else nothing).
    let classify = |i: usize, m: f32, r: f32, free: f32| {
        let kind = pixel_kind(m, r, tolerance);
        let d = match kind {
            PixelKind::Invalid => free,
            PixelKind::Surface => noise.free_depth(m),
            // Principal, case iv: free up to the robot, the robot's own extent, then gray; a
            // secondary shows no obstacle up to where the robot ends. The exit image is read
            // only here: most pixels are not the robot's.
            PixelKind::Robot => shadow.robot_end(r, exit[i], principal),
        };
        (kind, d)
    };
    let (seen, robot_depth) = (&mut out.seen, &mut out.robot_depth);
    let mut write = |i: usize, (kind, d): (PixelKind, f32), r: f32| {
        kinds[i] = kind;
        depth[i] = d;
        if principal {
            seen[i] = kind == PixelKind::Surface;
            robot_depth[i] = if kind == PixelKind::Robot { r } else { 0.0 };
        }
    };
    for i in 0..n {
        let (m, r) = (metres[i], robot[i]);
        write(i, classify(i, m, r, 0.0), r);
    }
    // The hole rule's pixels, few: one filled with the robot reads as the robot's depth, one
    // filled with free depth stays invalid, free up to that depth.
    let robot_image = camera.robot.as_ref().map(|r| r.metres.as_slice());
    for &(i, fill) in rule.fill_sparse(k, metres, robot_image, scratch) {
        let (i, r) = (i as usize, robot[i as usize]);
        let (m, free) = match fill {
            Fill::None => (metres[i], 0.0),
            Fill::Free(free) => (metres[i], free),
            Fill::Robot => (r, 0.0),
        };
        write(i, classify(i, m, r, free), r);
    }
    // The silhouette ring: the robot's edge just outside its model's outline is the robot, with
    // nothing assumed behind its measured surface. Its candidates lie next to the robot image's
    // runs of pixels; testing every pixel's neighbours cost more than the rest of this stage.
    let width = camera.depth.width as usize;
    let height = n / width;
    for y in 0..height {
        let row = &robot[y * width..(y + 1) * width];
        let mut x = 0;
        while x < width {
            if !(row[x] > 0.0) {
                x += 1;
                continue;
            }
            let start = x;
            while x < width && row[x] > 0.0 {
                x += 1;
            }
            for ny in y.saturating_sub(1)..=(y + 1).min(height - 1) {
                for nx in start.saturating_sub(1)..=x.min(width - 1) {
                    let i = ny * width + nx;
                    let m = metres[i];
                    if kinds[i] == PixelKind::Surface
                        && robot[i] == 0.0
                        && in_silhouette_ring(robot, width, i, m, tolerance)
                    {
                        kinds[i] = PixelKind::Robot;
                        depth[i] = shadow.robot_end(m, m, principal);
                        if principal {
                            out.seen[i] = false;
                            out.robot_depth[i] = m;
                        }
                    }
                }
            }
        }
    }
    out
}

/// Whether pixel `i` (no robot depth of its own, measured depth `m`, metres) lies in the robot's
/// silhouette ring: some 8-neighbour has a robot depth `r_n` with `|m - r_n|` within the
/// tolerance at `r_n`. A robot model is never exact (an inscribed tessellation, calibration and
/// joint errors): pixels along the outline measure the robot's own edge where the model shows
/// none (116-121 a camera on the bundled frame, README's avoidance section), and read as
/// obstacles they put one next to every link. The price is the same blind band as the tolerance's,
/// one pixel wider: an object within the tolerance of the robot's depth and within one pixel of
/// its outline reads as the robot (README, "What the distance guarantees").
pub fn in_silhouette_ring(robot: &[f32], width: usize, i: usize, m: f32, tolerance: &RobotTolerance) -> bool {
    let height = robot.len() / width;
    let (x, y) = (i % width, i / width);
    for ny in y.saturating_sub(1)..=(y + 1).min(height - 1) {
        for nx in x.saturating_sub(1)..=(x + 1).min(width - 1) {
            let r = robot[ny * width + nx];
            if r > 0.0 && ((m - r).abs() as f64) <= tolerance.at(r as f64) {
                return true;
            }
        }
    }
    false
}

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
        Evidence::new_in(rig, frame, shadow, &mut EvidenceBuffers::default())
    }

    /// [`Evidence::new`] in `buffers`' allocations: what an earlier evidence gave back
    /// ([`Evidence::recycle`]) and the hole rule's scratch, kept there for the next frame.
    pub fn new_in(rig: &Rig, frame: &Frame, shadow: RobotShadow, buffers: &mut EvidenceBuffers) -> Self {
        let rule = HoleRule::new(rig);
        buffers.cameras.resize_with(frame.cameras.len(), CameraBuffers::default);
        let rule = &rule;
        let camera = move |k: usize, b: &mut CameraBuffers| camera_evidence(rig, frame, rule, k, shadow, b);
        // The cameras' pixels are independent: each camera on its own thread (BENCHMARKS.md,
        // sixth session).
        let per_camera: Vec<CameraEvidence> = std::thread::scope(|s| {
            let (first, rest) = buffers.cameras.split_at_mut(1);
            let others: Vec<_> = rest.iter_mut().enumerate().map(|(k, b)| s.spawn(move || camera(k + 1, b))).collect();
            let principal = camera(0, &mut first[0]);
            std::iter::once(principal)
                .chain(others.into_iter().map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e))))
                .collect()
        });
        let mut kinds = Vec::with_capacity(frame.cameras.len());
        let mut depths = Vec::with_capacity(frame.cameras.len());
        let (mut observed, mut principal_robot_depth) = (Vec::new(), Vec::new());
        for (k, camera) in per_camera.into_iter().enumerate() {
            kinds.push(camera.kinds);
            depths.push(camera.depth);
            if k == 0 {
                (observed, principal_robot_depth) = (camera.seen, camera.robot_depth);
            }
        }
        let mut depths = depths.into_iter();
        let occupied_from = depths.next().unwrap_or_default();
        let free_until: Vec<Vec<f32>> = depths.collect();
        let id = NEXT_ID.fetch_add(1, Ordering::Relaxed);
        Evidence { id, occupied_from, observed, free_until, kinds, principal_robot_depth }
    }

    /// Gives this evidence's images back to `buffers`, for the next [`Evidence::new_in`].
    pub fn recycle(self, buffers: &mut EvidenceBuffers) {
        let Evidence { occupied_from, observed, free_until, kinds, principal_robot_depth, .. } = self;
        buffers.cameras.resize_with(kinds.len(), CameraBuffers::default);
        let depths = std::iter::once(occupied_from).chain(free_until);
        for ((b, kinds), depth) in buffers.cameras.iter_mut().zip(kinds).zip(depths) {
            b.out = CameraEvidence { kinds, depth, seen: Vec::new(), robot_depth: Vec::new() };
        }
        if let Some(b) = buffers.cameras.first_mut() {
            (b.out.seen, b.out.robot_depth) = (observed, principal_robot_depth);
        }
    }

    /// Which evidence this is: ids are unique in the process, and a clone keeps its original's.
    pub fn id(&self) -> u64 {
        self.id
    }

    /// Principal camera: depth where non-free space starts (metres): `m - k sigma(m)` for a
    /// surface, the fill depth for an invalid pixel of a filled region, else `0` for invalid pixels.
    pub fn occupied_from(&self) -> &[f32] {
        &self.occupied_from
    }

    /// Principal camera: whether `occupied_from` is an observed surface (`true`) or where gray
    /// area starts (`false`).
    pub fn observed(&self) -> &[bool] {
        &self.observed
    }

    /// Per secondary camera (rig order, principal excluded): depth up to which the pixel shows
    /// no obstacle (metres): `m - k sigma(m)` for a surface, the fill depth for an invalid pixel
    /// of a filled region, `0` for other invalid pixels, `inf` under [`RobotShadow::Free`].
    pub fn free_until(&self) -> &[Vec<f32>] {
        &self.free_until
    }

    /// Per camera, every pixel's kind.
    pub fn kinds(&self) -> &[Vec<PixelKind>] {
        &self.kinds
    }

    /// Principal camera: the robot's depth at robot pixels (metres), `0` elsewhere.
    pub fn principal_robot_depth(&self) -> &[f32] {
        &self.principal_robot_depth
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_silhouette_ring_is_one_pixel_wide_and_within_the_tolerance() {
        // A 4 x 3 image, the robot at 2 m in pixel (1, 1) only; the tolerance there 1 cm + 1.8 cm.
        let mut robot = vec![0.0f32; 12];
        robot[4 + 1] = 2.0;
        let tolerance = RobotTolerance::default();
        let ring = |i: usize, m: f32| in_silhouette_ring(&robot, 4, i, m, &tolerance);
        for i in [0, 1, 2, 4, 6, 8, 9, 10] {
            assert!(ring(i, 2.02), "pixel {i} touches the robot's pixel");
            assert!(!ring(i, 2.03), "pixel {i}: 3 cm off the robot's depth is not the robot");
        }
        assert!(!ring(3, 2.0) && !ring(7, 2.0) && !ring(11, 2.0), "two pixels away");
        assert!(ring(5, 2.0), "the robot's own pixel has it as a neighbour too");
    }
}
