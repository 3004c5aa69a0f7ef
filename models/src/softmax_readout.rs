//! The linear softmax readout shared by the ESN and the LSTM, and its weighted NLL loss.
//!
//! For a feature row `φ_i ∈ R^d`: `z_i = W φ_i + b` (`W` is 3×d row-major, `b` has 3 entries),
//! `p_i = softmax(z_i)`, and the batch loss is `L = Σ_i w_i (−log p_i[y_i]) / Σ_i w_i`
//! (`w_i = 1` without weights). Its gradient is `∂L/∂z_i = w_i (p_i − e_{y_i}) / Σ_j w_j`, then
//! `∂L/∂W = Σ_i (∂L/∂z_i) φ_iᵀ`, `∂L/∂b = Σ_i ∂L/∂z_i` and `∂L/∂φ_i = Wᵀ ∂L/∂z_i`.
//! A batch whose weights sum to zero (or an empty batch) has loss 0 and gradient 0.
#![forbid(unsafe_code)]

use crate::numeric::{MatMut, MatRef, Real, gemm};
use spikelane_datasets::window::N_CLASSES;

/// `z = Φ Wᵀ + b` for the `n × d` features `Φ`; writes `n × 3` logits.
pub fn logits<T: Real>(w: &[T], b: &[T], feats: &[T], d: usize, z: &mut [T]) {
    let n = z.len() / N_CLASSES;
    assert_eq!(w.len(), N_CLASSES * d, "readout weight length");
    assert_eq!(b.len(), N_CLASSES, "readout bias length");
    assert_eq!(feats.len(), n * d, "readout feature length");
    for row in z.chunks_exact_mut(N_CLASSES) {
        row.copy_from_slice(b);
    }
    gemm(
        n,
        d,
        N_CLASSES,
        T::ONE,
        MatRef::rows(feats, d),
        MatRef::transposed(w, d),
        T::ONE,
        MatMut::rows(z, N_CLASSES),
    );
}

/// `Σ_i w_i` (`n` without weights).
pub fn total_weight(n: usize, weight: Option<&[f32]>) -> f64 {
    weight.map_or(n as f64, |w| w.iter().map(|&v| f64::from(v)).sum())
}

/// The contribution `Σ_i w_i (−log p_i[y_i]) / total` of the `n × 3` logits `z` with labels `y`
/// to a batch loss whose weights sum to `total`; overwrites `z` with `∂L/∂z`
/// (`w_i (p_i − e_{y_i}) / total`). With `total == 0` it returns 0 and zeroes `z`.
pub fn nll_backward<T: Real>(z: &mut [T], y: &[u8], weight: Option<&[f32]>, total: f64) -> f64 {
    let n = y.len();
    assert_eq!(z.len(), n * N_CLASSES, "logits length");
    if let Some(w) = weight {
        assert_eq!(w.len(), n, "weights length");
    }
    if total == 0.0 {
        z.fill(T::ZERO);
        return 0.0;
    }
    let mut loss = 0.0f64;
    for (i, row) in z.chunks_exact_mut(N_CLASSES).enumerate() {
        let label = usize::from(y[i]);
        assert!(label < N_CLASSES, "label {label} out of range");
        let m = row.iter().copied().fold(row[0], T::max);
        let sum_exp: f64 = row.iter().map(|&v| (v - m).to_f64().exp()).sum();
        let log_sum = m.to_f64() + sum_exp.ln();
        let wi = weight.map_or(1.0, |w| f64::from(w[i]));
        loss += wi * (log_sum - row[label].to_f64());
        let scale = wi / total;
        for (c, v) in row.iter_mut().enumerate() {
            let p = (v.to_f64() - log_sum).exp();
            let target = if c == label { 1.0 } else { 0.0 };
            *v = T::from_f64(scale * (p - target));
        }
    }
    loss / total
}

/// Back-propagates `∂L/∂z` (`n × 3`): adds to `∂L/∂W` (3×d) and `∂L/∂b` (3), and writes
/// `∂L/∂Φ` (`n × d`) when asked for.
pub fn backward<T: Real>(
    dz: &[T],
    feats: &[T],
    d: usize,
    w: &[T],
    grad_w: &mut [T],
    grad_b: &mut [T],
    dfeats: Option<&mut [T]>,
) {
    let n = dz.len() / N_CLASSES;
    assert_eq!(feats.len(), n * d, "readout feature length");
    assert_eq!(
        grad_w.len(),
        N_CLASSES * d,
        "readout weight-gradient length"
    );
    assert_eq!(grad_b.len(), N_CLASSES, "readout bias-gradient length");
    gemm(
        N_CLASSES,
        n,
        d,
        T::ONE,
        MatRef::transposed(dz, N_CLASSES),
        MatRef::rows(feats, d),
        T::ONE,
        MatMut::rows(grad_w, d),
    );
    for row in dz.chunks_exact(N_CLASSES) {
        for (g, &v) in grad_b.iter_mut().zip(row) {
            *g = *g + v;
        }
    }
    if let Some(df) = dfeats {
        assert_eq!(df.len(), n * d, "feature-gradient length");
        gemm(
            n,
            N_CLASSES,
            d,
            T::ONE,
            MatRef::rows(dz, N_CLASSES),
            MatRef::rows(w, d),
            T::ZERO,
            MatMut::rows(df, d),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numeric::softmax_in_place;

    fn loss_of(w: &[f64], b: &[f64], feats: &[f64], d: usize, y: &[u8], wt: Option<&[f32]>) -> f64 {
        let mut z = vec![0.0; y.len() * 3];
        logits(w, b, feats, d, &mut z);
        nll_backward(&mut z, y, wt, total_weight(y.len(), wt))
    }

    #[test]
    fn hand_computed_loss_and_gradient() {
        // One sample, d = 1, φ = 2, W = [1, 0, −1], b = 0: z = [2, 0, −2], label 0.
        let (w, b, f) = ([1.0, 0.0, -1.0], [0.0; 3], [2.0]);
        let mut z = vec![0.0; 3];
        logits(&w, &b, &f, 1, &mut z);
        assert_eq!(z, vec![2.0, 0.0, -2.0]);
        let lse = (2f64.exp() + 1.0 + (-2f64).exp()).ln();
        let loss = nll_backward(&mut z, &[0], None, 1.0);
        assert!((loss - (lse - 2.0)).abs() < 1e-12);
        let p0 = (2.0 - lse).exp();
        assert!((z[0] - (p0 - 1.0)).abs() < 1e-12);
        let mut probs = vec![2.0, 0.0, -2.0];
        softmax_in_place(&mut probs);
        assert!((probs.iter().sum::<f64>() - 1.0).abs() < 1e-12 && (probs[0] - p0).abs() < 1e-12);
    }

    #[test]
    fn gradient_matches_central_differences() {
        let (n, d) = (7, 4);
        let w: Vec<f64> = (0..3 * d)
            .map(|i| ((i * 37 % 11) as f64 - 5.0) * 0.1)
            .collect();
        let b = vec![0.1, -0.2, 0.05];
        let feats: Vec<f64> = (0..n * d)
            .map(|i| ((i * 13 % 17) as f64 - 8.0) * 0.15)
            .collect();
        let y = [0u8, 1, 2, 2, 1, 0, 1];
        let wt = [1.0f32, 2.0, 0.5, 1.0, 3.0, 0.0, 1.5];
        let mut z = vec![0.0; n * 3];
        logits(&w, &b, &feats, d, &mut z);
        nll_backward(&mut z, &y, Some(&wt), total_weight(n, Some(&wt)));
        let (mut gw, mut gb, mut gf) = (vec![0.0; 3 * d], vec![0.0; 3], vec![0.0; n * d]);
        backward(&z, &feats, d, &w, &mut gw, &mut gb, Some(&mut gf));
        let eps = 1e-6;
        let fd = |f: &dyn Fn(f64) -> f64| (f(eps) - f(-eps)) / (2.0 * eps);
        for k in 0..w.len() {
            let g = fd(&|e| {
                let mut w2 = w.clone();
                w2[k] += e;
                loss_of(&w2, &b, &feats, d, &y, Some(&wt))
            });
            assert!((g - gw[k]).abs() < 1e-8, "W[{k}]: fd {g} vs {}", gw[k]);
        }
        for k in 0..3 {
            let g = fd(&|e| {
                let mut b2 = b.clone();
                b2[k] += e;
                loss_of(&w, &b2, &feats, d, &y, Some(&wt))
            });
            assert!((g - gb[k]).abs() < 1e-8, "b[{k}]");
        }
        for k in 0..feats.len() {
            let g = fd(&|e| {
                let mut f2 = feats.clone();
                f2[k] += e;
                loss_of(&w, &b, &f2, d, &y, Some(&wt))
            });
            assert!((g - gf[k]).abs() < 1e-8, "phi[{k}]");
        }
    }

    #[test]
    fn zero_total_weight_gives_zero_loss_and_gradient() {
        let mut z = vec![1.0f32, 2.0, 3.0];
        assert_eq!(nll_backward(&mut z, &[1], Some(&[0.0]), 0.0), 0.0);
        assert_eq!(z, vec![0.0; 3]);
    }

    #[test]
    fn softmax_is_stable_for_huge_logits() {
        let mut z = vec![1000.0f32, 0.0, -1000.0];
        softmax_in_place(&mut z);
        assert_eq!(z, vec![1.0, 0.0, 0.0]);
        let mut z = vec![1000.0f32, 0.0, -1000.0];
        let loss = nll_backward(&mut z, &[2], None, 1.0);
        assert!((loss - 2000.0).abs() < 1e-3 && loss.is_finite());
    }
}
