//! Eigen-decomposition of small symmetric matrices (3×3 plane fits, the 6×6 normal matrix of the
//! registration) by cyclic Jacobi rotations.
//!
//! Written here rather than taken from a linear-algebra crate: the registration needs one
//! symmetric decomposition of at most 6×6, and Jacobi's method is short, unconditionally stable
//! and accurate to the last bits on the small eigenvalues that decide observability, which a
//! Cholesky solve would not report.

/// Eigenvalues and unit eigenvectors of the symmetric matrix `a`: `a = V diag(values) Vᵀ`, with
/// `vectors[i][k]` the `i`-th component of the eigenvector of `values[k]`, values ascending.
pub fn symmetric_eigen<const N: usize>(mut a: [[f64; N]; N]) -> ([f64; N], [[f64; N]; N]) {
    let mut v = [[0.0; N]; N];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    let scale: f64 = a.iter().flatten().map(|x| x * x).sum::<f64>().sqrt();
    // Jacobi converges quadratically; 50 sweeps are never reached for N <= 6.
    for _ in 0..50 {
        let off: f64 = (0..N).flat_map(|p| (p + 1..N).map(move |q| (p, q))).map(|(p, q)| a[p][q] * a[p][q]).sum();
        if !(off.sqrt() > 1e-15 * scale) {
            break;
        }
        for p in 0..N {
            for q in p + 1..N {
                if a[p][q] == 0.0 {
                    continue;
                }
                // The rotation by φ in the (p, q) plane with t = tan φ the smaller root of
                // t² + 2θ t - 1 = 0, θ = (a_qq - a_pp) / (2 a_pq), zeroes a_pq.
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for row in a.iter_mut() {
                    let (kp, kq) = (row[p], row[q]);
                    row[p] = c * kp - s * kq;
                    row[q] = s * kp + c * kq;
                }
                let (row_p, row_q) = (a[p], a[q]);
                a[p] = std::array::from_fn(|k| c * row_p[k] - s * row_q[k]);
                a[q] = std::array::from_fn(|k| s * row_p[k] + c * row_q[k]);
                for row in v.iter_mut() {
                    let (kp, kq) = (row[p], row[q]);
                    row[p] = c * kp - s * kq;
                    row[q] = s * kp + c * kq;
                }
            }
        }
    }
    let mut order: [usize; N] = std::array::from_fn(|i| i);
    order.sort_by(|&i, &j| a[i][i].total_cmp(&a[j][j]));
    let values = std::array::from_fn(|k| a[order[k]][order[k]]);
    let vectors = std::array::from_fn(|i| std::array::from_fn(|k| v[i][order[k]]));
    (values, vectors)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reconstructs_a_symmetric_matrix() {
        // A fixed symmetric matrix with one tiny eigenvalue (an almost unobservable direction).
        let b: [[f64; 6]; 6] = std::array::from_fn(|i| std::array::from_fn(|j| ((i * 7 + j * 3) % 5) as f64 - 2.0));
        let mut a = [[0.0; 6]; 6];
        for i in 0..6 {
            for j in 0..6 {
                a[i][j] = (0..6).map(|k| b[i][k] * b[j][k]).sum::<f64>() + if i == j { 1e-9 } else { 0.0 };
            }
        }
        let (values, vectors) = symmetric_eigen(a);
        assert!(values.windows(2).all(|w| w[0] <= w[1]), "{values:?}");
        for i in 0..6 {
            for j in 0..6 {
                let back: f64 = (0..6).map(|k| vectors[i][k] * values[k] * vectors[j][k]).sum();
                assert!((back - a[i][j]).abs() < 1e-10, "({i}, {j}): {back} vs {}", a[i][j]);
                let dot: f64 = (0..6).map(|k| vectors[k][i] * vectors[k][j]).sum();
                assert!((dot - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
    }
}
