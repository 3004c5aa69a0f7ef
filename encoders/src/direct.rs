//! Direct encoding (the paper's): every feature's value enters `fc1` at every step,
//! `(t, f, x_t,f)` for all `t, f`: exactly `T · F` events per window.

use crate::{EncodeError, Encoder, EventCost, Samples};
use spikelane_engine::{InputId, InputKind, Stimulus};

/// The paper's encoding: real values, every step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Direct;

impl Encoder for Direct {
    fn name(&self) -> &'static str {
        "direct"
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
            formula: "T · F (every feature every step)".into(),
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
        out.clear(samples.steps() as u32);
        for t in 0..samples.steps() {
            for f in 0..samples.features() {
                out.set(t as u32, group, f, samples.at(t, f))?;
            }
        }
        Ok(())
    }
    fn adapt_weights(&self, w: &[f32], _n_out: usize, _features: usize) -> Vec<f32> {
        w.to_vec()
    }
}
