//! The spectral radius `ρ(W) = max |λ_i(W)|` of a square matrix by power iteration.
//!
//! Iterates `v_{k+1} = W v_k / ‖W v_k‖` from a seeded random start and returns the geometric
//! mean of the growth factors `‖W v_k‖` over [`AVERAGED`] iterations after [`BURN_IN`].
//! For a non-symmetric `W` the dominant eigenvalue may be a complex pair (or `±ρ`), so the
//! direction `v_k` never settles and a single ratio `‖W v‖ / ‖v‖` oscillates; the geometric mean
//! still converges to `ρ`, since `‖W^k v‖^{1/k} → ρ` for any start with a component along the
//! dominant eigenspace (true with probability 1 for a random start). Convergence is governed by
//! the gap between the largest and the next eigenvalue magnitudes; with a small gap the estimate
//! is slightly low. Accuracy on matrices with known spectra is tested to 1e-3 relative.
#![forbid(unsafe_code)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Iterations discarded before averaging.
pub const BURN_IN: usize = 500;
/// Iterations whose growth factors are averaged (geometrically).
pub const AVERAGED: usize = 1500;

/// The spectral radius of the `n × n` matrix applied by `matvec(v, out)` (`out ← W v`).
/// Returns 0 when the iteration reaches the zero vector (e.g. a nilpotent matrix).
pub fn spectral_radius(n: usize, seed: u64, mut matvec: impl FnMut(&[f64], &mut [f64])) -> f64 {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut v: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut w = vec![0.0; n];
    normalise(&mut v);
    let mut log_sum = 0.0;
    for k in 0..BURN_IN + AVERAGED {
        matvec(&v, &mut w);
        let norm = normalise(&mut w);
        if norm == 0.0 || !norm.is_finite() {
            return 0.0;
        }
        if k >= BURN_IN {
            log_sum += norm.ln();
        }
        std::mem::swap(&mut v, &mut w);
    }
    (log_sum / AVERAGED as f64).exp()
}

/// Scales `v` to unit Euclidean norm and returns its previous norm (0 leaves `v` unchanged).
fn normalise(v: &mut [f64]) -> f64 {
    let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    if norm > 0.0 {
        v.iter_mut().for_each(|x| *x /= norm);
    }
    norm
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::seq::SliceRandom;

    fn dense_matvec(a: &[f64], n: usize) -> impl FnMut(&[f64], &mut [f64]) + '_ {
        move |v, out| {
            for (i, o) in out.iter_mut().enumerate() {
                *o = (0..n).map(|j| a[i * n + j] * v[j]).sum();
            }
        }
    }

    /// Conjugates `a` by a random permutation: same spectrum, no visible block structure.
    fn permute(a: &[f64], n: usize, seed: u64) -> Vec<f64> {
        let mut p: Vec<usize> = (0..n).collect();
        p.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
        let mut out = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                out[p[i] * n + p[j]] = a[i * n + j];
            }
        }
        out
    }

    #[test]
    fn dominant_complex_pair_of_rotation_blocks() {
        // 2x2 blocks r [[cos θ, −sin θ], [sin θ, cos θ]]: eigenvalues r e^{±iθ}. Largest r = 1.2.
        let n = 20;
        let mut a = vec![0.0; n * n];
        for b in 0..n / 2 {
            let r = 0.3 + 0.1 * b as f64;
            let th = 0.7 + 0.37 * b as f64;
            let (i, j) = (2 * b, 2 * b + 1);
            a[i * n + i] = r * th.cos();
            a[i * n + j] = -r * th.sin();
            a[j * n + i] = r * th.sin();
            a[j * n + j] = r * th.cos();
        }
        let a = permute(&a, n, 3);
        let rho = spectral_radius(n, 1, dense_matvec(&a, n));
        assert!((rho - 1.2).abs() < 1.2e-3, "rho {rho}");
    }

    #[test]
    fn non_normal_triangular_matrix_with_negative_dominant_eigenvalue() {
        let n = 30;
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            a[i * n + i] = if i == 7 {
                -2.0
            } else {
                1.6 * (i as f64 / n as f64) - 0.8
            };
            for j in i + 1..n {
                a[i * n + j] = rng.random_range(-1.0..1.0);
            }
        }
        let a = permute(&a, n, 8);
        let rho = spectral_radius(n, 2, dense_matvec(&a, n));
        assert!((rho - 2.0).abs() < 2e-3, "rho {rho}");
    }

    #[test]
    fn opposite_real_eigenvalues_and_nilpotent_matrices() {
        let a = [0.0, 1.0, 4.0, 0.0]; // eigenvalues ±2
        assert!((spectral_radius(2, 0, dense_matvec(&a, 2)) - 2.0).abs() < 1e-9);
        let nil = [0.0, 1.0, 0.0, 0.0];
        assert_eq!(spectral_radius(2, 0, dense_matvec(&nil, 2)), 0.0);
    }
}
