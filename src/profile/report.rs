//! The profile report: counts, energies and the verdict, built from an [`EncoderRun`] and
//! energy presets. Every figure is derived from the executors' counts (or, for the ANN / ESN /
//! LSTM comparisons, from the analytic MAC counts of [`super::baselines`]); none is typed in.
//!
//! JSON keys (stable): `model_file`, `windows_file`, `split`, `arithmetic`, `windows`, `encoder`
//! ([`EncoderInfo`]), `accuracy` ([`Accuracy`]), `totals` (`event`, `dense`: [`CountSummary`]
//! summed over the windows), `per_window` ([`PerWindow`]: mean, min and max of the event run),
//! `layers` ([`LayerReport`]), `baselines` ([`BaselineMacs`]), `energy` ([`PresetEnergy`], one
//! per preset) and `verdict` (sentences).
//!
//! Per preset, `*_pj` and `layers[].{event,dense,ann}_pj` are compute only (as before data
//! movement was modelled); `layers[].{event,dense,ann}_memory` (`param_pj`, `state_pj`,
//! `route_pj`) and `deployment` ([`Deployment`], per window: compute, memory and their sum for
//! the event-driven run, the dense run, the ANN-equivalent under the preset and at 45 nm fp32 and
//! int8) add data movement (`spikelane_engine::memory`).

use super::baselines::BaselineMacs;
use super::run::{EncoderRun, WindowCounts};
use serde::Serialize;
use spikelane_encoders::Encoder;
use spikelane_engine::{
    EnergyPreset, EnergyReport, LayerCounts, MemoryEnergy, Network, OpCounts, ann_counts,
};

/// Which model and data the report is about.
#[derive(Clone, Debug, Serialize)]
pub struct ReportMeta {
    pub model_file: String,
    pub windows_file: String,
    pub split: String,
}

/// The encoder and what it costs.
#[derive(Clone, Debug, Serialize)]
pub struct EncoderInfo {
    pub name: String,
    /// Its configuration, as given.
    pub config: String,
    /// Features per sample (the trained network's inputs).
    pub features: usize,
    pub input_kind: String,
    /// Inputs of the encoded group (`features · channels`).
    pub inputs: usize,
    pub steps_per_window: u32,
    pub cost_formula: String,
    pub max_events_per_sample_feature: u64,
    /// Whether the adapted network keeps the trained model's time base and current.
    pub fits_trained_model: bool,
}

/// Accuracy under the encoder, measured on the executors; `null` when the encoder does not
/// fit the trained model (see `note`).
#[derive(Clone, Debug, Serialize)]
pub struct Accuracy {
    /// Natural-distribution accuracy, event executor.
    pub event: Option<f64>,
    pub dense: Option<f64>,
    /// Mean recall over the classes present, event executor.
    pub balanced_event: Option<f64>,
    pub balanced_dense: Option<f64>,
    /// Fraction of windows on which the event and dense executors predict the same class.
    pub executors_agree: f64,
    pub note: String,
}

/// Counts of a set of runs, with the derived sparsities.
#[derive(Clone, Debug, Serialize)]
pub struct CountSummary {
    pub runs: u64,
    pub input_events: u64,
    /// Input events, spikes and predicted crossings.
    pub events: u64,
    pub dense_synops: u64,
    pub effective_macs: u64,
    pub effective_acs: u64,
    pub neuron_steps: u64,
    pub membrane_updates: u64,
    pub prediction_evals: u64,
    pub spikes: u64,
    pub queue_ops: u64,
    /// `1 − spikes / neuron_steps` over all populations.
    pub activation_sparsity: f64,
}

impl CountSummary {
    /// The summary of `counts`.
    pub fn of(counts: &OpCounts) -> Self {
        let (dense_synops, effective_macs, effective_acs) = counts.synaptic_totals();
        let neuron_steps: u64 = counts.populations.iter().map(|p| p.neuron_steps).sum();
        let spikes: u64 = counts.populations.iter().map(|p| p.spikes).sum();
        Self {
            runs: counts.runs,
            input_events: counts.input_events,
            events: counts.events(),
            dense_synops,
            effective_macs,
            effective_acs,
            neuron_steps,
            membrane_updates: counts.membrane_updates(),
            prediction_evals: counts.populations.iter().map(|p| p.prediction_evals).sum(),
            spikes,
            queue_ops: counts.queue_ops(),
            activation_sparsity: if neuron_steps == 0 {
                1.0
            } else {
                1.0 - spikes as f64 / neuron_steps as f64
            },
        }
    }
}

/// Summed counts of both executors.
#[derive(Clone, Debug, Serialize)]
pub struct Totals {
    pub event: CountSummary,
    pub dense: CountSummary,
}

/// Mean per window.
#[derive(Clone, Debug, Serialize)]
pub struct WindowMeans {
    pub input_events: f64,
    pub events: f64,
    pub effective_macs: f64,
    pub effective_acs: f64,
    pub membrane_updates: f64,
    pub spikes: f64,
    pub queue_ops: f64,
}

/// Per-window spread of the event run's counts.
#[derive(Clone, Debug, Serialize)]
pub struct PerWindow {
    pub mean: WindowMeans,
    pub min: WindowCounts,
    pub max: WindowCounts,
}

/// One layer (a population with its incoming projections, or the readout), both executors.
#[derive(Clone, Debug, Serialize)]
pub struct LayerReport {
    pub name: String,
    pub event: LayerCounts,
    pub dense: LayerCounts,
    /// `1 − spikes / neuron_steps` (`null` for the readout).
    pub activation_sparsity: Option<f64>,
}

/// Where a layer's event-driven energy goes, pJ over the set.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Breakdown {
    pub mac_pj: f64,
    pub ac_pj: f64,
    /// Membrane and synapse updates and crossing predictions.
    pub update_pj: f64,
    pub idle_pj: f64,
    pub queue_pj: f64,
}

impl Breakdown {
    fn of(l: &LayerCounts, e: &EnergyPreset) -> Self {
        Self {
            mac_pj: l.effective_macs as f64 * e.mac_pj,
            ac_pj: l.effective_acs as f64 * e.ac_pj,
            update_pj: (l.membrane_updates + l.synapse_updates + l.prediction_evals) as f64
                * e.neuron_update_pj,
            idle_pj: l.neuron_steps.saturating_sub(l.membrane_updates) as f64 * e.neuron_idle_pj,
            queue_pj: l.queue_ops as f64 * e.queue_op_pj,
        }
    }

    /// The sum of the parts.
    pub fn total(&self) -> f64 {
        self.mac_pj + self.ac_pj + self.update_pj + self.idle_pj + self.queue_pj
    }
}

/// A layer's energies over the set, pJ.
#[derive(Clone, Debug, Serialize)]
pub struct LayerEnergyRow {
    pub name: String,
    /// Event-driven run (its effective counts).
    pub event_pj: f64,
    /// Dense clock-driven run, no zero-skipping (its counts).
    pub dense_pj: f64,
    /// ANN-equivalent of the trained topology (analytic MACs).
    pub ann_pj: f64,
    pub event_breakdown: Breakdown,
    /// Data movement of each execution over the set.
    pub event_memory: MemoryEnergy,
    pub dense_memory: MemoryEnergy,
    pub ann_memory: MemoryEnergy,
}

/// Compute and data movement of one execution, pJ per window.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Split {
    pub compute_pj: f64,
    pub memory_pj: f64,
    /// `compute_pj + memory_pj`.
    pub total_pj: f64,
}

impl Split {
    fn new(compute_pj: f64, memory_pj: f64) -> Self {
        Self {
            compute_pj,
            memory_pj,
            total_pj: compute_pj + memory_pj,
        }
    }
}

/// The deployment figures of one preset, per window: compute plus data movement.
#[derive(Clone, Debug, Serialize)]
pub struct Deployment {
    pub event: Split,
    pub dense: Split,
    /// The ANN-equivalent under this preset.
    pub ann: Split,
    /// The ANN-equivalent on 45 nm CMOS at fp32 and int8 (`cmos45-fp32`, `cmos45-int8`), the
    /// same accounting whatever this preset is.
    pub ann_fp32: Split,
    pub ann_int8: Split,
    /// Totals over totals.
    pub event_over_dense: f64,
    pub event_over_ann_fp32: f64,
    pub event_over_ann_int8: f64,
}

/// Energies of the compared executions, pJ (per window or over the set).
#[derive(Clone, Debug, Serialize)]
pub struct Energies {
    pub event: f64,
    pub dense: f64,
    /// The dense run charged only for its non-zero operands (NeuroBench's effective counts on a
    /// clock-driven machine).
    pub dense_zero_skip: f64,
    pub ann: f64,
    pub esn: Option<f64>,
    pub lstm: Option<f64>,
}

impl Energies {
    fn scaled(&self, k: f64) -> Self {
        Self {
            event: self.event * k,
            dense: self.dense * k,
            dense_zero_skip: self.dense_zero_skip * k,
            ann: self.ann * k,
            esn: self.esn.map(|v| v * k),
            lstm: self.lstm.map(|v| v * k),
        }
    }
}

/// Everything under one energy preset.
#[derive(Clone, Debug, Serialize)]
pub struct PresetEnergy {
    pub preset: String,
    /// The preset's costs per operation and their source.
    pub costs: EnergyPreset,
    pub total_pj: Energies,
    pub per_window_pj: Energies,
    pub event_over_dense: f64,
    pub event_over_ann: f64,
    pub layers: Vec<LayerEnergyRow>,
    pub deployment: Deployment,
}

/// The whole profile.
#[derive(Clone, Debug, Serialize)]
pub struct ProfileReport {
    #[serde(flatten)]
    pub meta: ReportMeta,
    /// What both executors computed in: `f32`, or a quantised model's fixed point.
    pub arithmetic: String,
    pub windows: usize,
    pub encoder: EncoderInfo,
    pub accuracy: Accuracy,
    pub totals: Totals,
    pub per_window: PerWindow,
    pub layers: Vec<LayerReport>,
    pub baselines: Vec<BaselineMacs>,
    pub energy: Vec<PresetEnergy>,
    pub verdict: Vec<String>,
}

/// Inputs of [`ProfileReport::new`] besides the run.
pub struct ReportInputs<'a> {
    pub meta: ReportMeta,
    /// The executors' arithmetic, as the report states it.
    pub arithmetic: String,
    pub encoder: &'a dyn Encoder,
    pub encoder_config: String,
    /// The trained network (before adaptation): the topology of the ANN-equivalent.
    pub trained: &'a Network,
    /// Samples per window (the trained time base).
    pub samples: u64,
    pub labels: &'a [u8],
    pub presets: &'a [EnergyPreset],
    /// Analytic MACs per window of the ANN-equivalent, ESN and LSTM (by `model` name).
    pub baselines: Vec<BaselineMacs>,
}

/// Per layer of `network` (populations, then the readout), the ANN-equivalent's MACs per window.
pub fn ann_layer_macs(network: &Network, samples: u64) -> Vec<u64> {
    let mut layers: Vec<u64> = network
        .populations()
        .iter()
        .enumerate()
        .map(|(p, _)| {
            network
                .projections()
                .iter()
                .filter(|proj| proj.target.0 == p)
                .map(|proj| samples * proj.weights.len() as u64)
                .sum()
        })
        .collect();
    layers.push(network.readout().synapses() as u64);
    layers
}

fn baseline(baselines: &[BaselineMacs], model: &str) -> Option<u64> {
    baselines
        .iter()
        .find(|b| b.model == model)
        .map(|b| b.macs_per_window)
}

impl ProfileReport {
    /// Builds the report of `run`.
    pub fn new(run: &EncoderRun, inputs: ReportInputs) -> Self {
        let n = run.per_window.len();
        let encoder = inputs.encoder;
        let fits = encoder.fits_trained_model();
        let accuracy = Accuracy {
            event: fits.then(|| run.accuracy_event(inputs.labels)),
            dense: fits.then(|| run.accuracy_dense(inputs.labels)),
            balanced_event: fits.then(|| run.balanced_accuracy_event(inputs.labels)),
            balanced_dense: fits.then(|| run.balanced_accuracy_dense(inputs.labels)),
            executors_agree: run.agreement(),
            note: if fits {
                format!(
                    "measured: argmax of the logits of each executor on the network adapted to the {} encoding, against the labels",
                    encoder.name()
                )
            } else {
                format!(
                    "not measured: the trained model does not fit the {} encoding (its time base differs), so only its counts are reported",
                    encoder.name()
                )
            },
        };
        let input = &run.network.inputs()[0];
        let info = EncoderInfo {
            name: encoder.name().into(),
            config: inputs.encoder_config.clone(),
            features: inputs.trained.input_width(),
            input_kind: format!("{:?}", input.kind).to_lowercase(),
            inputs: input.size,
            steps_per_window: run.steps,
            cost_formula: encoder.cost().formula,
            max_events_per_sample_feature: encoder.cost().max_per_sample_feature,
            fits_trained_model: fits,
        };
        let event_layers = run.event.layers();
        let dense_layers = run.dense.layers();
        let names = layer_names(&run.network);
        let layers: Vec<LayerReport> = event_layers
            .iter()
            .zip(&dense_layers)
            .zip(&names)
            .map(|((e, d), name)| LayerReport {
                name: name.clone(),
                event: e.clone(),
                dense: d.clone(),
                activation_sparsity: (e.neuron_steps > 0)
                    .then(|| 1.0 - e.spikes as f64 / e.neuron_steps as f64),
            })
            .collect();
        let ann_layers = ann_layer_macs(inputs.trained, inputs.samples);
        let energy = inputs
            .presets
            .iter()
            .map(|p| {
                preset_energy(
                    run,
                    p,
                    &AnnInputs {
                        macs: &ann_layers,
                        trained: inputs.trained,
                        samples: inputs.samples,
                    },
                    &inputs.baselines,
                    n,
                )
            })
            .collect();
        let mut report = Self {
            meta: inputs.meta,
            arithmetic: inputs.arithmetic,
            windows: n,
            encoder: info,
            accuracy,
            totals: Totals {
                event: CountSummary::of(&run.event),
                dense: CountSummary::of(&run.dense),
            },
            per_window: per_window(&run.per_window),
            layers,
            baselines: inputs.baselines,
            energy,
            verdict: Vec::new(),
        };
        report.verdict = super::verdict::verdict(&report, inputs.samples);
        report
    }
}

/// The name of each layer as the engine counts it (its populations, then the readout): a
/// population is named with the projections into it, whose synapses it counts, e.g.
/// `fc1 → lif`; the readout by its own name.
fn layer_names(network: &Network) -> Vec<String> {
    let mut names: Vec<String> = network
        .populations()
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let into: Vec<&str> = network
                .projections()
                .iter()
                .filter(|j| j.target.0 == i)
                .map(|j| j.name.as_str())
                .collect();
            if into.is_empty() {
                p.name.clone()
            } else {
                format!("{} → {}", into.join(" + "), p.name)
            }
        })
        .collect();
    names.push(network.readout().name.clone());
    names
}

/// What the ANN-equivalent's energies are computed from: its analytic MACs per layer and
/// window, and the trained topology (for its data movement).
struct AnnInputs<'a> {
    macs: &'a [u64],
    trained: &'a Network,
    samples: u64,
}

/// The ANN-equivalent's compute and data movement per window under `preset`.
fn ann_split(ann: &AnnInputs, preset: &EnergyPreset) -> Split {
    let macs: u64 = ann.macs.iter().sum();
    let counts = ann_counts(ann.trained, ann.samples as u32, 1);
    let memory = EnergyReport::new(&counts, preset).total_ann_memory_pj;
    Split::new(macs as f64 * preset.mac_pj, memory)
}

/// The ANN-equivalent under a built-in preset (`cmos45-fp32` or `cmos45-int8`).
fn ann_builtin(ann: &AnnInputs, name: &str) -> Split {
    EnergyPreset::builtin(name)
        .map(|p| ann_split(ann, &p))
        .unwrap_or_default()
}

fn preset_energy(
    run: &EncoderRun,
    preset: &EnergyPreset,
    ann: &AnnInputs,
    baselines: &[BaselineMacs],
    n: usize,
) -> PresetEnergy {
    let ann_layers = ann.macs;
    let event = EnergyReport::new(&run.event, preset);
    let dense = EnergyReport::new(&run.dense, preset);
    let ann_memory = EnergyReport::new(
        &ann_counts(ann.trained, ann.samples as u32, n as u64),
        preset,
    );
    let counts = run.event.layers();
    let names = layer_names(&run.network);
    let layers: Vec<LayerEnergyRow> = event
        .layers
        .iter()
        .zip(&dense.layers)
        .zip(&counts)
        .zip(&names)
        .enumerate()
        .map(|(i, (((e, d), c), name))| LayerEnergyRow {
            name: name.clone(),
            event_pj: e.event_pj,
            dense_pj: d.dense_pj,
            ann_pj: ann_layers.get(i).copied().unwrap_or(0) as f64 * n as f64 * preset.mac_pj,
            event_breakdown: Breakdown::of(c, preset),
            event_memory: e.event_memory,
            dense_memory: d.dense_memory,
            ann_memory: ann_memory
                .layers
                .get(i)
                .map(|l| l.ann_memory)
                .unwrap_or_default(),
        })
        .collect();
    let windows = n as f64;
    let mac_energy = |model: &str| baseline(baselines, model).map(|m| m as f64 * preset.mac_pj);
    let per_window = Energies {
        event: event.total_event_pj / windows,
        dense: dense.total_dense_pj / windows,
        dense_zero_skip: dense.total_event_pj / windows,
        ann: layers.iter().map(|l| l.ann_pj).sum::<f64>() / windows,
        esn: mac_energy("esn"),
        lstm: mac_energy("lstm"),
    };
    let split = |compute: f64, memory: f64| Split::new(compute / windows, memory / windows);
    let event_split = split(event.total_event_pj, event.total_event_memory_pj);
    let dense_split = split(dense.total_dense_pj, dense.total_dense_memory_pj);
    let (ann_fp32, ann_int8) = (
        ann_builtin(ann, "cmos45-fp32"),
        ann_builtin(ann, "cmos45-int8"),
    );
    let deployment = Deployment {
        event: event_split,
        dense: dense_split,
        ann: ann_split(ann, preset),
        ann_fp32,
        ann_int8,
        event_over_dense: event_split.total_pj / dense_split.total_pj,
        event_over_ann_fp32: event_split.total_pj / ann_fp32.total_pj,
        event_over_ann_int8: event_split.total_pj / ann_int8.total_pj,
    };
    PresetEnergy {
        preset: preset.name.clone(),
        costs: preset.clone(),
        deployment,
        total_pj: per_window.scaled(windows),
        event_over_dense: per_window.event / per_window.dense,
        event_over_ann: per_window.event / per_window.ann,
        per_window_pj: per_window,
        layers,
    }
}

fn per_window(rows: &[WindowCounts]) -> PerWindow {
    let n = rows.len().max(1) as f64;
    let mean = |f: fn(&WindowCounts) -> u64| rows.iter().map(f).sum::<u64>() as f64 / n;
    let fold = |pick: fn(u64, u64) -> u64| {
        let first = rows.first().cloned().unwrap_or_default();
        rows.iter().fold(first, |a, b| WindowCounts {
            input_events: pick(a.input_events, b.input_events),
            events: pick(a.events, b.events),
            effective_macs: pick(a.effective_macs, b.effective_macs),
            effective_acs: pick(a.effective_acs, b.effective_acs),
            membrane_updates: pick(a.membrane_updates, b.membrane_updates),
            spikes: pick(a.spikes, b.spikes),
            queue_ops: pick(a.queue_ops, b.queue_ops),
        })
    };
    PerWindow {
        mean: WindowMeans {
            input_events: mean(|w| w.input_events),
            events: mean(|w| w.events),
            effective_macs: mean(|w| w.effective_macs),
            effective_acs: mean(|w| w.effective_acs),
            membrane_updates: mean(|w| w.membrane_updates),
            spikes: mean(|w| w.spikes),
            queue_ops: mean(|w| w.queue_ops),
        },
        min: fold(u64::min),
        max: fold(u64::max),
    }
}
