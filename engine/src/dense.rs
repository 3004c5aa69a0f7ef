//! The dense (clock-driven) reference executor: every neuron, every weight, every step.
//!
//! Per step `t`, for each population in order, the current is accumulated exactly as the
//! trainer does, `acc_i = b_i; for j in 0..n_in { acc_i += W[i][j] x_j }` (projections in order,
//! biases of all incoming projections summed first), then each neuron takes one LIF step.
//! Spikes of population `q` at `t` feed later populations at the same `t`.

use crate::compiled::Compiled;
use crate::error::{BuildError, RunError};
use crate::network::{InputKind, Network, ReadoutKind, Source};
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
    membrane: Vec<Vec<P::Value>>,
    spiked: Vec<Vec<bool>>,
    acc: Vec<Vec<P::Acc>>,
    spiking_inputs: Vec<(usize, usize)>,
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
        let record = RunRecord::shaped(compiled.readout.outputs, &sizes, compiled.empty_counts(1));
        Ok(Self {
            inputs: network.inputs().iter().map(|g| zeros(g.size)).collect(),
            spike_values: sizes.iter().map(|&n| zeros(n)).collect(),
            membrane: sizes.iter().map(|&n| zeros(n)).collect(),
            spiked: sizes.iter().map(|&n| vec![false; n]).collect(),
            acc: sizes.iter().map(|&n| vec![P::Acc::default(); n]).collect(),
            spiking_inputs: Vec::new(),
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
                for (j, &x) in frame[offset..offset + group.size].iter().enumerate() {
                    if group.kind == InputKind::Spike && x != 0.0 && x != 1.0 {
                        return Err(RunError::NotASpike {
                            step: t,
                            input: offset + j,
                            value: x,
                        });
                    }
                    self.inputs[g][j] = self.compiled.precision.value(x);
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
        {
            v.fill(P::Value::default());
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
            acc.copy_from_slice(&pop.bias);
            for &k in &pop.incoming {
                let proj = &c.projections[k];
                let source = match proj.source {
                    Source::Input(id) => &self.inputs[id.0],
                    Source::Population(q) => &self.spike_values[q.0],
                };
                let counts = &mut self.record.counts.projections[k];
                for (j, &x) in source.iter().enumerate() {
                    let column = &proj.w_col[j * proj.n_out..(j + 1) * proj.n_out];
                    for (a, &w) in acc.iter_mut().zip(column) {
                        *a = p_.mac(*a, w, x);
                    }
                    if !P::is_zero(x) {
                        if proj.real_valued {
                            counts.effective_macs += proj.nnz_col[j];
                        } else {
                            counts.effective_acs += proj.nnz_col[j];
                        }
                    }
                }
                counts.dense_synops += (proj.n_in * proj.n_out) as u64;
            }
            let (membrane, spiked, values) = (
                &mut self.membrane[p],
                &mut self.spiked[p],
                &mut self.spike_values[p],
            );
            let (spikes, spike_counts) =
                (&mut self.record.spikes[p], &mut self.record.spike_counts[p]);
            for i in 0..pop.size {
                let (u, s) = p_.step(&pop.lif, membrane[i], spiked[i], p_.current(acc[i]));
                membrane[i] = u;
                spiked[i] = s;
                values[i] = if s { p_.one() } else { P::Value::default() };
                if s {
                    spikes.push(Spike {
                        step: t,
                        neuron: i as u32,
                    });
                    spike_counts[i] += 1;
                }
            }
            if self.trace {
                self.membrane_trace[p].extend(membrane.iter().map(|&u| p_.to_f32(u)));
            }
            let counts = &mut self.record.counts.populations[p];
            counts.membrane_updates += pop.size as u64;
            counts.spikes += spike_counts_delta(spikes, t);
        }
        for (g, j) in self.spiking_inputs.drain(..) {
            self.inputs[g][j] = P::Value::default();
        }
    }

    fn finish(&mut self, steps: u32) {
        let c = &self.compiled;
        let source = c.readout.source;
        for (j, r) in self.rates.iter_mut().enumerate() {
            *r = match c.readout.kind {
                ReadoutKind::SpikeRate => self.record.spike_counts[source][j] as f32 / steps as f32,
                ReadoutKind::MembraneFinal => c.precision.to_f32(self.membrane[source][j]),
            };
        }
        c.readout_logits(
            &self.rates,
            &mut self.record.logits,
            &mut self.record.counts.readout,
        );
    }
}

/// Spikes at step `t` at the end of a `(step, neuron)`-ordered list.
fn spike_counts_delta(spikes: &[Spike], t: u32) -> u64 {
    spikes.iter().rev().take_while(|s| s.step == t).count() as u64
}
