//! Data movement: the memory accesses of a layer under each execution, and what they cost.
//!
//! An accounting model (not a trace of this CPU simulator's loads): what a chip executing the
//! network must read and write, counted from [`LayerCounts`]. One *word* is one parameter
//! (weight) of `param_bits` or one state value (membrane, held current, spike counter, input
//! value) of `state_bits`.
//!
//! | access | event-driven SNN | dense (clock-driven) SNN | ANN-equivalent |
//! |---|---|---|---|
//! | parameter reads | `MACs + ACs` (one weight per effective op) | `dense_synops` | `dense_synops` |
//! | input reads | 0 (the value travels with the event) | `dense_input_reads` | `dense_input_reads` |
//! | state reads | `2·membrane_updates` (u, held I) `+ MACs + ACs` (held I) `+ synapse_updates + queue_ops + spikes` | `neuron_steps + synapse_updates + spikes` | `neuron_steps` |
//! | state writes | `membrane_updates + MACs + ACs + synapse_updates + queue_ops + spikes` | `neuron_steps + synapse_updates + spikes` | `neuron_steps` |
//! | routed events | `routed_events` (input changes and spikes delivered) | 0 | 0 |
//!
//! The readout layer (`neuron_steps = 0`) reads its source values once per run
//! (`dense_input_reads`) in every execution; the event-driven readout reads only the weights of
//! non-zero rates. A spike increments its neuron's spike counter (one read, one write); the
//! ANN's neuron-step reads and writes the running sum of its temporal mean. Biases are left out,
//! as in NeuroBench's counts (a dense run would read one per neuron-step: leaving them out
//! favours dense and ANN, never the event-driven run).
//!
//! Energy: `reads·E_read(level) + writes·E_write(level) + routed·E_route`, with the cost of one
//! word access `E = level_pj · word_bits / access_bits` (a wide access fetches
//! `access_bits / word_bits` packed words, all used). Parameters sit in the first level large
//! enough for `param_words · param_bits / 8` bytes, state in the first level large enough for
//! `state_words · state_bits / 8` bytes (three words per neuron: u, held I, spike counter); a
//! footprint larger than every level is charged at the last. A preset without levels
//! (e.g. Loihi, whose per-operation figures include its memory accesses) charges routing only.

use crate::counts::{LayerCounts, OpCounts};
use serde::{Deserialize, Serialize};

/// One memory level: its capacity and the energy of one access of `access_bits`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MemoryLevel {
    pub name: String,
    pub capacity_bytes: u64,
    pub access_bits: u32,
    pub read_pj: f64,
    pub write_pj: f64,
}

/// A preset's data-movement costs (all zero by default: compute only, as presets without a
/// `memory` field).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MemoryModel {
    /// Bits of one stored parameter (weight).
    pub param_bits: u32,
    /// Bits of one stored state value.
    pub state_bits: u32,
    /// Smallest first.
    pub levels: Vec<MemoryLevel>,
    /// Energy to deliver one event (input change or spike) to a layer.
    pub route_pj: f64,
    /// Where the figures come from and how they were derived.
    pub source: String,
}

/// Memory accesses of one layer (module docs for the rules).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Accesses {
    pub param_reads: u64,
    pub input_reads: u64,
    pub state_reads: u64,
    pub state_writes: u64,
    pub routed_events: u64,
}

impl Accesses {
    /// An event-driven run's accesses.
    pub fn event(l: &LayerCounts) -> Self {
        let ops = l.effective_macs + l.effective_acs;
        let shared = l.synapse_updates + l.queue_ops + l.spikes;
        let readout = l.neuron_steps == 0;
        Self {
            param_reads: ops,
            input_reads: if readout { l.dense_input_reads } else { 0 },
            state_reads: 2 * l.membrane_updates + if readout { 0 } else { ops } + shared,
            state_writes: l.membrane_updates + if readout { 0 } else { ops } + shared,
            routed_events: l.routed_events,
        }
    }

    /// A dense (clock-driven) run's accesses.
    pub fn dense(l: &LayerCounts) -> Self {
        let state = l.neuron_steps + l.synapse_updates + l.spikes;
        Self {
            param_reads: l.dense_synops,
            input_reads: l.dense_input_reads,
            state_reads: state,
            state_writes: state,
            routed_events: 0,
        }
    }

    /// The ANN-equivalent's accesses (same topology and steps, real-valued activations).
    pub fn ann(l: &LayerCounts) -> Self {
        Self {
            param_reads: l.dense_synops,
            input_reads: l.dense_input_reads,
            state_reads: l.neuron_steps,
            state_writes: l.neuron_steps,
            routed_events: 0,
        }
    }
}

/// Words stored by a network: parameters (weights and biases) and state (three per neuron).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Footprint {
    pub param_words: u64,
    pub state_words: u64,
}

impl Footprint {
    /// The footprint of the network whose counts these are.
    pub fn of(counts: &OpCounts) -> Self {
        let param_words = counts
            .projections
            .iter()
            .chain(std::iter::once(&counts.readout))
            .map(|p| p.inputs * p.outputs + p.outputs)
            .sum();
        let neurons: u64 = counts.populations.iter().map(|p| p.neurons).sum();
        Self {
            param_words,
            state_words: 3 * neurons,
        }
    }
}

/// A layer's memory energy, pJ.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MemoryEnergy {
    pub param_pj: f64,
    pub state_pj: f64,
    pub route_pj: f64,
}

impl MemoryEnergy {
    /// The sum of the parts.
    pub fn total(&self) -> f64 {
        self.param_pj + self.state_pj + self.route_pj
    }
}

impl MemoryModel {
    /// The level holding `bytes`: the first large enough, else the last (`None` without levels).
    pub fn level(&self, bytes: u64) -> Option<&MemoryLevel> {
        self.levels
            .iter()
            .find(|l| l.capacity_bytes >= bytes)
            .or(self.levels.last())
    }

    /// `(read, write)` pJ of one word of `bits` in the level holding `words` such words.
    fn word_costs(&self, words: u64, bits: u32) -> (f64, f64) {
        match self.level(words * u64::from(bits) / 8) {
            Some(l) if l.access_bits > 0 => {
                let share = f64::from(bits) / f64::from(l.access_bits);
                (l.read_pj * share, l.write_pj * share)
            }
            _ => (0.0, 0.0),
        }
    }

    /// The energy of `a` for a network of footprint `f`.
    pub fn energy(&self, a: &Accesses, f: &Footprint) -> MemoryEnergy {
        let (param_read, _) = self.word_costs(f.param_words, self.param_bits);
        let (state_read, state_write) = self.word_costs(f.state_words, self.state_bits);
        MemoryEnergy {
            param_pj: a.param_reads as f64 * param_read,
            state_pj: (a.input_reads + a.state_reads) as f64 * state_read
                + a.state_writes as f64 * state_write,
            route_pj: a.routed_events as f64 * self.route_pj,
        }
    }

    /// Checks the costs: finite and `>= 0`, levels named and growing, bit widths set when
    /// levels exist. Returns the first offending field.
    pub(crate) fn check(&self) -> Result<(), (String, f64)> {
        if !(self.route_pj.is_finite() && self.route_pj >= 0.0) {
            return Err(("memory.route_pj".into(), self.route_pj));
        }
        if !self.levels.is_empty() {
            for (field, bits) in [
                ("memory.param_bits", self.param_bits),
                ("memory.state_bits", self.state_bits),
            ] {
                if bits == 0 {
                    return Err((field.into(), 0.0));
                }
            }
        }
        let mut previous = 0;
        for (i, l) in self.levels.iter().enumerate() {
            for (field, v) in [("read_pj", l.read_pj), ("write_pj", l.write_pj)] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err((format!("memory.levels[{i}].{field}"), v));
                }
            }
            if l.access_bits == 0 {
                return Err((format!("memory.levels[{i}].access_bits"), 0.0));
            }
            if l.capacity_bytes <= previous {
                return Err((
                    format!("memory.levels[{i}].capacity_bytes (must grow level by level)"),
                    l.capacity_bytes as f64,
                ));
            }
            previous = l.capacity_bytes;
        }
        Ok(())
    }
}
