//! What both executors do, as one trait: [`DenseExecutor`](crate::DenseExecutor) and
//! [`EventExecutor`](crate::EventExecutor) implement [`Executor`] with their inherent methods of
//! the same names, so code that compares or sweeps executors can take either (or a list of them).

use crate::counts::OpCounts;
use crate::error::RunError;
use crate::network::Network;
use crate::record::RunRecord;
use crate::stimulus::Stimulus;

/// A reusable executor of one [`Network`]: each [`run`](Executor::run) starts from rest and
/// overwrites the last run's record. Both executors give the same spikes and outputs, bit for
/// bit in fixed point and within [`F32_TOLERANCE`](crate::F32_TOLERANCE) in f32 (crate docs).
pub trait Executor {
    /// The network this executor runs.
    fn network(&self) -> &Network;
    /// Runs `stimulus` from the resting state (`u = 0`, inputs 0).
    fn run(&mut self, stimulus: &Stimulus) -> Result<&RunRecord, RunError>;
    /// The last run's record.
    fn record(&self) -> &RunRecord;
    /// Membrane potentials of population `pop` after the last run, as f32.
    fn membranes(&self, pop: usize) -> Vec<f32>;
    /// The operations of the last run.
    fn counts(&self) -> &OpCounts {
        &self.record().counts
    }
}
