//! Kinect-like measurement noise on a depth image, reproducible bit for bit from a `u64` seed.
//!
//! The generator (SplitMix64, [`super::rng`]), the gaussian draw (Box-Muller) and the `ln`, `sin`, `cos` it needs
//! are written here with IEEE-exact `+ - * / sqrt` only, so the noisy images, and the committed
//! assets made from them, do not change with the platform's libm or a dependency's version.

use super::rng::SplitMix64;

/// A structured-light sensor's errors, applied to measured depth (never to the robot image).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoiseModel {
    /// `k` of the axial noise `sigma(z) = k z^2` (metres, with `z` in metres).
    pub sigma_per_m2: f64,
    /// Depth step of the output (metres); `0` keeps the noisy value unrounded.
    pub quantization_m: f64,
    /// Probability that a pixel reads invalid (`0.0`).
    pub dropout: f64,
    /// Number of invalid discs, like the interference spots of two Kinects (Fig. 14).
    pub blobs: usize,
    /// Mean radius of a disc (pixels); each disc's radius is uniform in `[0.5, 1.5)` times this.
    pub blob_radius_px: f64,
}

impl NoiseModel {
    /// A Kinect v1 at VGA: `sigma = 1.5e-3 z^2` m, 1 mm steps, 2 % dropouts, 5 spots of ~10 px.
    pub fn kinect() -> Self {
        NoiseModel { sigma_per_m2: 1.5e-3, quantization_m: 0.001, dropout: 0.02, blobs: 5, blob_radius_px: 10.0 }
    }

    /// Adds the noise to the row-major `depth` image (metres, `0.0` = invalid) in place:
    /// `z' = round((z + sigma(z) n) / q) q` with `n ~ N(0, 1)`, then dropouts and discs set to
    /// `0.0`. A value that the noise pushes to `z' <= 0` reads invalid. Every pixel draws the same
    /// number of random values whether valid or not, so a pixel's noise depends only on the seed
    /// and its index.
    pub fn apply(&self, depth: &mut [f32], width: usize, height: usize, seed: u64) {
        assert_eq!(depth.len(), width * height, "depth image is not width x height");
        let mut rng = SplitMix64::new(seed);
        for z in depth.iter_mut() {
            let n = rng.normal();
            let drop = rng.uniform() < self.dropout;
            if *z <= 0.0 || !z.is_finite() || drop {
                *z = 0.0;
                continue;
            }
            let z0 = *z as f64;
            let mut noisy = z0 + self.sigma_per_m2 * z0 * z0 * n;
            if self.quantization_m > 0.0 {
                noisy = (noisy / self.quantization_m).round() * self.quantization_m;
            }
            *z = if noisy > 0.0 { noisy as f32 } else { 0.0 };
        }
        for _ in 0..self.blobs {
            let cx = rng.uniform() * width as f64;
            let cy = rng.uniform() * height as f64;
            let r = self.blob_radius_px * (0.5 + rng.uniform());
            let (x0, x1) = ((cx - r).floor().max(0.0) as usize, ((cx + r).ceil().max(0.0) as usize).min(width));
            let (y0, y1) = ((cy - r).floor().max(0.0) as usize, ((cy + r).ceil().max(0.0) as usize).min(height));
            for y in y0..y1 {
                for x in x0..x1 {
                    let (dx, dy) = (x as f64 - cx, y as f64 - cy);
                    if dx * dx + dy * dy <= r * r {
                        depth[y * width + x] = 0.0;
                    }
                }
            }
        }
    }
}

/// Natural logarithm of a positive normal `x`: `x = m 2^e` with `m in [sqrt(1/2), sqrt(2))`, and
/// `ln m = 2 atanh(s) = 2 (s + s^3/3 + s^5/5 + ...)` with `s = (m - 1) / (m + 1)`, `|s| < 0.172`,
/// so 12 terms reach `s^25 / 25 < 1e-20`.
pub(crate) fn ln(x: f64) -> f64 {
    debug_assert!(x > 0.0 && x.is_normal());
    let bits = x.to_bits();
    let mut e = ((bits >> 52) & 0x7ff) as i64 - 1023;
    let mut m = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000);
    if m > std::f64::consts::SQRT_2 {
        m *= 0.5;
        e += 1;
    }
    let s = (m - 1.0) / (m + 1.0);
    let s2 = s * s;
    let mut term = s;
    let mut sum = 0.0;
    for k in 0..12 {
        sum += term / (2 * k + 1) as f64;
        term *= s2;
    }
    2.0 * sum + e as f64 * std::f64::consts::LN_2
}

/// `(sin 2 pi u, cos 2 pi u)` for `u in [0, 1)`: the quadrant `floor(4 u)` by symmetry, and Taylor
/// series on `theta in [0, pi/2)`, where 14 terms bring the remainder below `1e-20`.
pub(crate) fn sin_cos_turns(u: f64) -> (f64, f64) {
    let quarter = (u * 4.0).floor();
    let theta = (u * 4.0 - quarter) * std::f64::consts::FRAC_PI_2;
    let t2 = theta * theta;
    let (mut s, mut c) = (0.0, 0.0);
    let (mut ts, mut tc) = (theta, 1.0);
    for k in 0..14 {
        s += ts;
        c += tc;
        let n = (2 * k + 2) as f64;
        ts *= -t2 / (n * (n + 1.0));
        tc *= -t2 / ((n - 1.0) * n);
    }
    match quarter as u8 & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn own_ln_and_trig_match_std() {
        for i in 1..2000 {
            let x = i as f64 / 1999.0;
            assert!((ln(x) - x.ln()).abs() < 4e-16 * x.ln().abs().max(1.0), "ln({x})");
            let u = (i - 1) as f64 / 1999.0;
            let (s, c) = sin_cos_turns(u);
            let a = u * std::f64::consts::TAU;
            assert!((s - a.sin()).abs() < 1e-15 && (c - a.cos()).abs() < 1e-15, "sin_cos({u})");
        }
    }

    #[test]
    fn splitmix64_matches_reference() {
        // The first outputs of Vigna's splitmix64.c seeded with 0.
        let mut r = SplitMix64::new(0);
        assert_eq!(r.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(r.next_u64(), 0x6E78_9E6A_A1B9_65F4);
        assert_eq!(r.next_u64(), 0x06C4_5D18_8009_454F);
    }

    #[test]
    fn normal_has_unit_variance() {
        let mut r = SplitMix64::new(7);
        let n = 200_000;
        let v: Vec<f64> = (0..n).map(|_| r.normal()).collect();
        let mean = v.iter().sum::<f64>() / n as f64;
        let var = v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.01, "variance {var}");
    }
}
