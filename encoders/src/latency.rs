//! Latency (time-to-first-spike) coding: each sample is given `L` engine sub-steps, and each
//! feature's magnitude is sent as the time of one spike on its ON (x > 0) or OFF (x < 0) input:
//!
//! ```text
//! k = round((1 − min(|x| / x_max, 1)) · (L − 1))     sub-step of the spike, 0 = earliest
//! spike at engine step t · L + k  iff  |x| > x_min
//! decoded |x̂| = x_max (1 − k / (L − 1))               error ≤ x_max / (2 (L − 1)) for |x| ≤ x_max
//! ```
//!
//! Channel 0 of feature `f` is ON, channel 1 OFF. Cost: at most one event per sample and
//! feature (`T · F`), none for `|x| ≤ x_min`. The network runs `T · L` steps, a time base the
//! paper's SNN was not trained on, so [`fits_trained_model`](Encoder::fits_trained_model) is
//! false: the adapted first layer (`±x_max · W1`) is only a vehicle for counting operations.

use crate::{EncodeError, Encoder, EventCost, Samples, check_param, scale_channels};
use spikelane_engine::{InputId, InputKind, Stimulus};

/// Time-to-first-spike coding with ON/OFF channels and `L` sub-steps per sample.
#[derive(Clone, Debug, PartialEq)]
pub struct Latency {
    max_abs: f32,
    min_abs: f32,
    substeps: u32,
}

impl Latency {
    /// `0 ≤ min_abs < max_abs`, `substeps ≥ 2`.
    pub fn new(max_abs: f32, min_abs: f32, substeps: u32) -> Result<Self, EncodeError> {
        check_param("latency", "max_abs", max_abs, "> 0", max_abs > 0.0)?;
        check_param(
            "latency",
            "min_abs",
            min_abs,
            "0 <= min_abs < max_abs",
            (0.0..max_abs).contains(&min_abs),
        )?;
        check_param(
            "latency",
            "substeps",
            substeps as f32,
            ">= 2",
            substeps >= 2,
        )?;
        Ok(Self {
            max_abs,
            min_abs,
            substeps,
        })
    }

    /// The spike of sample `x`: `(channel, sub-step)`, or `None` below `min_abs`.
    pub fn spike_of(&self, x: f32) -> Option<(usize, u32)> {
        if x.abs() <= self.min_abs {
            return None;
        }
        let level = (x.abs() / self.max_abs).min(1.0);
        let k = ((1.0 - level) * (self.substeps - 1) as f32).round() as u32;
        Some((usize::from(x < 0.0), k))
    }

    /// The signed value a spike at sub-step `k` on `channel` stands for.
    pub fn decode(&self, channel: usize, k: u32) -> f32 {
        let magnitude = self.max_abs * (1.0 - k as f32 / (self.substeps - 1) as f32);
        if channel == 0 { magnitude } else { -magnitude }
    }
}

impl Encoder for Latency {
    fn name(&self) -> &'static str {
        "latency"
    }
    fn input_kind(&self) -> InputKind {
        InputKind::Spike
    }
    fn channels(&self) -> usize {
        2
    }
    fn steps_per_sample(&self) -> u32 {
        self.substeps
    }
    fn fits_trained_model(&self) -> bool {
        false
    }
    fn cost(&self) -> EventCost {
        EventCost {
            formula: format!("Σ_t,f [|x_t,f| > {}] ≤ T · F", self.min_abs),
            max_per_sample_feature: 1,
        }
    }
    fn encode(
        &self,
        _window_index: u64,
        samples: &Samples,
        group: InputId,
        out: &mut Stimulus,
    ) -> Result<(), EncodeError> {
        out.clear(samples.steps() as u32 * self.substeps);
        let mut spikes: Vec<(u32, usize)> = Vec::with_capacity(samples.features());
        for t in 0..samples.steps() {
            spikes.clear();
            for f in 0..samples.features() {
                if let Some((channel, k)) = self.spike_of(samples.at(t, f)) {
                    spikes.push((t as u32 * self.substeps + k, 2 * f + channel));
                }
            }
            spikes.sort_unstable();
            for &(step, input) in &spikes {
                out.spike(step, group, input)?;
            }
        }
        Ok(())
    }
    fn adapt_weights(&self, w: &[f32], n_out: usize, features: usize) -> Vec<f32> {
        scale_channels(w, n_out, features, &[self.max_abs, -self.max_abs])
    }
}
