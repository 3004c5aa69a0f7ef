//! Rate coding: each feature drives `copies` ON and `copies` OFF spike inputs, which fire in
//! each step independently with probability
//!
//! ```text
//! p_ON = min(max(x, 0) / x_max, 1),   p_OFF = min(max(−x, 0) / x_max, 1)
//! ```
//!
//! (seeded Bernoulli). Channel `c < copies` of feature `f` is ON copy `c`, channel
//! `copies + c` OFF copy `c`. With adapted weights `w' = ± (x_max / copies) w`, the expected
//! current is `E[I_t] = W1 clip(x_t, ±x_max) + b1`, the trained model's current for
//! `|x| ≤ x_max`, on the trained time base; more copies lower its variance at a cost in events.
//! Cost: `copies · min(|x|/x_max, 1)` expected events per sample and feature.

use crate::{EncodeError, Encoder, EventCost, Samples, check_param, scale_channels};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spikelane_engine::{InputId, InputKind, Stimulus};

/// Seeded Bernoulli rate coding with ON/OFF channels.
#[derive(Clone, Debug, PartialEq)]
pub struct Rate {
    max_abs: f32,
    copies: usize,
    seed: u64,
}

impl Rate {
    /// Rate coding of `|x| ≤ max_abs` (> 0) with `copies ≥ 1` inputs per sign.
    pub fn new(max_abs: f32, copies: usize, seed: u64) -> Result<Self, EncodeError> {
        check_param("rate", "max_abs", max_abs, "> 0", max_abs > 0.0)?;
        check_param("rate", "copies", copies as f32, ">= 1", copies >= 1)?;
        Ok(Self {
            max_abs,
            copies,
            seed,
        })
    }

    /// Firing probabilities `(p_ON, p_OFF)` of a sample `x`.
    pub fn probabilities(&self, x: f32) -> (f32, f32) {
        let p = (x.abs() / self.max_abs).min(1.0);
        if x >= 0.0 { (p, 0.0) } else { (0.0, p) }
    }
}

impl Encoder for Rate {
    fn name(&self) -> &'static str {
        "rate"
    }
    fn input_kind(&self) -> InputKind {
        InputKind::Spike
    }
    fn channels(&self) -> usize {
        2 * self.copies
    }
    fn fits_trained_model(&self) -> bool {
        true
    }
    fn cost(&self) -> EventCost {
        EventCost {
            formula: format!(
                "Σ_t,f {} · min(|x_t,f| / {}, 1) expected",
                self.copies, self.max_abs
            ),
            max_per_sample_feature: self.copies as u64,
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
        let c = self.copies;
        for t in 0..samples.steps() {
            for f in 0..samples.features() {
                let (on, off) = self.probabilities(samples.at(t, f));
                for (sign, p) in [on, off].into_iter().enumerate() {
                    for k in 0..c {
                        // One draw per channel and step, whatever p, so streams stay aligned.
                        if rng.random::<f32>() < p {
                            out.spike(t as u32, group, f * 2 * c + sign * c + k)?;
                        }
                    }
                }
            }
        }
        Ok(())
    }
    fn adapt_weights(&self, w: &[f32], n_out: usize, features: usize) -> Vec<f32> {
        let g = self.max_abs / self.copies as f32;
        let gains: Vec<f32> = (0..2 * self.copies)
            .map(|k| if k < self.copies { g } else { -g })
            .collect();
        scale_channels(w, n_out, features, &gains)
    }
}
