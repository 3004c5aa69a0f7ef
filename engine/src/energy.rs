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
//! Each of the three also gets its data movement, `*_memory` ([`crate::memory`]: parameter and
//! state reads and writes by memory level, routed events), from the preset's `memory` (absent:
//! zero, the compute-only figures above). `*_pj` stay compute only; compute + memory is the
//! deployment figure.
//!
//! Built-in presets (embedded with `include_str!`, loadable by name): `cmos45-fp32`,
//! `cmos45-int8` (Horowitz, ISSCC 2014) and `loihi` (Davies et al. 2018). A user preset is the
//! same RON structure, loaded with [`EnergyPreset::from_ron`].

use crate::counts::{OpCounts, PopulationCounts, ProjectionCounts};
use crate::error::PresetError;
use crate::memory::{Accesses, Footprint, MemoryEnergy, MemoryModel};
use crate::network::Network;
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
    /// Data-movement costs (absent in a preset: none charged).
    #[serde(default)]
    pub memory: MemoryModel,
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
        if let Err((field, value)) = preset.memory.check() {
            return Err(PresetError::MemoryCost {
                name: preset.name,
                field,
                value,
            });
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
    /// Data movement of the event-driven run, the dense run and the ANN-equivalent.
    pub event_memory: MemoryEnergy,
    pub dense_memory: MemoryEnergy,
    pub ann_memory: MemoryEnergy,
}

/// Per-layer and total energies of one set of counts under one preset.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EnergyReport {
    pub preset: String,
    pub layers: Vec<LayerEnergy>,
    pub total_event_pj: f64,
    pub total_dense_pj: f64,
    pub total_ann_pj: f64,
    /// Totals of the layers' `*_memory`.
    pub total_event_memory_pj: f64,
    pub total_dense_memory_pj: f64,
    pub total_ann_memory_pj: f64,
}

impl EnergyReport {
    /// Energies of the runs counted in `counts` (from an [`EventExecutor`](crate::EventExecutor)).
    pub fn new(counts: &OpCounts, preset: &EnergyPreset) -> Self {
        let e = preset;
        let footprint = Footprint::of(counts);
        let memory = |a: Accesses| e.memory.energy(&a, &footprint);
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
                    event_memory: memory(Accesses::event(&l)),
                    dense_memory: memory(Accesses::dense(&l)),
                    ann_memory: memory(Accesses::ann(&l)),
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
            total_event_memory_pj: layers.iter().map(|l| l.event_memory.total()).sum(),
            total_dense_memory_pj: layers.iter().map(|l| l.dense_memory.total()).sum(),
            total_ann_memory_pj: layers.iter().map(|l| l.ann_memory.total()).sum(),
            layers,
        }
    }
}

/// Counts of `runs` runs of the ANN-equivalent of `network` over `steps` steps: every synapse
/// of every projection once per step (`steps · in · out` dense synops, recurrent ones included),
/// every neuron once per step, the readout once per run; no spike, event or effective op.
/// [`EnergyReport::new`] on them gives the ANN's compute (`total_ann_pj`) and data movement
/// (`total_ann_memory_pj`) for `network`'s own topology, whatever an encoder made of its input.
pub fn ann_counts(network: &Network, steps: u32, runs: u64) -> OpCounts {
    let calls = runs * u64::from(steps);
    let projections = network
        .projections()
        .iter()
        .map(|p| {
            let (inputs, outputs) = (
                network.source_size(p.source) as u64,
                network.populations()[p.target.0].size as u64,
            );
            ProjectionCounts {
                name: p.name.clone(),
                target: Some(p.target.0),
                real_valued: true,
                dense_synops: calls * inputs * outputs,
                inputs,
                outputs,
                ..ProjectionCounts::default()
            }
        })
        .collect();
    let populations = network
        .populations()
        .iter()
        .map(|p| PopulationCounts {
            name: p.name.clone(),
            neurons: p.size as u64,
            neuron_steps: calls * p.size as u64,
            ..PopulationCounts::default()
        })
        .collect();
    let ro = network.readout();
    let ro_inputs = (ro.synapses() / ro.outputs.max(1)) as u64;
    OpCounts {
        runs,
        steps: calls,
        input_events: 0,
        projections,
        populations,
        readout: ProjectionCounts {
            name: ro.name.clone(),
            target: None,
            real_valued: true,
            dense_synops: runs * ro.synapses() as u64,
            inputs: ro_inputs,
            outputs: ro.outputs as u64,
            ..ProjectionCounts::default()
        },
    }
}
