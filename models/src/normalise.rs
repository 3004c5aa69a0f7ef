//! Input normalisation (DESIGN §2.2): a z-score per feature, `x' = (x − mean_f) / std_f`,
//! with `mean_f` and `std_f` pooled over every step of every training window (the same
//! statistics at all 12 steps), stored in the model file so that evaluation and streaming apply
//! exactly what training saw.
//!
//! `std_f` is the population standard deviation (divisor n). A feature that is constant over the
//! training split (std below 1e-6) gets `std_f = 1`, so it is centred but not blown up.

use serde::{Deserialize, Serialize};
use spikelane_datasets::{N_FEATURES, Window};

/// Standard deviations below this are replaced by 1.
pub const MIN_STD: f32 = 1e-6;

/// Per-feature mean and standard deviation, in [`spikelane_datasets::FEATURE_NAMES`] order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Normalisation {
    pub mean: [f32; N_FEATURES],
    pub std: [f32; N_FEATURES],
}

impl Normalisation {
    /// The identity (mean 0, std 1).
    pub fn identity() -> Normalisation {
        Normalisation {
            mean: [0.0; N_FEATURES],
            std: [1.0; N_FEATURES],
        }
    }

    /// Statistics of `windows` pooled over steps; `None` when there is no window.
    pub fn fit<'a>(windows: impl IntoIterator<Item = &'a Window>) -> Option<Normalisation> {
        let mut n = 0u64;
        let mut sum = [0f64; N_FEATURES];
        let mut sum_sq = [0f64; N_FEATURES];
        for w in windows {
            for step in &w.x {
                for f in 0..N_FEATURES {
                    let v = f64::from(step[f]);
                    sum[f] += v;
                    sum_sq[f] += v * v;
                }
                n += 1;
            }
        }
        if n == 0 {
            return None;
        }
        let n = n as f64;
        let mut out = Normalisation::identity();
        for f in 0..N_FEATURES {
            let mean = sum[f] / n;
            let var = (sum_sq[f] / n - mean * mean).max(0.0);
            out.mean[f] = mean as f32;
            let std = var.sqrt() as f32;
            out.std[f] = if std < MIN_STD { 1.0 } else { std };
        }
        Some(out)
    }

    /// Writes window `w` normalised into `out[t * 5 + f]` (length 60).
    pub fn apply(&self, w: &Window, out: &mut [f32]) {
        for (step, dst) in w.x.iter().zip(out.chunks_exact_mut(N_FEATURES)) {
            dst.copy_from_slice(&self.apply_step(step));
        }
    }

    /// One step normalised: `(x_f − mean_f) / std_f`.
    #[inline]
    pub fn apply_step(&self, x: &[f32; N_FEATURES]) -> [f32; N_FEATURES] {
        std::array::from_fn(|f| (x[f] - self.mean[f]) / self.std[f])
    }

    /// A description of what is wrong (non-finite values, std ≤ 0), if anything.
    pub fn check(&self) -> Result<(), String> {
        for f in 0..N_FEATURES {
            if !self.mean[f].is_finite() {
                return Err(format!("normalisation.mean[{f}] is not finite"));
            }
            if !(self.std[f].is_finite() && self.std[f] > 0.0) {
                return Err(format!(
                    "normalisation.std[{f}] is {}, expected a positive number",
                    self.std[f]
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use spikelane_datasets::{Label, Split, WINDOW_STEPS};

    fn window(value: impl Fn(usize, usize) -> f32) -> Window {
        let mut x = [[0f32; N_FEATURES]; WINDOW_STEPS];
        for (t, step) in x.iter_mut().enumerate() {
            for (f, v) in step.iter_mut().enumerate() {
                *v = value(t, f);
            }
        }
        Window {
            split: Split::Train,
            source: "s".into(),
            vehicle: "v".into(),
            end_frame: 0,
            label: Label::Keep,
            x,
        }
    }

    #[test]
    fn pooled_statistics_by_hand() {
        // Feature 0 takes the values 0..12 over the steps of window a and 12..24 in window b:
        // mean 11.5, population variance (24² − 1) / 12 = 47.9166...
        let a = window(|t, f| if f == 0 { t as f32 } else { 3.0 });
        let b = window(|t, f| if f == 0 { (t + 12) as f32 } else { 3.0 });
        let n = Normalisation::fit([&a, &b]).unwrap();
        assert!((n.mean[0] - 11.5).abs() < 1e-6);
        assert!((n.std[0] - (575f32 / 12.0).sqrt()).abs() < 1e-5);
        // Constant features: centred, std replaced by 1.
        assert_eq!(n.mean[1], 3.0);
        assert_eq!(n.std[1], 1.0);
        let mut out = [0f32; 60];
        n.apply(&b, &mut out);
        assert!((out[0] - (12.0 - 11.5) / n.std[0]).abs() < 1e-6);
        assert_eq!(out[1], 0.0);
        assert!(n.check().is_ok());
    }

    #[test]
    fn empty_and_bad_are_reported() {
        assert!(Normalisation::fit(std::iter::empty::<&Window>()).is_none());
        let mut n = Normalisation::identity();
        n.std[3] = 0.0;
        assert!(n.check().unwrap_err().contains("std[3]"));
    }
}
