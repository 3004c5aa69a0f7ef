//! The per-vehicle SNN state and its two modes.
//!
//! - [`Mode::Windowed`] (default): a ring of the input currents `I_t = W1 x_t + b1` of the
//!   vehicle's last 12 steps; each update runs the 12-step forward from rest over them. This is
//!   the offline window ending at that step, computed by the model's own kernel
//!   ([`SnnForward`]), so the probabilities equal `spikelane eval`'s bit for bit. Each current is
//!   computed once, when its step arrives (it depends only on `x_t`), so an update costs 12 LIF
//!   steps and the readout.
//! - [`Mode::Continuous`]: the LIF neurons run on from the vehicle's first step and are never
//!   reset to rest; the output is `softmax(W2 r + b2)` with `r` the spike rate over the last 12
//!   steps. It costs one LIF step per update, but its answers differ from the offline windows
//!   (the membrane carries history from before the window) and the model was not trained so.

use spikelane_datasets::{N_CLASSES, N_FEATURES, WINDOW_STEPS};
use spikelane_models::snn::{HiddenRow, SnnForward};

const HIDDEN: usize = spikelane_models::snn::HIDDEN;

/// How the network runs over a vehicle's steps (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    #[default]
    Windowed,
    Continuous,
}

/// The network state of one vehicle: pre-allocated, nothing is allocated per update.
#[derive(Debug, Clone)]
pub struct NetState {
    /// Input currents of the last 12 steps; `currents[head]` is the oldest once full.
    currents: [HiddenRow; WINDOW_STEPS],
    head: usize,
    filled: usize,
    /// Continuous mode: membrane and spikes of the last step.
    u: HiddenRow,
    s: HiddenRow,
    /// Continuous mode: spikes of the last 12 steps, one bit per neuron, ring like `currents`.
    spike_bits: [u32; WINDOW_STEPS],
    /// Continuous mode: spikes per neuron within the last 12 steps.
    spike_counts: [u8; HIDDEN],
}

impl Default for NetState {
    fn default() -> Self {
        NetState {
            currents: [[0.0; HIDDEN]; WINDOW_STEPS],
            head: 0,
            filled: 0,
            u: [0.0; HIDDEN],
            s: [0.0; HIDDEN],
            spike_bits: [0; WINDOW_STEPS],
            spike_counts: [0; HIDDEN],
        }
    }
}

impl NetState {
    /// Back to rest with no step held (a new trajectory).
    pub fn reset(&mut self) {
        *self = NetState::default();
    }

    /// Steps held (at most 12).
    pub fn filled(&self) -> usize {
        self.filled
    }
}

/// A trained SNN, prepared for per-vehicle updates.
#[derive(Debug, Clone)]
pub struct Predictor {
    forward: SnnForward,
    mode: Mode,
}

impl Predictor {
    pub fn new(forward: SnnForward, mode: Mode) -> Predictor {
        Predictor { forward, mode }
    }

    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Consumes the vehicle's next normalised step; returns the class probabilities once 12
    /// steps are held (every step after that), `None` before.
    #[inline]
    pub fn step(&self, net: &mut NetState, x: &[f32; N_FEATURES]) -> Option<[f32; N_CLASSES]> {
        let current = self.forward.current(x);
        let slot = net.head;
        net.head = (net.head + 1) % WINDOW_STEPS;
        net.filled = (net.filled + 1).min(WINDOW_STEPS);
        match self.mode {
            Mode::Windowed => {
                net.currents[slot] = current;
                if net.filled < WINDOW_STEPS {
                    return None;
                }
                let (newer, older) = net.currents.split_at(net.head);
                Some(self.forward.proba_from_currents(older.iter().chain(newer)))
            }
            Mode::Continuous => {
                self.forward.step(&current, &mut net.u, &mut net.s);
                let leaving = net.spike_bits[slot];
                let mut bits = 0u32;
                for h in 0..HIDDEN {
                    let spiked = net.s[h] > 0.0;
                    bits |= u32::from(spiked) << h;
                    net.spike_counts[h] =
                        net.spike_counts[h] + u8::from(spiked) - ((leaving >> h) & 1) as u8;
                }
                net.spike_bits[slot] = bits;
                if net.filled < WINDOW_STEPS {
                    return None;
                }
                let steps = WINDOW_STEPS as f32;
                let rate = net.spike_counts.map(|c| f32::from(c) / steps);
                Some(self.forward.proba_from_rate(&rate))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use spikelane_models::{Classifier, Snn, SnnConfig};

    #[test]
    fn windowed_updates_equal_predict_proba_of_the_last_twelve_steps() {
        let mut snn = Snn::new(SnnConfig::default(), 7);
        let p = Predictor::new(snn.forward(), Mode::Windowed);
        let xs: Vec<[f32; N_FEATURES]> = (0..40)
            .map(|i| std::array::from_fn(|f| ((i * 7 + f * 3) % 11) as f32 * 0.4 - 2.0))
            .collect();
        let mut net = NetState::default();
        for (i, x) in xs.iter().enumerate() {
            let got = p.step(&mut net, x);
            if i + 1 < WINDOW_STEPS {
                assert!(got.is_none());
                continue;
            }
            let window: Vec<f32> = xs[i + 1 - WINDOW_STEPS..=i].concat();
            let mut want = [0f32; N_CLASSES];
            snn.predict_proba(&window, &mut want);
            assert_eq!(got.unwrap(), want, "step {i}");
        }
    }

    #[test]
    fn continuous_mode_keeps_membrane_history_and_matches_a_hand_run() {
        let snn = Snn::new(SnnConfig::default(), 3);
        let p = Predictor::new(snn.forward(), Mode::Continuous);
        let xs: Vec<[f32; N_FEATURES]> = (0..30)
            .map(|i| std::array::from_fn(|f| (i as f32 * 0.37 + f as f32).sin() * 2.5))
            .collect();
        // Reference from the model's equations, written out here (not the model's kernel):
        // I = W1 x + b1, u = β u + I − s θ (subtractive reset), s = [u > θ], never reset to
        // rest; p = softmax(W2 r + b2), r the spike rate over the last 12 steps.
        let (w1, b1, w2, b2) = (snn.w1(), snn.b1(), snn.w2(), snn.b2());
        let (beta, theta) = (snn.beta(), snn.config().threshold);
        let (mut u, mut s) = ([0f32; HIDDEN], [0f32; HIDDEN]);
        let mut spikes = Vec::new();
        let mut net = NetState::default();
        for (i, x) in xs.iter().enumerate() {
            for h in 0..HIDDEN {
                let current: f32 = b1[h]
                    + (0..N_FEATURES)
                        .map(|f| w1[h * N_FEATURES + f] * x[f])
                        .sum::<f32>();
                u[h] = beta * u[h] + current - s[h] * theta;
                s[h] = f32::from(u8::from(u[h] > theta));
            }
            spikes.push(s);
            let got = p.step(&mut net, x);
            if i + 1 < WINDOW_STEPS {
                assert!(got.is_none());
                continue;
            }
            let rate: Vec<f32> = (0..HIDDEN)
                .map(|h| {
                    spikes[i + 1 - WINDOW_STEPS..=i]
                        .iter()
                        .map(|r| r[h])
                        .sum::<f32>()
                        / 12.0
                })
                .collect();
            let z: Vec<f64> = (0..N_CLASSES)
                .map(|c| {
                    f64::from(b2[c])
                        + (0..HIDDEN)
                            .map(|h| f64::from(w2[c * HIDDEN + h] * rate[h]))
                            .sum::<f64>()
                })
                .collect();
            let top = z.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let total: f64 = z.iter().map(|v| (v - top).exp()).sum();
            let got = got.unwrap();
            for c in 0..N_CLASSES {
                let want = (z[c] - top).exp() / total;
                assert!(
                    (f64::from(got[c]) - want).abs() < 1e-5,
                    "step {i}: {got:?} vs {z:?}"
                );
            }
        }
        assert!(
            spikes.iter().flatten().any(|&v| v > 0.0) && spikes.iter().flatten().any(|&v| v == 0.0),
            "the inputs make some neurons spike and others not"
        );
    }
}
