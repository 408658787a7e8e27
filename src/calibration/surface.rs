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
/// The normal comes from the `(2 r + 1)²` window, the point from the same fit over the inner
/// window of half-width `⌈r / 2⌉` (less curvature bias, see below).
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
                let sums = |r: usize| -> [f64; CHANNELS] {
                    let (x0, x1) = (x.saturating_sub(r), (x + r + 1).min(width));
                    let (y0, y1) = (y.saturating_sub(r), (y + r + 1).min(height));
                    let at = |xx: usize, yy: usize| &integral[yy * stride + xx];
                    let (a, b, c, d) = (at(x1, y1), at(x0, y1), at(x1, y0), at(x0, y0));
                    std::array::from_fn(|k| a[k] - b[k] - c[k] + d[k])
                };
                let mut plane = fit_plane(&sums(r), (2 * r + 1) * (2 * r + 1), uv(x, y), per_m2, floor_m)?;
                // The point from the inner window: on a curved surface a plane's offset at the
                // centre is off by about h² / (6 R) for a window of half-width h.
                let inner = r.div_ceil(2);
                let near = fit_plane(&sums(inner), (2 * inner + 1) * (2 * inner + 1), uv(x, y), per_m2, floor_m)?;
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
) -> Option<LocalPlane> {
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
    Some(LocalPlane { point, normal, sigma: z0 * z0 * sigma_w * inverse.z_axis.z.sqrt(), normal_covariance })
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
