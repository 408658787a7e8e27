//! Lens distortion as OpenCV and ROS `CameraInfo` define it, on normalized image coordinates.
//!
//! Frame: a camera's optical frame. A camera-frame point `(X, Y, Z)`, `Z > 0`, has the *ideal*
//! normalized coordinates `(x, y) = (X / Z, Y / Z)` (dimensionless, `z = 1` plane); the lens moves
//! it to the *distorted* normalized coordinates `(x_d, y_d)`, which the camera matrix takes to
//! pixels: `u = fx x_d + cx`, `v = fy y_d + cy`. [`Distortion::distort`] is that map, exactly as
//! `cv::projectPoints` (`plumb_bob`, `rational_polynomial`) and `cv::fisheye::projectPoints` /
//! `cv::fisheye::distortPoints` (`equidistant`) compute it; [`Distortion::undistort`] inverts it
//! by Newton's method.
//!
//! Only the part of the ideal plane where the model is one-to-one is used: polynomial models fold
//! back beyond some radius (`k1 < 0` makes `r_d(r)` peak and fall), and a point there would be
//! mistaken for one nearer the centre. [`Distortion::domain`] is that part, found once when the
//! model is built; `undistort` answers only inside it.

use glam::{DMat2, DVec2};

/// A lens model by its ROS `CameraInfo.distortion_model` name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DistortionModel {
    /// `plumb_bob`: `D = [k1, k2, p1, p2, k3]`, Brown-Conrady radial and tangential.
    PlumbBob,
    /// `rational_polynomial`: `D = [k1, k2, p1, p2, k3, k4, k5, k6]`, radial as a ratio.
    RationalPolynomial,
    /// `equidistant`: `D = [k1, k2, k3, k4]`, OpenCV's fisheye model.
    Equidistant,
}

impl DistortionModel {
    pub const ALL: [DistortionModel; 3] =
        [DistortionModel::PlumbBob, DistortionModel::RationalPolynomial, DistortionModel::Equidistant];

    /// The ROS `distortion_model` string.
    pub fn name(self) -> &'static str {
        match self {
            DistortionModel::PlumbBob => "plumb_bob",
            DistortionModel::RationalPolynomial => "rational_polynomial",
            DistortionModel::Equidistant => "equidistant",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.name() == name)
    }

    /// The coefficients' names in `D` order (ROS and OpenCV agree).
    pub fn coefficient_names(self) -> &'static [&'static str] {
        match self {
            DistortionModel::PlumbBob => &["k1", "k2", "p1", "p2", "k3"],
            DistortionModel::RationalPolynomial => &["k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"],
            DistortionModel::Equidistant => &["k1", "k2", "k3", "k4"],
        }
    }
}

/// Why a model cannot be built from the coefficients given.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DistortionError {
    #[error("`{model}` takes {} coefficients [{}], got {got}", .names.len(), .names.join(", "))]
    CoefficientCount { model: &'static str, names: &'static [&'static str], got: usize },
    #[error("coefficient {name} must be finite, got {value}")]
    NonFinite { name: &'static str, value: f64 },
}

/// A lens model with its coefficients and the part of the ideal plane where it is one-to-one.
#[derive(Clone, Debug, PartialEq)]
pub struct Distortion {
    model: DistortionModel,
    /// As given, in `D` order.
    coefficients: Vec<f64>,
    domain: Domain,
}

/// Where a model is one-to-one: ideal points with radius `r = |(x, y)|` below `max_radius`.
/// For `equidistant` that is the incidence angle `theta = atan r` below `max_theta` (radians),
/// and `max_radius = tan(max_theta)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Domain {
    pub max_radius: f64,
    pub max_theta: f64,
}

/// Ideal radii scanned for the fold of the polynomial models: up to `r = 20` (87° off axis), in
/// steps small against any radial polynomial's features there.
const SCAN_RADIUS: f64 = 20.0;
const SCAN_STEPS: usize = 200_000;
/// `undistort` accepts a solution whose distortion is this close to the point given (normalized
/// units; 1e-6 px at a focal length of 1e5 px).
const RESIDUAL: f64 = 1e-11;

impl Distortion {
    /// The model with coefficients in ROS `D` order; checks their count and that they are finite,
    /// and finds the [`Domain`].
    pub fn new(model: DistortionModel, coefficients: &[f64]) -> Result<Self, DistortionError> {
        let names = model.coefficient_names();
        if coefficients.len() != names.len() {
            return Err(DistortionError::CoefficientCount { model: model.name(), names, got: coefficients.len() });
        }
        if let Some((name, &value)) = names.iter().zip(coefficients).find(|(_, v)| !v.is_finite()) {
            return Err(DistortionError::NonFinite { name, value });
        }
        let mut d = Distortion {
            model,
            coefficients: coefficients.to_vec(),
            domain: Domain { max_radius: f64::INFINITY, max_theta: std::f64::consts::FRAC_PI_2 },
        };
        d.domain = d.find_domain();
        Ok(d)
    }

    pub fn model(&self) -> DistortionModel {
        self.model
    }

    /// The coefficients in ROS `D` order.
    pub fn coefficients(&self) -> &[f64] {
        &self.coefficients
    }

    pub fn domain(&self) -> Domain {
        self.domain
    }

    /// `[k1, k2, p1, p2, k3, k4, k5, k6]`, OpenCV's layout, zeros where the model has none.
    fn polynomial(&self) -> [f64; 8] {
        let mut k = [0.0; 8];
        k[..self.coefficients.len()].copy_from_slice(&self.coefficients);
        k
    }

    /// Ideal → distorted normalized coordinates, as OpenCV computes them.
    ///
    /// `plumb_bob` and `rational_polynomial` (`cv::projectPoints`), with `r² = x² + y²`:
    /// `x_d = x c + 2 p1 x y + p2 (r² + 2 x²)`, `y_d = y c + p1 (r² + 2 y²) + 2 p2 x y`,
    /// `c = (1 + k1 r² + k2 r⁴ + k3 r⁶) / (1 + k4 r² + k5 r⁴ + k6 r⁶)`.
    ///
    /// `equidistant` (`cv::fisheye`), with `r = |(x, y)|`, `theta = atan r`:
    /// `theta_d = theta (1 + k1 theta² + k2 theta⁴ + k3 theta⁶ + k4 theta⁸)`,
    /// `(x_d, y_d) = (theta_d / r) (x, y)` (`(x, y)` itself for `r <= 1e-8`).
    pub fn distort(&self, ideal: DVec2) -> DVec2 {
        match self.model {
            DistortionModel::Equidistant => {
                let r = ideal.length();
                let theta_d = self.theta_d(r.atan());
                // OpenCV's guard against 0/0 at the centre.
                let cdist = if r > 1e-8 { theta_d / r } else { 1.0 };
                ideal * cdist
            }
            _ => {
                let k = self.polynomial();
                let (x, y) = (ideal.x, ideal.y);
                let r2 = x * x + y * y;
                let r4 = r2 * r2;
                let r6 = r4 * r2;
                let (a1, a2, a3) = (2.0 * x * y, r2 + 2.0 * x * x, r2 + 2.0 * y * y);
                let cdist = 1.0 + k[0] * r2 + k[1] * r4 + k[4] * r6;
                let icdist2 = 1.0 / (1.0 + k[5] * r2 + k[6] * r4 + k[7] * r6);
                DVec2::new(x * cdist * icdist2 + k[2] * a1 + k[3] * a2, y * cdist * icdist2 + k[2] * a3 + k[3] * a1)
            }
        }
    }

    /// Distorted → ideal normalized coordinates: the `p` in the [`Domain`] with
    /// `|distort(p) - distorted| <= 1e-11`, or `None` where there is none (the point lies beyond
    /// the fold, or behind the camera for a fisheye, or Newton did not converge).
    pub fn undistort(&self, distorted: DVec2) -> Option<DVec2> {
        if !distorted.is_finite() {
            return None;
        }
        let ideal = match self.model {
            DistortionModel::Equidistant => self.undistort_equidistant(distorted)?,
            _ => self.undistort_polynomial(distorted)?,
        };
        let ok = ideal.length() < self.domain.max_radius
            && (self.distort(ideal) - distorted).length() <= RESIDUAL
            && self.jacobian(ideal).determinant() > 0.0;
        ok.then_some(ideal)
    }

    /// `theta_d(theta)` of the equidistant model.
    fn theta_d(&self, theta: f64) -> f64 {
        let k = &self.coefficients;
        let t2 = theta * theta;
        theta * (1.0 + t2 * (k[0] + t2 * (k[1] + t2 * (k[2] + t2 * k[3]))))
    }

    fn theta_d_slope(&self, theta: f64) -> f64 {
        let k = &self.coefficients;
        let t2 = theta * theta;
        1.0 + t2 * (3.0 * k[0] + t2 * (5.0 * k[1] + t2 * (7.0 * k[2] + t2 * 9.0 * k[3])))
    }

    /// Solves `theta_d(theta) = |distorted|` on `[0, max_theta)`, where `theta_d` rises
    /// (Newton inside a shrinking bracket), then scales the point to `r = tan theta`.
    fn undistort_equidistant(&self, distorted: DVec2) -> Option<DVec2> {
        let r_d = distorted.length();
        if r_d <= 1e-8 {
            return Some(distorted);
        }
        let (mut lo, mut hi) = (0.0, self.domain.max_theta);
        if !(r_d < self.theta_d(hi)) {
            return None;
        }
        let mut theta = r_d.min(hi * 0.5);
        for _ in 0..100 {
            let f = self.theta_d(theta) - r_d;
            let step = f / self.theta_d_slope(theta);
            if step.abs() <= 1e-16 * theta {
                break;
            }
            if f > 0.0 {
                hi = theta;
            } else {
                lo = theta;
            }
            let next = theta - step;
            theta = if next > lo && next < hi { next } else { 0.5 * (lo + hi) };
            if hi - lo <= 1e-16 * hi {
                break;
            }
        }
        Some(distorted * (theta.tan() / r_d))
    }

    /// Newton's method on `distort(p) = distorted` from `p = distorted`, each step halved until
    /// it stays inside the domain.
    fn undistort_polynomial(&self, distorted: DVec2) -> Option<DVec2> {
        let mut p = distorted;
        if !(p.length() < self.domain.max_radius) {
            p *= 0.5 * self.domain.max_radius / p.length();
        }
        for _ in 0..100 {
            let residual = distorted - self.distort(p);
            let j = self.jacobian(p);
            let det = j.determinant();
            if !(det.abs() > 1e-300) {
                return None;
            }
            let mut step = j.inverse() * residual;
            if !step.is_finite() {
                return None;
            }
            while !((p + step).length() < self.domain.max_radius) {
                step *= 0.5;
                if step.length() < 1e-300 {
                    return None;
                }
            }
            p += step;
            // Newton converges quadratically: a step at rounding level ends it.
            if step.length() <= 1e-15 * p.length().max(1.0) {
                break;
            }
        }
        Some(p)
    }

    /// `d distort / d ideal` at `ideal`: columns are the derivatives along `x` and `y`.
    pub fn jacobian(&self, ideal: DVec2) -> DMat2 {
        match self.model {
            DistortionModel::Equidistant => {
                let r = ideal.length();
                if r <= 1e-8 {
                    return DMat2::IDENTITY;
                }
                // (x_d, y_d) = g(r) (x, y) / r with g = theta_d(atan r):
                // J = (g / r) I + (g' - g / r) (x, y)(x, y)^T / r².
                let theta = r.atan();
                let g = self.theta_d(theta);
                let g_slope = self.theta_d_slope(theta) / (1.0 + r * r);
                let s = g / r;
                let n = ideal / r;
                DMat2::from_diagonal(DVec2::splat(s)) + DMat2::from_cols(n * n.x, n * n.y) * (g_slope - s)
            }
            _ => {
                let k = self.polynomial();
                let (x, y) = (ideal.x, ideal.y);
                let r2 = x * x + y * y;
                let num = 1.0 + r2 * (k[0] + r2 * (k[1] + r2 * k[4]));
                let den = 1.0 + r2 * (k[5] + r2 * (k[6] + r2 * k[7]));
                let num_slope = k[0] + r2 * (2.0 * k[1] + r2 * 3.0 * k[4]);
                let den_slope = k[5] + r2 * (2.0 * k[6] + r2 * 3.0 * k[7]);
                let c = num / den;
                // dc / d(r²)
                let c_slope = (num_slope * den - num * den_slope) / (den * den);
                let (p1, p2) = (k[2], k[3]);
                let dxdx = c + 2.0 * x * x * c_slope + 2.0 * p1 * y + 6.0 * p2 * x;
                let dxdy = 2.0 * x * y * c_slope + 2.0 * p1 * x + 2.0 * p2 * y;
                let dydx = 2.0 * x * y * c_slope + 2.0 * p1 * x + 2.0 * p2 * y;
                let dydy = c + 2.0 * y * y * c_slope + 6.0 * p1 * y + 2.0 * p2 * x;
                DMat2::from_cols(DVec2::new(dxdx, dydx), DVec2::new(dxdy, dydy))
            }
        }
    }

    /// The largest radius (or angle) from the centre up to which the radial part rises: the
    /// first step of a fine scan where it stops rising, or the rational model's denominator
    /// reaches 0.
    fn find_domain(&self) -> Domain {
        match self.model {
            DistortionModel::Equidistant => {
                // theta_d must rise on [0, max_theta); theta = pi/2 is the camera's side plane.
                let end = std::f64::consts::FRAC_PI_2;
                let steps = SCAN_STEPS;
                let mut max_theta = end;
                let mut previous = 0.0;
                for n in 1..=steps {
                    let theta = end * n as f64 / steps as f64;
                    let t = self.theta_d(theta);
                    if !(t > previous && self.theta_d_slope(theta) > 0.0) {
                        max_theta = end * (n - 1) as f64 / steps as f64;
                        break;
                    }
                    previous = t;
                }
                Domain { max_radius: max_theta.tan(), max_theta }
            }
            _ => {
                let k = self.polynomial();
                let radial = |r: f64| {
                    let r2 = r * r;
                    let den = 1.0 + r2 * (k[5] + r2 * (k[6] + r2 * k[7]));
                    (r * (1.0 + r2 * (k[0] + r2 * (k[1] + r2 * k[4]))) / den, den)
                };
                let mut max_radius = SCAN_RADIUS;
                let mut previous = 0.0;
                for n in 1..=SCAN_STEPS {
                    let r = SCAN_RADIUS * n as f64 / SCAN_STEPS as f64;
                    let (g, den) = radial(r);
                    if !(g > previous && den > 0.0) {
                        max_radius = SCAN_RADIUS * (n - 1) as f64 / SCAN_STEPS as f64;
                        break;
                    }
                    previous = g;
                }
                Domain { max_radius, max_theta: max_radius.atan() }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobian_matches_central_differences() {
        let models = [
            Distortion::new(DistortionModel::PlumbBob, &[-0.28, 0.07, 0.0012, -0.0007, -0.008]).unwrap(),
            Distortion::new(
                DistortionModel::RationalPolynomial,
                &[0.42, -0.09, 0.0011, -0.0013, 0.004, 0.78, 0.05, 0.012],
            )
            .unwrap(),
            Distortion::new(DistortionModel::Equidistant, &[-0.013, 0.045, -0.05, 0.02]).unwrap(),
        ];
        let h = 1e-6;
        for d in &models {
            for p in [DVec2::new(0.3, -0.2), DVec2::new(-0.5, 0.4), DVec2::new(0.01, 0.02)] {
                let j = d.jacobian(p);
                let dx = (d.distort(p + DVec2::X * h) - d.distort(p - DVec2::X * h)) / (2.0 * h);
                let dy = (d.distort(p + DVec2::Y * h) - d.distort(p - DVec2::Y * h)) / (2.0 * h);
                assert!(
                    (j.x_axis - dx).length() < 1e-8 && (j.y_axis - dy).length() < 1e-8,
                    "{:?} at {p}: {j:?} vs {dx} {dy}",
                    d.model
                );
            }
        }
    }

    #[test]
    fn barrel_domain_ends_at_the_fold() {
        // r_d = r (1 + k1 r²) peaks at r = sqrt(-1 / (3 k1)).
        let d = Distortion::new(DistortionModel::PlumbBob, &[-0.5, 0.0, 0.0, 0.0, 0.0]).unwrap();
        let fold = (1.0f64 / 1.5).sqrt();
        assert!((d.domain().max_radius - fold).abs() < 2e-4, "{:?}", d.domain());
        // Beyond the peak's height there is no ideal point.
        let peak = fold * (1.0 - 0.5 * fold * fold);
        assert_eq!(d.undistort(DVec2::new(peak * 1.001, 0.0)), None);
        assert!(d.undistort(DVec2::new(peak * 0.99, 0.0)).is_some());
    }
}
