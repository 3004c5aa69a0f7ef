//! spikelane-engine: event-driven and dense (clock-driven) LIF executors with
//! NeuroBench-compatible operation counting and energy estimates (DESIGN §4).
//!
//! # Model
//!
//! Discrete time `t = 0..T`. A [`Network`] has input groups, LIF populations, projections and
//! one readout, wired once with [`NetworkBuilder`] and validated by [`NetworkBuilder::build`]
//! (shapes, ids, non-finite weights, `0 ≤ β ≤ 1`, `θ > 0`, `0 ≤ α ≤ 1`: each error names the
//! element and says what is wrong). A population's current is the sum over its incoming
//! projections of `b + W x` (weights row-major `[out][in]`, as `nn.Linear.weight`):
//!
//! ```text
//! I_t      = Σ_p (b_p + W_p x_{p,t})        x = held real inputs, or spikes (1 this step, else 0)
//! reset_t  = H(u_{t-1} - θ)                  H(x) = 1 if x > 0, u_{-1} = 0
//! u_t      = β u_{t-1} + I_t - reset_t θ     (snnTorch `Leaky`, delayed subtractive reset: default)
//! s_t      = H(u_t - θ)
//! r_j      = (1/T) Σ_t s_{t,j}               (ReadoutKind::SpikeRate; MembraneFinal: r_j = u_{T-1,j})
//! z        = W_out r + b_out                 logits; softmax is left to the caller ([`softmax`])
//! ```
//!
//! Reset to zero, no reset and snnTorch's immediate reset (`reset_delay=False`) are options
//! ([`ResetMode`], [`ResetTiming`], equations in [`lif`]). The bias is a constant current every
//! step. Spikes of a population feed later populations in the same step (no synaptic delay).
//!
//! What NIR graphs need besides (`spikelane-nir` maps them): *recurrent* projections
//! ([`NetworkBuilder::recurrent_projection`]), one step late from any population, itself and
//! later ones included: `I_t += b + W s_{t-1}` for `t ≥ 1`, nothing (no bias either) at step 0,
//! as nirtorch runs a cycle; a current-based [`Synapse`]
//! ([`NetworkBuilder::synaptic_population`], snnTorch's `Synaptic`): `syn_t = α syn_{t-1} + I_t`
//! charges the membrane instead of `I_t` (the kernel's [`Lif::integrate`] with no reset, so the
//! LIF update is still written once); and a readout over several populations
//! ([`NetworkBuilder::readout_term`]: `z = b + Σ_k W_k r_k`, terms summed in order), with
//! [`ReadoutKind::MembraneMean`] `r_j = (1/T) Σ_t u_{t,j}` for leaky integrators.
//! The step is written once, [`Lif::step`] over a [`LifMath`] (the number type and lane
//! width): both executors, every [`Precision`], the SIMD path and the trainer of
//! `spikelane-models` run it.
//!
//! # Inputs
//!
//! A [`Stimulus`] is the list of input events of one run, in strictly increasing
//! `(step, group, index)` order: `Set(value)` on a real-valued input (it *holds* that value until
//! the next `Set`; `x_{-1} = 0`) and `Spike` on a spike input (1 in that step only). Encoders
//! emit these: direct encoding = every value every step ([`FrameEvents::EveryStep`]),
//! send-on-delta = a `Set` only when the value moved, rate/latency/population = `Spike`s.
//! [`DenseExecutor::run_frames`] takes step-major dense frames directly (the fast path).
//!
//! # Executors
//!
//! [`DenseExecutor`] steps every neuron and multiplies every weight every step, accumulating
//! `acc_i = Σ_p b_p[i]`, then `acc_i += W[i][j] x_j` for `j` ascending, then one LIF step
//! `(β u + I) - θ` without fused multiply-add: with one projection this is exactly the trainer's
//! f32 forward pass, bit for bit (tested against a straightforward implementation).
//!
//! [`EventExecutor`] does work only where events are. A changed real input `j` adds
//! `W[:, j] Δx_j` to its targets' held currents; a spike adds `W[:, j]` to a one-step pulse
//! current. Each neuron keeps a segment (state after `done` steps and the current held since)
//! and is advanced lazily: only when an event touches it, or while it can still cross θ.
//! [`SchedulerKind`] says how the latter are found. The default, `ActiveSet`, keeps a bit set of
//! the neurons that can cross under their present current within the steps left (an O(1)
//! closed-form bound, [`Precision::can_cross`]) and steps them, without a queue, in blocks of
//! [`LANES`] = 8 neurons: a block holding a touched or active neuron steps as a whole in one
//! SIMD chunk ([`Precision::step_lanes`]: [`wide::f32x8`] for f32, bit-identical to the scalar
//! step), a block without one costs nothing. `Calendar` (per-step buckets with lazy deletion)
//! and `PriorityQueue` (the `priority-queue` crate, rescheduled in place) instead predict each
//! neuron's next crossing and step single neurons when due, which is the neuron-granular work
//! an event-driven chip does (the profiles use `Calendar`) but measured 3.6x and 6.4x slower
//! than `ActiveSet` on the 5-24-3 network at 10 % input changes (criterion). All three give the
//! same spikes. A neuron with no input and a decaying membrane costs nothing in all three.
//!
//! **Same-step order** (deterministic): at step `t`, (1) input events in `(group, index)` order;
//! (2) populations in build order; for each, (a) this step's spikes (spike inputs, earlier
//! populations) are delivered, (b) with a queue: neurons stepped at `t - 1` and not touched now
//! get their next crossing predicted (deferred one step so that a neuron touched every step
//! never pays for a prediction), (c) due crossings are popped, (d) touched and due (or active)
//! neurons are stepped in ascending index, and their spikes (ascending) go to later
//! populations. Projections without delay only feed later populations, so the event executor
//! runs one population over all steps before the next (its spikes kept as per-step bit sets):
//! the same operations in the same order per neuron. A recurrent projection delivers its
//! source's spikes of `t - 1` at (2a); one from a later population `q` back to `p` makes
//! `p..=q` a block that runs step-major. A population with a synapse, or read by a membrane
//! mean, is *clocked*: inputs arrive as events, but every neuron steps every step. Spike lists
//! in a [`RunRecord`] are in `(step, neuron)` order in both executors.
//!
//! **Cost** (callgrind instructions per 12-step run, `examples/workload_probe.rs`): on a
//! 1,024 x 1,024 layer at 5 % input changes the event executor does 13.9x fewer than the dense
//! one. On the paper's 5-24-3 network it is 1.1x (10 % input changes) to 1.4x (none) cheaper
//! (3.3x for a sparsely active network without input changes): any input change touches all
//! 24 neurons and most of them stay near θ, so event-driven execution saves the
//! multiply-accumulates (a third of the dense executor's instructions) but not the neuron
//! updates. The benchmarks `event_vs_dense` and `break_even` measure the rest.
//!
//! Both executors are reusable: build once, then `run` any number of times; scratch state is
//! allocated up front and reset per run (no allocation per run once warmed up). Both implement
//! [`Executor`] (`run`, `record`, `membranes`, `counts`).
//!
//! # Exactness
//!
//! Executors are generic over a [`Precision`]:
//! - [`Fixed`] (`i32` values with `F` fractional bits, exact `i64` current accumulators,
//!   round-to-nearest, saturation to `i32`; details in [`precision`]): the event executor
//!   replays the step function between events, so event and dense executors agree **bit for
//!   bit** (spikes, membranes, logits; property-tested over random networks).
//! - [`Float`] (f32): the event executor's running-sum currents and its closed-form advance
//!   `u_{t+k} = β^k u_t + I Σ_{m<k} β^m` differ from the dense values by rounding only.
//!   **Tolerance**: membranes agree within [`F32_TOLERANCE`] `· max(1, θ, max_t |u_t|)`
//!   ([`F32_TOLERANCE`] = 1e-4; measured worst
//!   `4.7e-6` relative over 3,000 random networks of up to 64 inputs x 64 + 16 neurons and 50
//!   steps, all with identical spikes); spikes agree unless a membrane lies within that
//!   tolerance of θ, and identical spikes give bit-identical rate readouts.
//!
//! # Operation counts
//!
//! [`OpCounts`] (per projection, per population and for the readout; `+=` over runs; serde):
//! dense synaptic ops (`in x out` per projection call), effective MACs (real-valued input:
//! NeuroBench's `x ≠ 0 ∧ w ≠ 0` in the dense executor, the performed `w Δx` updates with
//! `Δx ≠ 0 ∧ w ≠ 0` in the event executor), effective ACs (spike `∧ w ≠ 0`), membrane updates,
//! prediction evaluations (closed-form trajectory evaluations of a crossing prediction, or the
//! `can_cross` bounds evaluated with `ActiveSet`), synaptic-current updates, events and queue
//! operations. A recurrent projection is called `T - 1` times (not at step 0).
//! Membrane updates in the event executor:
//! one per stepped neuron (with `ActiveSet`, every neuron of a stepped block) plus one per
//! closed-form catch-up of `k` skipped steps (f32); in fixed point a catch-up replays and costs
//! `k`. Definitions in [`counts`].
//!
//! # Energy
//!
//! [`EnergyPreset`] (RON, embedded: `cmos45-fp32`, `cmos45-int8` (Horowitz, ISSCC 2014),
//! `loihi` (Davies et al. 2018); user presets via [`EnergyPreset::from_ron`]) and
//! [`EnergyReport`]: per layer, the event-driven run, the dense run of the same SNN and the
//! ANN-equivalent of the same topology, each as compute and as data movement ([`memory`]:
//! parameter and state accesses by memory level, routed events). Formulas in [`energy`].
//!
//! # Streaming
//!
//! [`StreamNet`] runs a network per vehicle, one model step at a time: prepared once and shared
//! by every vehicle and thread, with one [`VehicleNet`] state per vehicle; each
//! [`StreamNet::step`] takes the step's input events ([`StepEvent`], from a per-step encoder)
//! and returns the update's logits and its own [`UpdateCounts`] (energy:
//! [`EnergyPreset::update_energy_pj`]). [`StreamMode::Windowed`] equals the dense executor on
//! the window ending at the step (and the trainer) bit for bit; [`StreamMode::Continuous`]
//! carries the membranes over and equals an offline run of the same steps. Details, and how
//! the per-update counts add up to offline counts, in [`stream`].
//!
//! # Example: the paper's 5-24-3 network
//!
//! ```
//! use spikelane_engine::*;
//!
//! let mut b = NetworkBuilder::new();
//! let x = b.input("x", 5, InputKind::Real);
//! let h = b.population("lif", 24, LifParams::default()); // β = 0.9, θ = 1, delayed subtract
//! b.projection("fc1", Source::Input(x), h, vec![0.3; 24 * 5], vec![0.05; 24]);
//! b.readout("fc2", h, ReadoutKind::SpikeRate, vec![0.1; 3 * 24], vec![0.0; 3]);
//! let net = b.build()?;
//!
//! let window = vec![0.5f32; 12 * 5]; // 12 steps x 5 features, step-major
//! let mut dense = DenseExecutor::new(&net, Float)?;
//! let dense_logits = dense.run_frames(12, &window)?.logits.clone();
//!
//! let mut stimulus = Stimulus::new(12);
//! stimulus.push_frames(x, 5, &window, FrameEvents::OnChange)?; // send-on-change: 5 events
//! let mut event = EventExecutor::new(&net, Float)?;
//! let record = event.run(&stimulus)?;
//! assert_eq!(record.logits, dense_logits); // same spikes, so the same rate readout
//! let energy = EnergyReport::new(&record.counts, &EnergyPreset::builtin("cmos45-fp32")?);
//! assert!(energy.total_event_pj < energy.total_dense_pj);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![forbid(unsafe_code)]

mod compiled;
pub mod counts;
pub mod dense;
pub mod energy;
pub mod error;
pub mod event;
pub mod executor;
pub mod lif;
pub mod memory;
pub mod network;
pub mod precision;
pub mod record;
pub mod scheduler;
pub mod stimulus;
pub mod stream;

pub use counts::{LayerCounts, OpCounts, PopulationCounts, ProjectionCounts};
pub use dense::DenseExecutor;
pub use energy::{EnergyPreset, EnergyReport, LayerEnergy, ann_counts};
pub use error::{BuildError, PresetError, RunError, StimulusError};
pub use event::EventExecutor;
pub use executor::Executor;
pub use lif::{F32_TOLERANCE, Graded, Lif, LifMath, LifParams, ResetMode, ResetTiming};
pub use memory::{Accesses, Footprint, MemoryEnergy, MemoryLevel, MemoryModel};
pub use network::{
    InputId, InputKind, InputSpec, Network, NetworkBuilder, NetworkParts, PopulationId,
    PopulationSpec, ProjectionSpec, ReadoutKind, ReadoutSpec, ReadoutTerm, Source, Synapse,
};
pub use precision::{Fixed, Float, LANES, LaneBits, Lanes, Precision, step_each};
pub use record::{RunRecord, Spike, argmax, softmax, softmax_in_place};
pub use scheduler::SchedulerKind;
pub use stimulus::{EventKind, FrameEvents, InputEvent, Stimulus};
pub use stream::{
    StepError, StepEvent, StepOutcome, StreamMode, StreamNet, StreamPrecision, UpdateCounts,
    VehicleNet,
};
