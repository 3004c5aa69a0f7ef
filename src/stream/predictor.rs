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

use serde::Serialize;
use spikelane_datasets::{N_CLASSES, N_FEATURES, WINDOW_STEPS};
use spikelane_engine::EnergyPreset;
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

/// The operations of one update (the keys of its `ops` record). The trainer's kernel counts
/// none (all zero); the engine's per-vehicle state counts them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct UpdateCounts {
    pub macs: u64,
    pub acs: u64,
    pub membrane_updates: u64,
    pub events: u64,
}

/// Event-driven energy of one update's counts under `preset` (pJ).
pub fn update_energy_pj(preset: &EnergyPreset, c: &UpdateCounts) -> f64 {
    c.macs as f64 * preset.mac_pj
        + c.acs as f64 * preset.ac_pj
        + c.membrane_updates as f64 * preset.neuron_update_pj
}

/// One model step of a vehicle: its probabilities once 12 steps are held, and what it cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    pub probs: Option<[f32; N_CLASSES]>,
    pub counts: UpdateCounts,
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

    /// Consumes the vehicle's next normalised step: the class probabilities once 12 steps are
    /// held (every step after that), and the step's counts.
    #[inline]
    pub fn step(&self, net: &mut NetState, x: &[f32; N_FEATURES]) -> StepOutcome {
        StepOutcome {
            probs: self.probs(net, x),
            counts: UpdateCounts::default(),
        }
    }

    #[inline]
    fn probs(&self, net: &mut NetState, x: &[f32; N_FEATURES]) -> Option<[f32; N_CLASSES]> {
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
            let got = p.step(&mut net, x).probs;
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
        let fwd = snn.forward();
        let p = Predictor::new(fwd.clone(), Mode::Continuous);
        let xs: Vec<[f32; N_FEATURES]> = (0..30)
            .map(|i| std::array::from_fn(|f| (i as f32 * 0.37 + f as f32).sin() * 2.5))
            .collect();
        // Reference: one long run of the LIF neurons, rate over the last 12 spike rows.
        let (mut u, mut s) = ([0f32; HIDDEN], [0f32; HIDDEN]);
        let mut spikes = Vec::new();
        let mut net = NetState::default();
        for (i, x) in xs.iter().enumerate() {
            fwd.step(&fwd.current(x), &mut u, &mut s);
            spikes.push(s);
            let got = p.step(&mut net, x).probs;
            if i + 1 < WINDOW_STEPS {
                continue;
            }
            let mut rate = [0f32; HIDDEN];
            for row in &spikes[i + 1 - WINDOW_STEPS..=i] {
                for h in 0..HIDDEN {
                    rate[h] += row[h];
                }
            }
            let want = fwd.proba_from_rate(&rate.map(|c| c / WINDOW_STEPS as f32));
            assert_eq!(got.unwrap(), want, "step {i}");
        }
    }
}
