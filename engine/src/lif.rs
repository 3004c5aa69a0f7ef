//! Leaky integrate-and-fire parameters and the f32 step function (snnTorch `Leaky` semantics).
//!
//! Discrete time, `H(x) = 1 if x > 0`, `u_{-1} = 0`. With the default (delayed, subtractive) reset:
//!
//! ```text
//! reset_t = H(u_{t-1} - θ)            (= s_{t-1})
//! u_t     = β u_{t-1} + I_t - reset_t θ
//! s_t     = H(u_t - θ)
//! ```
//!
//! Reset to zero (delayed) follows snnTorch's `_base_zero`: `u_t = β (1 - reset_t) u_{t-1} + I_t`.
//! No reset: `u_t = β u_{t-1} + I_t`. The immediate reset (snnTorch `reset_delay=False`) applies
//! the reset in the step that spiked: `v_t = β u_{t-1} + I_t`, `s_t = H(v_t - θ)`,
//! `u_t = v_t - s_t θ` (subtract) or `(1 - s_t) v_t` (zero).

use serde::{Deserialize, Serialize};

/// What a spike does to the membrane.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum ResetMode {
    /// `u ← u - θ` (snnTorch `reset_mechanism="subtract"`, the default).
    #[default]
    Subtract,
    /// `u ← 0` (snnTorch `reset_mechanism="zero"`).
    Zero,
    /// The membrane is left alone (snnTorch `reset_mechanism="none"`).
    None,
}

/// When the reset of a spike at step `t` is applied.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum ResetTiming {
    /// In step `t + 1`, computed from `u_t` (snnTorch `reset_delay=True`, the default).
    #[default]
    Delayed,
    /// In step `t` itself, after the spike is emitted (snnTorch `reset_delay=False`).
    Immediate,
}

/// Parameters of one LIF population. Valid when `0 ≤ β ≤ 1` and `θ > 0`, both finite.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LifParams {
    /// Membrane decay per step, `β`.
    pub beta: f32,
    /// Firing threshold, `θ`.
    pub threshold: f32,
    /// Reset mechanism.
    pub reset: ResetMode,
    /// Reset timing.
    pub timing: ResetTiming,
}

impl Default for LifParams {
    /// The paper's and snnTorch's defaults: β = 0.9, θ = 1, delayed reset by subtraction.
    fn default() -> Self {
        Self {
            beta: 0.9,
            threshold: 1.0,
            reset: ResetMode::Subtract,
            timing: ResetTiming::Delayed,
        }
    }
}

impl LifParams {
    /// Parameters with the given β and θ and the default (delayed, subtractive) reset.
    pub fn new(beta: f32, threshold: f32) -> Self {
        Self {
            beta,
            threshold,
            ..Self::default()
        }
    }

    /// The same parameters with another reset mechanism.
    pub fn with_reset(self, reset: ResetMode) -> Self {
        Self { reset, ..self }
    }

    /// The same parameters with another reset timing.
    pub fn with_timing(self, timing: ResetTiming) -> Self {
        Self { timing, ..self }
    }

    /// Whether a spike in the previous step changes this step's update (delayed, non-`None` reset).
    pub(crate) fn delayed_reset(&self) -> bool {
        self.timing == ResetTiming::Delayed && self.reset != ResetMode::None
    }

    /// One f32 step: `(u_{t-1}, s_{t-1}, I_t) -> (u_t, s_t)`, in the operation order the trainer
    /// uses (`(β u + I) - θ`, no fused multiply-add), so both agree bit for bit.
    pub fn step(&self, u_prev: f32, spiked_prev: bool, current: f32) -> (f32, bool) {
        let (beta, theta) = (self.beta, self.threshold);
        match self.timing {
            ResetTiming::Delayed => {
                let u = match (self.reset, spiked_prev) {
                    (ResetMode::Subtract, true) => beta * u_prev + current - theta,
                    (ResetMode::Zero, true) => beta * 0.0 + current,
                    _ => beta * u_prev + current,
                };
                (u, u > theta)
            }
            ResetTiming::Immediate => {
                let v = beta * u_prev + current;
                let spiked = v > theta;
                let u = match (self.reset, spiked) {
                    (ResetMode::Subtract, true) => v - theta,
                    (ResetMode::Zero, true) => 0.0,
                    _ => v,
                };
                (u, spiked)
            }
        }
    }
}
