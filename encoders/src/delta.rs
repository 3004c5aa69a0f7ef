//! Send-on-delta encoding: feature `f` sends its value only when it has moved by more than its
//! threshold `δ_f` (normalised units) since the value it last sent.
//!
//! ```text
//! x̂_f = 0 (the engine's held value before the first event)
//! at each step t: if |x_t,f − x̂_f| > δ_f { send (t, f, x_t,f); x̂_f = x_t,f }
//! ```
//! The engine holds `x̂` between events, so the first layer sees a signal within `δ_f` of the
//! true one at every step (`|x_t,f − x̂_t,f| ≤ δ_f`). Cost: at most `T · F` events, one per
//! sample that moved; `δ = 0` sends every change. The threshold trades accuracy for events.

use crate::{EncodeError, Encoder, EventCost, Samples, check_param};
use spikelane_engine::{InputId, InputKind, Stimulus};

/// Send-on-delta with a threshold per feature (or one for all).
#[derive(Clone, Debug, PartialEq)]
pub struct SendOnDelta {
    thresholds: Thresholds,
}

#[derive(Clone, Debug, PartialEq)]
enum Thresholds {
    Uniform(f32),
    PerFeature(Vec<f32>),
}

impl SendOnDelta {
    /// The same threshold `δ ≥ 0` for every feature.
    pub fn uniform(delta: f32) -> Result<Self, EncodeError> {
        check_param("delta", "threshold", delta, ">= 0", delta >= 0.0)?;
        Ok(Self {
            thresholds: Thresholds::Uniform(delta),
        })
    }

    /// One threshold `δ_f ≥ 0` per feature.
    pub fn per_feature(deltas: Vec<f32>) -> Result<Self, EncodeError> {
        for &d in &deltas {
            check_param("delta", "threshold", d, ">= 0", d >= 0.0)?;
        }
        Ok(Self {
            thresholds: Thresholds::PerFeature(deltas),
        })
    }

    /// The threshold of feature `f`.
    pub fn threshold(&self, f: usize) -> Option<f32> {
        match &self.thresholds {
            Thresholds::Uniform(d) => Some(*d),
            Thresholds::PerFeature(d) => d.get(f).copied(),
        }
    }

    /// The held signal `x̂_t,f` the first layer sees (step-major, `[t · F + f]`): the module's
    /// rule, which [`Encoder::encode`] turns into an event wherever `x̂` changes. Training on it
    /// puts the encoder in the training loop.
    pub fn held(&self, samples: &Samples) -> Result<Vec<f32>, EncodeError> {
        let features = samples.features();
        let deltas = self.thresholds(features)?;
        let mut held = vec![0.0f32; features];
        let mut out = Vec::with_capacity(samples.steps() * features);
        for t in 0..samples.steps() {
            for (f, (h, &delta)) in held.iter_mut().zip(&deltas).enumerate() {
                let x = samples.at(t, f);
                if (x - *h).abs() > delta {
                    *h = x;
                }
            }
            out.extend_from_slice(&held);
        }
        Ok(out)
    }

    /// The thresholds `δ_f` of `features` features (a per-feature encoder must have that many).
    pub fn thresholds(&self, features: usize) -> Result<Vec<f32>, EncodeError> {
        match &self.thresholds {
            Thresholds::Uniform(d) => Ok(vec![*d; features]),
            Thresholds::PerFeature(d) if d.len() == features => Ok(d.clone()),
            Thresholds::PerFeature(d) => Err(EncodeError::FeatureCount {
                encoder: "delta",
                given: d.len(),
                features,
            }),
        }
    }
}

impl Encoder for SendOnDelta {
    fn name(&self) -> &'static str {
        "delta"
    }
    fn input_kind(&self) -> InputKind {
        InputKind::Real
    }
    fn channels(&self) -> usize {
        1
    }
    fn fits_trained_model(&self) -> bool {
        true
    }
    fn cost(&self) -> EventCost {
        EventCost {
            formula: "Σ_t,f [|x_t,f − x̂_f| > δ_f] ≤ T · F (data-dependent)".into(),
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
        let features = samples.features();
        let held = self.held(samples)?;
        out.clear(samples.steps() as u32);
        // x̂ changes exactly when a value is sent (|x − x̂| > δ ≥ 0 implies x ≠ x̂).
        let mut previous = vec![0.0f32; features];
        for (t, row) in held.chunks_exact(features.max(1)).enumerate() {
            for (f, (p, &x)) in previous.iter_mut().zip(row).enumerate() {
                if x != *p {
                    out.set(t as u32, group, f, x)?;
                    *p = x;
                }
            }
        }
        Ok(())
    }
    fn adapt_weights(&self, w: &[f32], _n_out: usize, _features: usize) -> Vec<f32> {
        w.to_vec()
    }
}
