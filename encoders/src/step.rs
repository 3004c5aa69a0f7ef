//! Per-step encoding for streaming: one vehicle's sample of `F` normalised features → that
//! step's input events ([`StepEvent`]) for [`StreamNet::step`](spikelane_engine::StreamNet::step).
//!
//! A [`StepEncoder`] is prepared once (shared by every vehicle); each vehicle keeps an
//! [`EncoderState`]. Run over the `T` samples of a window from a fresh state, it emits exactly
//! the events of the window encoder of the same name ([`Direct`](crate::Direct),
//! [`SendOnDelta`]), step by step:
//!
//! ```text
//! direct:  every step, (f, x_f) for every feature f                         F events
//! delta:   x̂_f = 0 in a fresh state; every step, for f ascending:
//!          if |x_f − x̂_f| > δ_f { emit (f, x_f); x̂_f = x_f }               0..=F events
//! ```
//!
//! In a stream the state lives as long as the vehicle, so `x̂` carries over from window to
//! window (the engine holds `x̂` between events; the first layer sees a signal within `δ_f` of
//! the true one at every step).

use crate::{EncodeError, SendOnDelta};
use spikelane_engine::{InputId, StepEvent};

/// A per-step encoder (module docs): direct or send-on-delta, into one real-valued input group.
#[derive(Clone, Debug, PartialEq)]
pub struct StepEncoder {
    group: InputId,
    features: usize,
    /// `δ_f` per feature (send-on-delta), `None` for direct.
    thresholds: Option<Vec<f32>>,
}

/// A vehicle's encoder state: the last value sent per feature (send-on-delta) and the steps
/// encoded (for error messages).
#[derive(Clone, Debug, PartialEq)]
pub struct EncoderState {
    sent: Vec<f32>,
    steps: usize,
}

impl EncoderState {
    /// Back to a fresh state (`x̂ = 0`).
    pub fn reset(&mut self) {
        self.sent.fill(0.0);
        self.steps = 0;
    }
}

impl StepEncoder {
    /// Direct encoding of `features` features into input group `group`.
    pub fn direct(group: InputId, features: usize) -> Self {
        Self {
            group,
            features,
            thresholds: None,
        }
    }

    /// Send-on-delta with `encoder`'s thresholds; a per-feature encoder must have `features`.
    pub fn send_on_delta(
        encoder: &SendOnDelta,
        group: InputId,
        features: usize,
    ) -> Result<Self, EncodeError> {
        Ok(Self {
            group,
            features,
            thresholds: Some(encoder.thresholds(features)?),
        })
    }

    /// `direct` or `delta`, as the window encoders.
    pub fn name(&self) -> &'static str {
        match self.thresholds {
            None => "direct",
            Some(_) => "delta",
        }
    }

    /// Features per sample.
    pub fn features(&self) -> usize {
        self.features
    }

    /// A fresh vehicle state.
    pub fn state(&self) -> EncoderState {
        let sent = match self.thresholds {
            Some(_) => vec![0.0; self.features],
            None => Vec::new(),
        };
        EncoderState { sent, steps: 0 }
    }

    /// Clears `out` and fills it with this step's events for sample `x` (`F` finite values),
    /// in ascending input order. On an error the state is unchanged.
    pub fn encode(
        &self,
        state: &mut EncoderState,
        x: &[f32],
        out: &mut Vec<StepEvent>,
    ) -> Result<(), EncodeError> {
        out.clear();
        if x.len() != self.features {
            return Err(EncodeError::Shape {
                len: x.len(),
                features: self.features,
            });
        }
        if let Some(f) = x.iter().position(|v| !v.is_finite()) {
            return Err(EncodeError::NonFinite {
                step: state.steps,
                feature: f,
                value: x[f],
            });
        }
        state.steps += 1;
        match &self.thresholds {
            None => out.extend(
                x.iter()
                    .enumerate()
                    .map(|(f, &v)| StepEvent::set(self.group, f, v)),
            ),
            Some(deltas) => {
                for (f, ((held, &v), &delta)) in
                    state.sent.iter_mut().zip(x).zip(deltas).enumerate()
                {
                    if (v - *held).abs() > delta {
                        out.push(StepEvent::set(self.group, f, v));
                        *held = v;
                    }
                }
            }
        }
        Ok(())
    }
}
