//! Operation counts, NeuroBench-compatible, per projection and per population.
//!
//! | count | meaning |
//! |---|---|
//! | `dense_synops` | synaptic operations of a dense execution: `in x out` per projection per step (per run for the readout), whatever the data |
//! | `effective_macs` | multiply-accumulates actually needed with a real-valued input: dense executor, `x_j ≠ 0` and `w_ij ≠ 0` (NeuroBench); event executor, the updates `w_ij Δx_j` it performs (`Δx_j ≠ 0`, `w_ij ≠ 0`) |
//! | `effective_acs` | accumulates with a spike input: spike `s_j = 1` and `w_ij ≠ 0` |
//! | `synapse_updates` | synaptic-current computations `syn = α syn + I` of populations with a [`Synapse`](crate::Synapse): one per neuron per step in both executors |
//! | `membrane_updates` | LIF state computations: dense, one per neuron per step; event (f32), one per processed neuron-step (`ActiveSet`: every neuron of a stepped block of [`LANES`](crate::LANES)) plus one per closed-form catch-up (`k` skipped steps cost one update); event (fixed point), catch-ups replay every skipped step and cost `k` |
//! | `prediction_evals` | event executor only: trajectory evaluations spent predicting the next threshold crossing (queued strategies), or `can_cross` bounds evaluated (`ActiveSet`: one per stepped neuron that did not spike and was touched or has just reset) |
//! | `events` | input events received (projections: source events delivered; populations: spikes emitted and predicted crossings processed) |
//! | `queue_ops` | event executor only: scheduler insertions, in-place reschedules, removals and pops |
//!
//! Shapes ride along (not summed): a projection's `inputs` and `outputs`, a population's
//! `neurons`; with them a layer's `dense_input_reads` (`Σ dense_synops / outputs`: one read of
//! each source value per projection call) and the parameter and state footprints of
//! [`crate::memory`] follow from the counts alone.
//!
//! Counts add up over runs with `+=`, so a profile over many windows is one [`OpCounts`].

use serde::{Deserialize, Serialize};
use std::ops::{Add, AddAssign};

/// Counts of one projection (or of the readout).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ProjectionCounts {
    pub name: String,
    /// Index of the target population (`None` for the readout).
    pub target: Option<usize>,
    /// Whether the source is real-valued (MACs) or spikes (ACs).
    pub real_valued: bool,
    pub dense_synops: u64,
    pub effective_macs: u64,
    pub effective_acs: u64,
    /// Source events delivered through this projection (input changes or spikes).
    pub events: u64,
    /// Source width (shape, not summed).
    #[serde(default)]
    pub inputs: u64,
    /// Target width (shape, not summed).
    #[serde(default)]
    pub outputs: u64,
}

impl ProjectionCounts {
    fn absorb(&mut self, other: &Self) {
        if self.name.is_empty() {
            self.name.clone_from(&other.name);
            self.target = other.target;
            self.real_valued = other.real_valued;
            self.inputs = other.inputs;
            self.outputs = other.outputs;
        }
        self.dense_synops += other.dense_synops;
        self.effective_macs += other.effective_macs;
        self.effective_acs += other.effective_acs;
        self.events += other.events;
    }
}

/// Counts of one LIF population.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct PopulationCounts {
    pub name: String,
    /// Population size (shape, not summed).
    #[serde(default)]
    pub neurons: u64,
    /// Neurons x steps of the runs (what a clock-driven executor updates).
    pub neuron_steps: u64,
    pub membrane_updates: u64,
    /// Synaptic-current updates (populations with a synapse only).
    #[serde(default)]
    pub synapse_updates: u64,
    pub prediction_evals: u64,
    pub spikes: u64,
    /// Predicted threshold crossings popped from the scheduler.
    pub crossing_events: u64,
    pub queue_ops: u64,
}

impl PopulationCounts {
    fn absorb(&mut self, other: &Self) {
        if self.name.is_empty() {
            self.name.clone_from(&other.name);
            self.neurons = other.neurons;
        }
        self.neuron_steps += other.neuron_steps;
        self.membrane_updates += other.membrane_updates;
        self.synapse_updates += other.synapse_updates;
        self.prediction_evals += other.prediction_evals;
        self.spikes += other.spikes;
        self.crossing_events += other.crossing_events;
        self.queue_ops += other.queue_ops;
    }

    /// Fraction of neuron-steps without a spike, `1 - spikes / neuron_steps`.
    pub fn activation_sparsity(&self) -> f64 {
        if self.neuron_steps == 0 {
            return 1.0;
        }
        1.0 - self.spikes as f64 / self.neuron_steps as f64
    }
}

/// Everything one or more runs did.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct OpCounts {
    pub runs: u64,
    pub steps: u64,
    /// Input events in the stimuli (real-value changes, including unchanged values, and spikes).
    pub input_events: u64,
    /// In the network's projection order.
    pub projections: Vec<ProjectionCounts>,
    /// In the network's population order.
    pub populations: Vec<PopulationCounts>,
    pub readout: ProjectionCounts,
}

/// One layer of a report: a population with its incoming projections, or the readout.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LayerCounts {
    pub name: String,
    pub dense_synops: u64,
    /// Dense synops whose source is real-valued (charged as MACs by a dense run).
    pub dense_real_synops: u64,
    /// Source values read by a dense execution: `dense_synops / outputs` per incoming projection.
    #[serde(default)]
    pub dense_input_reads: u64,
    pub effective_macs: u64,
    pub effective_acs: u64,
    /// Zero for the readout.
    pub neuron_steps: u64,
    pub membrane_updates: u64,
    #[serde(default)]
    pub synapse_updates: u64,
    pub prediction_evals: u64,
    pub spikes: u64,
    pub events: u64,
    /// Source events delivered into the layer by its projections (input changes, spikes).
    #[serde(default)]
    pub routed_events: u64,
    pub queue_ops: u64,
}

impl OpCounts {
    /// All events: input events, spikes and predicted crossings.
    pub fn events(&self) -> u64 {
        self.input_events
            + self
                .populations
                .iter()
                .map(|p| p.spikes + p.crossing_events)
                .sum::<u64>()
    }

    /// Totals over projections and the readout: `(dense_synops, effective_macs, effective_acs)`.
    pub fn synaptic_totals(&self) -> (u64, u64, u64) {
        self.projections
            .iter()
            .chain(std::iter::once(&self.readout))
            .fold((0, 0, 0), |acc, p| {
                (
                    acc.0 + p.dense_synops,
                    acc.1 + p.effective_macs,
                    acc.2 + p.effective_acs,
                )
            })
    }

    /// Total membrane updates.
    pub fn membrane_updates(&self) -> u64 {
        self.populations.iter().map(|p| p.membrane_updates).sum()
    }

    /// Total synaptic-current updates.
    pub fn synapse_updates(&self) -> u64 {
        self.populations.iter().map(|p| p.synapse_updates).sum()
    }

    /// Total scheduler operations.
    pub fn queue_ops(&self) -> u64 {
        self.populations.iter().map(|p| p.queue_ops).sum()
    }

    /// Per layer: each population with its incoming projections, then the readout.
    pub fn layers(&self) -> Vec<LayerCounts> {
        let mut layers: Vec<LayerCounts> = self
            .populations
            .iter()
            .map(|p| LayerCounts {
                name: p.name.clone(),
                neuron_steps: p.neuron_steps,
                membrane_updates: p.membrane_updates,
                synapse_updates: p.synapse_updates,
                prediction_evals: p.prediction_evals,
                spikes: p.spikes,
                events: p.spikes + p.crossing_events,
                queue_ops: p.queue_ops,
                ..LayerCounts::default()
            })
            .collect();
        let mut readout = LayerCounts {
            name: self.readout.name.clone(),
            ..LayerCounts::default()
        };
        for proj in self
            .projections
            .iter()
            .chain(std::iter::once(&self.readout))
        {
            let layer = match proj.target.and_then(|t| layers.get_mut(t)) {
                Some(layer) => layer,
                None => &mut readout,
            };
            layer.dense_synops += proj.dense_synops;
            if proj.real_valued {
                layer.dense_real_synops += proj.dense_synops;
            }
            layer.effective_macs += proj.effective_macs;
            layer.effective_acs += proj.effective_acs;
            layer.events += proj.events;
            layer.routed_events += proj.events;
            layer.dense_input_reads += proj.dense_synops.checked_div(proj.outputs).unwrap_or(0);
        }
        layers.push(readout);
        layers
    }
}

impl AddAssign<&OpCounts> for OpCounts {
    /// Sums counts layer by layer (by index); an empty (default) left side takes the right's shape.
    fn add_assign(&mut self, other: &OpCounts) {
        self.runs += other.runs;
        self.steps += other.steps;
        self.input_events += other.input_events;
        if self.projections.len() < other.projections.len() {
            self.projections
                .resize_with(other.projections.len(), Default::default);
        }
        for (a, b) in self.projections.iter_mut().zip(&other.projections) {
            a.absorb(b);
        }
        if self.populations.len() < other.populations.len() {
            self.populations
                .resize_with(other.populations.len(), Default::default);
        }
        for (a, b) in self.populations.iter_mut().zip(&other.populations) {
            a.absorb(b);
        }
        self.readout.absorb(&other.readout);
    }
}

impl Add for OpCounts {
    type Output = OpCounts;
    fn add(mut self, other: OpCounts) -> OpCounts {
        self += &other;
        self
    }
}

impl OpCounts {
    /// Zeroes every count, keeps the names and shape, and sets up one run of `steps` steps.
    pub(crate) fn clear_for_run(&mut self, steps: u32, sizes: &[usize]) {
        let steps64 = u64::from(steps);
        self.runs = 1;
        self.steps = steps64;
        self.input_events = 0;
        for p in self
            .projections
            .iter_mut()
            .chain(std::iter::once(&mut self.readout))
        {
            p.dense_synops = 0;
            p.effective_macs = 0;
            p.effective_acs = 0;
            p.events = 0;
        }
        for (p, &n) in self.populations.iter_mut().zip(sizes) {
            *p = PopulationCounts {
                name: std::mem::take(&mut p.name),
                neurons: p.neurons,
                neuron_steps: n as u64 * steps64,
                ..Default::default()
            };
        }
    }
}
