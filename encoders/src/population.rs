//! Gaussian population coding: each feature is seen by `M` receptive fields with centres
//! spread evenly over `[−x_max, x_max]`; field `m` fires in each step with probability
//!
//! ```text
//! c_m = −x_max + m Δ,  Δ = 2 x_max / (M − 1),  σ = width · Δ
//! a_m(x) = exp(−(x − c_m)² / (2 σ²))                      (seeded Bernoulli, p = a_m)
//! ```
//!
//! For `σ ≥ Δ` the fields form a partition of unity up to a negligible ripple:
//! `Σ_m a_m(x) ≈ S = σ √(2π) / Δ` and `Σ_m a_m(x) c_m ≈ S x` for `x` at least `3σ` inside the
//! range. So with adapted weights `w'_(f,m) = w_f c_m / S` the expected current equals the
//! trained one there (beyond, `x` is pulled back towards the range). Cost: about `S` expected
//! events per sample and feature (`width · √(2π)`, 2.5 for width 1), at most `M`.

use crate::{EncodeError, Encoder, EventCost, Samples, check_param, scale_channels};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spikelane_engine::{InputId, InputKind, Stimulus};

/// Gaussian receptive fields, Bernoulli spikes.
#[derive(Clone, Debug, PartialEq)]
pub struct Population {
    max_abs: f32,
    fields: usize,
    width: f32,
    seed: u64,
}

impl Population {
    /// `fields ≥ 2` centres over `[−max_abs, max_abs]`, `σ = width · Δ` (`width > 0`).
    pub fn new(max_abs: f32, fields: usize, width: f32, seed: u64) -> Result<Self, EncodeError> {
        check_param("population", "max_abs", max_abs, "> 0", max_abs > 0.0)?;
        check_param("population", "fields", fields as f32, ">= 2", fields >= 2)?;
        check_param("population", "width", width, "> 0", width > 0.0)?;
        Ok(Self {
            max_abs,
            fields,
            width,
            seed,
        })
    }

    fn spacing(&self) -> f32 {
        2.0 * self.max_abs / (self.fields - 1) as f32
    }

    /// Centre `c_m` of field `m`.
    pub fn centre(&self, m: usize) -> f32 {
        -self.max_abs + m as f32 * self.spacing()
    }

    /// Firing probability `a_m(x)` of field `m`.
    pub fn activation(&self, m: usize, x: f32) -> f32 {
        let sigma = self.width * self.spacing();
        let d = x - self.centre(m);
        (-(d * d) / (2.0 * sigma * sigma)).exp()
    }

    /// `S = σ √(2π) / Δ`, the expected number of active fields in the interior.
    pub fn normaliser(&self) -> f32 {
        self.width * (2.0 * std::f32::consts::PI).sqrt()
    }

    /// The expected decoded value `Σ_m a_m(x) c_m / S` (what the adapted layer sees on average).
    pub fn expected_decode(&self, x: f32) -> f32 {
        (0..self.fields)
            .map(|m| self.activation(m, x) * self.centre(m))
            .sum::<f32>()
            / self.normaliser()
    }
}

impl Encoder for Population {
    fn name(&self) -> &'static str {
        "population"
    }
    fn input_kind(&self) -> InputKind {
        InputKind::Spike
    }
    fn channels(&self) -> usize {
        self.fields
    }
    fn fits_trained_model(&self) -> bool {
        true
    }
    fn cost(&self) -> EventCost {
        EventCost {
            formula: format!(
                "Σ_t,f Σ_m a_m(x_t,f) ≈ T · F · {:.2} expected",
                self.normaliser()
            ),
            max_per_sample_feature: self.fields as u64,
        }
    }
    fn encode(
        &self,
        window_index: u64,
        samples: &Samples,
        group: InputId,
        out: &mut Stimulus,
    ) -> Result<(), EncodeError> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(window_index);
        out.clear(samples.steps() as u32);
        for t in 0..samples.steps() {
            for f in 0..samples.features() {
                let x = samples.at(t, f);
                for m in 0..self.fields {
                    if rng.random::<f32>() < self.activation(m, x) {
                        out.spike(t as u32, group, f * self.fields + m)?;
                    }
                }
            }
        }
        Ok(())
    }
    fn adapt_weights(&self, w: &[f32], n_out: usize, features: usize) -> Vec<f32> {
        let s = self.normaliser();
        let gains: Vec<f32> = (0..self.fields).map(|m| self.centre(m) / s).collect();
        scale_channels(w, n_out, features, &gains)
    }
}
