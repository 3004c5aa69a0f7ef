//! Per-vehicle streaming (DESIGN §6): a network prepared once ([`StreamNet`], shared by every
//! vehicle and thread), a persistent state per vehicle ([`VehicleNet`]), and one call per model
//! step ([`StreamNet::step`]) that takes the step's input events (from a per-step encoder of
//! `spikelane-encoders`) and returns the update's logits with what it did ([`UpdateCounts`];
//! its energy is [`EnergyPreset::update_energy_pj`]).
//!
//! ```text
//! let net = StreamNet::new(&network, Float, StreamMode::Windowed, 12)?;   // once
//! let mut vehicle = net.state();                                          // on first sight
//! let outcome = net.step(&mut vehicle, &events)?;                         // every step
//! outcome.logits: Option<&[f32]>   outcome.counts: UpdateCounts
//! ```
//!
//! The caller owns the states: it creates one when a vehicle appears, drops it on eviction, and
//! calls [`VehicleNet::reset`] (or takes a fresh state) when a trajectory restarts (a gap). A
//! state belongs to the `StreamNet` that made it. `step` allocates nothing; a state holds
//! `O(window_steps · neurons)` values (the paper's network, windowed: about 2 KB).
//!
//! # A step
//!
//! `W` = `window_steps`, `k` = the vehicle's step index (0 at its first step after rest).
//!
//! 1. **Events** ([`StepEvent`]): `Set(v)` on a real input holds `v` from this step on (held
//!    values start at 0); `Spike` makes a spike input 1 in this step only. They are checked first
//!    (group, index, kind, finite value, strictly increasing `(group, index)`); on an error the
//!    state is left unchanged ([`StepError`]).
//! 2. **Input part** of each population's current, in the dense executor's order (which is the
//!    trainer's): `a_i = Σ_p b_p[i]`, then for each projection from an input group, in
//!    projection order, `a_i += W[i][j] x_j` for `j` ascending, without fused multiply-add. It
//!    depends only on this step's inputs, so it is computed once, when the step arrives, and
//!    only when the step has an event (or follows a step with spike inputs, which are 0 again):
//!    otherwise it is the previous step's part, reused without an operation.
//! 3. **Neurons**, populations in order: the current is the input part plus the projections from
//!    earlier populations (`a_i += W[i][j] s_j`, this step's spikes, `j` ascending), then one
//!    [`Lif::step`] per neuron: the one kernel of the trainer and both executors.
//! 4. **Readout** `z = W_out r + b_out` (f32, `j` ascending): `r_j` = the spike rate of the
//!    readout population over the last `W` steps, `(1/W) Σ s_j` ([`ReadoutKind::SpikeRate`]),
//!    or its membrane after the last step ([`ReadoutKind::MembraneFinal`]). Logits come once
//!    `W` steps are held (`k ≥ W - 1`), every step after that; before, `logits` is `None`.
//!
//! # Modes
//!
//! - [`StreamMode::Windowed`] (the offline windows): a ring holds the input parts of the last `W`
//!   steps; each update runs the neurons **from rest** over them (steps 3 and 4 over `W` steps).
//!   The update at `k` is the offline run of the window `k-W+1..=k`: bit for bit
//!   [`DenseExecutor::run_frames`](crate::DenseExecutor::run_frames) over the held input values
//!   of those steps, in every precision, and so, for the paper's network under direct encoding,
//!   the trainer's forward pass (`spikelane eval`). With no projection from a population (the
//!   paper's 5-24-3), a population's window runs in the lane kernel: [`Float`] eight neurons at
//!   a time ([`wide::f32x8`], the kernel's lane arithmetic, bit-identical to the scalar step).
//! - [`StreamMode::Continuous`]: the neurons run on from the vehicle's first step, one kernel
//!   step per update, never reset (the membrane carries history from before the window; the
//!   paper's model was not trained so). The state after step `k` is the dense executor's after
//!   running steps `0..=k` of the same events, bit for bit in every precision (the same
//!   operations in the same order), hence the event executor's bit for bit in [`Fixed`] and
//!   within [`F32_TOLERANCE`](crate::F32_TOLERANCE) in f32 (crate docs, *Exactness*; tested
//!   with identical spikes and delayed reset timing, as the executors' equivalence tests are).
//!
//! A population's projections from input groups must come before its projections from
//! populations ([`StreamNet::new`] refuses another order): the input part is their prefix of
//! the dense executor's sum.
//!
//! # Counts
//!
//! [`UpdateCounts`] are what *this* step performed, by the definitions of [`counts`](crate::counts)
//! (NeuroBench's effective operations): `macs` = input part `Σ_{j: x_j ≠ 0}` (non-zero weights
//! of column `j`) over real-input projections, when the part was computed, plus the readout's
//! `Σ_{j: r_j ≠ 0}` (non-zero weights of column `j`) when logits were computed; `acs` = the same
//! sum over spike-input projections and, per neuron step run, over projections from populations
//! (a spike times its non-zero outgoing weights); `membrane_updates` = neuron steps run (windowed:
//! `W · N` per update and 0 before the window is full; continuous: `N` every step; `N` = all
//! neurons); `events` = this step's input events plus the spikes emitted by the neuron steps run.
//! No neuron step is idle (every neuron of every step run is updated).
//!
//! **Identities with offline runs** (tested). Let `m_t` be the input-part operations of step `t`
//! (MACs and spike-input ACs; as the dense executor counts them at step `t`) and let every step
//! carry an event (direct encoding), so that every step computes its part.
//! - Continuous, `n` steps: the sums over steps equal the dense executor's run of the same `n`
//!   steps: `Σ acs`, `Σ membrane_updates` and `Σ events` exactly, and `Σ macs` = its MACs plus
//!   the readouts' MACs of the updates (the dense run reads out once, at its end). Without an
//!   event at some steps (send-on-delta) the streamer performs no input part there, so `Σ macs`
//!   is the dense run's MACs minus `m_t` of those steps.
//! - Windowed, one trajectory of `n ≥ W` steps, against the dense executor (`profile`'s
//!   counting) run on each of its `n - W + 1` windows: per update, `membrane_updates`, the
//!   spikes (in `events`), the ACs of projections from populations and the readout MACs equal
//!   that window's. A step's input part is computed once here, when the step arrives, but once
//!   per window holding it there (`c_t = min(t + 1, W, n - t, n - W + 1)` windows hold step
//!   `t`): the profile's input-part operations are `Σ_t c_t m_t` against the streamer's
//!   `Σ_t m_t`; for a constant `m`, `W (n - W + 1) m` against `n m`, of which the first `W - 1`
//!   steps (no logits yet) carry `(W - 1) m`. Input events likewise: `W` per step there.
//!
//! # Cost
//!
//! The paper's network, f32, direct encoding, 1,000 vehicles round-robin, ~16 % of hidden
//! neuron-steps spiking (`benches/stream_update.rs`; instructions by callgrind,
//! `examples/stream_probe.rs`, building the 5 events included): a windowed update is 2,314
//! instructions, of which the 12-step window of 24 neurons is ~1,030 (three 8-lane chunks
//! stepped side by side, 72 instructions per step); a continuous one 1,847. Against today's
//! trainer-kernel predictor on the same weights (`models/benches/stream_kernels.rs`, softmax on
//! both sides): 2,414 against 1,769 instructions windowed, 1,947 against 823 continuous; the
//! engine's update also checks its events and counts its operations.
//!
use crate::compiled::Compiled;
use crate::energy::EnergyPreset;
use crate::error::BuildError;
use crate::lif::Lif;
use crate::network::{InputId, InputKind, Network, ReadoutKind, Source};
use crate::precision::{Bits, Fixed, Float, FloatX8, LANES, Precision};
use crate::stimulus::EventKind;
use serde::{Deserialize, Serialize};
use std::ops::{Add, AddAssign, Range};
use thiserror::Error;
use wide::{f32x4, f32x8, i32x8};

/// The longest window: spike counts within it are whole numbers in f32, exact up to `2^24`.
pub const MAX_WINDOW: usize = 1 << 24;

/// How a [`StreamNet`] runs over a vehicle's steps (module docs, *Modes*).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum StreamMode {
    /// Each update is the offline window of the last `window_steps` steps, run from rest.
    #[default]
    Windowed,
    /// The membranes are carried over: one step per update; the readout reads the last
    /// `window_steps` steps.
    Continuous,
}

/// One input event of a step: `Set(value)` on a real-valued input (held from this step on) or a
/// `Spike` on a spike input (1 in this step only).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepEvent {
    pub group: InputId,
    pub index: usize,
    pub kind: EventKind,
}

impl StepEvent {
    /// `x_{group,index} = value` from this step on.
    pub fn set(group: InputId, index: usize, value: f32) -> Self {
        Self {
            group,
            index,
            kind: EventKind::Set(value),
        }
    }

    /// A spike of input `(group, index)` in this step.
    pub fn spike(group: InputId, index: usize) -> Self {
        Self {
            group,
            index,
            kind: EventKind::Spike,
        }
    }
}

/// The operations one step performed (module docs, *Counts*); `+` and `+=` sum them.
#[derive(Clone, Copy, Default, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct UpdateCounts {
    /// Effective multiply-accumulates: a non-zero real-valued input (or rate) times a non-zero weight.
    pub macs: u64,
    /// Effective accumulates: a spike times a non-zero weight.
    pub acs: u64,
    /// LIF neuron steps.
    pub membrane_updates: u64,
    /// Input events of the step plus spikes emitted.
    pub events: u64,
}

impl AddAssign for UpdateCounts {
    fn add_assign(&mut self, o: Self) {
        self.macs += o.macs;
        self.acs += o.acs;
        self.membrane_updates += o.membrane_updates;
        self.events += o.events;
    }
}

impl Add for UpdateCounts {
    type Output = Self;
    fn add(mut self, o: Self) -> Self {
        self += o;
        self
    }
}

impl std::iter::Sum for UpdateCounts {
    fn sum<I: Iterator<Item = Self>>(iter: I) -> Self {
        iter.fold(Self::default(), Add::add)
    }
}

impl EnergyPreset {
    /// The event-driven energy of one update in pJ, by [`EnergyReport`](crate::EnergyReport)'s
    /// event formula (see [`energy`](crate::energy)): `macs·E_mac + acs·E_ac +
    /// membrane_updates·E_update`. Its other terms are zero here: the streamer has no crossing
    /// predictions or queue, and no idle neuron-step (it updates every neuron of every step it runs).
    pub fn update_energy_pj(&self, c: &UpdateCounts) -> f64 {
        c.macs as f64 * self.mac_pj
            + c.acs as f64 * self.ac_pj
            + c.membrane_updates as f64 * self.neuron_update_pj
    }
}

/// Why [`StreamNet::step`] refused a step's events (the state is unchanged). `event` is the
/// position in the step's slice.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum StepError {
    #[error("step event {event}: input group #{group} does not exist (the network has {groups})")]
    UnknownGroup {
        event: usize,
        group: usize,
        groups: usize,
    },
    #[error("step event {event}: index {index} is outside input group '{group}' of size {size}")]
    IndexOutOfRange {
        event: usize,
        group: String,
        index: usize,
        size: usize,
    },
    #[error("step event {event}: input group '{group}' takes {expected} events")]
    KindMismatch {
        event: usize,
        group: String,
        expected: &'static str,
    },
    #[error("step event {event}: value {value} for input {index} of group '{group}' is not finite")]
    NonFinite {
        event: usize,
        group: String,
        index: usize,
        value: f32,
    },
    #[error(
        "step event {event} (group #{group}, index {index}) is not after the one before: a step's events must be in strictly increasing (group, index) order"
    )]
    OutOfOrder {
        event: usize,
        group: usize,
        index: usize,
    },
}

/// What one [`StreamNet::step`] gave.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutcome<'a> {
    /// `z = W_out r + b_out` (logits; softmax is the caller's) once `window_steps` steps are
    /// held, `None` before. Borrowed from the vehicle's state.
    pub logits: Option<&'a [f32]>,
    /// What this step performed.
    pub counts: UpdateCounts,
}

/// The precisions a [`StreamNet`] runs in, [`Float`] and [`Fixed`] (sealed): each says how a
/// window of a population fed only by inputs runs, [`Float`] up to 24 neurons at a time on
/// [`wide::f32x8`] lanes, [`Fixed`] neuron by neuron, both by [`Lif::step`].
pub trait StreamPrecision: Precision + sealed::Window {}

impl StreamPrecision for Float {}
impl StreamPrecision for Fixed {}

mod sealed {
    use crate::lif::Lif;
    use crate::precision::Precision;

    /// The cached input parts of one population over a window: a ring of `steps` rows of `row`
    /// values, oldest at slot `head`; the population's neurons are `offset..offset + size` of a
    /// row.
    pub struct Parts<'a, A> {
        pub parts: &'a [A],
        pub row: usize,
        pub offset: usize,
        pub size: usize,
        pub head: usize,
        pub steps: usize,
    }

    impl<'a, A> Parts<'a, A> {
        /// The rows of the window, oldest first, as two runs `(rows, count)`: slots `head..`,
        /// then `..head`.
        #[inline(always)]
        pub fn runs(&self) -> [(&'a [A], usize); 2] {
            let (newer, older) = self.parts.split_at(self.head * self.row);
            [(older, self.steps - self.head), (newer, self.head)]
        }
    }

    pub trait Window: Precision {
        /// Runs the population from rest over `parts` (its current is the part alone): stores
        /// per neuron its spikes in `counts` (whole numbers) and its last membrane in `last`
        /// (both from the population's offset, padded), returns the spikes.
        fn window(
            &self,
            lif: &Lif<Self::Value>,
            parts: Parts<'_, Self::Acc>,
            counts: &mut [f32],
            last: &mut [Self::Value],
        ) -> u64;
    }
}

use sealed::Parts;

impl sealed::Window for Float {
    fn window(
        &self,
        lif: &Lif<f32>,
        parts: Parts<'_, f32>,
        counts: &mut [f32],
        last: &mut [f32],
    ) -> u64 {
        lif.specialise(
            #[inline(always)]
            |lif| {
                let lif8 = lif.map(f32x8::splat);
                let (chunks, mut spikes) = (parts.size.div_ceil(LANES), i32x8::ZERO);
                let mut first = 0;
                while first < chunks {
                    spikes += match chunks - first {
                        1 => float_group::<1>(&lif8, &parts, first, counts, last),
                        2 => float_group::<2>(&lif8, &parts, first, counts, last),
                        _ => float_group::<GROUP>(&lif8, &parts, first, counts, last),
                    };
                    first += (chunks - first).min(GROUP);
                }
                spikes.reduce_add() as u64
            },
        )
    }
}

/// Chunks of [`LANES`] neurons that [`Float`]'s window steps together, in registers (3: the
/// paper's 24 neurons; membranes and counts of three chunks fit the 16 SSE registers).
const GROUP: usize = 3;

/// [`Float`]'s window for `C ≤ GROUP` chunks of [`LANES`] neurons from chunk `first`: step by
/// step, the chunks side by side in registers through the kernel on [`FloatX8`] (lane for lane
/// the scalar [`Lif::step`]); spikes counted by subtracting the spike masks (−1 in a lane that
/// spiked). Returns the chunks' spikes per lane.
#[inline(always)]
fn float_group<const C: usize>(
    lif8: &Lif<f32x8>,
    parts: &Parts<'_, f32>,
    first: usize,
    counts: &mut [f32],
    last: &mut [f32],
) -> i32x8 {
    let (mut u, mut s, mut n) = ([f32x8::ZERO; C], [f32x8::ZERO; C], [i32x8::ZERO; C]);
    let at = parts.offset + first * LANES;
    for (run, rows) in parts.runs() {
        for t in 0..rows {
            let start = t * parts.row + at;
            let lanes = &run[start..start + C * LANES];
            for c in 0..C {
                let i: [f32; LANES] = lanes[c * LANES..(c + 1) * LANES]
                    .try_into()
                    .expect("a chunk of LANES lanes");
                (u[c], s[c]) = lif8.step(&FloatX8, u[c], s[c], f32x8::from(i));
                n[c] -= bytemuck::cast::<f32x8, i32x8>(s[c]);
            }
        }
    }
    let mut spikes = i32x8::ZERO;
    for c in 0..C {
        let lanes = (first + c) * LANES..(first + c + 1) * LANES;
        counts[lanes.clone()].copy_from_slice(&f32x8::from_i32x8(n[c]).to_array());
        last[lanes].copy_from_slice(&u[c].to_array());
        spikes += n[c];
    }
    spikes
}

impl sealed::Window for Fixed {
    fn window(
        &self,
        lif: &Lif<i32>,
        parts: Parts<'_, i64>,
        counts: &mut [f32],
        last: &mut [i32],
    ) -> u64 {
        let mut spikes = 0;
        for i in 0..parts.size {
            let (mut u, mut s, mut n) = (0, false, 0u32);
            for (run, rows) in parts.runs() {
                for t in 0..rows {
                    let part = run[t * parts.row + parts.offset + i];
                    (u, s) = lif.step(self, u, s, self.current(part));
                    n += u32::from(s);
                }
            }
            (counts[i], last[i]) = (n as f32, u);
            spikes += u64::from(n);
        }
        spikes
    }
}

/// `Σ_{j: x_j ≠ 0} nnz_j`: the effective operations of one projection call (`nnz_j` = the
/// non-zero weights of column `j`).
#[inline(always)]
fn effective<V: Copy + Default + PartialEq>(x: &[V], nnz: &[u64]) -> u64 {
    x.iter()
        .zip(nnz)
        .map(|(&xj, &n)| if xj == V::default() { 0 } else { n })
        .sum()
}

/// Outputs per block of the readout ([`wide::f32x4`]).
const READOUT_LANES: usize = 4;

/// `w(i, j)` of an `n_out x n_in` matrix in blocks of `lanes` rows (`n_out` padded with `zero`):
/// `w(c·lanes + l, j)` at `(c · n_in + j) · lanes + l`.
fn blocked<T: Copy>(
    n_out: usize,
    n_in: usize,
    lanes: usize,
    w: impl Fn(usize, usize) -> T,
    zero: T,
) -> Vec<T> {
    let blocks = n_out.div_ceil(lanes);
    let mut out = vec![zero; blocks * n_in * lanes];
    for c in 0..blocks {
        for j in 0..n_in {
            for l in (0..lanes).filter(|l| c * lanes + l < n_out) {
                out[(c * n_in + j) * lanes + l] = w(c * lanes + l, j);
            }
        }
    }
    out
}

/// A projection from an input group into a population, as the input part sums it.
#[derive(Clone, Debug)]
struct InputTerm {
    projection: usize,
    /// The group's values in the held inputs.
    inputs: Range<usize>,
    /// The target's padded neurons in a row.
    target: Range<usize>,
    /// The target's first term: its accumulators start from the bias.
    first: bool,
    real_valued: bool,
}

/// Where a population sits in a row of per-neuron values, and what feeds it.
#[derive(Clone, Debug)]
struct Layout {
    offset: usize,
    size: usize,
    /// `size` rounded up to whole [`LANES`] chunks.
    padded: usize,
    /// Projections from earlier populations, in projection order: `(projection, source)`.
    from_populations: Vec<(usize, usize)>,
    /// Whether a projection takes this population's spikes.
    feeds: bool,
}

/// A network prepared once for per-vehicle streaming, shared by all vehicles and threads
/// (`Send + Sync`; [`step`](Self::step) takes `&self`). See the module docs.
pub struct StreamNet<P: StreamPrecision = Float> {
    compiled: Compiled<P>,
    mode: StreamMode,
    window: usize,
    layout: Vec<Layout>,
    /// Per-neuron values of all populations, each padded to whole chunks.
    row: usize,
    /// Per projection, its weights in blocks of [`LANES`] targets, the target padded to whole
    /// blocks: `W[c·LANES + l][j]` at `(c · n_in + j) · LANES + l`.
    blocks: Vec<Vec<P::Value>>,
    /// `Σ_p b_p` of every population, one row.
    bias: Vec<P::Acc>,
    /// The projections from input groups, by population, in projection order.
    terms: Vec<InputTerm>,
    /// The padded neurons of the populations without one: their input part is the bias.
    bias_only: Vec<Range<usize>>,
    /// The readout in blocks of [`READOUT_LANES`] outputs: `W_out[g·4 + l][j]` at
    /// `(g · n_in + j) · 4 + l`, and `b_out` padded.
    readout_blocks: Vec<f32>,
    readout_bias: Vec<f32>,
    /// No projection from a population: each population's window runs alone in the lane kernel.
    input_driven: bool,
    /// Per input group: its offset in the held inputs, size and kind.
    groups: Vec<(usize, usize, InputKind)>,
}

/// The persistent engine state of one vehicle, created at rest by [`StreamNet::state`] (all its
/// memory is allocated there).
#[derive(Clone, Debug)]
pub struct VehicleNet<P: Precision = Float> {
    /// Held value of every input (spike inputs: 1 during the step of their spike).
    inputs: Vec<P::Value>,
    /// Steps since rest.
    steps: u64,
    /// Ring slot of the step to come (windowed: of the parts, continuous: of the history).
    slot: usize,
    /// Whether the last input part is also the next step's if it has no event.
    reusable: bool,
    /// Windowed: the input parts of the last `W` steps, `[slot · row + i]`. Continuous: one
    /// row, the last step's.
    parts: Vec<P::Acc>,
    /// Membranes and spikes: continuous, the state; windowed, scratch of the window run.
    u: Vec<P::Value>,
    spiked: Vec<bool>,
    /// A population's current being summed.
    acc: Vec<P::Acc>,
    /// This step's spikes as values (0 or 1), of the populations that feed others.
    spike_values: Vec<P::Value>,
    /// Spikes per neuron within the window, as whole numbers (continuous: of the readout
    /// population only).
    counts: Vec<f32>,
    /// Continuous spike-rate readout: the readout population's spikes of the last `W` steps,
    /// bit sets of `words` words per slot.
    history: Vec<u64>,
    words: usize,
    rate: Vec<f32>,
    logits: Vec<f32>,
}

impl<P: Precision> VehicleNet<P> {
    /// Back to rest with no step held (a new trajectory); keeps the allocation.
    pub fn reset(&mut self) {
        let zero = P::Value::default();
        self.inputs.fill(zero);
        self.u.fill(zero);
        self.spike_values.fill(zero);
        self.spiked.fill(false);
        self.parts.fill(P::Acc::default());
        self.counts.fill(0.0);
        self.history.fill(0);
        (self.steps, self.slot, self.reusable) = (0, 0, false);
    }

    /// Steps taken since rest.
    pub fn steps(&self) -> u64 {
        self.steps
    }
}

impl<P: StreamPrecision> StreamNet<P> {
    /// Prepares `network` in `precision` for streaming in `mode` with windows (windowed) or
    /// rate readouts (continuous) of `window_steps ≥ 1` steps. Besides the executors' checks
    /// ([`BuildError`]), refuses a population whose projections from input groups do not all
    /// come before its projections from populations ([`BuildError::Stream`]).
    pub fn new(
        network: &Network,
        precision: P,
        mode: StreamMode,
        window_steps: usize,
    ) -> Result<Self, BuildError> {
        if !(1..=MAX_WINDOW).contains(&window_steps) {
            return Err(BuildError::Stream(format!(
                "window_steps = {window_steps}: must be between 1 and {MAX_WINDOW}"
            )));
        }
        let compiled = Compiled::new(network, precision)?;
        let mut layout = Vec::with_capacity(compiled.populations.len());
        let (mut terms, mut bias_only) = (Vec::new(), Vec::new());
        let mut row = 0;
        for (p, pop) in compiled.populations.iter().enumerate() {
            let padded = pop.size.next_multiple_of(LANES);
            let mut from_populations = Vec::new();
            let first_term = terms.len();
            for &k in &pop.incoming {
                let proj = &compiled.projections[k];
                match proj.source {
                    Source::Input(g) if from_populations.is_empty() => {
                        let offset = compiled.input_offsets[g.0];
                        terms.push(InputTerm {
                            projection: k,
                            inputs: offset..offset + proj.n_in,
                            target: row..row + padded,
                            first: terms.len() == first_term,
                            real_valued: proj.real_valued,
                        });
                    }
                    Source::Input(_) => {
                        return Err(BuildError::Stream(format!(
                            "population '{}': projection '{}' from an input group comes after a projection from a population; put the projections from input groups first",
                            network.populations()[p].name,
                            network.projections()[k].name
                        )));
                    }
                    Source::Population(q) => from_populations.push((k, q.0)),
                }
            }
            if terms.len() == first_term {
                bias_only.push(row..row + padded);
            }
            layout.push(Layout {
                offset: row,
                size: pop.size,
                padded,
                from_populations,
                feeds: false,
            });
            row += padded;
        }
        for proj in &compiled.projections {
            match proj.source {
                Source::Population(q) => layout[q.0].feeds = true,
                Source::Input(_) => {}
            }
        }
        let blocks = compiled
            .projections
            .iter()
            .map(|proj| {
                let w = |i: usize, j: usize| proj.w_col[j * proj.n_out + i];
                blocked(proj.n_out, proj.n_in, LANES, w, P::Value::default())
            })
            .collect();
        let mut bias = vec![P::Acc::default(); row];
        for (l, pop) in layout.iter().zip(&compiled.populations) {
            bias[l.offset..l.offset + l.size].copy_from_slice(&pop.bias);
        }
        let ro = &compiled.readout;
        let w = |k: usize, j: usize| ro.w_row[k * ro.n_in + j];
        let readout_blocks = blocked(ro.outputs, ro.n_in, READOUT_LANES, w, 0.0);
        let mut readout_bias = ro.bias.clone();
        readout_bias.resize(ro.outputs.next_multiple_of(READOUT_LANES), 0.0);
        let groups = network
            .inputs()
            .iter()
            .zip(&compiled.input_offsets)
            .map(|(g, &offset)| (offset, g.size, g.kind))
            .collect();
        Ok(Self {
            groups,
            readout_blocks,
            readout_bias,
            input_driven: layout.iter().all(|l| l.from_populations.is_empty()),
            compiled,
            mode,
            window: window_steps,
            layout,
            row,
            blocks,
            bias,
            terms,
            bias_only,
        })
    }

    /// The network this was prepared from.
    pub fn network(&self) -> &Network {
        &self.compiled.network
    }

    /// The streaming mode.
    pub fn mode(&self) -> StreamMode {
        self.mode
    }

    /// Steps per window (windowed) or per rate readout (continuous).
    pub fn window_steps(&self) -> usize {
        self.window
    }

    /// Number of logits of an update.
    pub fn outputs(&self) -> usize {
        self.compiled.readout.outputs
    }

    /// Population `pop`'s membranes in `state`, as f32: continuous, after the vehicle's last
    /// step; windowed, at the end of its last window run (0 before the first).
    pub fn membranes(&self, state: &VehicleNet<P>, pop: usize) -> Vec<f32> {
        let l = &self.layout[pop];
        state.u[l.offset..l.offset + l.size]
            .iter()
            .map(|&u| self.compiled.precision.to_f32(u))
            .collect()
    }

    /// A vehicle's state at rest, with no step held; all its memory is allocated here.
    pub fn state(&self) -> VehicleNet<P> {
        let zeros = |n| vec![P::Value::default(); n];
        let ro = &self.compiled.readout;
        let words = self.layout[ro.source].size.div_ceil(64);
        let continuous_rate =
            self.mode == StreamMode::Continuous && ro.kind == ReadoutKind::SpikeRate;
        let slots = match self.mode {
            StreamMode::Windowed => self.window,
            StreamMode::Continuous => 1,
        };
        VehicleNet {
            inputs: zeros(self.compiled.network.input_width()),
            steps: 0,
            slot: 0,
            reusable: false,
            parts: vec![P::Acc::default(); slots * self.row],
            u: zeros(self.row),
            spiked: vec![false; self.row],
            acc: vec![P::Acc::default(); self.row],
            spike_values: zeros(self.row),
            counts: vec![0.0; self.row],
            history: vec![
                0;
                if continuous_rate {
                    self.window * words
                } else {
                    0
                }
            ],
            words,
            rate: vec![0.0; ro.n_in],
            logits: vec![0.0; ro.outputs],
        }
    }

    /// One model step of one vehicle (`state` from this net's [`state`](Self::state)): this
    /// step's input events (in strictly increasing `(group, index)` order; direct encoding:
    /// every feature, send-on-delta: the moved ones) → the update's logits once
    /// `window_steps` steps are held, and what this step performed. Allocates nothing. On an
    /// error the state is unchanged.
    pub fn step<'s>(
        &self,
        state: &'s mut VehicleNet<P>,
        events: &[StepEvent],
    ) -> Result<StepOutcome<'s>, StepError> {
        self.check(events)?;
        let c = &self.compiled;
        let mut counts = UpdateCounts {
            events: events.len() as u64,
            ..UpdateCounts::default()
        };
        let mut spike_inputs = false;
        for e in events {
            let held = &mut state.inputs[self.groups[e.group.0].0 + e.index];
            match e.kind {
                EventKind::Set(v) => *held = c.precision.value(v),
                EventKind::Spike => {
                    *held = c.precision.one();
                    spike_inputs = true;
                }
            }
        }
        let (row, slot) = (self.row, state.slot);
        let fresh = !events.is_empty() || !state.reusable;
        match self.mode {
            StreamMode::Windowed if fresh => {
                let part = &mut state.parts[slot * row..(slot + 1) * row];
                self.input_part(&state.inputs, part, &mut counts);
            }
            StreamMode::Windowed => {
                // The same inputs as the step before: its part, without an operation.
                let prev = if slot == 0 { self.window - 1 } else { slot - 1 };
                state
                    .parts
                    .copy_within(prev * row..(prev + 1) * row, slot * row);
            }
            StreamMode::Continuous if fresh => {
                self.input_part(&state.inputs, &mut state.parts, &mut counts);
            }
            StreamMode::Continuous => {}
        }
        state.reusable = !spike_inputs;
        if spike_inputs {
            for e in events.iter().filter(|e| e.kind == EventKind::Spike) {
                state.inputs[self.groups[e.group.0].0 + e.index] = P::Value::default();
            }
        }
        state.steps += 1;
        state.slot = if slot + 1 == self.window { 0 } else { slot + 1 };
        let full = state.steps >= self.window as u64;
        match self.mode {
            StreamMode::Windowed if full => counts.events += self.run_window(state, &mut counts),
            StreamMode::Windowed => {}
            StreamMode::Continuous => counts.events += self.advance(state, slot, &mut counts),
        }
        if !full {
            return Ok(StepOutcome {
                logits: None,
                counts,
            });
        }
        self.readout(state, &mut counts);
        Ok(StepOutcome {
            logits: Some(&state.logits),
            counts,
        })
    }

    /// Checks a step's events against the network (module docs, *A step*): known group, index
    /// inside it, kind, finite value, and a strictly increasing position `offset + index` in the
    /// held inputs (which is strictly increasing `(group, index)`).
    #[inline(always)]
    fn check(&self, events: &[StepEvent]) -> Result<(), StepError> {
        let mut next = 0;
        for e in events {
            let Some(&(offset, size, kind)) = self.groups.get(e.group.0) else {
                return self.validate(events);
            };
            let valid = match (kind, e.kind) {
                (InputKind::Real, EventKind::Set(v)) => v.is_finite(),
                (InputKind::Spike, EventKind::Spike) => true,
                _ => false,
            };
            if !(valid && e.index < size && offset + e.index >= next) {
                return self.validate(events);
            }
            next = offset + e.index + 1;
        }
        Ok(())
    }

    /// Checks events one by one, naming the first thing wrong (the slow path of
    /// [`check`](Self::check)).
    #[cold]
    fn validate(&self, events: &[StepEvent]) -> Result<(), StepError> {
        let groups = self.compiled.network.inputs();
        let mut prev = None;
        for (n, e) in events.iter().enumerate() {
            let Some(group) = groups.get(e.group.0) else {
                return Err(StepError::UnknownGroup {
                    event: n,
                    group: e.group.0,
                    groups: groups.len(),
                });
            };
            if e.index >= group.size {
                return Err(StepError::IndexOutOfRange {
                    event: n,
                    group: group.name.clone(),
                    index: e.index,
                    size: group.size,
                });
            }
            match (group.kind, e.kind) {
                (InputKind::Real, EventKind::Set(value)) if !value.is_finite() => {
                    return Err(StepError::NonFinite {
                        event: n,
                        group: group.name.clone(),
                        index: e.index,
                        value,
                    });
                }
                (InputKind::Real, EventKind::Set(_)) | (InputKind::Spike, EventKind::Spike) => {}
                (kind, _) => {
                    return Err(StepError::KindMismatch {
                        event: n,
                        group: group.name.clone(),
                        expected: match kind {
                            InputKind::Real => "value (Set)",
                            InputKind::Spike => "spike",
                        },
                    });
                }
            }
            let key = (e.group.0, e.index);
            if prev.is_some_and(|p| p >= key) {
                return Err(StepError::OutOfOrder {
                    event: n,
                    group: key.0,
                    index: key.1,
                });
            }
            prev = Some(key);
        }
        Ok(())
    }

    /// Every population's input part of a step into `part` (one row), with its operations:
    /// `Σ_p b_p`, then each projection from an input group in projection order, a block of
    /// [`LANES`] accumulators at a time in registers (the first term starts from the bias).
    fn input_part(&self, inputs: &[P::Value], part: &mut [P::Acc], counts: &mut UpdateCounts) {
        for range in &self.bias_only {
            part[range.clone()].copy_from_slice(&self.bias[range.clone()]);
        }
        for term in &self.terms {
            let x = &inputs[term.inputs.clone()];
            // Small fan-ins (the paper's 5 features) with the column loop unrolled.
            let ops = match x.len() {
                1 => self.input_term::<1>(term, x, part),
                2 => self.input_term::<2>(term, x, part),
                3 => self.input_term::<3>(term, x, part),
                4 => self.input_term::<4>(term, x, part),
                5 => self.input_term::<5>(term, x, part),
                6 => self.input_term::<6>(term, x, part),
                7 => self.input_term::<7>(term, x, part),
                8 => self.input_term::<8>(term, x, part),
                _ => self.input_term::<0>(term, x, part),
            };
            if term.real_valued {
                counts.macs += ops;
            } else {
                counts.acs += ops;
            }
        }
    }

    /// One term of [`input_part`](Self::input_part) (`N` = its fan-in, or 0 for any); returns
    /// its effective operations.
    #[inline(always)]
    fn input_term<const N: usize>(
        &self,
        term: &InputTerm,
        x: &[P::Value],
        part: &mut [P::Acc],
    ) -> u64 {
        let p = &self.compiled.precision;
        let n_in = if N == 0 { x.len() } else { N };
        let x = &x[..n_in];
        let stride = n_in * LANES;
        let weights = &self.blocks[term.projection];
        for (b, at) in term.target.clone().step_by(LANES).enumerate() {
            let from = if term.first { &self.bias } else { &*part };
            let mut a: [P::Acc; LANES] = from[at..at + LANES].try_into().expect("a block");
            let w = &weights[b * stride..(b + 1) * stride];
            for (&xj, wj) in x.iter().zip(w.chunks_exact(LANES)) {
                for (a, &w) in a.iter_mut().zip(wj) {
                    *a = p.mac(*a, w, xj);
                }
            }
            part[at..at + LANES].copy_from_slice(&a);
        }
        effective(
            x,
            &self.compiled.projections[term.projection].nnz_col[..n_in],
        )
    }

    /// `acc_i += W[i][j] x_j` of projection `k` over its target's padded neurons `acc`, `j`
    /// ascending (the dense executor's order), a block of [`LANES`] accumulators at a time
    /// kept in registers.
    #[inline(always)]
    fn accumulate(&self, k: usize, acc: &mut [P::Acc], x: &[P::Value]) {
        let p = &self.compiled.precision;
        let stride = x.len() * LANES;
        for (b, block) in acc.chunks_exact_mut(LANES).enumerate() {
            let w = &self.blocks[k][b * stride..(b + 1) * stride];
            let mut a: [P::Acc; LANES] = (*block).try_into().expect("a block of LANES");
            for (&xj, wj) in x.iter().zip(w.chunks_exact(LANES)) {
                for (a, &w) in a.iter_mut().zip(wj) {
                    *a = p.mac(*a, w, xj);
                }
            }
            block.copy_from_slice(&a);
        }
    }

    /// The window ending at the newest step, from rest (windowed mode): per-neuron spike
    /// counts in `state.counts`, last membranes in `state.u`; returns the spikes.
    fn run_window(&self, state: &mut VehicleNet<P>, counts: &mut UpdateCounts) -> u64 {
        let neurons: usize = self.layout.iter().map(|l| l.size).sum();
        counts.membrane_updates += (self.window * neurons) as u64;
        let precision = &self.compiled.precision;
        if self.input_driven {
            let mut spikes = 0;
            for (l, pop) in self.layout.iter().zip(&self.compiled.populations) {
                let parts = Parts {
                    parts: &state.parts,
                    row: self.row,
                    offset: l.offset,
                    size: l.size,
                    head: state.slot,
                    steps: self.window,
                };
                let range = l.offset..l.offset + l.padded;
                spikes += precision.window(
                    &pop.lif,
                    parts,
                    &mut state.counts[range.clone()],
                    &mut state.u[range],
                );
            }
            return spikes;
        }
        let zero = P::Value::default();
        state.u.fill(zero);
        state.spiked.fill(false);
        state.counts.fill(0.0);
        let VehicleNet {
            parts,
            u,
            spiked,
            acc,
            spike_values,
            counts: window_counts,
            slot: head,
            ..
        } = state;
        let (mut spikes, mut slot) = (0, *head);
        for _ in 0..self.window {
            let part = &parts[slot * self.row..(slot + 1) * self.row];
            for (p, l) in self.layout.iter().enumerate() {
                spikes += self.neuron_step(p, part, u, spiked, acc, spike_values, counts);
                let live = l.offset..l.offset + l.size;
                for (n, &s) in window_counts[live.clone()].iter_mut().zip(&spiked[live]) {
                    *n += f32::from(u8::from(s));
                }
            }
            slot = if slot + 1 == self.window { 0 } else { slot + 1 };
        }
        spikes
    }

    /// One step of every neuron from the input part `part` (continuous mode), `slot` being the
    /// step's slot in the history ring; returns the spikes.
    fn advance(&self, state: &mut VehicleNet<P>, slot: usize, counts: &mut UpdateCounts) -> u64 {
        let neurons: usize = self.layout.iter().map(|l| l.size).sum();
        counts.membrane_updates += neurons as u64;
        let VehicleNet {
            parts,
            u,
            spiked,
            acc,
            spike_values,
            ..
        } = state;
        let mut spikes = 0;
        for p in 0..self.layout.len() {
            spikes += self.neuron_step(p, &parts[..self.row], u, spiked, acc, spike_values, counts);
        }
        let ro = &self.compiled.readout;
        if ro.kind == ReadoutKind::SpikeRate {
            let l = &self.layout[ro.source];
            let words = state.words;
            for (w, old) in state.history[slot * words..(slot + 1) * words]
                .iter_mut()
                .enumerate()
            {
                let first = l.offset + w * 64;
                let new = state.spiked[first..l.offset + l.size]
                    .iter()
                    .take(64)
                    .enumerate()
                    .fold(0u64, |bits, (b, &s)| bits | u64::from(s) << b);
                let window = &mut state.counts[first..];
                for b in Bits(new & !*old) {
                    window[b] += 1.0;
                }
                for b in Bits(*old & !new) {
                    window[b] -= 1.0;
                }
                *old = new;
            }
        }
        spikes
    }

    /// One [`Lif::step`] of every neuron of population `p`: its current is `part` plus its
    /// projections from earlier populations' spikes of this step; records its spikes as values
    /// if it feeds another population; returns them.
    #[allow(clippy::too_many_arguments)]
    fn neuron_step(
        &self,
        p: usize,
        part: &[P::Acc],
        u: &mut [P::Value],
        spiked: &mut [bool],
        acc: &mut [P::Acc],
        spike_values: &mut [P::Value],
        counts: &mut UpdateCounts,
    ) -> u64 {
        let c = &self.compiled;
        let l = &self.layout[p];
        let live = l.offset..l.offset + l.size;
        let padded = l.offset..l.offset + l.padded;
        acc[padded.clone()].copy_from_slice(&part[padded.clone()]);
        for &(k, q) in &l.from_populations {
            let source = &self.layout[q];
            let x = &spike_values[source.offset..source.offset + source.size];
            self.accumulate(k, &mut acc[padded.clone()], x);
            counts.acs += effective(x, &c.projections[k].nnz_col);
        }
        c.precision.step_all(
            &c.populations[p].lif,
            &mut u[live.clone()],
            &mut spiked[live.clone()],
            &acc[live.clone()],
        );
        if l.feeds {
            for (v, &s) in spike_values[live.clone()]
                .iter_mut()
                .zip(&spiked[live.clone()])
            {
                *v = if s {
                    c.precision.one()
                } else {
                    P::Value::default()
                };
            }
        }
        spiked[live].iter().filter(|&&s| s).count() as u64
    }

    /// `z_k = b_k + Σ_j W_out[k][j] r_j` from the state's window counts or membranes, in f32,
    /// `j` ascending (the executors' readout): [`READOUT_LANES`] outputs at a time, each lane
    /// accumulating in that order. Counts `Σ_{j: r_j ≠ 0}` (non-zero weights of column `j`).
    fn readout(&self, state: &mut VehicleNet<P>, counts: &mut UpdateCounts) {
        let c = &self.compiled;
        let ro = &c.readout;
        let offset = self.layout[ro.source].offset;
        let rate = &mut state.rate;
        match ro.kind {
            ReadoutKind::SpikeRate => {
                let steps = self.window as f32;
                for (r, &n) in rate.iter_mut().zip(&state.counts[offset..]) {
                    *r = n / steps;
                }
            }
            ReadoutKind::MembraneFinal => {
                for (r, &u) in rate.iter_mut().zip(&state.u[offset..]) {
                    *r = c.precision.to_f32(u);
                }
            }
        }
        counts.macs += effective(rate, &ro.nnz_col);
        for group in 0..ro.outputs.div_ceil(READOUT_LANES) {
            let outputs = group * READOUT_LANES..(ro.outputs).min((group + 1) * READOUT_LANES);
            let at = group * READOUT_LANES;
            let bias: [f32; READOUT_LANES] = self.readout_bias[at..at + READOUT_LANES]
                .try_into()
                .expect("a block");
            let mut acc = f32x4::from(bias);
            let w = &self.readout_blocks[at * ro.n_in..(at + READOUT_LANES) * ro.n_in];
            for (&r, wj) in rate.iter().zip(w.chunks_exact(READOUT_LANES)) {
                let wj: [f32; READOUT_LANES] = wj.try_into().expect("a block");
                acc += f32x4::from(wj) * f32x4::splat(r);
            }
            for (z, a) in state.logits[outputs].iter_mut().zip(acc.to_array()) {
                *z = a;
            }
        }
    }
}
