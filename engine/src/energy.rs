//! Energy estimates: a cost per counted operation (RON presets with their sources), applied to
//! the counts of an event-driven run to compare, per layer:
//!
//! - **event**: `MACs·E_mac + ACs·E_ac + (membrane updates + synapse updates + prediction
//!   evals)·E_update + (neuron-steps − membrane updates)·E_idle + queue ops·E_queue`
//!   (effective counts of the run);
//! - **dense**: the same SNN run clock-driven without zero-skipping: `real-input synops·E_mac +
//!   spike-input synops·E_ac + (neuron-steps + synapse updates)·E_update` (both executors update
//!   every synaptic current every step, so the counts agree);
//! - **ANN-equivalent**: the same topology with real-valued activations, every synop a MAC:
//!   `synops·E_mac` (activation functions are not charged).
//!
//! Built-in presets (embedded with `include_str!`, loadable by name): `cmos45-fp32`,
//! `cmos45-int8` (Horowitz, ISSCC 2014) and `loihi` (Davies et al. 2018). A user preset is the
//! same RON structure, loaded with [`EnergyPreset::from_ron`].

use crate::counts::OpCounts;
use crate::error::PresetError;
use serde::{Deserialize, Serialize};

const BUILTIN: [&str; 3] = [
    include_str!("../presets/cmos45_fp32.ron"),
    include_str!("../presets/cmos45_int8.ron"),
    include_str!("../presets/loihi.ron"),
];

/// Energy per operation, in picojoules, with where the figures come from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EnergyPreset {
    pub name: String,
    /// Citation of the figures.
    pub source: String,
    /// How the costs were derived from the source.
    pub notes: String,
    pub mac_pj: f64,
    pub ac_pj: f64,
    pub neuron_update_pj: f64,
    pub neuron_idle_pj: f64,
    pub queue_op_pj: f64,
}

impl EnergyPreset {
    /// Parses and checks a RON preset.
    pub fn from_ron(text: &str) -> Result<Self, PresetError> {
        let preset: Self = ron::from_str(text)?;
        let costs = [
            ("mac_pj", preset.mac_pj),
            ("ac_pj", preset.ac_pj),
            ("neuron_update_pj", preset.neuron_update_pj),
            ("neuron_idle_pj", preset.neuron_idle_pj),
            ("queue_op_pj", preset.queue_op_pj),
        ];
        for (field, value) in costs {
            if !(value.is_finite() && value >= 0.0) {
                return Err(PresetError::Cost {
                    name: preset.name,
                    field,
                    value,
                });
            }
        }
        Ok(preset)
    }

    /// The built-in presets.
    pub fn builtins() -> Vec<Self> {
        BUILTIN
            .iter()
            .filter_map(|text| Self::from_ron(text).ok())
            .collect()
    }

    /// A built-in preset by name (`cmos45-fp32`, `cmos45-int8`, `loihi`).
    pub fn builtin(name: &str) -> Result<Self, PresetError> {
        let all = Self::builtins();
        let known = all
            .iter()
            .map(|p| p.name.as_str())
            .collect::<Vec<_>>()
            .join(", ");
        all.iter()
            .find(|p| p.name == name)
            .cloned()
            .ok_or(PresetError::Unknown {
                name: name.to_owned(),
                known,
            })
    }
}

/// Energies of one layer, in picojoules.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LayerEnergy {
    pub name: String,
    pub event_pj: f64,
    pub dense_pj: f64,
    pub ann_pj: f64,
}

/// Per-layer and total energies of one set of counts under one preset.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EnergyReport {
    pub preset: String,
    pub layers: Vec<LayerEnergy>,
    pub total_event_pj: f64,
    pub total_dense_pj: f64,
    pub total_ann_pj: f64,
}

impl EnergyReport {
    /// Energies of the runs counted in `counts` (from an [`EventExecutor`](crate::EventExecutor)).
    pub fn new(counts: &OpCounts, preset: &EnergyPreset) -> Self {
        let e = preset;
        let layers: Vec<LayerEnergy> = counts
            .layers()
            .into_iter()
            .map(|l| {
                let idle = l.neuron_steps.saturating_sub(l.membrane_updates);
                let event_pj = l.effective_macs as f64 * e.mac_pj
                    + l.effective_acs as f64 * e.ac_pj
                    + (l.membrane_updates + l.synapse_updates + l.prediction_evals) as f64
                        * e.neuron_update_pj
                    + idle as f64 * e.neuron_idle_pj
                    + l.queue_ops as f64 * e.queue_op_pj;
                let spike_synops = l.dense_synops - l.dense_real_synops;
                let dense_pj = l.dense_real_synops as f64 * e.mac_pj
                    + spike_synops as f64 * e.ac_pj
                    + (l.neuron_steps + l.synapse_updates) as f64 * e.neuron_update_pj;
                let ann_pj = l.dense_synops as f64 * e.mac_pj;
                LayerEnergy {
                    name: l.name,
                    event_pj,
                    dense_pj,
                    ann_pj,
                }
            })
            .collect();
        Self {
            preset: preset.name.clone(),
            total_event_pj: layers.iter().map(|l| l.event_pj).sum(),
            total_dense_pj: layers.iter().map(|l| l.dense_pj).sum(),
            total_ann_pj: layers.iter().map(|l| l.ann_pj).sum(),
            layers,
        }
    }
}
