//! Weighted ridge regression of one-hot class targets, solved in closed form by Cholesky.
//!
//! For feature rows `φ_i ∈ R^d` (f32, accumulated chunk by chunk so memory stays bounded),
//! labels `y_i` and weights `w_i`, [`RidgeAccumulator::solve`] minimises
//! ```text
//! (1 / Σ_i w_i) Σ_i w_i ‖Wᵀ φ_i − e_{y_i}‖² + λ Σ_{k penalised} ‖W_k‖²
//! ```
//! over `W` (d × 3) by solving `(G / Σw + λ P) W = R / Σw` with `G = Σ_i w_i φ_i φ_iᵀ`,
//! `R = Σ_i w_i φ_i e_{y_i}ᵀ` and `P` the diagonal that marks penalised features (a bias column is
//! usually left unpenalised). Dividing by `Σw` makes `λ` independent of the number of samples.
//! Each chunk's Gram matrix is one f32 GEMM (at most a few hundred rows, so its rounding stays
//! small) added into an f64 accumulator; the d × d solve is in f64.
#![forbid(unsafe_code)]

use crate::numeric::{MatMut, MatRef, gemm};
use spikelane_datasets::window::N_CLASSES;

/// Why a ridge problem could not be solved.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RidgeError {
    #[error("ridge regression needs samples with positive total weight (got {0})")]
    NoWeight(f64),
    #[error("ridge penalty must be finite and non-negative, got {0}")]
    BadLambda(f64),
    #[error("ridge system is not positive definite (pivot {pivot} is {value:e}); increase lambda")]
    NotPositiveDefinite { pivot: usize, value: f64 },
}

/// A lower-triangular Cholesky factor `L` of a symmetric positive-definite `A = L Lᵀ`.
#[derive(Debug, Clone)]
pub struct Cholesky {
    n: usize,
    /// Row-major n × n; entries above the diagonal are zero.
    l: Vec<f64>,
}

impl Cholesky {
    /// Factors the n × n row-major symmetric matrix `a` (only its lower triangle is read).
    pub fn factor(a: &[f64], n: usize) -> Result<Self, RidgeError> {
        assert_eq!(a.len(), n * n, "Cholesky: matrix length");
        let mut l = vec![0.0; n * n];
        for j in 0..n {
            let row_j = &l[j * n..j * n + j];
            let diag = a[j * n + j] - row_j.iter().map(|v| v * v).sum::<f64>();
            if !diag.is_finite() || diag <= 0.0 {
                return Err(RidgeError::NotPositiveDefinite {
                    pivot: j,
                    value: diag,
                });
            }
            let d = diag.sqrt();
            l[j * n + j] = d;
            for i in j + 1..n {
                let (upper, lower) = l.split_at_mut(i * n);
                let dot: f64 = lower[..j]
                    .iter()
                    .zip(&upper[j * n..j * n + j])
                    .map(|(p, q)| p * q)
                    .sum();
                lower[j] = (a[i * n + j] - dot) / d;
            }
        }
        Ok(Cholesky { n, l })
    }

    /// The factor `L`, row-major.
    pub fn lower(&self) -> &[f64] {
        &self.l
    }

    /// Overwrites the n × m row-major right-hand sides `b` with `A⁻¹ b`
    /// (forward substitution with `L`, then back substitution with `Lᵀ`).
    pub fn solve_in_place(&self, b: &mut [f64], m: usize) {
        let n = self.n;
        assert_eq!(b.len(), n * m, "Cholesky: right-hand side length");
        for c in 0..m {
            for i in 0..n {
                let s: f64 = (0..i).map(|k| self.l[i * n + k] * b[k * m + c]).sum();
                b[i * m + c] = (b[i * m + c] - s) / self.l[i * n + i];
            }
            for i in (0..n).rev() {
                let s: f64 = (i + 1..n).map(|k| self.l[k * n + i] * b[k * m + c]).sum();
                b[i * m + c] = (b[i * m + c] - s) / self.l[i * n + i];
            }
        }
    }
}

/// Accumulates `G`, `R` and `Σw` over chunks of samples, then solves the ridge problem.
#[derive(Debug, Clone)]
pub struct RidgeAccumulator {
    d: usize,
    gram: Vec<f64>,
    rhs: Vec<f64>,
    total_weight: f64,
    scaled: Vec<f32>,
    chunk_gram: Vec<f32>,
}

impl RidgeAccumulator {
    /// An empty problem over `d` features.
    pub fn new(d: usize) -> Self {
        RidgeAccumulator {
            d,
            gram: vec![0.0; d * d],
            rhs: vec![0.0; d * N_CLASSES],
            total_weight: 0.0,
            scaled: Vec::new(),
            chunk_gram: vec![0.0; d * d],
        }
    }

    /// Adds the samples `feats` (`n × d`, row-major) with labels `y` and optional weights.
    pub fn add(&mut self, feats: &[f32], y: &[u8], weight: Option<&[f32]>) {
        let (d, n) = (self.d, y.len());
        assert_eq!(feats.len(), n * d, "ridge: feature length");
        let w_of = |i: usize| weight.map_or(1.0f32, |w| w[i]);
        self.scaled.clear();
        for (i, row) in feats.chunks_exact(d).enumerate() {
            let s = w_of(i).sqrt();
            self.scaled.extend(row.iter().map(|v| v * s));
            let label = usize::from(y[i]);
            assert!(label < N_CLASSES, "label {label} out of range");
            let wi = f64::from(w_of(i));
            self.total_weight += wi;
            for (k, v) in row.iter().enumerate() {
                self.rhs[k * N_CLASSES + label] += wi * f64::from(*v);
            }
        }
        gemm(
            d,
            n,
            d,
            1.0,
            MatRef::transposed(&self.scaled, d),
            MatRef::rows(&self.scaled, d),
            0.0,
            MatMut::rows(&mut self.chunk_gram, d),
        );
        for (acc, &v) in self.gram.iter_mut().zip(&self.chunk_gram) {
            *acc += f64::from(v);
        }
    }

    /// The minimiser `W` (d × 3, row-major) for penalty `lambda` on every feature whose
    /// `penalised[k]` is true.
    pub fn solve(&self, lambda: f64, penalised: &[bool]) -> Result<Vec<f64>, RidgeError> {
        let d = self.d;
        assert_eq!(penalised.len(), d, "ridge: penalty mask length");
        if !lambda.is_finite() || lambda < 0.0 {
            return Err(RidgeError::BadLambda(lambda));
        }
        if self.total_weight.is_nan() || self.total_weight <= 0.0 {
            return Err(RidgeError::NoWeight(self.total_weight));
        }
        let inv = 1.0 / self.total_weight;
        let mut a: Vec<f64> = self.gram.iter().map(|v| v * inv).collect();
        for (k, &p) in penalised.iter().enumerate() {
            if p {
                a[k * d + k] += lambda;
            }
        }
        let mut w: Vec<f64> = self.rhs.iter().map(|v| v * inv).collect();
        Cholesky::factor(&a, d)?.solve_in_place(&mut w, N_CLASSES);
        Ok(w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random(n: usize, seed: u64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n).map(|_| rng.random_range(-1.0..1.0)).collect()
    }

    #[test]
    fn cholesky_reconstructs_and_solves_a_spd_matrix() {
        let n = 40;
        let b = random(n * n, 1);
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                a[i * n + j] = (0..n).map(|k| b[k * n + i] * b[k * n + j]).sum::<f64>()
                    + if i == j { 0.5 } else { 0.0 };
            }
        }
        let ch = Cholesky::factor(&a, n).unwrap();
        let l = ch.lower();
        for i in 0..n {
            for j in 0..n {
                let llt: f64 = (0..n).map(|k| l[i * n + k] * l[j * n + k]).sum();
                assert!((llt - a[i * n + j]).abs() < 1e-10);
                if j > i {
                    assert_eq!(l[i * n + j], 0.0);
                }
            }
        }
        let x_true = random(n * 2, 2);
        let mut rhs = vec![0.0; n * 2];
        for i in 0..n {
            for c in 0..2 {
                rhs[i * 2 + c] = (0..n).map(|k| a[i * n + k] * x_true[k * 2 + c]).sum();
            }
        }
        ch.solve_in_place(&mut rhs, 2);
        for (x, t) in rhs.iter().zip(&x_true) {
            assert!((x - t).abs() < 1e-8);
        }
    }

    #[test]
    fn cholesky_rejects_indefinite_matrices() {
        let a = [1.0, 2.0, 2.0, 1.0]; // eigenvalues 3 and −1
        assert!(matches!(
            Cholesky::factor(&a, 2),
            Err(RidgeError::NotPositiveDefinite { pivot: 1, .. })
        ));
        assert!(matches!(
            Cholesky::factor(&[f64::NAN], 1),
            Err(RidgeError::NotPositiveDefinite { pivot: 0, .. })
        ));
    }

    #[test]
    fn solution_satisfies_the_normal_equations_computed_naively() {
        let (n, d) = (700, 6);
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let feats: Vec<f32> = (0..n * d)
            .map(|i| {
                if i % d == d - 1 {
                    1.0
                } else {
                    rng.random_range(-1.0..1.0)
                }
            })
            .collect();
        let y: Vec<u8> = (0..n).map(|_| rng.random_range(0..3u8)).collect();
        let w: Vec<f32> = (0..n).map(|_| rng.random_range(0.1..2.0)).collect();
        let mut acc = RidgeAccumulator::new(d);
        acc.add(&feats[..300 * d], &y[..300], Some(&w[..300]));
        acc.add(&feats[300 * d..], &y[300..], Some(&w[300..]));
        let lambda = 0.05;
        let mut penalised = vec![true; d];
        penalised[d - 1] = false;
        let sol = acc.solve(lambda, &penalised).unwrap();
        let total: f64 = w.iter().map(|&v| f64::from(v)).sum();
        for k in 0..d {
            for c in 0..3 {
                let mut lhs = 0.0;
                let mut rhs = 0.0;
                for i in 0..n {
                    let wi = f64::from(w[i]);
                    let phi_k = f64::from(feats[i * d + k]);
                    let pred: f64 = (0..d)
                        .map(|q| f64::from(feats[i * d + q]) * sol[q * 3 + c])
                        .sum();
                    lhs += wi * phi_k * pred;
                    rhs += wi * phi_k * if usize::from(y[i]) == c { 1.0 } else { 0.0 };
                }
                lhs = lhs / total
                    + if penalised[k] {
                        lambda * sol[k * 3 + c]
                    } else {
                        0.0
                    };
                assert!(
                    (lhs - rhs / total).abs() < 1e-6,
                    "k {k} c {c}: {lhs} vs {}",
                    rhs / total
                );
            }
        }
    }

    #[test]
    fn bad_problems_are_reported() {
        let acc = RidgeAccumulator::new(2);
        assert_eq!(
            acc.solve(1.0, &[true, true]),
            Err(RidgeError::NoWeight(0.0))
        );
        let mut acc = RidgeAccumulator::new(2);
        acc.add(&[1.0, 1.0], &[0], None);
        assert!(matches!(
            acc.solve(-1.0, &[true, true]),
            Err(RidgeError::BadLambda(_))
        ));
        // Two identical columns and no penalty: singular.
        assert!(matches!(
            acc.solve(0.0, &[false, false]),
            Err(RidgeError::NotPositiveDefinite { .. })
        ));
        assert!(acc.solve(1e-3, &[true, true]).is_ok());
    }
}
