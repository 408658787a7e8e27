//! The calibration check: does each secondary camera see the surfaces where the principal camera
//! sees them?
//!
//! Every valid pixel `(x, y)` of secondary camera `k` with depth `d` (metres) is lifted to its
//! world point `P = world_from_k · K_k⁻¹ (x d, y d, d)` (eq. 3, then the pose), projected into the
//! principal camera (eqs. 1-2) and kept in the principal pixel `pixel_index(p_x), pixel_index(p_y)`
//! that holds it (pixel centres at integers, errata item 7), the nearest depth winning when several
//! land in one pixel. Where the principal pixel and the reprojection both hold a surface, the
//! residual is `principal depth − reprojected depth` (metres).
//!
//! In a calibrated rig the residuals are depth noise, except where the cameras see different
//! surfaces: where the secondary camera sees a surface the principal camera sees something in
//! front of (an occlusion: a large negative residual), and at depth edges. With cameras 120°
//! apart, as in the bundled rig, that is a quarter of the compared pixels, so neither single
//! pixels nor the share of pixels beyond the noise threshold `|r| > absolute + per_metre2 · z²`
//! can tell a good rig from a bad one (both are reported, for display). The verdict judges a
//! statistic that occlusions and noise leave near zero and a pose error does not: the image is cut
//! into blocks of [`BLOCK`]² pixels, each block with enough comparisons gives its median residual
//! (noise averaged out), and the median over blocks of its magnitude (occluded blocks a minority)
//! must stay within [`CalibrationOptions::max_block_median_m`]. On the bundled scene that is
//! 1.5 mm noise-free and 7.7 mm with the bundled noise for the true rig, and 32 mm or more with
//! the secondary camera turned by 2° about any of its axes or moved by 5 cm along one.

use crate::camera::pixel_index;
use crate::frame::Frame;
use crate::rig::Rig;

/// Gates of the check. The defaults pass the bundled rig on its own frames, noisy or not, and
/// fail it with the secondary camera's pose off by 2° or 5 cm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CalibrationOptions {
    /// Constant part of the per-pixel threshold (metres).
    pub threshold_m: f64,
    /// Depth-dependent part of the per-pixel threshold (metres per metre², times `z²`).
    pub threshold_per_m2: f64,
    /// The largest median, over blocks of [`BLOCK`]² pixels, of the magnitude of each block's
    /// median residual, for a passed check (metres).
    pub max_block_median_m: f64,
    /// Fewer compared pixels than this and the check cannot say.
    pub min_compared: usize,
    /// Fewer blocks than this (each with a quarter of its pixels compared) and the check cannot say.
    pub min_blocks: usize,
}

impl Default for CalibrationOptions {
    fn default() -> Self {
        CalibrationOptions {
            threshold_m: 0.02,
            threshold_per_m2: 4.5e-3,
            max_block_median_m: 0.015,
            min_compared: 2000,
            min_blocks: 50,
        }
    }
}

/// The outcome of the check for one secondary camera.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    Passed,
    Failed,
    /// Too few pixels seen by both cameras to judge.
    Inconclusive,
}

/// The check of one secondary camera against the principal one.
#[derive(Clone, Debug, PartialEq)]
pub struct SecondaryCheck {
    /// Index of the camera in the rig.
    pub camera: usize,
    pub name: String,
    /// Principal image size (pixels).
    pub width: u32,
    pub height: u32,
    /// Per principal pixel, row-major: principal depth minus reprojected depth (metres); NaN where
    /// no comparison was made.
    pub residual: Vec<f32>,
    /// Pixels compared (finite entries of `residual`).
    pub compared: usize,
    /// Median of `|residual|` over the compared pixels (metres); NaN when none.
    pub median_abs_m: f64,
    /// Share (0 to 1) of compared pixels beyond the threshold, occlusions included; NaN when none.
    pub share_beyond: f64,
    /// Blocks of [`BLOCK`]² pixels with at least a quarter of their pixels compared.
    pub blocks: usize,
    /// Median over those blocks of `|block's median residual|` (metres): what the verdict judges.
    pub block_median_abs_m: f64,
    pub verdict: Verdict,
    /// The verdict in a sentence, with the numbers behind it.
    pub message: String,
}

/// The check of every secondary camera.
#[derive(Clone, Debug, PartialEq)]
pub struct CalibrationReport {
    pub checks: Vec<SecondaryCheck>,
    pub options: CalibrationOptions,
}

impl CalibrationReport {
    /// Whether every secondary camera passed (a rig without secondary cameras passes).
    pub fn passed(&self) -> bool {
        self.checks.iter().all(|c| c.verdict == Verdict::Passed)
    }

    /// The whole rig's verdict in a sentence.
    pub fn summary(&self) -> String {
        if self.checks.is_empty() {
            return "Nothing to check: the rig has no secondary camera.".into();
        }
        let failed: Vec<&str> =
            self.checks.iter().filter(|c| c.verdict != Verdict::Passed).map(|c| c.name.as_str()).collect();
        if failed.is_empty() {
            "Calibration check passed: every secondary camera sees the surfaces where the principal camera does.".into()
        } else {
            format!("Calibration check failed for {}: recalibrate before trusting the gray area.", failed.join(", "))
        }
    }
}

/// Reprojects secondary camera `k`'s valid pixels into the principal image: per principal pixel,
/// the nearest reprojected depth (metres, principal `z`), `inf` where none lands.
pub fn reproject_into_principal(rig: &Rig, frame: &Frame, k: usize) -> Vec<f32> {
    let principal = rig.principal();
    let pi = principal.intrinsics;
    let (pw, ph) = (pi.width as i64, pi.height as i64);
    let mut nearest = vec![f32::INFINITY; pi.pixel_count()];
    let secondary = &rig.cameras[k];
    let si = secondary.intrinsics;
    let principal_from_secondary = principal.world_from_camera.inverse().compose(&secondary.world_from_camera);
    let depth = &frame.cameras[k].depth;
    for y in 0..si.height {
        for x in 0..si.width {
            let d = depth.at(x, y);
            if !(d > 0.0) {
                continue;
            }
            let p_secondary =
                si.camera_from_depth_point(crate::camera::DepthPoint { px: x as f64, py: y as f64, d: d as f64 });
            let p_principal = principal_from_secondary.transform_point(p_secondary);
            if !(p_principal.z > 0.0) {
                continue;
            }
            let q = pi.depth_point_from_camera(p_principal);
            let (gx, gy) = (pixel_index(q.px), pixel_index(q.py));
            if gx < 0 || gy < 0 || gx >= pw || gy >= ph {
                continue;
            }
            let slot = &mut nearest[(gy * pw + gx) as usize];
            *slot = slot.min(q.d as f32);
        }
    }
    nearest
}

/// Checks every secondary camera of `rig` against the principal one on `frame`.
pub fn check_calibration(rig: &Rig, frame: &Frame, options: &CalibrationOptions) -> CalibrationReport {
    let checks = (1..rig.cameras.len()).map(|k| check_secondary(rig, frame, k, options)).collect();
    CalibrationReport { checks, options: *options }
}

/// Checks secondary camera `k` (rig index, not 0) against the principal one.
pub fn check_secondary(rig: &Rig, frame: &Frame, k: usize, options: &CalibrationOptions) -> SecondaryCheck {
    let pi = rig.principal().intrinsics;
    let principal = &frame.cameras[0].depth.metres;
    let reprojected = reproject_into_principal(rig, frame, k);
    let mut residual = vec![f32::NAN; pi.pixel_count()];
    let mut magnitudes = Vec::new();
    let mut beyond = 0usize;
    for (i, (&z, &r)) in principal.iter().zip(&reprojected).enumerate() {
        if !(z > 0.0 && r.is_finite()) {
            continue;
        }
        let v = z - r;
        residual[i] = v;
        let a = v.abs() as f64;
        magnitudes.push(a);
        let z = z as f64;
        if a > options.threshold_m + options.threshold_per_m2 * z * z {
            beyond += 1;
        }
    }
    let compared = magnitudes.len();
    let median_abs_m = median(&mut magnitudes);
    let share_beyond = if compared == 0 { f64::NAN } else { beyond as f64 / compared as f64 };
    let mut block_medians = block_median_magnitudes(&residual, pi.width as usize, pi.height as usize);
    let blocks = block_medians.len();
    let block_median_abs_m = median(&mut block_medians);
    let name = rig.cameras[k].name.clone();
    let numbers = format!(
        "median |residual| {:.1} mm over {compared} pixels, {:.1} % beyond the noise threshold (occlusions included); \
         over {blocks} blocks of {BLOCK}×{BLOCK} pixels the median |block median| is {:.1} mm (passes up to {:.1} mm)",
        median_abs_m * 1e3,
        share_beyond * 100.0,
        block_median_abs_m * 1e3,
        options.max_block_median_m * 1e3
    );
    let (verdict, message) = if compared < options.min_compared || blocks < options.min_blocks {
        (
            Verdict::Inconclusive,
            format!(
                "Cannot check `{name}`: only {compared} pixels in {blocks} blocks seen by both cameras \
                 (at least {} pixels and {} blocks needed).",
                options.min_compared, options.min_blocks
            ),
        )
    } else if block_median_abs_m <= options.max_block_median_m {
        (Verdict::Passed, format!("`{name}` agrees with the principal camera: {numbers}."))
    } else {
        (Verdict::Failed, format!("`{name}` disagrees with the principal camera, its pose is likely off: {numbers}."))
    };
    SecondaryCheck {
        camera: k,
        name,
        width: pi.width,
        height: pi.height,
        residual,
        compared,
        median_abs_m,
        share_beyond,
        blocks,
        block_median_abs_m,
        verdict,
        message,
    }
}

/// Side of the blocks whose median residuals the verdict judges (pixels).
pub const BLOCK: usize = 8;

/// Per `BLOCK × BLOCK` block of the residual image with at least a quarter of its pixels
/// compared, the magnitude of the block's median residual (metres).
fn block_median_magnitudes(residual: &[f32], width: usize, height: usize) -> Vec<f64> {
    let mut medians = Vec::new();
    let mut values = Vec::with_capacity(BLOCK * BLOCK);
    for by in (0..height).step_by(BLOCK) {
        for bx in (0..width).step_by(BLOCK) {
            values.clear();
            for y in by..(by + BLOCK).min(height) {
                values.extend(
                    residual[y * width..][bx..(bx + BLOCK).min(width)]
                        .iter()
                        .filter(|r| r.is_finite())
                        .map(|&r| r as f64),
                );
            }
            if 4 * values.len() >= BLOCK * BLOCK {
                medians.push(median(&mut values).abs());
            }
        }
    }
    medians
}

/// The median (the upper one of an even count); NaN when empty. Reorders `values`.
fn median(values: &mut [f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mid = values.len() / 2;
    *values.select_nth_unstable_by(mid, f64::total_cmp).1
}
