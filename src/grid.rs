//! The depth grid (Sec. III): cells along the principal camera's pixel rays.
//!
//! Cell `(gx, gy, gd)` is principal pixel `(gx, gy)` between the depths `near(gd)` and
//! `far(gd)` (metres, principal-camera `z`). Eq. (4) gives `gd = r(d)`.

/// How depth is cut into cells.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Quantization {
    /// Eq. (4): `r(d) = floor((d - d_min) / delta_d)`.
    Uniform,
    /// The paper's depth-dependent option (Sec. III): cells grow in proportion to depth, as the
    /// sensor's resolution falls. Boundaries `d_min q^k` with `q = 1 + delta_d / d_min`, so the
    /// first cell is `delta_d` deep; `r(d) = floor(ln(d / d_min) / ln q)`.
    Proportional,
}

/// Grid parameters as the rig file gives them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridParams {
    /// Depth of the grid's near plane (metres).
    pub d_min: f64,
    /// Cell depth (metres); the first cell's depth for [`Quantization::Proportional`].
    pub delta_d: f64,
    /// Number of cells along each ray.
    pub cells: u32,
    pub quantization: Quantization,
}

/// The grid's depth boundaries, `cells + 1` increasing values (metres).
#[derive(Clone, Debug, PartialEq)]
pub struct DepthGrid {
    params: GridParams,
    boundaries: Vec<f64>,
    /// `1 / delta_d` (uniform) or `1 / ln q` (proportional), for the closed form of `r(d)`.
    inv_step: f64,
}

impl DepthGrid {
    pub fn new(params: GridParams) -> Self {
        let boundaries = (0..=params.cells).map(|k| boundary(&params, k)).collect();
        let inv_step = match params.quantization {
            Quantization::Uniform => 1.0 / params.delta_d,
            Quantization::Proportional => 1.0 / (1.0 + params.delta_d / params.d_min).ln(),
        };
        DepthGrid { params, boundaries, inv_step }
    }

    pub fn params(&self) -> &GridParams {
        &self.params
    }

    pub fn cells(&self) -> u32 {
        self.params.cells
    }

    pub fn d_min(&self) -> f64 {
        self.boundaries[0]
    }

    /// Far end of the last cell (metres).
    pub fn d_max(&self) -> f64 {
        self.boundaries[self.params.cells as usize]
    }

    /// Near depth of cell `gd` (metres).
    pub fn near(&self, gd: u32) -> f64 {
        self.boundaries[gd as usize]
    }

    /// Far depth of cell `gd` (metres).
    pub fn far(&self, gd: u32) -> f64 {
        self.boundaries[gd as usize + 1]
    }

    /// Eq. (4), `r(d)`: the cell holding depth `d` (metres), `None` outside `[d_min, d_max)`.
    /// The closed form is checked against the stored boundaries so that `near(r(d)) <= d <
    /// far(r(d))` holds exactly.
    pub fn cell_of_depth(&self, d: f64) -> Option<u32> {
        if !(d >= self.d_min() && d < self.d_max()) {
            return None;
        }
        let p = &self.params;
        // Non-negative here, so truncation is the floor of eq. (4).
        let guess = match p.quantization {
            Quantization::Uniform => (d - p.d_min) * self.inv_step,
            Quantization::Proportional => (d / p.d_min).ln() * self.inv_step,
        };
        let mut k = (guess as u32).min(p.cells - 1);
        // The closed form is off by at most one near a boundary; the loops make it exact.
        while k > 0 && d < self.boundaries[k as usize] {
            k -= 1;
        }
        while k + 1 < p.cells && d >= self.boundaries[k as usize + 1] {
            k += 1;
        }
        Some(k)
    }

    /// The cell holding `d`, with depths outside the grid (and NaN) clamped to the first or last
    /// cell. The query's hot path: one correction step, since the closed form is off by at most
    /// one cell, and only next to a boundary.
    #[inline]
    pub fn cell_of_depth_clamped(&self, d: f64) -> u32 {
        let p = &self.params;
        let guess = match p.quantization {
            Quantization::Uniform => (d - p.d_min) * self.inv_step,
            Quantization::Proportional => (d / p.d_min).ln() * self.inv_step,
        };
        // `as` saturates: negative and NaN guesses give 0.
        let k = (guess as u32).min(p.cells - 1);
        if k > 0 && d < self.boundaries[k as usize] {
            k - 1
        } else if k + 1 < p.cells && d >= self.boundaries[k as usize + 1] {
            k + 1
        } else {
            k
        }
    }
}

fn boundary(p: &GridParams, k: u32) -> f64 {
    match p.quantization {
        Quantization::Uniform => p.d_min + k as f64 * p.delta_d,
        Quantization::Proportional => p.d_min * (1.0 + p.delta_d / p.d_min).powi(k as i32),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(quantization: Quantization) -> DepthGrid {
        DepthGrid::new(GridParams { d_min: 0.2882, delta_d: 0.01, cells: 343, quantization })
    }

    #[test]
    fn uniform_matches_eq_4() {
        let g = grid(Quantization::Uniform);
        assert!((g.d_max() - (0.2882 + 3.43)).abs() < 1e-12);
        for i in 0..10_000 {
            let d = 0.2882 + 3.43 * (i as f64 + 0.37) / 10_000.0;
            let k = g.cell_of_depth(d).unwrap();
            assert!(g.near(k) <= d && d < g.far(k));
            assert!((k as f64 - ((d - 0.2882) / 0.01).floor()).abs() <= 1.0);
        }
        assert_eq!(g.cell_of_depth(0.28), None);
        assert_eq!(g.cell_of_depth(g.d_max()), None);
        assert_eq!(g.cell_of_depth(f64::NAN), None);
    }

    #[test]
    fn clamped_lookup_agrees_with_the_exact_one() {
        for q in [Quantization::Uniform, Quantization::Proportional] {
            let g = grid(q);
            for k in 0..g.cells() {
                for d in [g.near(k), g.near(k) + 1e-12, g.far(k) - 1e-12, 0.5 * (g.near(k) + g.far(k))] {
                    if let Some(exact) = g.cell_of_depth(d) {
                        assert_eq!(g.cell_of_depth_clamped(d), exact, "{q:?} {d}");
                    }
                }
            }
            assert_eq!(g.cell_of_depth_clamped(0.0), 0);
            assert_eq!(g.cell_of_depth_clamped(f64::NAN), 0);
            assert_eq!(g.cell_of_depth_clamped(1e9), g.cells() - 1);
        }
    }

    #[test]
    fn proportional_cells_grow_with_depth() {
        let g = grid(Quantization::Proportional);
        assert!((g.far(0) - g.near(0) - 0.01).abs() < 1e-12);
        let ratio = (g.far(100) - g.near(100)) / g.near(100);
        assert!((ratio - 0.01 / 0.2882).abs() < 1e-9);
        for i in 0..10_000 {
            let d = g.d_min() + (g.d_max() - g.d_min()) * (i as f64 + 0.5) / 10_000.0;
            let k = g.cell_of_depth(d).unwrap();
            assert!(g.near(k) <= d && d < g.far(k));
        }
    }
}
