//! Runs one encoding of a window set through the engine: every window is encoded, run on the
//! [`EventExecutor`] *and* on the [`DenseExecutor`] (same network, same stimulus), and their
//! [`OpCounts`] are summed over the set. Nothing here is a formula: every count is what an
//! executor did.

use spikelane_encoders::{Encoder, Samples, adapt_network};
use spikelane_engine::{
    DenseExecutor, EventExecutor, Fixed, Float, InputId, Network, OpCounts, Precision,
    SchedulerKind, Stimulus,
};

/// The arithmetic both executors run in: f32 (trained float models) or a quantised model's
/// fixed point.
#[derive(Clone, Copy, Debug, Default)]
pub enum Arithmetic {
    #[default]
    Float,
    Fixed(Fixed),
}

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

    /// Balanced accuracy (mean recall over the classes present) of the event executor.
    pub fn balanced_accuracy_event(&self, y: &[u8]) -> f64 {
        balanced_accuracy(&self.predicted_event, y)
    }

    /// Balanced accuracy of the dense executor.
    pub fn balanced_accuracy_dense(&self, y: &[u8]) -> f64 {
        balanced_accuracy(&self.predicted_dense, y)
    }

    /// Fraction of windows on which both executors predict the same class.
    pub fn agreement(&self) -> f64 {
        fraction_equal(&self.predicted_event, &self.predicted_dense)
    }

    /// One CSV row per window (labels `y`), header [`PER_WINDOW_HEADER`].
    pub fn per_window_csv(&self, y: &[u8]) -> String {
        let mut out = String::from(PER_WINDOW_HEADER);
        out.push('\n');
        for (i, w) in self.per_window.iter().enumerate() {
            out.push_str(&format!(
                "{i},{},{},{},{},{},{},{},{},{},{}\n",
                y.get(i).copied().unwrap_or_default(),
                self.predicted_event[i],
                self.predicted_dense[i],
                w.input_events,
                w.events,
                w.effective_macs,
                w.effective_acs,
                w.membrane_updates,
                w.spikes,
                w.queue_ops
            ));
        }
        out
    }
}

/// Columns of [`EncoderRun::per_window_csv`]: the window's index in the profiled set, its label,
/// both executors' predicted classes and the event executor's counts.
pub const PER_WINDOW_HEADER: &str = "window,label,predicted_event,predicted_dense,input_events,events,effective_macs,effective_acs,membrane_updates,spikes,queue_ops";

/// Mean recall over the classes present in `y` (scikit-learn's balanced accuracy).
pub fn balanced_accuracy(predicted: &[u8], y: &[u8]) -> f64 {
    let classes = y.iter().copied().max().map_or(0, |m| m as usize + 1);
    let mut support = vec![0u64; classes];
    let mut hits = vec![0u64; classes];
    for (&p, &t) in predicted.iter().zip(y) {
        support[t as usize] += 1;
        hits[t as usize] += u64::from(p == t);
    }
    let recalls: Vec<f64> = support
        .iter()
        .zip(&hits)
        .filter(|(s, _)| **s > 0)
        .map(|(&s, &h)| h as f64 / s as f64)
        .collect();
    if recalls.is_empty() {
        return 0.0;
    }
    recalls.iter().sum::<f64>() / recalls.len() as f64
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
/// (adapted to the encoder) in f32 and sums what they did.
pub fn run_encoder(
    network: &Network,
    encoder: &dyn Encoder,
    set: &WindowSet,
) -> Result<EncoderRun, RunFailure> {
    run_encoder_in(network, encoder, set, Arithmetic::Float)
}

/// [`run_encoder`] in `arithmetic`.
pub fn run_encoder_in(
    network: &Network,
    encoder: &dyn Encoder,
    set: &WindowSet,
    arithmetic: Arithmetic,
) -> Result<EncoderRun, RunFailure> {
    match arithmetic {
        Arithmetic::Float => run_in(network, encoder, set, Float),
        Arithmetic::Fixed(fixed) => run_in(network, encoder, set, fixed),
    }
}

fn run_in<P: Precision>(
    network: &Network,
    encoder: &dyn Encoder,
    set: &WindowSet,
    precision: P,
) -> Result<EncoderRun, RunFailure> {
    if set.is_empty() {
        return Err(RunFailure::NoWindows);
    }
    let adapted = adapt_network(network, encoder)?;
    // The profile counts DESIGN §4's event semantics: lazy closed-form advances and predicted
    // threshold crossings held in a queue (the calendar scheduler), so that queue operations
    // and crossing events are real counts; the engine's faster default (the active set) does
    // the same arithmetic with different bookkeeping.
    let mut event_exec =
        EventExecutor::with_scheduler(&adapted, precision.clone(), SchedulerKind::Calendar)?;
    let mut dense_exec = DenseExecutor::new(&adapted, precision)?;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn balanced_accuracy_is_the_mean_recall_of_present_classes() {
        // class 0: 2 of 3 right; class 2: 1 of 1; class 1 absent.
        let y = [0, 0, 0, 2];
        let p = [0, 1, 0, 2];
        assert!((balanced_accuracy(&p, &y) - (2.0 / 3.0 + 1.0) / 2.0).abs() < 1e-12);
        assert_eq!(fraction_equal(&p, &y), 0.75);
    }

    #[test]
    fn per_window_csv_has_a_row_per_window() {
        let mut b = spikelane_engine::NetworkBuilder::new();
        let x = b.input("x", 1, spikelane_engine::InputKind::Real);
        let p = b.population("p", 1, spikelane_engine::LifParams::default());
        b.projection(
            "w",
            spikelane_engine::Source::Input(x),
            p,
            vec![1.0],
            vec![0.0],
        );
        b.readout(
            "r",
            p,
            spikelane_engine::ReadoutKind::SpikeRate,
            vec![1.0],
            vec![0.0],
        );
        let run = EncoderRun {
            network: b.build().unwrap(),
            steps: 1,
            event: OpCounts::default(),
            dense: OpCounts::default(),
            per_window: vec![
                WindowCounts {
                    events: 7,
                    ..WindowCounts::default()
                },
                WindowCounts::default(),
            ],
            predicted_event: vec![1, 0],
            predicted_dense: vec![1, 2],
        };
        let csv = run.per_window_csv(&[1, 2]);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 3);
        assert_eq!(lines[0], PER_WINDOW_HEADER);
        assert_eq!(lines[1], "0,1,1,1,0,7,0,0,0,0,0");
        assert_eq!(lines[2], "1,2,0,2,0,0,0,0,0,0,0");
    }
}
