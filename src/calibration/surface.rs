//! What the registration matches: each camera's surface as local planes, the principal's to
//! match against, the secondary's as its samples (fitted points and normals).
//!
//! Only surface pixels take part ([`PixelKind::Surface`]): invalid pixels have no depth, and
//! robot pixels (`|measured − robot depth| ≤ tolerance`, the rig's `[robot]` table) move with the
//! robot, which the cameras may not see at the same instant.

use glam::{DMat3, DVec3};

use crate::camera::{Camera, Pose};
use crate::frame::CameraFrame;
use crate::frame::evidence::{PixelKind, pixel_kind};
use crate::rig::RobotTolerance;

/// Standard deviation (metres) of a depth measurement at depth `z` (metres):
/// `σ(z) = sqrt((k z²)² + floor²)`, the structured-light axial noise `k z²` (see
/// [`crate::scene::NoiseModel`]) and a floor for quantization and model error.
pub fn depth_sigma(z: f64, per_m2: f64, floor_m: f64) -> f64 {
    let axial = per_m2 * z * z;
    (axial * axial + floor_m * floor_m).sqrt()
}

/// Whether each pixel of a camera's frame is a surface that is not the robot.
pub fn surface_mask(frame: &CameraFrame, tolerance: &RobotTolerance) -> Vec<bool> {
    let robot = frame.robot.as_ref().map(|r| r.metres.as_slice());
    frame
        .depth
        .metres
        .iter()
        .enumerate()
        .map(|(i, &m)| pixel_kind(m, robot.map_or(0.0, |r| r[i]), tolerance) == PixelKind::Surface)
        .collect()
}

/// The plane fitted to a camera's surface around one pixel, in that camera's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalPlane {
    /// Where the plane meets the pixel's ray (metres).
    pub point: DVec3,
    /// Unit normal, facing the camera (`normal · point < 0`).
    pub normal: DVec3,
    /// Standard deviation of `point` along the ray (metres), from the fit.
    pub sigma: f64,
    /// Covariance of the normal (radians², in the plane), from the fit.
    pub normal_covariance: DMat3,
}

/// Per pixel of a camera, the plane through the surface pixels of the `(2 r + 1)²` window
/// around it, fitted as inverse depth linear in the normalized image coordinates
/// `u = (x − cx) / fx`, `v = (y − cy) / fy`: a plane `n · X = −h` holds the points
/// `X = z (u, v, 1)` with `1/z = −(n_x u + n_y v + n_z) / h`. Ordinary least squares on
/// `w = 1/z = a (u − u₀) + b (v − v₀) + c` is unbiased under noise in depth alone, and
/// homoscedastic for `σ(z) = k z²` (`σ_w = k`), unlike a total-least-squares plane through the
/// points, whose normal tilts toward the ray where depth noise exceeds the window's extent (far,
/// grazing surfaces). The sums come from integral images, O(1) per pixel.
///
/// Next to a depth step the window holds two surfaces and its plane lies between them, leaning
/// the registration where a view's edges carry most of what it says (a camera facing the
/// principal one, across the floor). So each pixel is fitted over the whole window and over
/// its four halves (the rows or columns from the pixel to one side, the pixel's own line
/// included), and the lowest-residual half is used where the whole window's mean square
/// residual exceeds [`STEP_RMS_RATIO`] times that half's, or where the whole window yields no
/// plane: the pixel's own side of the step. The normal comes from the chosen window, the point
/// from the same fit over its inner part, each extent `⌈e / 2⌉` (less curvature bias, see
/// below). This is not in the paper (which has no calibration check).
///
/// A plane is kept when the window is at least half surface, its points lie within
/// `2 σ(z) + 2 mm` RMS of it (a window across a depth edge does not) and the camera sees it
/// within 84° of its normal.
pub struct SurfacePlanes {
    pub width: usize,
    pub height: usize,
    /// Row-major, `None` where no plane was kept.
    planes: Vec<Option<LocalPlane>>,
}

/// A window's fit gives way to its best half's when its mean square residual is this many times
/// the half's. On a plane under noise alone the two agree to within sampling (the best of four
/// halves reads a little low), and a step of a few σ is well past it; 1.5 was the first value
/// tried, on the tuning cells (seeds 0-20), and kept.
const STEP_RMS_RATIO: f64 = 1.5;

/// The channels summed: count, `u, v, w`, `uu, uv, vv, uw, vw, ww` (`w = 1/z`).
const CHANNELS: usize = 10;

impl SurfacePlanes {
    pub fn new(camera: &Camera, depth: &[f32], mask: &[bool], window_px: usize, per_m2: f64, floor_m: f64) -> Self {
        let i = &camera.intrinsics;
        let (width, height) = (i.width as usize, i.height as usize);
        let stride = width + 1;
        let uv = |x: usize, y: usize| ((x as f64 - i.cx) / i.fx, (y as f64 - i.cy) / i.fy);
        let mut integral = vec![[0.0f64; CHANNELS]; stride * (height + 1)];
        for y in 0..height {
            let mut row = [0.0f64; CHANNELS];
            for x in 0..width {
                let idx = y * width + x;
                if mask[idx] {
                    let (u, v) = uv(x, y);
                    let w = 1.0 / depth[idx] as f64;
                    let values = [1.0, u, v, w, u * u, u * v, v * v, u * w, v * w, w * w];
                    for (r, value) in row.iter_mut().zip(values) {
                        *r += value;
                    }
                }
                let above = integral[y * stride + x + 1];
                integral[(y + 1) * stride + x + 1] = std::array::from_fn(|c| above[c] + row[c]);
            }
        }
        let r = window_px;
        let planes = (0..width * height)
            .map(|idx| {
                if !mask[idx] {
                    return None;
                }
                let (x, y) = (idx % width, idx / width);
                // The sums over the window reaching `(left, right, up, down)` pixels from the pixel.
                let sums = |(l, rt, u, d): (usize, usize, usize, usize)| -> ([f64; CHANNELS], usize) {
                    let (x0, x1) = (x.saturating_sub(l), (x + rt + 1).min(width));
                    let (y0, y1) = (y.saturating_sub(u), (y + d + 1).min(height));
                    let at = |xx: usize, yy: usize| &integral[yy * stride + xx];
                    let (a, b, c, dd) = (at(x1, y1), at(x0, y1), at(x1, y0), at(x0, y0));
                    (std::array::from_fn(|k| a[k] - b[k] - c[k] + dd[k]), (l + rt + 1) * (u + d + 1))
                };
                // A window's plane and RMS residual (metres), with the window.
                let fit = |extent: (usize, usize, usize, usize)| {
                    let (s, window) = sums(extent);
                    fit_plane(&s, window, uv(x, y), per_m2, floor_m).map(|(plane, rms)| (plane, rms, extent))
                };
                let shrink = |(l, rt, u, d): (usize, usize, usize, usize)| {
                    let inner = |e: usize| e.div_ceil(2);
                    (inner(l), inner(rt), inner(u), inner(d))
                };
                // The whole window, or the half of it on the pixel's own side of a depth step: a
                // window across a step fits a plane between the two surfaces.
                let halves = [(r, 0, r, r), (0, r, r, r), (r, r, r, 0), (r, r, 0, r)];
                let best_half = halves.into_iter().filter_map(&fit).min_by(|a, b| a.1.total_cmp(&b.1));
                let (mut plane, _, extent) = match (fit((r, r, r, r)), best_half) {
                    (Some(whole), Some(half)) if whole.1 * whole.1 > STEP_RMS_RATIO * half.1 * half.1 => half,
                    (Some(whole), _) => whole,
                    (None, half) => half?,
                };
                // The point from the inner window: on a curved surface a plane's offset at the
                // centre is off by about h² / (6 R) for a window of half-width h.
                let (near, ..) = fit(shrink(extent))?;
                plane.point = near.point;
                plane.sigma = near.sigma;
                Some(plane)
            })
            .collect();
        SurfacePlanes { width, height, planes }
    }

    /// The plane at pixel `(x, y)`, if one was kept.
    pub fn plane(&self, x: usize, y: usize) -> Option<&LocalPlane> {
        self.planes[y * self.width + x].as_ref()
    }
}

/// The plane of a window's sums `s` (see [`CHANNELS`]) out of `window` pixels, at the pixel with
/// normalized coordinates `(u0, v0)`.
fn fit_plane(
    s: &[f64; CHANNELS],
    window: usize,
    (u0, v0): (f64, f64),
    per_m2: f64,
    floor_m: f64,
) -> Option<(LocalPlane, f64)> {
    let n = s[0];
    if 2.0 * n < window as f64 || n < 6.0 {
        return None;
    }
    // Sums over the centred coordinates du = u − u0, dv = v − v0.
    let (su, sv) = (s[1] - n * u0, s[2] - n * v0);
    let suu = s[4] - 2.0 * u0 * s[1] + n * u0 * u0;
    let suv = s[5] - u0 * s[2] - v0 * s[1] + n * u0 * v0;
    let svv = s[6] - 2.0 * v0 * s[2] + n * v0 * v0;
    let (suw, svw) = (s[7] - u0 * s[3], s[8] - v0 * s[3]);
    let normal_matrix = DMat3::from_cols(DVec3::new(suu, suv, su), DVec3::new(suv, svv, sv), DVec3::new(su, sv, n));
    if !(normal_matrix.determinant().abs() > 1e-30) {
        return None;
    }
    let inverse = normal_matrix.inverse();
    let rhs = DVec3::new(suw, svw, s[3]);
    let theta = inverse * rhs;
    let (a, b, c) = (theta.x, theta.y, theta.z);
    if !(c > 0.0) {
        return None;
    }
    let z0 = 1.0 / c;
    let point = DVec3::new(u0, v0, 1.0) * z0;
    // (a, b, c − a u0 − b v0) is −n / h: the plane's coefficients in u, v.
    let coefficients = DVec3::new(a, b, c - a * u0 - b * v0);
    let length = coefficients.length();
    let normal = -coefficients / length;
    let sigma_z = depth_sigma(z0, per_m2, floor_m);
    let rms_m = ((s[9] - theta.dot(rhs)).max(0.0) / n).sqrt() * z0 * z0;
    let facing = -normal.dot(point.normalize());
    if !(rms_m <= 2.0 * sigma_z + 0.002 && facing > 0.1 && normal.is_finite()) {
        return None;
    }
    // Cov(θ) = σ_w² M⁻¹ with σ_w = σ(z) / z²; the coefficients are T θ, T = (1 0 0; 0 1 0; −u0 −v0 1).
    let sigma_w = sigma_z / (z0 * z0);
    let t = DMat3::from_cols(DVec3::new(1.0, 0.0, -u0), DVec3::new(0.0, 1.0, -v0), DVec3::Z);
    let covariance = t * inverse * t.transpose() * (sigma_w * sigma_w);
    let in_plane = DMat3::IDENTITY - DMat3::from_cols(normal * normal.x, normal * normal.y, normal * normal.z);
    // The normal is −T θ / |T θ|: dn = −(I − n nᵀ) T dθ / |T θ|.
    let normal_covariance = in_plane * covariance * in_plane * (1.0 / (length * length));
    let plane = LocalPlane { point, normal, sigma: z0 * z0 * sigma_w * inverse.z_axis.z.sqrt(), normal_covariance };
    Some((plane, rms_m))
}

/// A secondary camera's surface pixel as a point in the principal camera frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Where the rig's poses put its own camera's fitted plane point (metres, principal frame).
    pub point: DVec3,
    /// The normal of its own camera's plane there (principal camera frame).
    pub normal: DVec3,
    /// Standard deviation of its depth (metres).
    pub sigma: f64,
}

/// Every `stride`-th surface pixel of `camera` in both directions that has a plane in `planes`
/// (its own camera's): the plane's point on the pixel's ray (eq. 3 at the fitted depth), mapped
/// by `principal_from_camera`. Its standard deviation stays that of one measurement, although
/// the fit averages several: neighbouring samples share their windows, so their errors are not
/// independent.
pub fn samples(
    camera: &Camera,
    planes: &SurfacePlanes,
    principal_from_camera: &Pose,
    stride: usize,
    per_m2: f64,
    floor_m: f64,
) -> Vec<Sample> {
    let i = &camera.intrinsics;
    let width = i.width as usize;
    let mut out = Vec::new();
    for y in (0..i.height as usize).step_by(stride.max(1)) {
        for x in (0..width).step_by(stride.max(1)) {
            let Some(plane) = planes.plane(x, y) else { continue };
            out.push(Sample {
                // The fitted point, not the measured one: a noisy point projected into the
                // principal image lands on the principal surface's plane at a shifted pixel, and
                // on curved surfaces (people) that lands a few tenths of a millimetre outside on
                // average, which the weakest direction of the pose amplified to centimetres.
                point: principal_from_camera.transform_point(plane.point),
                normal: principal_from_camera.rotation * plane.normal,
                // From the fitted depth: a weight from the measured one would favour the samples
                // the noise moved nearer, biasing the fit toward the camera by about 4 σ² / z.
                sigma: depth_sigma(plane.point.z, per_m2, floor_m),
            });
        }
    }
    out
}

// The random scene needs the seeded generator, which comes with the scenes.
#[cfg(all(test, feature = "scene"))]
mod tests {
    use super::*;
    use crate::camera::Intrinsics;
    use crate::scene::rng::SplitMix64;

    /// Two parallel planes meeting at a step across the image (vertical or horizontal, random
    /// tilt and depth, a step of 4-8 σ): the pixels on either side of the step keep planes whose
    /// points lie on their own surface, not between the two, and the pixels a window away are
    /// within the fit's noise. Single pixels at a step of a few σ can still take the other side
    /// (a half across the step fits about as well as theirs), so the step's pixels are judged
    /// by their median.
    #[test]
    fn a_pixel_next_to_a_depth_step_gets_its_own_surface() {
        let intrinsics = Intrinsics { fx: 70.0, fy: 70.0, cx: 39.5, cy: 29.5, width: 80, height: 60 };
        let camera = Camera { name: "step".into(), intrinsics, depth_scale: 1e-3, world_from_camera: Pose::IDENTITY };
        let (per_m2, floor_m, window_px) = (5e-4, 1e-3, 5);
        let (width, height) = (80usize, 60usize);
        for seed in 0..8u64 {
            let mut rng = SplitMix64::new(0x5e9_0000 + seed);
            let vertical = seed % 2 == 0;
            let tilt = DVec3::new(rng.range(-0.6, 0.6), rng.range(-0.6, 0.6), 0.0);
            let normal = (tilt - DVec3::Z).normalize();
            let near_m = rng.range(1.5, 3.0);
            let step_m = rng.range(4.0, 8.0) * depth_sigma(near_m, per_m2, 0.0);
            let edge = if vertical { 40 } else { 30 };
            // `n · X = −h`; the far side is `step_m` further along the normal.
            let offset = |x: usize, y: usize| {
                let beyond = if vertical { x >= edge } else { y >= edge };
                near_m + if beyond { step_m } else { 0.0 }
            };
            let truth = |x: usize, y: usize| {
                let ray = DVec3::new((x as f64 - 39.5) / 70.0, (y as f64 - 29.5) / 70.0, 1.0);
                -offset(x, y) / normal.dot(ray)
            };
            let depth: Vec<f32> = (0..width * height)
                .map(|i| {
                    let z = truth(i % width, i / width);
                    (z + depth_sigma(z, per_m2, 0.0) * rng.normal()) as f32
                })
                .collect();
            let planes = SurfacePlanes::new(&camera, &depth, &vec![true; width * height], window_px, per_m2, floor_m);
            // Relative errors of the pixels on either side of the step, and of those within a
            // window of it.
            let (mut adjacent, mut near, mut lost) = (Vec::new(), Vec::new(), 0);
            for y in window_px..height - window_px {
                for x in window_px..width - window_px {
                    let along = if vertical { x } else { y };
                    let from_step = if along < edge { edge - 1 - along } else { along - edge };
                    let Some(p) = planes.plane(x, y) else {
                        lost += usize::from(from_step == 0);
                        continue;
                    };
                    let error = p.point.z - truth(x, y);
                    match from_step {
                        0 => adjacent.push(error.abs() / step_m),
                        f if f < window_px => near.push(error.abs() / step_m),
                        _ => assert!(
                            error.abs() <= 4.0 * p.sigma + 5e-4,
                            "seed {seed}, pixel ({x}, {y}), away from the step: point {:.1} mm off (σ {:.2} mm)",
                            error * 1e3,
                            p.sigma * 1e3
                        ),
                    }
                }
            }
            let median = |v: &mut Vec<f64>| {
                v.sort_by(f64::total_cmp);
                v[v.len() / 2]
            };
            let (at, next) = (median(&mut adjacent), median(&mut near));
            eprintln!(
                "seed {seed}: step {:.1} mm, median error at it {at:.3} step, within a window {next:.3}, {lost} lost",
                step_m * 1e3
            );
            // A window across the step puts these points about half the step off (0.45-0.53 on
            // these seeds with the whole window alone); the halves 0.04-0.09.
            assert!(at <= 0.2, "seed {seed}: points at the step {at:.2} of the step off (median)");
            assert!(next <= 0.15, "seed {seed}: points within a window of the step {next:.2} of the step off (median)");
            assert!(lost * 10 <= adjacent.len() + lost, "seed {seed}: {lost} pixels at the step lost their plane");
        }
    }
}
