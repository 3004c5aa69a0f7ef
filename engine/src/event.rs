//! The event-driven executor (DESIGN §4): work follows input changes and spikes.
//!
//! Each neuron keeps a *segment*: its state `(u0, s0)` after `done` steps and a held current
//! `I = current(held)`, constant until an event changes it. Between events its trajectory is
//! known ([`Precision::advance`]), so it is only materialised when an event touches it or when
//! its predicted threshold crossing ([`Precision::next_crossing`], kept in the
//! [scheduler](crate::SchedulerKind)) is due. A neuron with no input and a decaying membrane
//! has no pending crossing and costs nothing.
//!
//! Order within step `t` (deterministic):
//! 1. input events of step `t` in `(group, index)` order; a real-valued change `Δx_j` adds
//!    `W[:, j] Δx_j` to the held currents of every target, a spike input is queued for step 2;
//! 2. populations in build order; for each: spikes of step `t` (spike inputs, earlier
//!    populations' spikes of this step) add `W[:, j]` to a one-step pulse current, then the
//!    crossings due at `t` are popped, then every touched or due neuron is stepped in
//!    ascending neuron order, and its next crossing is predicted and rescheduled in place.
//!
//! A touched neuron is first caught up to the start of step `t` under its old current, then
//! stepped once with `held + pulse`, exactly as the dense step function would.

use crate::compiled::Compiled;
use crate::error::{BuildError, RunError};
use crate::network::{InputKind, Network, ReadoutKind, Source};
use crate::precision::{Float, Precision};
use crate::record::{RunRecord, Spike};
use crate::scheduler::{Scheduler, SchedulerKind};
use crate::stimulus::{EventKind, Stimulus};

/// Per-population state of the event executor.
struct PopulationState<P: Precision> {
    u0: Vec<P::Value>,
    spiked0: Vec<bool>,
    done: Vec<u32>,
    held: Vec<P::Acc>,
    pulse: Vec<P::Acc>,
    /// `t + 1` when the neuron was touched (caught up) during step `t`.
    touched: Vec<u32>,
    /// Neurons to step at the current step.
    active: Vec<u64>,
    /// Neurons that spiked at the current step, ascending.
    step_spikes: Vec<u32>,
    scheduler: Scheduler,
    /// Crossings predicted from the resting state for a run of `initial_steps` steps.
    initial: Vec<Option<u32>>,
    initial_steps: u32,
}

/// Event-driven executor over precision `P`; reusable, with all scratch state allocated up front.
pub struct EventExecutor<P: Precision = Float> {
    compiled: Compiled<P>,
    sizes: Vec<usize>,
    /// Held value of every real-valued input.
    held_inputs: Vec<Vec<P::Value>>,
    /// Spike inputs of the current step, per group.
    input_spikes: Vec<Vec<u32>>,
    pops: Vec<PopulationState<P>>,
    rates: Vec<f32>,
    record: RunRecord,
}

impl<P: Precision> EventExecutor<P> {
    /// Compiles `network` for precision `P` with the default scheduler.
    pub fn new(network: &Network, precision: P) -> Result<Self, BuildError> {
        Self::with_scheduler(network, precision, SchedulerKind::default())
    }

    /// Compiles `network` for precision `P` with the given scheduler.
    pub fn with_scheduler(
        network: &Network,
        precision: P,
        kind: SchedulerKind,
    ) -> Result<Self, BuildError> {
        let compiled = Compiled::new(network, precision)?;
        let sizes: Vec<usize> = network.populations().iter().map(|p| p.size).collect();
        let pops = compiled
            .populations
            .iter()
            .map(|pop| {
                let n = pop.size;
                PopulationState {
                    u0: vec![P::Value::default(); n],
                    spiked0: vec![false; n],
                    done: vec![0; n],
                    held: pop.bias.clone(),
                    pulse: vec![P::Acc::default(); n],
                    touched: vec![0; n],
                    active: vec![0; n.div_ceil(64)],
                    step_spikes: Vec::with_capacity(n),
                    scheduler: Scheduler::new(kind, n),
                    initial: Vec::new(),
                    initial_steps: 0,
                }
            })
            .collect();
        let record = RunRecord::shaped(compiled.readout.outputs, &sizes, compiled.empty_counts(1));
        Ok(Self {
            held_inputs: network
                .inputs()
                .iter()
                .map(|g| vec![P::Value::default(); g.size])
                .collect(),
            input_spikes: network.inputs().iter().map(|_| Vec::new()).collect(),
            rates: vec![0.0; compiled.readout.n_in],
            pops,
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

    /// Membrane potentials of population `pop` after the last run, as f32 (materialised on
    /// demand; a diagnostic, not counted).
    pub fn membranes(&self, pop: usize) -> Vec<f32> {
        let steps = self.record.counts.steps as u32;
        let (c, state) = (&self.compiled, &self.pops[pop]);
        let cp = &c.populations[pop];
        (0..cp.size)
            .map(|i| {
                let k = steps - state.done[i];
                let u = if k == 0 {
                    state.u0[i]
                } else {
                    let current = c.precision.current(state.held[i]);
                    c.precision
                        .advance(
                            &cp.lif,
                            &cp.decay,
                            state.u0[i],
                            state.spiked0[i],
                            current,
                            k,
                        )
                        .0
                };
                c.precision.to_f32(u)
            })
            .collect()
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
                match event.kind {
                    EventKind::Set(v) => self.input_change(t, event.group.0, event.index, v),
                    EventKind::Spike => self.input_spikes[event.group.0].push(event.index as u32),
                }
            }
            for p in 0..self.pops.len() {
                self.deliver_spikes(t, p);
                self.step_population(t, steps, p);
            }
            for spikes in &mut self.input_spikes {
                spikes.clear();
            }
        }
        self.finish(steps);
        Ok(&self.record)
    }

    fn reset(&mut self, steps: u32) {
        self.record.clear(steps, &self.sizes);
        self.compiled.grow_decay(steps);
        for v in &mut self.held_inputs {
            v.fill(P::Value::default());
        }
        let c = &self.compiled;
        for (p, (state, pop)) in self.pops.iter_mut().zip(&c.populations).enumerate() {
            state.u0.fill(P::Value::default());
            state.spiked0.fill(false);
            state.done.fill(0);
            state.held.copy_from_slice(&pop.bias);
            state.pulse.fill(P::Acc::default());
            state.touched.fill(0);
            state.scheduler.reset(steps);
            let counts = &mut self.record.counts.populations[p];
            // Crossings from rest under the bias alone; the same for every run of this length.
            if state.initial_steps != steps || state.initial.len() != pop.size {
                state.initial.clear();
                for &b in &pop.bias {
                    let current = c.precision.current(b);
                    let (k, evals) = c.precision.next_crossing(
                        &pop.lif,
                        &pop.decay,
                        P::Value::default(),
                        false,
                        current,
                        steps,
                    );
                    state.initial.push(k);
                    counts.prediction_evals += evals;
                }
                state.initial_steps = steps;
            }
            for (n, k) in state.initial.iter().enumerate() {
                if let Some(k) = k {
                    counts.queue_ops += state.scheduler.schedule(n as u32, k - 1);
                }
            }
        }
    }

    /// Catches neuron `i` of population `p` up to the start of step `t` and marks it active.
    fn touch(
        c: &Compiled<P>,
        state: &mut PopulationState<P>,
        updates: &mut u64,
        p: usize,
        i: usize,
        t: u32,
    ) {
        if state.touched[i] == t + 1 {
            return;
        }
        state.touched[i] = t + 1;
        state.active[i / 64] |= 1 << (i % 64);
        let k = t - state.done[i];
        if k > 0 {
            let pop = &c.populations[p];
            let current = c.precision.current(state.held[i]);
            let (u, s) = c.precision.advance(
                &pop.lif,
                &pop.decay,
                state.u0[i],
                state.spiked0[i],
                current,
                k,
            );
            state.u0[i] = u;
            state.spiked0[i] = s;
            state.done[i] = t;
            *updates += P::advance_cost(k);
        }
    }

    /// Applies `x_{group,j} = value` at step `t`: `held += W[:, j] Δx_j` for every target.
    fn input_change(&mut self, t: u32, group: usize, j: usize, value: f32) {
        let c = &self.compiled;
        let new = c.precision.value(value);
        let old = self.held_inputs[group][j];
        if new == old {
            return;
        }
        self.held_inputs[group][j] = new;
        for &k in &c.real_fanout[group] {
            let proj = &c.projections[k];
            let state = &mut self.pops[proj.target];
            let mut updates = 0;
            let column = &proj.w_col[j * proj.n_out..(j + 1) * proj.n_out];
            for (i, &w) in column.iter().enumerate() {
                if !P::is_zero(w) {
                    Self::touch(c, state, &mut updates, proj.target, i, t);
                    state.held[i] = c.precision.mac_delta(state.held[i], w, new, old);
                }
            }
            let counts = &mut self.record.counts;
            counts.populations[proj.target].membrane_updates += updates;
            counts.projections[k].effective_macs += proj.nnz_col[j];
            counts.projections[k].events += 1;
        }
    }

    /// Adds the pulses of this step's source spikes to population `p`'s targets.
    fn deliver_spikes(&mut self, t: u32, p: usize) {
        let c = &self.compiled;
        let (earlier, rest) = self.pops.split_at_mut(p);
        let state = &mut rest[0];
        let mut updates = 0;
        for &k in &c.populations[p].incoming {
            let proj = &c.projections[k];
            let spikes: &[u32] = match proj.source {
                Source::Input(id) if c.network.inputs()[id.0].kind == InputKind::Spike => {
                    &self.input_spikes[id.0]
                }
                Source::Input(_) => continue,
                Source::Population(q) => &earlier[q.0].step_spikes,
            };
            let counts = &mut self.record.counts.projections[k];
            for &j in spikes {
                let j = j as usize;
                let column = &proj.w_col[j * proj.n_out..(j + 1) * proj.n_out];
                for (i, &w) in column.iter().enumerate() {
                    if !P::is_zero(w) {
                        Self::touch(c, state, &mut updates, p, i, t);
                        state.pulse[i] = c.precision.accumulate(state.pulse[i], w);
                    }
                }
                counts.effective_acs += proj.nnz_col[j];
                counts.events += 1;
            }
        }
        self.record.counts.populations[p].membrane_updates += updates;
    }

    /// Steps every touched or due neuron of population `p` at step `t`, ascending.
    fn step_population(&mut self, t: u32, steps: u32, p: usize) {
        let c = &self.compiled;
        let pop = &c.populations[p];
        let state = &mut self.pops[p];
        let counts = &mut self.record.counts.populations[p];
        let active = &mut state.active;
        counts.queue_ops += state
            .scheduler
            .pop_due(t, |n| active[n as usize / 64] |= 1 << (n % 64));
        state.step_spikes.clear();
        let (spikes, spike_counts) = (&mut self.record.spikes[p], &mut self.record.spike_counts[p]);
        for word in 0..state.active.len() {
            let mut bits = std::mem::take(&mut state.active[word]);
            while bits != 0 {
                let i = word * 64 + bits.trailing_zeros() as usize;
                bits &= bits - 1;
                let held = c.precision.current(state.held[i]);
                let (u, s) = if state.touched[i] == t + 1 {
                    let current = c
                        .precision
                        .current(c.precision.add(state.held[i], state.pulse[i]));
                    state.pulse[i] = P::Acc::default();
                    counts.membrane_updates += 1;
                    c.precision
                        .step(&pop.lif, state.u0[i], state.spiked0[i], current)
                } else {
                    let k = t + 1 - state.done[i];
                    counts.membrane_updates += P::advance_cost(k);
                    counts.crossing_events += 1;
                    c.precision.advance(
                        &pop.lif,
                        &pop.decay,
                        state.u0[i],
                        state.spiked0[i],
                        held,
                        k,
                    )
                };
                state.u0[i] = u;
                state.spiked0[i] = s;
                state.done[i] = t + 1;
                if s {
                    state.step_spikes.push(i as u32);
                    spikes.push(Spike {
                        step: t,
                        neuron: i as u32,
                    });
                    spike_counts[i] += 1;
                    counts.spikes += 1;
                }
                let (next, evals) =
                    c.precision
                        .next_crossing(&pop.lif, &pop.decay, u, s, held, steps - (t + 1));
                counts.prediction_evals += evals;
                counts.queue_ops += match next {
                    Some(k) => state.scheduler.schedule(i as u32, t + k),
                    None => state.scheduler.cancel(i as u32),
                };
            }
        }
    }

    fn finish(&mut self, steps: u32) {
        let c = &self.compiled;
        for (counts, proj) in self
            .record
            .counts
            .projections
            .iter_mut()
            .zip(&c.projections)
        {
            counts.dense_synops += (proj.n_in * proj.n_out) as u64 * u64::from(steps);
        }
        let source = c.readout.source;
        match c.readout.kind {
            ReadoutKind::SpikeRate => {
                for (r, &n) in self.rates.iter_mut().zip(&self.record.spike_counts[source]) {
                    *r = n as f32 / steps as f32;
                }
            }
            ReadoutKind::MembraneFinal => {
                let (state, pop) = (&mut self.pops[source], &c.populations[source]);
                let counts = &mut self.record.counts.populations[source];
                for (i, r) in self.rates.iter_mut().enumerate() {
                    let k = steps - state.done[i];
                    if k > 0 {
                        let current = c.precision.current(state.held[i]);
                        state.u0[i] = c
                            .precision
                            .advance(
                                &pop.lif,
                                &pop.decay,
                                state.u0[i],
                                state.spiked0[i],
                                current,
                                k,
                            )
                            .0;
                        state.done[i] = steps;
                        counts.membrane_updates += P::advance_cost(k);
                    }
                    *r = c.precision.to_f32(state.u0[i]);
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
