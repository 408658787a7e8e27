//! The hole rule: invalid regions too small to hide an object of the rig's detection capability
//! `c` are filled from their valid border; larger ones stay unknown.
//!
//! Per camera, the invalid pixels are labelled into 8-connected regions `H` (8 rather than 4:
//! regions only grow, which only keeps more of them unknown). A region that touches the image
//! border, or has no valid 8-neighbour, stays unknown. Otherwise, with `w × h` its bounding box
//! (pixels), `f_b` the least free depth `m - k sigma(m)` over its valid 8-neighbours (metres,
//! [`DepthNoise::free_depth`]) and
//!
//! `Z_min(H) = (sqrt(3) / 2) c max(fx / (w + 1), fy / (h + 1))`,
//!
//! its pixels are filled with the free depth `f = f_b - c` when `f > 0` and `f_b <= Z_min + c / 2`:
//! free space up to `f`, unknown (gray, for the principal camera) beyond.
//!
//! # Why no object of size `c` is missed
//!
//! An object of size `c` contains a ball `B` of diameter `c`, centre depth `Z`, radius `R = c/2`.
//! Assume every valid measurement `m` has its surface no nearer than `m - k sigma(m)` (the noise
//! model) and `Z <= c min(fx, fy) / 2` (`B` spans at least 2 pixels: 13 m for Kinect optics and
//! 5 cm). Claim: on every pixel ray through `B`, a filled pixel's free depth `f` is at most `B`'s
//! front depth `Z - R`. Then no camera shows a point of `B` free, and the query's safety argument
//! (tests/reference.rs) goes through unchanged.
//!
//! - `B`'s image contains the image of its fronto-parallel disc: an ellipse of semi-axes
//!   `fx R / Z`, `fy R / Z` (at least 1 pixel each). The pixel row nearest its centre crosses it
//!   in a chord at least `sqrt(3)/2 fx c / Z` long, holding more than `sqrt(3)/2 fx c / Z - 1`
//!   pixel centres; likewise for columns.
//! - *`B` entirely in one region*: every pixel centre of `B`'s image lies in `H`, so
//!   `w + 1 > sqrt(3)/2 fx c / Z` and `h + 1 > sqrt(3)/2 fy c / Z`, i.e. `Z > Z_min(H)`, and
//!   `B`'s front lies beyond `Z_min - c/2 >= f_b - c = f`.
//! - *`B` partly visible*: some pixel centre of `B`'s image is not in `H`. The pixel centres of
//!   `B`'s (convex, at least 2 pixels wide) image are 8-connected, so one of them is a valid
//!   8-neighbour of `H`; its ray meets `B` (or something in front of it) no deeper than
//!   `Z + R`, so `f_b <= Z + R` and `f = f_b - c <= Z - R`.
//!
//! The rule is the same for the principal and the secondary cameras. A depth edge changes
//! nothing: `f_b` is the border's nearest free depth, whichever side of the edge it lies on.
//!
//! # Holes in the robot
//!
//! A region every pixel of which has a robot depth, whose valid 8-neighbours are all robot
//! pixels, and so small that no ball of diameter `c` fits in it nearer than the grid's far depth
//! (`Z_min - c/2 >= d_max`), takes the robot's own depth instead ([`Fill::Robot`]): the pixels
//! around it see the robot, and what could hide in it is either behind the grid or within the
//! robot tolerance of the robot's surface, the risk every robot pixel already carries. Filled
//! from the free depth `f` instead, the robot's own body behind such a dropout would be gray and
//! every control point on a link would read a few millimetres.

use crate::camera::Intrinsics;
use crate::frame::evidence::{PixelKind, pixel_kind};
use crate::rig::{DepthNoise, RobotTolerance};

/// What the hole rule does with one pixel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fill {
    /// Not a pixel of a filled region (valid, or an unknown region's).
    None,
    /// Free up to this depth (metres), unknown beyond.
    Free(f32),
    /// The robot, at the robot image's depth.
    Robot,
}

/// One camera's image as the hole rule reads it.
#[derive(Clone, Copy, Debug)]
pub struct HoleInput<'a> {
    /// Measured depth (metres, `0` = invalid), row-major.
    pub depth: &'a [f32],
    /// The robot's depth (metres, `0` = no robot), if known.
    pub robot: Option<&'a [f32]>,
    pub intrinsics: &'a Intrinsics,
    pub noise: &'a DepthNoise,
    pub tolerance: &'a RobotTolerance,
    /// The rig's detection capability `c` (metres).
    pub detection_capability: f64,
    /// The grid's far depth (metres).
    pub d_max: f64,
}

/// The hole rule of one rig: per camera what [`hole_fill`] needs besides the image, made once
/// from the rig and shared by the CPU evidence and the GPU path's upload.
#[derive(Clone, Debug, PartialEq)]
pub struct HoleRule {
    cameras: Vec<(Intrinsics, DepthNoise)>,
    tolerance: RobotTolerance,
    detection_capability: f64,
    d_max: f64,
}

impl HoleRule {
    pub fn new(rig: &crate::rig::Rig) -> Self {
        HoleRule {
            cameras: rig.cameras.iter().enumerate().map(|(k, c)| (c.intrinsics, rig.noise_of(k))).collect(),
            tolerance: rig.robot_tolerance,
            detection_capability: rig.detection_capability,
            d_max: crate::grid::DepthGrid::new(rig.grid).d_max(),
        }
    }

    /// [`hole_fill`] of camera `k`'s `depth` and `robot` images (metres) into `fill`, whose
    /// allocation is reused.
    pub fn fill_into(
        &self,
        k: usize,
        depth: &[f32],
        robot: Option<&[f32]>,
        scratch: &mut HoleScratch,
        fill: &mut Vec<Fill>,
    ) {
        hole_fill_into(&self.input(k, depth, robot), scratch, fill);
    }

    /// [`hole_fill_sparse`] of camera `k`'s `depth` and `robot` images (metres).
    pub fn fill_sparse<'s>(
        &self,
        k: usize,
        depth: &[f32],
        robot: Option<&[f32]>,
        scratch: &'s mut HoleScratch,
    ) -> &'s [(u32, Fill)] {
        hole_fill_sparse(&self.input(k, depth, robot), scratch)
    }

    fn input<'a>(&'a self, k: usize, depth: &'a [f32], robot: Option<&'a [f32]>) -> HoleInput<'a> {
        let (intrinsics, noise) = &self.cameras[k];
        HoleInput {
            depth,
            robot,
            intrinsics,
            noise,
            tolerance: &self.tolerance,
            detection_capability: self.detection_capability,
            d_max: self.d_max,
        }
    }
}

/// Per pixel of one camera's image, what the hole rule makes of it. `scratch` is reused.
pub fn hole_fill(input: &HoleInput, scratch: &mut HoleScratch) -> Vec<Fill> {
    let mut fill = Vec::new();
    hole_fill_into(input, scratch, &mut fill);
    fill
}

/// [`hole_fill`] into `fill`, whose allocation is reused.
pub fn hole_fill_into(input: &HoleInput, scratch: &mut HoleScratch, fill: &mut Vec<Fill>) {
    fill.clear();
    fill.resize(input.depth.len(), Fill::None);
    for &(i, value) in hole_fill_sparse(input, scratch) {
        fill[i as usize] = value;
    }
}

/// [`hole_fill`]'s pixels that are filled (row-major index, and what they take), each once, in
/// `scratch`: the few pixels of small holes, so that the CPU evidence and the GPU upload need not
/// read a whole image of [`Fill::None`] (on this memory-bound machine every image a pass reads or
/// writes costs, BENCHMARKS.md, eleventh session).
pub fn hole_fill_sparse<'s>(input: &HoleInput, scratch: &'s mut HoleScratch) -> &'s [(u32, Fill)] {
    let HoleInput { depth, robot, intrinsics, noise, tolerance, detection_capability: c, d_max } = *input;
    let (width, height) = (intrinsics.width as usize, intrinsics.height as usize);
    debug_assert_eq!(depth.len(), width * height);
    let robot_at = |i: usize| robot.map_or(0.0, |r| r[i]);
    let HoleScratch { seen, stack, region, filled } = scratch;
    filled.clear();
    seen.clear();
    seen.resize(depth.len(), false);
    let z_scale = 3f64.sqrt() / 2.0 * c;
    for start in 0..depth.len() {
        if depth[start] > 0.0 || seen[start] {
            continue;
        }
        // Flood the 8-connected invalid region of `start`.
        stack.clear();
        region.clear();
        stack.push(start as u32);
        seen[start] = true;
        let (mut x0, mut x1, mut y0, mut y1) = (usize::MAX, 0, usize::MAX, 0);
        let mut f_b = f32::INFINITY;
        let (mut on_border, mut all_robot) = (false, true);
        while let Some(i) = stack.pop() {
            let i = i as usize;
            region.push(i as u32);
            all_robot &= robot_at(i) > 0.0;
            let (x, y) = (i % width, i / width);
            (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
            on_border |= x == 0 || y == 0 || x + 1 == width || y + 1 == height;
            for ny in y.saturating_sub(1)..=(y + 1).min(height - 1) {
                for nx in x.saturating_sub(1)..=(x + 1).min(width - 1) {
                    let n = ny * width + nx;
                    let m = depth[n];
                    if m > 0.0 {
                        f_b = f_b.min(noise.free_depth(m));
                        all_robot &= pixel_kind(m, robot_at(n), tolerance) == PixelKind::Robot;
                    } else if !seen[n] {
                        seen[n] = true;
                        stack.push(n as u32);
                    }
                }
            }
        }
        if on_border || !f_b.is_finite() {
            continue;
        }
        let (w, h) = ((x1 - x0 + 1) as f64, (y1 - y0 + 1) as f64);
        let z_min = z_scale * (intrinsics.fx / (w + 1.0)).max(intrinsics.fy / (h + 1.0));
        let f = f_b as f64 - c;
        let value = if all_robot && z_min - c / 2.0 >= d_max {
            Fill::Robot
        } else if f > 0.0 && f_b as f64 <= z_min + c / 2.0 {
            Fill::Free(f as f32)
        } else {
            continue;
        };
        filled.extend(region.iter().map(|&i| (i, value)));
    }
    filled
}

/// Buffers [`hole_fill`] reuses.
#[derive(Clone, Debug, Default)]
pub struct HoleScratch {
    seen: Vec<bool>,
    stack: Vec<u32>,
    region: Vec<u32>,
    filled: Vec<(u32, Fill)>,
}

#[cfg(test)]
mod tests {
    use super::*;

    const KINECT: Intrinsics = Intrinsics { fx: 525.0, fy: 525.0, cx: 9.5, cy: 9.5, width: 20, height: 20 };

    fn fill(depth: &[f32], robot: Option<&[f32]>) -> Vec<Fill> {
        let input = HoleInput {
            depth,
            robot,
            intrinsics: &KINECT,
            noise: &DepthNoise::default(),
            tolerance: &RobotTolerance::default(),
            detection_capability: 0.05,
            d_max: 3.7,
        };
        hole_fill(&input, &mut HoleScratch::default())
    }

    #[test]
    fn a_single_dropout_is_filled_from_its_nearest_border_less_c() {
        let mut depth = vec![2.0f32; 400];
        depth[5 * 20 + 5] = 0.0;
        depth[4 * 20 + 4] = 1.5;
        let filled = fill(&depth, None);
        let expect = DepthNoise::default().free_depth(1.5) as f64 - 0.05;
        assert_eq!(filled[5 * 20 + 5], Fill::Free(expect as f32));
        assert_eq!(filled.iter().filter(|&&f| f != Fill::None).count(), 1);
        // In the robot, among robot pixels: the robot; with one border pixel not the robot: free.
        let mut robot = vec![2.0f32; 400];
        depth[4 * 20 + 4] = 2.0;
        assert_eq!(fill(&depth, Some(&robot))[5 * 20 + 5], Fill::Robot);
        robot[4 * 20 + 4] = 0.0;
        assert!(matches!(fill(&depth, Some(&robot))[5 * 20 + 5], Fill::Free(_)));
    }

    #[test]
    fn a_region_that_can_hide_a_ball_in_front_of_its_border_stays_unknown() {
        // 10 x 10 pixels at 2 m: Z_min = 0.866 * 0.05 * 525 / 11 = 2.07 m; f_b ~ 1.98 m is below
        // Z_min + c/2 = 2.09 m, so filled; at 3 m it is not.
        for (d, filled) in [(2.0f32, true), (3.0, false)] {
            let mut depth = vec![d; 400];
            for y in 5..15 {
                for x in 5..15 {
                    depth[y * 20 + x] = 0.0;
                }
            }
            assert_eq!(fill(&depth, None)[10 * 20 + 10] != Fill::None, filled, "border at {d} m");
        }
    }

    #[test]
    fn a_region_on_the_image_border_stays_unknown() {
        let mut depth = vec![2.0f32; 400];
        depth[0] = 0.0;
        assert!(fill(&depth, None).iter().all(|&f| f == Fill::None));
    }
}

#[cfg(all(test, feature = "scene"))]
mod sparse_tests {
    use super::*;
    use crate::scene::rng::SplitMix64;

    #[test]
    fn the_sparse_fill_lists_each_filled_pixel_once_as_the_dense_fill_has_it() {
        let mut rng = SplitMix64::new(0x686f_6c65);
        let (mut free, mut robot_fills) = (0, 0);
        for case in 0..30 {
            let (w, h) = (8 + rng.below(40), 8 + rng.below(30));
            let intrinsics = Intrinsics {
                fx: 80.0,
                fy: 80.0,
                cx: w as f64 / 2.0,
                cy: h as f64 / 2.0,
                width: w as u32,
                height: h as u32,
            };
            // Dropouts and small black spots on a surface, a robot over part of the image.
            let mut depth: Vec<f32> = (0..w * h).map(|_| rng.range(1.0, 3.0) as f32).collect();
            for _ in 0..rng.below(12) {
                let (x, y, s) = (rng.below(w), rng.below(h), 1 + rng.below(3));
                for yy in y..(y + s).min(h) {
                    for xx in x..(x + s).min(w) {
                        depth[yy * w + xx] = 0.0;
                    }
                }
            }
            // The robot's depth where it is measured (and under its dropouts): holes in it may
            // take the robot.
            let robot: Vec<f32> = (0..w * h)
                .map(|i| if i % w < w / 2 { if depth[i] > 0.0 { depth[i] } else { 2.0 } } else { 0.0 })
                .collect();
            let input = HoleInput {
                depth: &depth,
                robot: (case % 2 == 0).then_some(robot.as_slice()),
                intrinsics: &intrinsics,
                noise: &DepthNoise::default(),
                tolerance: &RobotTolerance::default(),
                detection_capability: 0.05,
                d_max: 0.5,
            };
            let dense = hole_fill(&input, &mut HoleScratch::default());
            let mut scratch = HoleScratch::default();
            let sparse = hole_fill_sparse(&input, &mut scratch).to_vec();
            let mut pixels: Vec<u32> = sparse.iter().map(|&(i, _)| i).collect();
            pixels.sort_unstable();
            pixels.dedup();
            assert_eq!(pixels.len(), sparse.len(), "case {case}: a pixel listed twice");
            for &(i, value) in &sparse {
                assert_ne!(value, Fill::None, "case {case}: pixel {i}");
                assert_eq!(dense[i as usize], value, "case {case}: pixel {i}");
                free += matches!(value, Fill::Free(_)) as usize;
                robot_fills += (value == Fill::Robot) as usize;
            }
            assert_eq!(dense.iter().filter(|&&f| f != Fill::None).count(), sparse.len(), "case {case}");
        }
        assert!(
            free > 0 && robot_fills > 0,
            "the cases must fill with free depth ({free}) and the robot ({robot_fills})"
        );
    }
}
