//! Does the engine run the trained SNN as the trainer does? Every window is run through the
//! trainer's forward pass ([`Snn::trace`]), the engine's dense executor and its event-driven
//! executor (f32, direct encoding: the 5 normalised features every step), and spikes and
//! predictions are compared.
//!
//! The dense executor performs the trainer's arithmetic in the trainer's order, so it must agree
//! bit for bit (spikes and logits). The event executor advances idle neurons in closed form
//! (`u_{t+k} = β^k u_t + (Σ β^m) I`) and updates currents by `W Δx`, which rounds differently in
//! f32; it can therefore flip a spike where the membrane lies within rounding distance of θ. A
//! window whose event spikes differ is *explained* when, at its first differing (step, neuron),
//! the trainer's membrane is within [`TIE_TOLERANCE`] of θ (an f32 tie at threshold); any other
//! difference is *unexplained* and is a bug.

use crate::dataset::{Dataset, WINDOW_LEN};
use crate::metrics::argmax;
use crate::snn::{ExportError, HIDDEN, Snn};
use serde::Serialize;
use spikelane_datasets::{N_FEATURES, WINDOW_STEPS};

use spikelane_engine::{
    DenseExecutor, EventExecutor, Float, FrameEvents, InputId, RunError, Spike, Stimulus,
};

/// `|u − θ|` below which a spike difference counts as an f32 tie at threshold: the engine's f32
/// tolerance ([`spikelane_engine::F32_TOLERANCE`], relative to `max(1, θ, |u|)`) at that scale.
pub const TIE_TOLERANCE: f32 = spikelane_engine::F32_TOLERANCE;

/// How the engine's executors agree with the trainer over a set of windows.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct EngineAgreement {
    pub windows: usize,
    /// Windows where the dense executor's spikes and logits equal the trainer's bit for bit.
    pub dense_identical: usize,
    /// Windows where the dense executor predicts another class than the trainer.
    pub dense_prediction_mismatches: usize,
    /// Windows where the event executor's spikes equal the trainer's.
    pub event_identical_spikes: usize,
    /// Windows where the event executor predicts another class than the trainer.
    pub event_prediction_mismatches: usize,
    /// Windows whose event spikes differ, explained by a tie at threshold.
    pub event_ties: usize,
    /// Windows whose event spikes differ without a tie (should be 0).
    pub event_unexplained: usize,
    /// The largest `|u − θ|` among the explained differences.
    pub max_tie_distance: f32,
}

/// What can stop the comparison.
#[derive(Debug, thiserror::Error)]
pub enum CheckError {
    #[error(transparent)]
    Export(#[from] ExportError),
    #[error("engine: {0}")]
    Run(#[from] RunError),
    #[error("engine: {0}")]
    Build(#[from] spikelane_engine::BuildError),
    #[error("engine: {0}")]
    Stimulus(#[from] spikelane_engine::StimulusError),
}

fn spike_matrix(spikes: &[Spike]) -> [[bool; HIDDEN]; WINDOW_STEPS] {
    let mut m = [[false; HIDDEN]; WINDOW_STEPS];
    for s in spikes {
        m[s.step as usize][s.neuron as usize] = true;
    }
    m
}

/// Runs every window of `ds` through the trainer's forward pass and both executors.
pub fn compare_with_engine(snn: &Snn, ds: &Dataset) -> Result<EngineAgreement, CheckError> {
    let network = snn.to_network()?;
    let mut dense = DenseExecutor::new(&network, Float)?;
    let mut event = EventExecutor::new(&network, Float)?;
    let theta = snn.config().threshold;
    let mut stimulus = Stimulus::new(WINDOW_STEPS as u32);
    let mut out = EngineAgreement {
        windows: ds.len(),
        ..EngineAgreement::default()
    };
    for x in ds.x.chunks_exact(WINDOW_LEN) {
        let trace = snn.trace(x);
        let trainer_spikes = trace.spikes.map(|row| row.map(|s| s > 0.5));
        let trainer_class = argmax(&trace.logits);

        let record = dense.run_frames(WINDOW_STEPS as u32, x)?;
        if spike_matrix(&record.spikes[0]) == trainer_spikes
            && record
                .logits
                .iter()
                .zip(&trace.logits)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        {
            out.dense_identical += 1;
        }
        if argmax(&record.logits) != trainer_class {
            out.dense_prediction_mismatches += 1;
        }

        stimulus.clear(WINDOW_STEPS as u32);
        stimulus.push_frames(InputId(0), N_FEATURES, x, FrameEvents::EveryStep)?;
        let record = event.run(&stimulus)?;
        let event_spikes = spike_matrix(&record.spikes[0]);
        if argmax(&record.logits) != trainer_class {
            out.event_prediction_mismatches += 1;
        }
        match classify(&trace.membrane, &trainer_spikes, &event_spikes, theta) {
            Difference::Identical => out.event_identical_spikes += 1,
            Difference::Tie(distance) => {
                out.event_ties += 1;
                out.max_tie_distance = out.max_tie_distance.max(distance);
            }
            Difference::Unexplained(_) => out.event_unexplained += 1,
        }
    }
    Ok(out)
}

/// How one window's engine spikes differ from the trainer's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Difference {
    Identical,
    /// The first differing spike sits at `|u − θ|` = this distance ≤ [`TIE_TOLERANCE`].
    Tie(f32),
    /// The first differing spike sits this far from θ.
    Unexplained(f32),
}

type Grid<T> = [[T; HIDDEN]; WINDOW_STEPS];

/// Compares spike matrices; a difference is judged at its first (step, neuron) by the trainer's
/// membrane `u` there.
pub fn classify(
    u: &Grid<f32>,
    trainer: &Grid<bool>,
    engine: &Grid<bool>,
    theta: f32,
) -> Difference {
    let first = (0..WINDOW_STEPS)
        .flat_map(|t| (0..HIDDEN).map(move |h| (t, h)))
        .find(|&(t, h)| engine[t][h] != trainer[t][h]);
    match first {
        None => Difference::Identical,
        Some((t, h)) => {
            let distance = (u[t][h] - theta).abs();
            if distance <= TIE_TOLERANCE {
                Difference::Tie(distance)
            } else {
                Difference::Unexplained(distance)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn differences_are_judged_at_the_first_differing_spike() {
        let mut u = [[0.5f32; HIDDEN]; WINDOW_STEPS];
        let trainer = [[false; HIDDEN]; WINDOW_STEPS];
        assert_eq!(classify(&u, &trainer, &trainer, 1.0), Difference::Identical);
        // The engine spikes at (3, 7) where the trainer's membrane is exactly θ: a tie; the
        // later consequences (4, 7) do not matter.
        let mut engine = trainer;
        engine[3][7] = true;
        engine[4][7] = true;
        u[3][7] = 1.0;
        assert_eq!(classify(&u, &trainer, &engine, 1.0), Difference::Tie(0.0));
        // Far from threshold: unexplained.
        u[3][7] = 0.9;
        match classify(&u, &trainer, &engine, 1.0) {
            Difference::Unexplained(d) => assert!((d - 0.1).abs() < 1e-6),
            other => panic!("{other:?}"),
        }
    }
}
