//! The evaluate stage: a model's class probabilities on a set of windows and their metrics on
//! the set's natural class distribution ([`spikelane_models::metrics`]).

use spikelane_datasets::N_CLASSES;
use spikelane_models::metrics::{RocCurve, class_roc};
use spikelane_models::{Classifier, Dataset, Metrics};

/// A model's predictions on a set and their metrics.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// `probs[i * 3 + c]`: probability of class `c` for window `i`.
    pub probs: Vec<f32>,
    /// `None` for an empty set.
    pub metrics: Option<Metrics>,
}

/// Runs `model` on every window of `set`.
pub fn evaluate<C: Classifier + ?Sized>(model: &mut C, set: &Dataset) -> Evaluation {
    let mut probs = vec![0f32; set.len() * N_CLASSES];
    model.predict_proba(&set.x, &mut probs);
    Evaluation {
        metrics: Metrics::compute(&set.y, &probs),
        probs,
    }
}

impl Evaluation {
    /// One-vs-rest ROC curve of each class on `set` (the set evaluated); `None` for a class
    /// without positives or negatives.
    pub fn roc(&self, set: &Dataset) -> Vec<Option<RocCurve>> {
        (0..N_CLASSES)
            .map(|c| class_roc(&set.y, &self.probs, c))
            .collect()
    }
}
