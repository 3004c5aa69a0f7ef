//! Analytic operation counts of the comparison models, per 12-step window. Only
//! multiply-accumulates are counted (as NeuroBench's MACs); bias additions and non-linearities
//! (tanh, σ, softmax) are not charged, for the SNN's ANN-equivalent alike.
//!
//! | model | MACs per window |
//! |---|---|
//! | ANN-equivalent of the SNN | `Σ_projections T · n_in · n_out + n_readout_in · n_out` (every synop a MAC) |
//! | ESN | `T · (nnz(W_in) + nnz(W) + N) + 3 N`: input and recurrent weights actually present, one leak MAC `h += a (tanh(·) − h)` per unit and step, readout on `h_T` |
//! | LSTM | `T · (4H (F + H) + 3H) + 3H`: the four gates, the three element-wise products `f⊙c`, `i⊙g`, `o⊙tanh c`, readout on `h_T` |

use serde::Serialize;
use spikelane_engine::{Accesses, EnergyPreset, Footprint, Network};
use spikelane_models::Esn;

/// MACs of one model per window, with how they were counted.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BaselineMacs {
    pub model: String,
    pub macs_per_window: u64,
    pub formula: String,
    /// Weights stored (trainable and fixed, biases included): the footprint its data
    /// movement is charged at.
    pub param_words: u64,
}

impl BaselineMacs {
    /// pJ per window under `preset`: its MACs, plus one parameter read per MAC from the
    /// memory level holding its `param_words` (its state traffic is not charged: a lower bound).
    pub fn energy_pj(&self, preset: &EnergyPreset) -> f64 {
        let reads = Accesses {
            param_reads: self.macs_per_window,
            ..Accesses::default()
        };
        let footprint = Footprint {
            param_words: self.param_words,
            state_words: 0,
        };
        self.macs_per_window as f64 * preset.mac_pj
            + preset.memory.energy(&reads, &footprint).total()
    }
}

/// The ANN-equivalent of `network` over `steps` steps: the same topology with real-valued
/// activations, every synapse a MAC.
pub fn ann_equivalent(network: &Network, steps: u64) -> BaselineMacs {
    let per_step: u64 = network
        .projections()
        .iter()
        .map(|p| p.weights.len() as u64)
        .sum();
    let readout = network.readout().synapses() as u64;
    let biases: u64 = network
        .projections()
        .iter()
        .map(|p| p.bias.len() as u64)
        .sum::<u64>()
        + network.readout().bias.len() as u64;
    BaselineMacs {
        param_words: per_step + readout + biases,
        model: "ann".into(),
        macs_per_window: steps * per_step + readout,
        formula: format!("T · Σ n_in·n_out + readout = {steps} · {per_step} + {readout}"),
    }
}

/// The ESN baseline, counting the reservoir weights actually present.
pub fn esn(esn: &Esn, steps: u64, classes: u64) -> BaselineMacs {
    let r = esn.reservoir();
    let w_in = r.w_in.iter().filter(|&&w| w != 0.0).count() as u64;
    let w = r.val.iter().filter(|&&w| w != 0.0).count() as u64;
    let n = r.units as u64;
    BaselineMacs {
        param_words: w_in + w + classes * (n + 1),
        model: "esn".into(),
        macs_per_window: steps * (w_in + w + n) + classes * n,
        formula: format!(
            "T · (nnz(W_in) + nnz(W) + N) + C · N = {steps} · ({w_in} + {w} + {n}) + {classes} · {n}"
        ),
    }
}

/// The LSTM baseline with `hidden` cells and `features` inputs.
pub fn lstm(hidden: u64, features: u64, steps: u64, classes: u64) -> BaselineMacs {
    let h = hidden;
    BaselineMacs {
        param_words: 4 * h * (features + h + 1) + classes * (h + 1),
        model: "lstm".into(),
        macs_per_window: steps * (4 * h * (features + h) + 3 * h) + classes * h,
        formula: format!(
            "T · (4H (F + H) + 3H) + C · H = {steps} · (4·{h}·({features} + {h}) + 3·{h}) + {classes} · {h}"
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lstm_of_the_paper() {
        // 12 · (4·256·261 + 768) + 3·256 = 12 · 268,032 + 768
        assert_eq!(lstm(256, 5, 12, 3).macs_per_window, 3_217_152);
        // 4 (256 (5 + 256) + 256) + 3 (256 + 1), the LSTM's parameter count.
        assert_eq!(lstm(256, 5, 12, 3).param_words, 269_059);
        // 1,076,236 B of fp32 parameters exceed the 1 MB SRAM (1,048,576 B): DRAM, 1,300 pJ per
        // 64 bits = 650 pJ per read, plus 4.6 per MAC; at int8 (269,059 B) the 1 MB SRAM,
        // 100 · 8 / 64 = 12.5 pJ per read plus 0.23.
        let fp32 = EnergyPreset::builtin("cmos45-fp32").unwrap();
        let e = lstm(256, 5, 12, 3).energy_pj(&fp32);
        assert!((e - 3_217_152.0 * (4.6 + 650.0)).abs() < 1e-3, "{e}");
        let int8 = EnergyPreset::builtin("cmos45-int8").unwrap();
        let e = lstm(256, 5, 12, 3).energy_pj(&int8);
        assert!((e - 3_217_152.0 * (0.23 + 12.5)).abs() < 1e-3, "{e}");
    }

    #[test]
    fn esn_counts_the_default_reservoir() {
        let e = Esn::new(&spikelane_models::EsnConfig::default()).unwrap();
        // 500 × 5 input weights, 10 recurrent connections per unit, 500 leak MACs, 3 × 500 readout.
        assert_eq!(
            esn(&e, 12, 3).macs_per_window,
            12 * (2500 + 5000 + 500) + 1500
        );
    }
}
