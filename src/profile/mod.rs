//! `spikelane profile`'s machinery: run a trained SNN under an encoder on the event-driven and
//! dense executors ([`run`]), compare with analytic baselines ([`baselines`]), estimate energy
//! and write the report ([`report`], [`verdict`], [`markdown`], [`figures`]), and sweep the
//! send-on-delta threshold ([`sweep`]).
//!
//! # Counting, and how it maps to NeuroBench
//! NeuroBench's `synaptic_operations` metric counts, per layer call, `Dense` = every weight of
//! the layer, `Effective_MACs` = multiplications whose input is non-zero and not binary, and
//! `Effective_ACs` = operations whose input is a binary spike (each with a non-zero weight).
//! Here (counted by the engine, see `spikelane_engine::counts`):
//! - the first layer `fc1` (5 → 24) is called once per step: its dense synops are
//!   `T · 5 · 24`; fed real values (direct, send-on-delta) its operations are MACs — the dense
//!   executor counts `x_j ≠ 0 ∧ w_ij ≠ 0` exactly as NeuroBench, the event executor counts the
//!   updates `w_ij Δx_j` it actually performs (only inputs that changed); fed spikes (rate,
//!   latency, population) they are ACs (`s_j = 1 ∧ w_ij ≠ 0`);
//! - the LIF layer: one membrane update per neuron and step on the dense executor (NeuroBench
//!   does not count neuron updates; we do, as the engine's own figure), fewer on the event one;
//! - the readout `fc2` (24 → 3) is applied **once per window** to the spike rates
//!   `r = (1/T) Σ_t s_t`, which are real numbers in [0, 1]: its `3 · 24` dense synops are
//!   counted once per window, and its effective operations are MACs on non-zero rates (as
//!   NeuroBench counts a `Linear` on a non-binary input). The division by `T` is not charged.
//! - `events` and `queue_ops` are the event executor's own work (input events, spikes and
//!   predicted crossings; scheduler operations), which NeuroBench does not define.
//!
//! Energies are `engine::EnergyReport`'s formulas applied to those counts; the ANN-equivalent,
//! ESN and LSTM energies are their analytic MACs times the preset's MAC cost.

pub mod baselines;
pub mod figures;
pub mod front;
pub mod markdown;
pub mod report;
pub mod run;
pub mod sweep;
pub mod verdict;

pub use report::{ProfileReport, ReportInputs, ReportMeta};
pub use run::{EncoderRun, WindowSet, run_encoder};
