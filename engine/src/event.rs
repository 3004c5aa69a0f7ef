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
//!    populations' spikes of this step) add `W[:, j]` to a one-step pulse current; the
//!    crossings due at `t` are popped; neurons stepped at `t - 1` and not touched now get their
//!    next crossing predicted (due now, or scheduled in place); then every touched or due
//!    neuron is stepped in ascending neuron order and its pending crossing, if any, cancelled.
//!
//! Predictions are deferred by one step so that a neuron touched at every step (a dense
//! stream of input changes) never pays for one; the prediction made at `t + 1` from the state
//! after `t` is the same as the one that would have been made at `t`.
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
    /// The current of the neuron's present segment (constant since step `done`).
    segment_current: Vec<P::Value>,
    /// Running sum `b + Σ_j W[:, j] x_j` over held real inputs; changes take effect this step.
    held: Vec<P::Acc>,
    /// Spike currents of this step.
    pulse: Vec<P::Acc>,
    /// Neurons whose current changes this step (bit set).
    touched: Vec<u64>,
    /// Neurons whose predicted crossing is due this step (bit set).
    due: Vec<u64>,
    /// Neurons stepped at the previous step whose next crossing is not predicted yet.
    pending: Vec<u32>,
    /// Neurons stepped at the current step (the next step's `pending`).
    stepped: Vec<u32>,
    /// Neurons that spiked at the current step, ascending.
    step_spikes: Vec<u32>,
    /// The crossing queue; `None` with [`SchedulerKind::ActiveSet`].
    scheduler: Option<Scheduler>,
    /// [`SchedulerKind::ActiveSet`]: neurons that can still cross under their current and are
    /// stepped every step (bit set).
    active: Vec<u64>,
    /// Neurons that can cross from rest under their bias alone within a run of
    /// `initial_active_steps` steps (the initial `active`, computed once per run length).
    initial_active: Vec<u64>,
    initial_active_steps: Option<u32>,
    /// Crossings predicted from the resting state for a run of `initial_steps` steps, and the
    /// evaluations that took (computed once, counted in every run so counts do not depend on
    /// what ran before).
    initial: Vec<Option<u32>>,
    initial_steps: u32,
    initial_evals: u64,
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
    /// Whether a population has an incoming projection fed by spikes (else no pulses to deliver).
    spike_fed: Vec<bool>,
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
                    segment_current: vec![P::Value::default(); n],
                    held: pop.bias.clone(),
                    pulse: vec![P::Acc::default(); n],
                    touched: vec![0; n.div_ceil(64)],
                    due: vec![0; n.div_ceil(64)],
                    pending: Vec::with_capacity(n),
                    stepped: Vec::with_capacity(n),
                    step_spikes: Vec::with_capacity(n),
                    scheduler: Scheduler::new(kind, n),
                    active: vec![0; n.div_ceil(64)],
                    initial_active: vec![0; n.div_ceil(64)],
                    initial_active_steps: None,
                    initial: Vec::new(),
                    initial_steps: 0,
                    initial_evals: 0,
                }
            })
            .collect();
        let record = RunRecord::shaped(compiled.readout.outputs, &sizes, compiled.idle_counts());
        let spike_fed = compiled
            .populations
            .iter()
            .map(|pop| {
                pop.incoming
                    .iter()
                    .any(|&k| !compiled.projections[k].real_valued)
            })
            .collect();
        Ok(Self {
            spike_fed,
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
                    EventKind::Set(v) => self.input_change(event.group.0, event.index, v),
                    EventKind::Spike => self.input_spikes[event.group.0].push(event.index as u32),
                }
            }
            for p in 0..self.pops.len() {
                if self.spike_fed[p] {
                    self.deliver_spikes(p);
                }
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
            for (current, &b) in state.segment_current.iter_mut().zip(&pop.bias) {
                *current = c.precision.current(b);
            }
            state.pulse.fill(P::Acc::default());
            state.touched.fill(0);
            state.due.fill(0);
            state.pending.clear();
            state.stepped.clear();
            if state.initial_active_steps != Some(steps) {
                state.initial_active.fill(0);
                for (i, &b) in pop.bias.iter().enumerate() {
                    let current = c.precision.current(b);
                    let rest = P::Value::default();
                    if c.precision
                        .can_cross(&pop.lif, &pop.decay, rest, false, current, steps)
                    {
                        state.initial_active[i / 64] |= 1 << (i % 64);
                    }
                }
                state.initial_active_steps = Some(steps);
            }
            state.active.copy_from_slice(&state.initial_active);
            let Some(scheduler) = &mut state.scheduler else {
                continue;
            };
            scheduler.reset(steps);
            let counts = &mut self.record.counts.populations[p];
            // Crossings from rest under the bias alone; the same for every run of this length.
            if state.initial_steps != steps || state.initial.len() != pop.size {
                state.initial.clear();
                state.initial_evals = 0;
                for &current in &state.segment_current {
                    let (k, evals) = c.precision.next_crossing(
                        &pop.lif,
                        &pop.decay,
                        P::Value::default(),
                        false,
                        current,
                        steps,
                    );
                    state.initial.push(k);
                    state.initial_evals += evals;
                }
                state.initial_steps = steps;
            }
            counts.prediction_evals += state.initial_evals;
            for (n, k) in state.initial.iter().enumerate() {
                if let Some(k) = k {
                    counts.queue_ops += scheduler.schedule(n as u32, k - 1);
                }
            }
        }
    }

    /// Applies `x_{group,j} = value` at step `t`: `held += W[:, j] Δx_j` for every target.
    fn input_change(&mut self, group: usize, j: usize, value: f32) {
        let c = &self.compiled;
        let new = c.precision.value(value);
        let old = self.held_inputs[group][j];
        if new == old {
            return;
        }
        self.held_inputs[group][j] = new;
        let delta = c.precision.delta(new, old);
        for &k in &c.real_fanout[group] {
            let proj = &c.projections[k];
            let state = &mut self.pops[proj.target];
            let column = &proj.w_col[j * proj.n_out..(j + 1) * proj.n_out];
            for (h, &w) in state.held.iter_mut().zip(column) {
                *h = c.precision.mac_delta(*h, w, delta);
            }
            mark(
                &mut state.touched,
                &proj.masks[j * proj.words..(j + 1) * proj.words],
            );
            let counts = &mut self.record.counts.projections[k];
            counts.effective_macs += proj.nnz_col[j];
            counts.events += 1;
        }
    }

    /// Adds the pulses of this step's source spikes to population `p`'s targets.
    fn deliver_spikes(&mut self, p: usize) {
        let c = &self.compiled;
        let (earlier, rest) = self.pops.split_at_mut(p);
        let state = &mut rest[0];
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
                for (pulse, &w) in state.pulse.iter_mut().zip(column) {
                    *pulse = c.precision.accumulate(*pulse, w);
                }
                mark(
                    &mut state.touched,
                    &proj.masks[j * proj.words..(j + 1) * proj.words],
                );
                counts.effective_acs += proj.nnz_col[j];
                counts.events += 1;
            }
        }
    }

    /// Steps every touched or due neuron of population `p` at step `t`, in ascending order.
    ///
    /// First the neurons stepped at `t - 1` and not touched now get their next crossing
    /// predicted (deferred by one step, so a neuron touched at every step never pays for a
    /// prediction); a crossing at `t` itself makes the neuron due now, a later one is scheduled.
    /// Then a touched neuron is caught up to the start of `t` under its segment current and
    /// takes one step with `held + pulse`; a due (untouched) neuron is advanced in one go to `t`.
    fn step_population(&mut self, t: u32, steps: u32, p: usize) {
        if self.pops[p].scheduler.is_none() {
            self.step_active(t, steps, p);
            return;
        }
        let c = &self.compiled;
        let pop = &c.populations[p];
        let state = &mut self.pops[p];
        let counts = &mut self.record.counts.populations[p];
        let Some(scheduler) = state.scheduler.as_mut() else {
            return;
        };
        let due = &mut state.due;
        counts.queue_ops += scheduler.pop_due(t, |n| due[n as usize / 64] |= 1 << (n % 64));
        for &n in &state.pending {
            let i = n as usize;
            if state.touched[i / 64] & (1 << (i % 64)) != 0 {
                continue;
            }
            let (u, s, current) = (state.u0[i], state.spiked0[i], state.segment_current[i]);
            let (next, evals) =
                c.precision
                    .next_crossing(&pop.lif, &pop.decay, u, s, current, steps - t);
            counts.prediction_evals += evals;
            match next {
                Some(1) => state.due[i / 64] |= 1 << (i % 64),
                Some(k) => counts.queue_ops += scheduler.schedule(n, t + k - 1),
                None => {}
            }
        }
        state.pending.clear();
        state.step_spikes.clear();
        let (spikes, spike_counts) = (&mut self.record.spikes[p], &mut self.record.spike_counts[p]);
        for word in 0..state.touched.len() {
            let touched = std::mem::take(&mut state.touched[word]);
            let mut bits = touched | std::mem::take(&mut state.due[word]);
            while bits != 0 {
                let bit = bits.trailing_zeros();
                bits &= bits - 1;
                let i = word * 64 + bit as usize;
                let (mut u, mut s) = (state.u0[i], state.spiked0[i]);
                let segment = state.segment_current[i];
                if touched & (1 << bit) != 0 {
                    let k = t - state.done[i];
                    if k > 0 {
                        (u, s) = c.precision.advance(&pop.lif, &pop.decay, u, s, segment, k);
                        counts.membrane_updates += P::advance_cost(k);
                    }
                    let current = c
                        .precision
                        .current(c.precision.add(state.held[i], state.pulse[i]));
                    state.pulse[i] = P::Acc::default();
                    (u, s) = c.precision.step(&pop.lif, u, s, current);
                    counts.membrane_updates += 1;
                    state.segment_current[i] = c.precision.current(state.held[i]);
                    counts.queue_ops += scheduler.cancel(i as u32);
                } else {
                    let k = t + 1 - state.done[i];
                    (u, s) = c.precision.advance(&pop.lif, &pop.decay, u, s, segment, k);
                    counts.membrane_updates += P::advance_cost(k);
                    counts.crossing_events += 1;
                }
                state.u0[i] = u;
                state.spiked0[i] = s;
                state.done[i] = t + 1;
                state.stepped.push(i as u32);
                if s {
                    state.step_spikes.push(i as u32);
                    spikes.push(Spike {
                        step: t,
                        neuron: i as u32,
                    });
                    spike_counts[i] += 1;
                    counts.spikes += 1;
                }
            }
        }
        std::mem::swap(&mut state.pending, &mut state.stepped);
    }

    /// [`SchedulerKind::ActiveSet`]: steps every touched or active neuron of population `p` at
    /// step `t`, in ascending order. A touched neuron that was left alone is first caught up to
    /// the start of `t` under its segment current; each then takes one step with `held + pulse`
    /// and stays active if it spiked, or, when it was touched or has just reset, if it can cross
    /// under `held` in the steps left ([`Precision::can_cross`], one prediction evaluation); an
    /// untouched active neuron keeps its current, so it stays active without a new bound.
    fn step_active(&mut self, t: u32, steps: u32, p: usize) {
        let c = &self.compiled;
        let (precision, pop) = (&c.precision, &c.populations[p]);
        let state = &mut self.pops[p];
        let counts = &mut self.record.counts.populations[p];
        let spike_counts = &mut self.record.spike_counts[p][..];
        state.step_spikes.clear();
        // Plain slices hoisted out of the loop, so their bounds are loaded once.
        let (u0, spiked0, done) = (
            &mut state.u0[..],
            &mut state.spiked0[..],
            &mut state.done[..],
        );
        let (segment_current, held, pulse) = (
            &mut state.segment_current[..],
            &state.held[..],
            &mut state.pulse[..],
        );
        let step_spikes = &mut state.step_spikes;
        let max_k = steps - t - 1;
        let (mut updates, mut evals) = (0, 0);
        for (word, (touched, active)) in state.touched.iter_mut().zip(&mut state.active).enumerate()
        {
            let touched = std::mem::take(touched);
            let mut bits = touched | *active;
            let mut next = *active;
            while bits != 0 {
                let bit = bits.trailing_zeros();
                bits &= bits - 1;
                let i = word * 64 + bit as usize;
                let (mut u, mut s) = (u0[i], spiked0[i]);
                let k = t - done[i];
                if k > 0 {
                    (u, s) = precision.advance(&pop.lif, &pop.decay, u, s, segment_current[i], k);
                    updates += P::advance_cost(k);
                }
                let current = precision.current(precision.add(held[i], pulse[i]));
                pulse[i] = P::Acc::default();
                let spiked_before = s;
                (u, s) = precision.step(&pop.lif, u, s, current);
                let segment = precision.current(held[i]);
                segment_current[i] = segment;
                updates += 1;
                // An untouched active neuron keeps its current and stays active (conservative)
                // unless it just left a spike behind; only then, or when touched, is it bounded.
                if s {
                    next |= 1 << bit;
                    step_spikes.push(i as u32);
                    spike_counts[i] += 1;
                } else if spiked_before || touched & (1 << bit) != 0 {
                    evals += 1;
                    let can = precision.can_cross(&pop.lif, &pop.decay, u, s, segment, max_k);
                    next = next & !(1 << bit) | u64::from(can) << bit;
                }
                u0[i] = u;
                spiked0[i] = s;
                done[i] = t + 1;
            }
            *active = next;
        }
        counts.membrane_updates += updates;
        counts.prediction_evals += evals;
        counts.spikes += step_spikes.len() as u64;
        self.record.spikes[p].extend(step_spikes.iter().map(|&neuron| Spike { step: t, neuron }));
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

/// `bits |= mask`, word by word.
fn mark(bits: &mut [u64], mask: &[u64]) {
    for (b, m) in bits.iter_mut().zip(mask) {
        *b |= m;
    }
}
