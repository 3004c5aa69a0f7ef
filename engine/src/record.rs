//! What a run leaves behind: logits, spikes and operation counts. Executors keep one
//! [`RunRecord`] and overwrite it in place on every run (no allocation once warmed up).

use crate::counts::OpCounts;
use serde::{Deserialize, Serialize};

/// A spike of neuron `neuron` at step `step`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct Spike {
    pub step: u32,
    pub neuron: u32,
}

/// The outcome of the last run of an executor.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// Readout output `z = W r + b` (logits; apply [`softmax`] for probabilities).
    pub logits: Vec<f32>,
    /// Per population, the spikes in `(step, neuron)` order.
    pub spikes: Vec<Vec<Spike>>,
    /// Per population, spikes per neuron.
    pub spike_counts: Vec<Vec<u32>>,
    /// Operations of this run.
    pub counts: OpCounts,
}

impl RunRecord {
    pub(crate) fn shaped(outputs: usize, sizes: &[usize], counts: OpCounts) -> Self {
        Self {
            logits: vec![0.0; outputs],
            spikes: sizes.iter().map(|_| Vec::new()).collect(),
            spike_counts: sizes.iter().map(|&n| vec![0; n]).collect(),
            counts,
        }
    }

    pub(crate) fn clear(&mut self, steps: u32, sizes: &[usize]) {
        for s in &mut self.spikes {
            s.clear();
        }
        for c in &mut self.spike_counts {
            c.fill(0);
        }
        self.counts.clear_for_run(steps, sizes);
    }

    /// Index of the largest logit (the first on ties).
    pub fn predicted_class(&self) -> usize {
        argmax(&self.logits)
    }

    /// `softmax(logits)`.
    pub fn probabilities(&self) -> Vec<f32> {
        softmax(&self.logits)
    }
}

/// Index of the largest value (the first on ties; 0 for an empty slice).
pub fn argmax(values: &[f32]) -> usize {
    values
        .iter()
        .enumerate()
        .fold((0, f32::NEG_INFINITY), |best, (i, &v)| {
            if v > best.1 { (i, v) } else { best }
        })
        .0
}

/// `softmax(logits)` as a new vector (see [`softmax_in_place`]).
pub fn softmax(logits: &[f32]) -> Vec<f32> {
    let mut p = logits.to_vec();
    softmax_in_place(&mut p);
    p
}

/// Replaces the logits `z` by `p_i = exp(z_i − max z) / Σ_k exp(z_k − max z)`: shifted by the
/// maximum so that it never overflows, the sum in index order. The workspace's one softmax
/// (f32 for inference, f64 for the models' gradient checks).
#[inline]
pub fn softmax_in_place<T: num_traits::Float>(z: &mut [T]) {
    let m = z.iter().fold(T::neg_infinity(), |a, &b| a.max(b));
    let mut total = T::zero();
    for v in z.iter_mut() {
        *v = (*v - m).exp();
        total = total + *v;
    }
    for v in z.iter_mut() {
        *v = *v / total;
    }
}
