//! Runs one encoding of a window set through the engine: every window is encoded, run on the
//! [`EventExecutor`] *and* on the [`DenseExecutor`] (same network, same stimulus), and their
//! [`OpCounts`] are summed over the set. Nothing here is a formula: every count is what an
//! executor did.

use spikelane_encoders::{Encoder, Samples, adapt_network};
use spikelane_engine::{DenseExecutor, EventExecutor, Float, InputId, Network, OpCounts, Stimulus};

/// Normalised windows, step-major per window (`x[(i · steps + t) · features + f]`), with labels.
#[derive(Clone, Copy, Debug)]
pub struct WindowSet<'a> {
    pub x: &'a [f32],
    pub y: &'a [u8],
    pub steps: usize,
    pub features: usize,
}

impl WindowSet<'_> {
    /// Number of windows.
    pub fn len(&self) -> usize {
        self.y.len()
    }

    /// True when there is no window.
    pub fn is_empty(&self) -> bool {
        self.y.is_empty()
    }

    fn window(&self, i: usize) -> &[f32] {
        let n = self.steps * self.features;
        &self.x[i * n..(i + 1) * n]
    }
}

/// What one window cost on the event executor.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct WindowCounts {
    pub input_events: u64,
    pub events: u64,
    pub effective_macs: u64,
    pub effective_acs: u64,
    pub membrane_updates: u64,
    pub spikes: u64,
    pub queue_ops: u64,
}

impl WindowCounts {
    fn of(c: &OpCounts) -> Self {
        let (_, macs, acs) = c.synaptic_totals();
        Self {
            input_events: c.input_events,
            events: c.events(),
            effective_macs: macs,
            effective_acs: acs,
            membrane_updates: c.membrane_updates(),
            spikes: c.populations.iter().map(|p| p.spikes).sum(),
            queue_ops: c.queue_ops(),
        }
    }
}

/// The outcome of running every window under one encoder.
#[derive(Clone, Debug)]
pub struct EncoderRun {
    /// The network actually run (the trained one, adapted to the encoder's input).
    pub network: Network,
    /// Engine steps per window.
    pub steps: u32,
    /// Summed counts of the event-driven runs.
    pub event: OpCounts,
    /// Summed counts of the dense (clock-driven) runs.
    pub dense: OpCounts,
    /// Per window, the event executor's counts.
    pub per_window: Vec<WindowCounts>,
    /// Predicted class per window, event executor.
    pub predicted_event: Vec<u8>,
    /// Predicted class per window, dense executor.
    pub predicted_dense: Vec<u8>,
}

impl EncoderRun {
    /// Fraction of windows the event executor classifies correctly.
    pub fn accuracy_event(&self, y: &[u8]) -> f64 {
        fraction_equal(&self.predicted_event, y)
    }

    /// Fraction of windows the dense executor classifies correctly.
    pub fn accuracy_dense(&self, y: &[u8]) -> f64 {
        fraction_equal(&self.predicted_dense, y)
    }

    /// Fraction of windows on which both executors predict the same class.
    pub fn agreement(&self) -> f64 {
        fraction_equal(&self.predicted_event, &self.predicted_dense)
    }
}

fn fraction_equal(a: &[u8], b: &[u8]) -> f64 {
    if a.is_empty() {
        return 0.0;
    }
    a.iter().zip(b).filter(|(p, q)| p == q).count() as f64 / a.len() as f64
}

/// Why a profile run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunFailure {
    #[error("no windows to profile")]
    NoWindows,
    #[error(transparent)]
    Adapt(#[from] spikelane_encoders::AdaptError),
    #[error(transparent)]
    Encode(#[from] spikelane_encoders::EncodeError),
    #[error(transparent)]
    Build(#[from] spikelane_engine::BuildError),
    #[error("window {window}: {source}")]
    Run {
        window: usize,
        source: spikelane_engine::RunError,
    },
}

/// Encodes every window of `set` with `encoder`, runs it on both executors of `network`
/// (adapted to the encoder) and sums what they did.
pub fn run_encoder(
    network: &Network,
    encoder: &dyn Encoder,
    set: &WindowSet,
) -> Result<EncoderRun, RunFailure> {
    if set.is_empty() {
        return Err(RunFailure::NoWindows);
    }
    let adapted = adapt_network(network, encoder)?;
    let mut event_exec = EventExecutor::new(&adapted, Float)?;
    let mut dense_exec = DenseExecutor::new(&adapted, Float)?;
    let mut stimulus = Stimulus::default();
    let (mut event, mut dense) = (OpCounts::default(), OpCounts::default());
    let mut per_window = Vec::with_capacity(set.len());
    let (mut predicted_event, mut predicted_dense) = (Vec::new(), Vec::new());
    for i in 0..set.len() {
        let samples = Samples::new(set.window(i), set.features)?;
        encoder.encode(i as u64, &samples, InputId(0), &mut stimulus)?;
        let failed = |source| RunFailure::Run { window: i, source };
        let record = event_exec.run(&stimulus).map_err(failed)?;
        event += &record.counts;
        per_window.push(WindowCounts::of(&record.counts));
        predicted_event.push(record.predicted_class() as u8);
        let record = dense_exec.run(&stimulus).map_err(failed)?;
        dense += &record.counts;
        predicted_dense.push(record.predicted_class() as u8);
    }
    Ok(EncoderRun {
        network: adapted,
        steps: stimulus.steps(),
        event,
        dense,
        per_window,
        predicted_event,
        predicted_dense,
    })
}
