//! spikelane-encoders: vehicle-state samples → engine input events (DESIGN §5).
//!
//! A window is `T` samples of `F` normalised features ([`Samples`], step-major). Each
//! [`Encoder`] turns it into a [`Stimulus`](spikelane_engine::Stimulus) for one input group of
//! `F · channels` inputs, and states its cost in events ([`EventCost`]):
//!
//! | encoder | input | steps | events per sample and feature |
//! |---|---|---|---|
//! | [`Direct`] (the paper's) | real | `T` | exactly 1 |
//! | [`SendOnDelta`] | real | `T` | 1 when `\|x_t − x̂\| > δ_f`, else 0 |
//! | [`Rate`] | spikes, ON/OFF × `copies` | `T` | `copies · min(\|x\|/x_max, 1)` expected |
//! | [`Latency`] | spikes, ON/OFF | `T · L` | 1 when `\|x\| > x_min`, else 0 |
//! | [`Population`] | spikes, `M` Gaussian fields | `T` | `Σ_m a_m(x) ≈ σ√(2π)/Δ` expected |
//!
//! # How a model trained on direct inputs consumes spike encodings
//! The paper's SNN was trained with real values into `fc1`. An encoder's
//! [`adapt_weights`](Encoder::adapt_weights) derives the first-layer weights for its channels
//! from the trained `W1` so that the *expected* current equals (rate, population) or
//! approximates the trained one; [`adapt_network`] rebuilds a network that way.
//! [`Encoder::fits_trained_model`] says whether that derivation keeps the trained model's time
//! base and current, i.e. whether an accuracy measured with it means anything: true for
//! direct, send-on-delta, rate and population, false for latency (a time-to-first-spike code
//! runs `L` sub-steps per sample, which the trained LIF dynamics never saw).
//!
//! # Streaming
//! [`StepEncoder`] encodes one vehicle's sample per step (direct or send-on-delta, with a
//! per-vehicle [`EncoderState`]) into the step's events for the engine's `StreamNet`; over a
//! window from a fresh state it emits exactly the window encoder's events.
//!
//! Random encoders (rate, population) draw from `ChaCha8Rng::seed_from_u64(seed)` on stream
//! `window_index`, so a window's spikes depend only on the seed and its index.
#![forbid(unsafe_code)]

mod adapt;
mod delta;
mod direct;
mod error;
mod latency;
mod population;
mod rate;
mod samples;
mod step;

pub use adapt::adapt_network;
pub use delta::SendOnDelta;
pub use direct::Direct;
pub use error::{AdaptError, EncodeError};
pub use latency::Latency;
pub use population::Population;
pub use rate::Rate;
pub use samples::Samples;
pub use step::{EncoderState, StepEncoder};

use serde::Serialize;
use spikelane_engine::{InputId, InputKind, Stimulus};

/// What an encoding costs in input events, stated before running it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EventCost {
    /// The cost as a formula, e.g. `"T · F"`.
    pub formula: String,
    /// The largest number of events one sample of one feature can cause.
    pub max_per_sample_feature: u64,
}

/// An encoding of windows into engine input events.
pub trait Encoder {
    /// Short name (`direct`, `delta`, `rate`, `latency`, `population`).
    fn name(&self) -> &'static str;
    /// What the input group carries.
    fn input_kind(&self) -> InputKind;
    /// Inputs per feature (the group has `features · channels` inputs).
    fn channels(&self) -> usize;
    /// Engine steps per sample.
    fn steps_per_sample(&self) -> u32 {
        1
    }
    /// Whether [`adapt_weights`](Self::adapt_weights) keeps the trained model's time base and
    /// (expected) input current, so that accuracy under this encoding is meaningful.
    fn fits_trained_model(&self) -> bool;
    /// The cost in events.
    fn cost(&self) -> EventCost;
    /// Clears `out` and fills it with the events of `samples` on input group `group`
    /// (input `f · channels + c` is channel `c` of feature `f`).
    fn encode(
        &self,
        window_index: u64,
        samples: &Samples,
        group: InputId,
        out: &mut Stimulus,
    ) -> Result<(), EncodeError>;
    /// First-layer weights for this encoding, row-major `[n_out][features · channels]`, from
    /// trained real-input weights `w` (row-major `[n_out][features]`).
    fn adapt_weights(&self, w: &[f32], n_out: usize, features: usize) -> Vec<f32>;
}

/// Engine steps of a window of `samples` under `encoder`.
pub fn steps(encoder: &dyn Encoder, samples: &Samples) -> u32 {
    samples.steps() as u32 * encoder.steps_per_sample()
}

/// `w'[i][f·C + c] = gains[c] · w[i][f]`: the adapted weights of an encoder whose channel `c`
/// stands for `gains[c]` times the feature.
pub(crate) fn scale_channels(w: &[f32], n_out: usize, features: usize, gains: &[f32]) -> Vec<f32> {
    let c = gains.len();
    let mut out = vec![0.0; n_out * features * c];
    for i in 0..n_out {
        for f in 0..features {
            for (k, g) in gains.iter().enumerate() {
                out[i * features * c + f * c + k] = g * w[i * features + f];
            }
        }
    }
    out
}

/// Checks that a parameter is finite and satisfies `ok`.
pub(crate) fn check_param(
    encoder: &'static str,
    parameter: &'static str,
    value: f32,
    range: &'static str,
    ok: bool,
) -> Result<(), EncodeError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(EncodeError::Parameter {
            encoder,
            parameter,
            value,
            range,
        })
    }
}
