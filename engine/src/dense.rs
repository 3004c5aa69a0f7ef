//! The dense (clock-driven) reference executor: every neuron, every weight, every step.
//!
//! Per step `t`, for each population in order, the current is accumulated exactly as the
//! trainer does, `acc_i = b_i; for j in 0..n_in { acc_i += W[i][j] x_j }` (projections in order,
//! biases of all incoming projections summed first), then each neuron takes one LIF step.
//! Spikes of population `q` at `t` feed later populations at the same `t`; a delayed
//! (recurrent) projection reads its source's spikes of `t - 1` and is skipped at step 0, bias
//! included. A population with a synapse first updates `syn = α syn + current(acc)` (the
//! kernel's [`Lif::integrate`](crate::Lif::integrate) without reset) and steps its membrane
//! with `syn`.

use crate::compiled::Compiled;
use crate::error::{BuildError, RunError};
use crate::executor::Executor;
use crate::network::{InputKind, Network, PopulationId, ReadoutKind, Source};
use crate::precision::{Float, Precision};
use crate::record::{RunRecord, Spike};
use crate::stimulus::{EventKind, Stimulus};

/// Dense executor over precision `P`; reusable, with all scratch state allocated up front.
pub struct DenseExecutor<P: Precision = Float> {
    compiled: Compiled<P>,
    sizes: Vec<usize>,
    /// Per input group, this step's values (real: held; spike: 1 this step, else 0).
    inputs: Vec<Vec<P::Value>>,
    /// Per population, this step's spikes as values (0 or 1).
    spike_values: Vec<Vec<P::Value>>,
    /// Per population read by a delayed projection, the previous step's spikes as values.
    previous_spikes: Vec<Vec<P::Value>>,
    /// Per population, the synaptic currents (empty without a synapse).
    synapse: Vec<Vec<P::Value>>,
    /// Per population read by a membrane mean, `Σ_t u_t` (else empty).
    membrane_sums: Vec<Vec<f64>>,
    membrane: Vec<Vec<P::Value>>,
    spiked: Vec<Vec<bool>>,
    acc: Vec<Vec<P::Acc>>,
    spiking_inputs: Vec<(usize, usize)>,
    /// Whether a projection takes population `p`'s spikes as input.
    feeds_forward: Vec<bool>,
    /// Whether a delayed projection takes population `p`'s spikes as input.
    feeds_back: Vec<bool>,
    rates: Vec<f32>,
    trace: bool,
    membrane_trace: Vec<Vec<f32>>,
    record: RunRecord,
}

impl<P: Precision> DenseExecutor<P> {
    /// Compiles `network` for precision `P`.
    pub fn new(network: &Network, precision: P) -> Result<Self, BuildError> {
        let compiled = Compiled::new(network, precision)?;
        let sizes: Vec<usize> = network.populations().iter().map(|p| p.size).collect();
        let zeros = |n: usize| vec![P::Value::default(); n];
        let record = RunRecord::shaped(compiled.readout.outputs, &sizes, compiled.idle_counts());
        let read_by = |p: usize, delayed: bool| {
            let source = Source::Population(PopulationId(p));
            compiled
                .projections
                .iter()
                .any(|proj| proj.source == source && proj.delayed == delayed)
        };
        let feeds_back: Vec<bool> = (0..sizes.len()).map(|p| read_by(p, true)).collect();
        let pops = &compiled.populations;
        Ok(Self {
            inputs: network.inputs().iter().map(|g| zeros(g.size)).collect(),
            spike_values: sizes.iter().map(|&n| zeros(n)).collect(),
            previous_spikes: sizes
                .iter()
                .zip(&feeds_back)
                .map(|(&n, &back)| zeros(if back { n } else { 0 }))
                .collect(),
            synapse: pops
                .iter()
                .map(|p| zeros(if p.synapse.is_some() { p.size } else { 0 }))
                .collect(),
            membrane_sums: pops
                .iter()
                .map(|p| vec![0.0; if p.mean_read { p.size } else { 0 }])
                .collect(),
            membrane: sizes.iter().map(|&n| zeros(n)).collect(),
            spiked: sizes.iter().map(|&n| vec![false; n]).collect(),
            acc: sizes.iter().map(|&n| vec![P::Acc::default(); n]).collect(),
            spiking_inputs: Vec::new(),
            feeds_forward: (0..sizes.len())
                .map(|p| read_by(p, false) || feeds_back[p])
                .collect(),
            feeds_back,
            rates: vec![0.0; compiled.readout.n_in],
            trace: false,
            membrane_trace: sizes.iter().map(|_| Vec::new()).collect(),
            sizes,
            compiled,
            record,
        })
    }

    /// The network this executor runs.
    pub fn network(&self) -> &Network {
        &self.compiled.network
    }

    /// The last run's record.
    pub fn record(&self) -> &RunRecord {
        &self.record
    }

    /// Membrane potentials of population `pop` after the last run, as f32.
    pub fn membranes(&self, pop: usize) -> Vec<f32> {
        self.membrane[pop]
            .iter()
            .map(|&u| self.compiled.precision.to_f32(u))
            .collect()
    }

    /// Records every membrane potential of every step (off by default; costs time and memory).
    pub fn set_trace(&mut self, on: bool) {
        self.trace = on;
    }

    /// With tracing on, population `pop`'s membranes of the last run, step-major `[t * n + i]`.
    pub fn membrane_trace(&self, pop: usize) -> &[f32] {
        &self.membrane_trace[pop]
    }

    /// Runs `stimulus` from the resting state (`u = 0`, inputs 0).
    pub fn run(&mut self, stimulus: &Stimulus) -> Result<&RunRecord, RunError> {
        self.compiled.validate(stimulus)?;
        let steps = stimulus.steps();
        self.reset(steps);
        self.record.counts.input_events = stimulus.events().len() as u64;
        let mut events = stimulus.events().iter().peekable();
        for t in 0..steps {
            while let Some(event) = events.next_if(|e| e.step == t) {
                let slot = &mut self.inputs[event.group.0][event.index];
                match event.kind {
                    EventKind::Set(v) => *slot = self.compiled.precision.value(v),
                    EventKind::Spike => {
                        *slot = self.compiled.precision.one();
                        self.spiking_inputs.push((event.group.0, event.index));
                    }
                }
            }
            self.step(t);
        }
        self.finish(steps);
        Ok(&self.record)
    }

    /// Runs step-major frames `frames[t * width + j]` (`width` = [`Network::input_width`], input
    /// groups side by side in order; spike inputs 0 or 1): the fast path for direct encoding.
    pub fn run_frames(&mut self, steps: u32, frames: &[f32]) -> Result<&RunRecord, RunError> {
        let width = self.compiled.network.input_width();
        if steps == 0 {
            return Err(RunError::NoSteps);
        }
        if frames.len() != steps as usize * width {
            return Err(RunError::FrameShape {
                got: frames.len(),
                steps: steps as usize,
                inputs: width,
            });
        }
        self.reset(steps);
        for t in 0..steps as usize {
            let frame = &frames[t * width..(t + 1) * width];
            for (g, group) in self.compiled.network.inputs().iter().enumerate() {
                let offset = self.compiled.input_offsets[g];
                let values = &frame[offset..offset + group.size];
                if group.kind == InputKind::Spike
                    && let Some(j) = values.iter().position(|&x| x != 0.0 && x != 1.0)
                {
                    return Err(RunError::NotASpike {
                        step: t,
                        input: offset + j,
                        value: values[j],
                    });
                }
                for (slot, &x) in self.inputs[g].iter_mut().zip(values) {
                    *slot = self.compiled.precision.value(x);
                }
            }
            self.record.counts.input_events += width as u64;
            self.step(t as u32);
        }
        self.finish(steps);
        Ok(&self.record)
    }

    fn reset(&mut self, steps: u32) {
        self.record.clear(steps, &self.sizes);
        for v in self
            .inputs
            .iter_mut()
            .chain(&mut self.membrane)
            .chain(&mut self.spike_values)
            .chain(&mut self.previous_spikes)
            .chain(&mut self.synapse)
        {
            v.fill(P::Value::default());
        }
        for sums in &mut self.membrane_sums {
            sums.fill(0.0);
        }
        for s in &mut self.spiked {
            s.fill(false);
        }
        for trace in &mut self.membrane_trace {
            trace.clear();
        }
    }

    fn step(&mut self, t: u32) {
        let c = &self.compiled;
        let p_ = &c.precision;
        for (p, pop) in c.populations.iter().enumerate() {
            let acc = &mut self.acc[p];
            acc.copy_from_slice(if t == 0 { &pop.bias } else { &pop.bias_all });
            for &k in &pop.incoming {
                let proj = &c.projections[k];
                let source = match proj.source {
                    _ if proj.delayed && t == 0 => continue,
                    Source::Population(q) if proj.delayed => &self.previous_spikes[q.0],
                    Source::Input(id) => &self.inputs[id.0],
                    Source::Population(q) => &self.spike_values[q.0],
                };
                let counts = &mut self.record.counts.projections[k];
                accumulate_columns(p_, acc, &proj.w_col, source);
                let mut effective = 0;
                for (&x, &nnz) in source.iter().zip(&proj.nnz_col) {
                    if !P::is_zero(x) {
                        effective += nnz;
                    }
                }
                if proj.real_valued {
                    counts.effective_macs += effective;
                } else {
                    counts.effective_acs += effective;
                }
                counts.dense_synops += (proj.n_in * proj.n_out) as u64;
            }
            let (membrane, spiked) = (&mut self.membrane[p], &mut self.spiked[p]);
            match &pop.synapse {
                Some(synapse) => {
                    let syn = &mut self.synapse[p];
                    for (((u, s), i), &a) in membrane
                        .iter_mut()
                        .zip(spiked.iter_mut())
                        .zip(syn)
                        .zip(acc.iter())
                    {
                        *i = synapse.integrate(p_, *i, false, p_.current(a));
                        (*u, *s) = pop.lif.step(p_, *u, *s, *i);
                    }
                    self.record.counts.populations[p].synapse_updates += pop.size as u64;
                }
                None => p_.step_all(&pop.lif, membrane, spiked, acc),
            }
            if pop.mean_read {
                for (sum, &u) in self.membrane_sums[p].iter_mut().zip(membrane.iter()) {
                    *sum += f64::from(p_.to_f32(u));
                }
            }
            let (spikes, spike_counts) =
                (&mut self.record.spikes[p], &mut self.record.spike_counts[p]);
            let before = spikes.len();
            for (i, (&s, count)) in spiked.iter().zip(spike_counts.iter_mut()).enumerate() {
                if s {
                    spikes.push(Spike {
                        step: t,
                        neuron: i as u32,
                    });
                    *count += 1;
                }
            }
            if self.feeds_forward[p] {
                for (v, &s) in self.spike_values[p].iter_mut().zip(spiked.iter()) {
                    *v = if s { p_.one() } else { P::Value::default() };
                }
            }
            if self.trace {
                self.membrane_trace[p].extend(membrane.iter().map(|&u| p_.to_f32(u)));
            }
            let counts = &mut self.record.counts.populations[p];
            counts.membrane_updates += pop.size as u64;
            counts.spikes += (spikes.len() - before) as u64;
        }
        for (g, j) in self.spiking_inputs.drain(..) {
            self.inputs[g][j] = P::Value::default();
        }
        if self.feeds_back.contains(&true) {
            for (previous, now) in self.previous_spikes.iter_mut().zip(&self.spike_values) {
                // Empty unless a delayed projection reads this population.
                if !previous.is_empty() {
                    previous.copy_from_slice(now);
                }
            }
        }
    }

    fn finish(&mut self, steps: u32) {
        let c = &self.compiled;
        let mut offset = 0;
        for term in &c.readout.terms {
            let source = term.source;
            let rates = &mut self.rates[offset..offset + term.n_in];
            offset += term.n_in;
            match term.kind {
                ReadoutKind::SpikeRate => {
                    for (r, &n) in rates.iter_mut().zip(&self.record.spike_counts[source]) {
                        *r = n as f32 / steps as f32;
                    }
                }
                ReadoutKind::MembraneFinal => {
                    for (r, &u) in rates.iter_mut().zip(&self.membrane[source]) {
                        *r = c.precision.to_f32(u);
                    }
                }
                ReadoutKind::MembraneMean => {
                    for (r, &sum) in rates.iter_mut().zip(&self.membrane_sums[source]) {
                        *r = (sum / f64::from(steps)) as f32;
                    }
                }
            }
        }
        c.readout_logits(
            &self.rates,
            &mut self.record.logits,
            &mut self.record.counts.readout,
        );
    }
}

impl<P: Precision> Executor for DenseExecutor<P> {
    fn network(&self) -> &Network {
        DenseExecutor::network(self)
    }
    fn run(&mut self, stimulus: &Stimulus) -> Result<&RunRecord, RunError> {
        DenseExecutor::run(self, stimulus)
    }
    fn record(&self) -> &RunRecord {
        DenseExecutor::record(self)
    }
    fn membranes(&self, pop: usize) -> Vec<f32> {
        DenseExecutor::membranes(self, pop)
    }
}

/// Targets per register block in [`accumulate_columns`].
const BLOCK: usize = 8;

/// `acc_i += Σ_j W[i][j] x_j`, each `acc_i` accumulated in ascending `j` (the trainer's order).
/// Small layers keep blocks of [`BLOCK`] accumulators in registers across all columns; large
/// layers stream each column `W[:, j]` through memory once.
fn accumulate_columns<P: Precision>(p: &P, acc: &mut [P::Acc], w_col: &[P::Value], x: &[P::Value]) {
    let n = acc.len();
    if n > 8 * BLOCK {
        for (&xj, column) in x.iter().zip(w_col.chunks_exact(n)) {
            for (a, &w) in acc.iter_mut().zip(column) {
                *a = p.mac(*a, w, xj);
            }
        }
        return;
    }
    let full = n - n % BLOCK;
    for start in (0..full).step_by(BLOCK) {
        let mut block: [P::Acc; BLOCK] = [P::Acc::default(); BLOCK];
        block.copy_from_slice(&acc[start..start + BLOCK]);
        for (&xj, column) in x.iter().zip(w_col.chunks_exact(n)) {
            for (a, &w) in block.iter_mut().zip(&column[start..start + BLOCK]) {
                *a = p.mac(*a, w, xj);
            }
        }
        acc[start..start + BLOCK].copy_from_slice(&block);
    }
    for (&xj, column) in x.iter().zip(w_col.chunks_exact(n)) {
        for (a, &w) in acc[full..].iter_mut().zip(&column[full..]) {
            *a = p.mac(*a, w, xj);
        }
    }
}
