//! The event-driven executor (DESIGN §4): work follows input changes and spikes.
//!
//! Each neuron keeps a *segment*: its state `(u0, s0)` after `done` steps and a held current
//! `I = current(held)`, constant until an event changes it. Between events its trajectory is
//! known ([`Precision::advance`]), so it is only materialised when an event touches it or when
//! it may cross θ: with [`SchedulerKind::ActiveSet`] while [`Precision::can_cross`] says it can,
//! with the queued schedulers when its predicted crossing ([`Precision::next_crossing`]) is due.
//! A neuron with no input and a decaying membrane costs nothing.
//!
//! Order within step `t` (deterministic):
//! 1. input events of step `t` in `(group, index)` order; a real-valued change `Δx_j` adds
//!    `W[:, j] Δx_j` to the held currents of every target, a spike input is kept for step 2;
//! 2. populations in build order; for each: spikes of step `t` (spike inputs, earlier
//!    populations' spikes of this step) add `W[:, j]` to a one-step pulse current; then the
//!    touched neurons and those that may cross (active, or due) are stepped, their spikes
//!    going to later populations at the same step.
//!
//! Because projections without delay only feed later populations, a population's step `t`
//! depends on its own past, on step `t` of its sources and on step `t - 1` of the sources of
//! its delayed (recurrent) projections only. The executor therefore runs the populations one
//! after another over all steps (population-major), keeping each population's spikes of every
//! step as bit sets for the next; a delayed projection from a *later* population ties the
//! populations between the two into a block that runs step-major (each step of every member
//! before the next step). Either way every neuron performs exactly the operations, in exactly
//! the order, of the step-by-step schedule above. A delayed projection delivers the spikes of
//! `t - 1` as pulses at `t ≥ 1`, and its bias joins the held currents at step 1.
//!
//! A population with a synapse, or read by a [`ReadoutKind::MembraneMean`] term, is *clocked*:
//! its inputs still arrive as events, but every neuron steps at every step (the synapse's and
//! the membrane's coupled decays have no closed form the segments could use, and a membrane
//! mean needs every step's membrane), as in the dense executor.
//!
//! With a queue, predictions are deferred by one step so that a neuron touched at every step
//! (a dense stream of input changes) never pays for one; the prediction made at `t + 1` from
//! the state after `t` is the same as the one that would have been made at `t`.
//!
//! A touched neuron is first caught up to the start of step `t` under its old current, then
//! stepped once with `held + pulse`, exactly as the dense step function would.

use crate::compiled::{Compiled, CompiledPopulation, CompiledProjection};
use crate::counts::{PopulationCounts, ProjectionCounts};
use crate::error::{BuildError, RunError};
use crate::executor::Executor;
use crate::network::{InputKind, Network, ReadoutKind, Source};
use crate::precision::{Bits, Float, LANES, Lanes, Precision};
use crate::record::{RunRecord, Spike};
use crate::scheduler::{Scheduler, SchedulerKind};
use crate::stimulus::{EventKind, Stimulus};

/// A real-valued input change of the run: `x_{group,j}` moves by `delta` at `step`.
struct Change<D> {
    step: u32,
    group: usize,
    j: usize,
    delta: D,
}

/// Per-population state of the event executor: its neurons, and how it finds the neurons that
/// may cross θ.
struct PopulationState<P: Precision> {
    neurons: Neurons<P>,
    strategy: Strategy,
}

/// The neurons of a population: segments, currents and spikes.
struct Neurons<P: Precision> {
    /// Membrane after `done` steps; this and the other per-neuron value arrays are padded
    /// with idle lanes to a multiple of [`LANES`].
    u0: Vec<P::Value>,
    /// Whether the neuron spiked at step `done - 1` (bit set).
    spiked0: Vec<u64>,
    done: Vec<u32>,
    /// The current of the neuron's present segment (constant since step `done`).
    segment_current: Vec<P::Value>,
    /// Running sum `b + Σ_j W[:, j] x_j` over held real inputs; changes take effect this step.
    held: Vec<P::Acc>,
    /// Spike currents of this step.
    pulse: Vec<P::Acc>,
    /// Neurons whose current changes this step (bit set).
    touched: Vec<u64>,
    /// The spikes of every step of the run, `[t * words + w]` (bit sets).
    spikes: Vec<u64>,
    /// Words of 64 neurons per bit set.
    words: usize,
    /// Synaptic currents (clocked populations with a synapse; else empty).
    synapse: Vec<P::Value>,
    /// `Σ_t u_t` (populations read by a membrane mean; else empty).
    membrane_sums: Vec<f64>,
}

/// How a population finds the neurons that may cross θ ([`SchedulerKind`]).
enum Strategy {
    /// [`SchedulerKind::ActiveSet`]: no queue.
    Active(ActiveSet),
    /// [`SchedulerKind::Calendar`] and [`SchedulerKind::PriorityQueue`]: predicted crossings.
    Queued(Queued),
    /// Every neuron at every step (a synapse, or a membrane mean read).
    Clocked,
}

/// [`SchedulerKind::ActiveSet`]'s state.
struct ActiveSet {
    /// Neurons that can still cross under their current and are stepped every step (bit set).
    active: Vec<u64>,
    /// Neurons stepped at the previous step (at the start of a run, all), whose state is that
    /// of the start of the current step; `done` and `segment_current` are exact for the
    /// others (bit set).
    fresh: Vec<u64>,
    /// Neurons that can cross from rest under their bias alone within a run of
    /// `initial_steps` steps (the initial `active`, computed once per run length).
    initial: Vec<u64>,
    initial_steps: Option<u32>,
}

/// A queued strategy's state.
struct Queued {
    /// The crossing queue.
    scheduler: Scheduler,
    /// Neurons whose predicted crossing is due this step (bit set).
    due: Vec<u64>,
    /// Neurons stepped at the previous step whose next crossing is not predicted yet.
    pending: Vec<u32>,
    /// Neurons stepped at the current step (the next step's `pending`).
    stepped: Vec<u32>,
    /// Crossings predicted from the resting state for a run of `initial_steps` steps, and the
    /// evaluations that took (computed once, counted in every run so counts do not depend on
    /// what ran before).
    initial: Vec<Option<u32>>,
    initial_steps: Option<u32>,
    initial_evals: u64,
}

impl Strategy {
    fn new(kind: SchedulerKind, neurons: usize) -> Self {
        let words = neurons.div_ceil(64);
        let queued = |scheduler| {
            Strategy::Queued(Queued {
                scheduler,
                due: vec![0; words],
                pending: Vec::with_capacity(neurons),
                stepped: Vec::with_capacity(neurons),
                initial: Vec::new(),
                initial_steps: None,
                initial_evals: 0,
            })
        };
        match kind {
            SchedulerKind::ActiveSet => Strategy::Active(ActiveSet {
                active: vec![0; words],
                fresh: vec![0; words],
                initial: vec![0; words],
                initial_steps: None,
            }),
            SchedulerKind::Calendar => queued(Scheduler::calendar(neurons)),
            SchedulerKind::PriorityQueue => queued(Scheduler::priority_queue(neurons)),
        }
    }
}

/// What the inputs of a population do to it at one step.
struct Currents<'a, P: Precision> {
    held: &'a mut [P::Acc],
    pulse: &'a mut [P::Acc],
    touched: &'a mut [u64],
}

/// Event-driven executor over precision `P`; reusable, with all scratch state allocated up front.
pub struct EventExecutor<P: Precision = Float> {
    compiled: Compiled<P>,
    sizes: Vec<usize>,
    /// Held value of every real-valued input.
    held_inputs: Vec<Vec<P::Value>>,
    /// The run's real-valued input changes, in stimulus order (unchanged values dropped).
    changes: Vec<Change<P::Delta>>,
    /// Per spike-input group, the spikes of every step, `[t * words + w]` (bit sets).
    input_spikes: Vec<Vec<u64>>,
    pops: Vec<PopulationState<P>>,
    /// Ranges of populations run together: alone (population-major), or step-major when a
    /// delayed projection goes from the block's last population back to its first.
    blocks: Vec<std::ops::Range<usize>>,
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
                let (padded, words) = (n.next_multiple_of(LANES), n.div_ceil(64));
                PopulationState {
                    neurons: Neurons {
                        u0: vec![P::Value::default(); padded],
                        spiked0: vec![0; words],
                        done: vec![0; n],
                        segment_current: vec![P::Value::default(); padded],
                        held: vec![P::Acc::default(); padded],
                        pulse: vec![P::Acc::default(); padded],
                        touched: vec![0; words],
                        spikes: Vec::new(),
                        words,
                        synapse: vec![
                            P::Value::default();
                            if pop.synapse.is_some() { n } else { 0 }
                        ],
                        membrane_sums: vec![0.0; if pop.mean_read { n } else { 0 }],
                    },
                    strategy: if pop.clocked {
                        Strategy::Clocked
                    } else {
                        Strategy::new(kind, n)
                    },
                }
            })
            .collect();
        let blocks = blocks(&compiled);
        let record = RunRecord::shaped(compiled.readout.outputs, &sizes, compiled.idle_counts());
        Ok(Self {
            held_inputs: network
                .inputs()
                .iter()
                .map(|g| vec![P::Value::default(); g.size])
                .collect(),
            changes: Vec::new(),
            input_spikes: network.inputs().iter().map(|_| Vec::new()).collect(),
            rates: vec![0.0; compiled.readout.n_in],
            pops,
            blocks,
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
                c.precision
                    .to_f32(state.membrane_at(&c.precision, cp, i, steps).0)
            })
            .collect()
    }

    /// Runs `stimulus` from the resting state (`u = 0`, inputs 0).
    pub fn run(&mut self, stimulus: &Stimulus) -> Result<&RunRecord, RunError> {
        self.compiled.validate(stimulus)?;
        let steps = stimulus.steps();
        self.reset(steps);
        self.read_inputs(stimulus);
        for b in 0..self.blocks.len() {
            let block = self.blocks[b].clone();
            if block.len() == 1 {
                self.run_population(block.start, 0..steps, steps);
            } else {
                for t in 0..steps {
                    for p in block.clone() {
                        self.run_population(p, t..t + 1, steps);
                    }
                }
            }
        }
        for p in 0..self.pops.len() {
            self.record_spikes(p);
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
        for (bits, group) in self.input_spikes.iter_mut().zip(c.network.inputs()) {
            if group.kind == InputKind::Spike {
                bits.clear();
                bits.resize(steps as usize * group.size.div_ceil(64), 0);
            }
        }
        for (p, (state, pop)) in self.pops.iter_mut().zip(&c.populations).enumerate() {
            let neurons = &mut state.neurons;
            neurons.reset(&c.precision, pop, steps);
            match &mut state.strategy {
                Strategy::Active(active) => active.reset(&c.precision, pop, steps),
                Strategy::Queued(queued) => {
                    let counts = &mut self.record.counts.populations[p];
                    queued.reset(&c.precision, pop, &neurons.segment_current, steps, counts);
                }
                Strategy::Clocked => {}
            }
        }
    }

    /// Turns the stimulus into real-valued changes `Δx` (a `Set` to the held value is no
    /// change) and per-step spike bit sets.
    fn read_inputs(&mut self, stimulus: &Stimulus) {
        let precision = &self.compiled.precision;
        self.record.counts.input_events = stimulus.events().len() as u64;
        self.changes.clear();
        for event in stimulus.events() {
            let (group, j) = (event.group.0, event.index);
            match event.kind {
                EventKind::Set(v) => {
                    let new = precision.value(v);
                    let old = std::mem::replace(&mut self.held_inputs[group][j], new);
                    if new != old {
                        self.changes.push(Change {
                            step: event.step,
                            group,
                            j,
                            delta: precision.delta(new, old),
                        });
                    }
                }
                EventKind::Spike => {
                    let bits = &mut self.input_spikes[group];
                    let words = bits.len() / stimulus.steps() as usize;
                    bits[event.step as usize * words + j / 64] |= 1 << (j % 64);
                }
            }
        }
    }

    /// Runs population `p` over the steps `range` of a run of `steps` steps, its inputs at
    /// each step coming from the input changes, the spike inputs, the spikes of earlier
    /// populations and, for delayed projections, any population's spikes of the step before.
    fn run_population(&mut self, p: usize, range: std::ops::Range<u32>, steps: u32) {
        let c = &self.compiled;
        let (earlier, rest) = self.pops.split_at_mut(p);
        let (state, later) = rest.split_first_mut().expect("population p exists");
        let counts = &mut self.record.counts;
        let (projections, population) = (&mut counts.projections, &mut counts.populations[p]);
        let mut feed = Feed {
            compiled: c,
            population: p,
            changes: &self.changes,
            cursor: self.changes.partition_point(|ch| ch.step < range.start),
            input_spikes: &self.input_spikes,
            earlier,
            later,
            counts: projections,
        };
        let pop = &c.populations[p];
        let neurons = &mut state.neurons;
        match &mut state.strategy {
            Strategy::Active(active) => {
                active.run(
                    neurons,
                    &c.precision,
                    pop,
                    (range, steps),
                    population,
                    &mut feed,
                );
            }
            Strategy::Queued(queued) => {
                for t in range {
                    let (own, mut currents) = neurons.inputs();
                    feed.apply(t, own, &mut currents);
                    queued.step(neurons, &c.precision, pop, t, steps, population);
                }
            }
            Strategy::Clocked => {
                for t in range {
                    let (own, mut currents) = neurons.inputs();
                    feed.apply(t, own, &mut currents);
                    neurons.step_clocked(&c.precision, pop, t, population);
                }
            }
        }
    }

    /// Appends population `p`'s spikes, in `(step, neuron)` order, to the record.
    fn record_spikes(&mut self, p: usize) {
        let neurons = &self.pops[p].neurons;
        let words = neurons.words.max(1);
        let fired: u32 = neurons.spikes.iter().map(|w| w.count_ones()).sum();
        self.record.counts.populations[p].spikes += u64::from(fired);
        let spikes = &mut self.record.spikes[p];
        let start = spikes.len();
        spikes.resize(start + fired as usize, Spike { step: 0, neuron: 0 });
        let (out, spike_counts) = (&mut spikes[start..], &mut self.record.spike_counts[p][..]);
        let mut k = 0;
        for (t, row) in neurons.spikes.chunks_exact(words).enumerate() {
            for (w, &bits) in row.iter().enumerate() {
                for b in Bits(bits) {
                    let neuron = w * 64 + b;
                    spike_counts[neuron] += 1;
                    out[k] = Spike {
                        step: t as u32,
                        neuron: neuron as u32,
                    };
                    k += 1;
                }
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
            let calls = u64::from(steps) - u64::from(proj.delayed);
            counts.dense_synops += (proj.n_in * proj.n_out) as u64 * calls;
        }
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
                    let (state, pop) = (&mut self.pops[source], &c.populations[source]);
                    let counts = &mut self.record.counts.populations[source];
                    for (i, r) in rates.iter_mut().enumerate() {
                        let (u, k) = state.membrane_at(&c.precision, pop, i, steps);
                        if k > 0 {
                            (state.neurons.u0[i], state.neurons.done[i]) = (u, steps);
                            counts.membrane_updates += P::advance_cost(k);
                        }
                        *r = c.precision.to_f32(u);
                    }
                }
                ReadoutKind::MembraneMean => {
                    let sums = &self.pops[source].neurons.membrane_sums;
                    for (r, &sum) in rates.iter_mut().zip(sums) {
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

impl<P: Precision> Executor for EventExecutor<P> {
    fn network(&self) -> &Network {
        EventExecutor::network(self)
    }
    fn run(&mut self, stimulus: &Stimulus) -> Result<&RunRecord, RunError> {
        EventExecutor::run(self, stimulus)
    }
    fn record(&self) -> &RunRecord {
        EventExecutor::record(self)
    }
    fn membranes(&self, pop: usize) -> Vec<f32> {
        EventExecutor::membranes(self, pop)
    }
}

/// The inputs of population `population` over a run, applied step by step.
struct Feed<'a, P: Precision> {
    compiled: &'a Compiled<P>,
    population: usize,
    changes: &'a [Change<P::Delta>],
    /// The first change not applied yet.
    cursor: usize,
    input_spikes: &'a [Vec<u64>],
    /// The populations before this one (their spikes of every step are known).
    earlier: &'a [PopulationState<P>],
    /// The populations after this one (their spikes are known up to the step before).
    later: &'a [PopulationState<P>],
    counts: &'a mut [ProjectionCounts],
}

impl<P: Precision> Feed<'_, P> {
    /// Applies the input changes and delivers the spikes of step `t`, and for delayed
    /// projections those of `t - 1` (`own`: this population's spikes, `[t * words + w]`).
    #[inline(always)]
    fn apply(&mut self, t: u32, own: &[u64], currents: &mut Currents<'_, P>) {
        let (c, pop) = (self.compiled, &self.compiled.populations[self.population]);
        while let Some(change) = self.changes.get(self.cursor).filter(|ch| ch.step == t) {
            self.cursor += 1;
            for &(group, k) in &pop.real_inputs {
                if group == change.group {
                    apply_change(
                        &c.precision,
                        &c.projections[k],
                        change,
                        currents,
                        &mut self.counts[k],
                    );
                }
            }
        }
        for &k in &pop.spike_inputs {
            let proj = &c.projections[k];
            let (bits, words) = match proj.source {
                Source::Input(id) => (&self.input_spikes[id.0], proj.n_in.div_ceil(64)),
                Source::Population(q) => {
                    let source = &self.earlier[q.0].neurons;
                    (&source.spikes, source.words)
                }
            };
            let row = &bits[t as usize * words..(t as usize + 1) * words];
            deliver_spikes(&c.precision, proj, row, currents, &mut self.counts[k]);
        }
        if t == 0 || pop.delayed_inputs.is_empty() {
            return;
        }
        for &k in &pop.delayed_inputs {
            let proj = &c.projections[k];
            let Source::Population(q) = proj.source else {
                unreachable!("validated: delayed projections come from populations")
            };
            let bits = match q.0.cmp(&self.population) {
                std::cmp::Ordering::Less => &self.earlier[q.0].neurons.spikes,
                std::cmp::Ordering::Equal => own,
                std::cmp::Ordering::Greater => {
                    &self.later[q.0 - self.population - 1].neurons.spikes
                }
            };
            let words = proj.n_in.div_ceil(64);
            let row = &bits[(t as usize - 1) * words..t as usize * words];
            deliver_spikes(&c.precision, proj, row, currents, &mut self.counts[k]);
        }
        if t == 1 && pop.late_mask.iter().any(|&w| w != 0) {
            for (h, &b) in currents.held.iter_mut().zip(&pop.late_bias) {
                *h = c.precision.add(*h, b);
            }
            mark(currents.touched, &pop.late_mask);
        }
    }
}

/// The populations in blocks: each alone, except that a delayed projection from population
/// `q` back to an earlier `p` puts `p..=q` (and any block overlapping it) in one block.
fn blocks<P: Precision>(compiled: &Compiled<P>) -> Vec<std::ops::Range<usize>> {
    let n = compiled.populations.len();
    let mut reach: Vec<usize> = (0..n).collect();
    for proj in compiled.projections.iter().filter(|p| p.delayed) {
        if let Source::Population(q) = proj.source {
            reach[proj.target] = reach[proj.target].max(q.0);
        }
    }
    let (mut blocks, mut start, mut end) = (Vec::new(), 0, 0);
    for (p, &r) in reach.iter().enumerate() {
        end = end.max(r);
        if p == end {
            blocks.push(start..p + 1);
            (start, end) = (p + 1, p + 1);
        }
    }
    blocks
}

/// `held += W[:, j] Δx_j` for a real-valued input change through projection `proj`.
fn apply_change<P: Precision>(
    precision: &P,
    proj: &CompiledProjection<P>,
    change: &Change<P::Delta>,
    currents: &mut Currents<'_, P>,
    counts: &mut ProjectionCounts,
) {
    let j = change.j;
    let column = &proj.w_col[j * proj.n_out..(j + 1) * proj.n_out];
    for (h, &w) in currents.held.iter_mut().zip(column) {
        *h = precision.mac_delta(*h, w, change.delta);
    }
    mark(
        currents.touched,
        &proj.masks[j * proj.words..(j + 1) * proj.words],
    );
    counts.effective_macs += proj.nnz_col[j];
    counts.events += 1;
}

/// `pulse += W[:, j]` for every spike `j` of `row` through projection `proj`.
fn deliver_spikes<P: Precision>(
    precision: &P,
    proj: &CompiledProjection<P>,
    row: &[u64],
    currents: &mut Currents<'_, P>,
    counts: &mut ProjectionCounts,
) {
    for j in ones(row) {
        let column = &proj.w_col[j * proj.n_out..(j + 1) * proj.n_out];
        for (pulse, &w) in currents.pulse.iter_mut().zip(column) {
            *pulse = precision.accumulate(*pulse, w);
        }
        mark(
            currents.touched,
            &proj.masks[j * proj.words..(j + 1) * proj.words],
        );
        counts.effective_acs += proj.nnz_col[j];
        counts.events += 1;
    }
}

impl<P: Precision> PopulationState<P> {
    /// Neuron `i`'s membrane after `steps` steps (the end of the run) and the steps it had to
    /// be advanced by to get there (0 when it is up to date): a neuron left alone keeps its
    /// segment, whose current is `held`.
    fn membrane_at(
        &self,
        precision: &P,
        pop: &CompiledPopulation<P>,
        i: usize,
        steps: u32,
    ) -> (P::Value, u32) {
        let n = &self.neurons;
        let fresh = match &self.strategy {
            Strategy::Active(active) => bit(&active.fresh, i),
            Strategy::Queued(_) | Strategy::Clocked => false,
        };
        let k = if fresh { 0 } else { steps - n.done[i] };
        if k == 0 {
            return (n.u0[i], 0);
        }
        let current = precision.current(n.held[i]);
        let (u, _) = precision.advance(
            &pop.lif,
            &pop.decay,
            n.u0[i],
            bit(&n.spiked0, i),
            current,
            k,
        );
        (u, k)
    }
}

impl<P: Precision> Neurons<P> {
    /// The resting state at the start of a run of `steps` steps: `u = 0`, currents = biases.
    fn reset(&mut self, precision: &P, pop: &CompiledPopulation<P>, steps: u32) {
        self.u0.fill(P::Value::default());
        self.spiked0.fill(0);
        self.done.fill(0);
        self.held[..pop.size].copy_from_slice(&pop.bias);
        for (current, &b) in self.segment_current.iter_mut().zip(&pop.bias) {
            *current = precision.current(b);
        }
        self.pulse.fill(P::Acc::default());
        self.touched.fill(0);
        self.spikes.clear();
        self.spikes.resize(steps as usize * self.words, 0);
        self.synapse.fill(P::Value::default());
        self.membrane_sums.fill(0.0);
    }

    /// The spikes so far and the currents, for [`Feed::apply`].
    fn inputs(&mut self) -> (&[u64], Currents<'_, P>) {
        let currents = Currents {
            held: &mut self.held,
            pulse: &mut self.pulse,
            touched: &mut self.touched,
        };
        (&self.spikes, currents)
    }

    /// A clocked population's step `t`: every neuron takes one step with `held + pulse`
    /// (through its synapse, `syn = α syn + I`, when it has one).
    fn step_clocked(
        &mut self,
        precision: &P,
        pop: &CompiledPopulation<P>,
        t: u32,
        counts: &mut PopulationCounts,
    ) {
        let words = self.words;
        for i in 0..pop.size {
            let current = precision.current(precision.add(self.held[i], self.pulse[i]));
            self.pulse[i] = P::Acc::default();
            let input = match &pop.synapse {
                Some(synapse) => {
                    self.synapse[i] = synapse.integrate(precision, self.synapse[i], false, current);
                    self.synapse[i]
                }
                None => current,
            };
            let (u, s) = pop
                .lif
                .step(precision, self.u0[i], bit(&self.spiked0, i), input);
            self.u0[i] = u;
            let (w, b) = (i / 64, i % 64);
            self.spiked0[w] = self.spiked0[w] & !(1 << b) | u64::from(s) << b;
            self.spikes[t as usize * words + w] |= u64::from(s) << b;
            self.done[i] = t + 1;
        }
        for (sum, &u) in self.membrane_sums.iter_mut().zip(&self.u0) {
            *sum += f64::from(precision.to_f32(u));
        }
        self.touched.fill(0);
        counts.membrane_updates += pop.size as u64;
        if pop.synapse.is_some() {
            counts.synapse_updates += pop.size as u64;
        }
    }
}

impl ActiveSet {
    /// At the start of a run of `steps` steps: the neurons that can cross from rest under
    /// their bias are active, and every neuron is fresh.
    fn reset<P: Precision>(&mut self, precision: &P, pop: &CompiledPopulation<P>, steps: u32) {
        if self.initial_steps != Some(steps) {
            self.initial.fill(0);
            for (i, &b) in pop.bias.iter().enumerate() {
                let current = precision.current(b);
                let rest = P::Value::default();
                if precision.can_cross(&pop.lif, &pop.decay, rest, false, current, steps) {
                    self.initial[i / 64] |= 1 << (i % 64);
                }
            }
            self.initial_steps = Some(steps);
        }
        self.active.copy_from_slice(&self.initial);
        for (w, fresh) in self.fresh.iter_mut().enumerate() {
            *fresh = u64::MAX >> (64 - (pop.size - w * 64).min(64));
        }
    }

    /// [`SchedulerKind::ActiveSet`]: runs the population over the steps of `range` (of a run
    /// of `steps`), in blocks of [`LANES`] neurons (one SIMD chunk of
    /// [`Precision::step_lanes`]). At step `t`, after
    /// `feed` has applied the step's inputs, every block holding a touched or active neuron
    /// steps as a whole. A neuron of it that was left alone is first caught up to the start of
    /// `t` under its segment current; each then takes one step with `held + pulse`. It stays
    /// active if it spiked; a touched or just-reset neuron stays active only if it can cross
    /// under `held` in the steps left ([`Precision::can_cross`], one prediction evaluation);
    /// any other neuron keeps its status (its current did not change, so neither did its
    /// bound). A block with no such neuron costs nothing.
    fn run<P: Precision>(
        &mut self,
        neurons: &mut Neurons<P>,
        precision: &P,
        pop: &CompiledPopulation<P>,
        (range, steps): (std::ops::Range<u32>, u32),
        counts: &mut PopulationCounts,
        feed: &mut Feed<'_, P>,
    ) {
        let spike_fed = !pop.spike_inputs.is_empty() || !pop.delayed_inputs.is_empty();
        let Neurons {
            u0,
            spiked0,
            done,
            segment_current,
            held,
            pulse,
            touched,
            spikes,
            words,
            ..
        } = neurons;
        let words = *words;
        let Self { active, fresh, .. } = self;
        let (u0, spiked0, done, segment) = (
            &mut u0[..],
            &mut spiked0[..],
            &mut done[..],
            &mut segment_current[..],
        );
        let (active, fresh, spikes) = (&mut active[..], &mut fresh[..], &mut spikes[..]);
        let (mut updates, mut evals) = (0, 0);
        for t in range {
            feed.apply(
                t,
                spikes,
                &mut Currents {
                    held,
                    pulse,
                    touched,
                },
            );
            let max_k = steps - t - 1;
            for w in 0..words {
                let touched_w = std::mem::take(&mut touched[w]);
                let active_w = active[w];
                let valid = u64::MAX >> (64 - (pop.size - w * 64).min(64));
                let stepped = blocks_of(touched_w | active_w) & valid;
                let fresh_w = std::mem::replace(&mut fresh[w], stepped);
                // Neurons current as of `t` that are left alone from now on (not touched, so
                // the current they keep is `held`).
                for b in Bits(fresh_w & !stepped) {
                    let i = w * 64 + b;
                    done[i] = t;
                    segment[i] = precision.current(held[i]);
                }
                if stepped == 0 {
                    continue;
                }
                let mut before = spiked0[w];
                for b in Bits(stepped & !fresh_w) {
                    let i = w * 64 + b;
                    let k = t - done[i];
                    let spiked = before >> b & 1 != 0;
                    let (u, s) =
                        precision.advance(&pop.lif, &pop.decay, u0[i], spiked, segment[i], k);
                    u0[i] = u;
                    before = before & !(1 << b) | u64::from(s) << b;
                    updates += P::advance_cost(k);
                }
                // Active neurons keep stepping without a new bound unless touched or just reset.
                let keep = active_w & !touched_w & !before;
                let bound = stepped & (touched_w | before);
                let lanes = w * 64..(w * 64 + 64).min(u0.len());
                let found = precision.step_lanes(
                    &pop.lif,
                    &pop.decay,
                    Lanes {
                        u: &mut u0[lanes.clone()],
                        held: &held[lanes.clone()],
                        pulse: spike_fed.then(|| &mut pulse[lanes]),
                        spiked: before,
                        stepped,
                        bound,
                        max_k,
                    },
                );
                let fired = found.spiked & stepped;
                let bounded = bound & !fired;
                updates += u64::from(stepped.count_ones());
                evals += u64::from(bounded.count_ones());
                active[w] = fired | keep | bounded & found.can;
                spiked0[w] = before & !stepped | fired;
                spikes[t as usize * words + w] = fired;
            }
        }
        counts.membrane_updates += updates;
        counts.prediction_evals += evals;
    }
}

impl Queued {
    /// At the start of a run of `steps` steps: an empty queue holding the crossings predicted
    /// from rest under the biases (`segment`), whose evaluations are counted in every run.
    fn reset<P: Precision>(
        &mut self,
        precision: &P,
        pop: &CompiledPopulation<P>,
        segment: &[P::Value],
        steps: u32,
        counts: &mut PopulationCounts,
    ) {
        self.due.fill(0);
        self.pending.clear();
        self.stepped.clear();
        self.scheduler.reset(steps);
        // Crossings from rest under the bias alone; the same for every run of this length.
        if self.initial_steps != Some(steps) {
            self.initial.clear();
            self.initial_evals = 0;
            for &current in &segment[..pop.size] {
                let (k, evals) = precision.next_crossing(
                    &pop.lif,
                    &pop.decay,
                    P::Value::default(),
                    false,
                    current,
                    steps,
                );
                self.initial.push(k);
                self.initial_evals += evals;
            }
            self.initial_steps = Some(steps);
        }
        counts.prediction_evals += self.initial_evals;
        for (n, k) in self.initial.iter().enumerate() {
            if let Some(k) = k {
                counts.queue_ops += self.scheduler.schedule(n as u32, k - 1);
            }
        }
    }

    /// A queued scheduler: steps every touched or due neuron at step `t`, in ascending order.
    ///
    /// First the neurons stepped at `t - 1` and not touched now get their next crossing
    /// predicted (deferred by one step, so a neuron touched at every step never pays for a
    /// prediction); a crossing at `t` itself makes the neuron due now, a later one is scheduled.
    /// Then a touched neuron is caught up to the start of `t` under its segment current and
    /// takes one step with `held + pulse`; a due (untouched) neuron is advanced in one go to `t`.
    fn step<P: Precision>(
        &mut self,
        cells: &mut Neurons<P>,
        precision: &P,
        pop: &CompiledPopulation<P>,
        t: u32,
        steps: u32,
        counts: &mut PopulationCounts,
    ) {
        let Self {
            scheduler,
            due,
            pending,
            stepped,
            ..
        } = self;
        counts.queue_ops += scheduler.pop_due(t, |n| due[n as usize / 64] |= 1 << (n % 64));
        for &n in pending.iter() {
            let i = n as usize;
            if bit(&cells.touched, i) {
                continue;
            }
            let (u, s) = (cells.u0[i], bit(&cells.spiked0, i));
            let current = cells.segment_current[i];
            let (next, evals) =
                precision.next_crossing(&pop.lif, &pop.decay, u, s, current, steps - t);
            counts.prediction_evals += evals;
            match next {
                Some(1) => due[i / 64] |= 1 << (i % 64),
                Some(k) => counts.queue_ops += scheduler.schedule(n, t + k - 1),
                None => {}
            }
        }
        pending.clear();
        let words = cells.words;
        for word in 0..words {
            let touched = std::mem::take(&mut cells.touched[word]);
            let due = std::mem::take(&mut due[word]);
            let (mut spiked, mut fired) = (cells.spiked0[word], 0);
            for b in Bits(touched | due) {
                let i = word * 64 + b;
                let (mut u, mut s) = (cells.u0[i], spiked >> b & 1 != 0);
                let segment = cells.segment_current[i];
                if touched & (1 << b) != 0 {
                    let k = t - cells.done[i];
                    if k > 0 {
                        (u, s) = precision.advance(&pop.lif, &pop.decay, u, s, segment, k);
                        counts.membrane_updates += P::advance_cost(k);
                    }
                    let current = precision.current(precision.add(cells.held[i], cells.pulse[i]));
                    cells.pulse[i] = P::Acc::default();
                    (u, s) = pop.lif.step(precision, u, s, current);
                    counts.membrane_updates += 1;
                    cells.segment_current[i] = precision.current(cells.held[i]);
                    counts.queue_ops += scheduler.cancel(i as u32);
                } else {
                    let k = t + 1 - cells.done[i];
                    (u, s) = precision.advance(&pop.lif, &pop.decay, u, s, segment, k);
                    counts.membrane_updates += P::advance_cost(k);
                    counts.crossing_events += 1;
                }
                cells.u0[i] = u;
                spiked = spiked & !(1 << b) | u64::from(s) << b;
                fired |= u64::from(s) << b;
                cells.done[i] = t + 1;
                stepped.push(i as u32);
            }
            cells.spiked0[word] = spiked;
            cells.spikes[t as usize * words + word] = fired;
        }
        std::mem::swap(pending, stepped);
    }
}

/// Every block of [`LANES`] bits in which `bits` has a set bit, all set.
fn blocks_of(bits: u64) -> u64 {
    const BLOCK: u64 = (1 << LANES) - 1;
    const LOW: u64 = u64::MAX / BLOCK; // the lowest bit of every block
    let mut any = bits;
    let mut shift = 1;
    while shift < LANES {
        any |= any >> shift;
        shift *= 2;
    }
    (any & LOW) * BLOCK
}

/// Bit `i` of a bit set.
fn bit(bits: &[u64], i: usize) -> bool {
    bits[i / 64] >> (i % 64) & 1 != 0
}

/// The indices of the set bits of a bit set, ascending.
fn ones(bits: &[u64]) -> impl Iterator<Item = usize> + '_ {
    bits.iter()
        .enumerate()
        .flat_map(|(w, &word)| Bits(word).map(move |b| w * 64 + b))
}

/// `bits |= mask`, word by word.
#[inline]
fn mark(bits: &mut [u64], mask: &[u64]) {
    for (b, m) in bits.iter_mut().zip(mask) {
        *b |= m;
    }
}
