//! The one seeded generator of the project: scenes' noise, the bench's sampled points and the
//! tests' random inputs all draw from it, so a seed names the same numbers everywhere.

use glam::{DMat3, DVec3};

use super::noise::{ln, sin_cos_turns};

/// SplitMix64 (Steele, Lea, Flood 2014): a 64-bit state advanced by a constant and hashed.
#[derive(Clone, Debug)]
pub struct SplitMix64 {
    state: u64,
    /// The second Box-Muller value, kept for the next call.
    spare: Option<f64>,
}

impl SplitMix64 {
    pub fn new(seed: u64) -> Self {
        SplitMix64 { state: seed, spare: None }
    }

    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)` with 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal by Box-Muller: `sqrt(-2 ln u1) (cos 2 pi u2, sin 2 pi u2)` with
    /// `u1 in (0, 1]`, `u2 in [0, 1)`.
    pub fn normal(&mut self) -> f64 {
        if let Some(v) = self.spare.take() {
            return v;
        }
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        let radius = (-2.0 * ln(u1)).sqrt();
        let (s, c) = sin_cos_turns(u2);
        self.spare = Some(radius * s);
        radius * c
    }

    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// Uniform integer in `0..n`.
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    /// A uniformly distributed unit vector.
    /// Uniform in the cube `[lo, hi)³`.
    pub fn vec(&mut self, lo: f64, hi: f64) -> DVec3 {
        DVec3::new(self.range(lo, hi), self.range(lo, hi), self.range(lo, hi))
    }

    pub fn unit_vector(&mut self) -> DVec3 {
        loop {
            let v = DVec3::new(self.range(-1.0, 1.0), self.range(-1.0, 1.0), self.range(-1.0, 1.0));
            let l = v.length();
            if l > 0.1 && l <= 1.0 {
                return v / l;
            }
        }
    }

    /// A uniformly distributed rotation (from a random unit quaternion).
    pub fn rotation(&mut self) -> DMat3 {
        let q = loop {
            let q = glam::DQuat::from_xyzw(
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            );
            let l = q.length();
            if l > 0.1 && l <= 1.0 {
                break q / l;
            }
        };
        DMat3::from_quat(q)
    }
}
