//! The LSTM through the shared trainer on a small separable problem, evaluated with the shared
//! metrics. A reduced hidden size keeps the test fast; the paper-size cost is benchmarked.

mod common;

use common::separable;
use spikelane_models::{Classifier, Lstm, LstmConfig, Metrics, TrainConfig, train};

#[test]
fn lstm_trained_by_the_shared_trainer_reaches_high_accuracy() {
    let (train_ds, val_ds, test_ds) = (separable(1200, 1), separable(300, 2), separable(300, 3));
    let mut lstm: Lstm = Lstm::new(&LstmConfig {
        hidden: 32,
        seed: 1,
    })
    .unwrap();
    let config = TrainConfig {
        epochs: 40,
        patience: 8,
        ..TrainConfig::default()
    };
    let report = train(&mut lstm, &train_ds, &val_ds, &config, |_| {}).unwrap();
    assert!(report.best_epoch > 0);
    let mut probs = vec![0.0; test_ds.len() * 3];
    lstm.predict_proba(&test_ds.x, &mut probs);
    let m = Metrics::compute(&test_ds.y, &probs).unwrap();
    assert!(m.accuracy > 0.95 && m.balanced_accuracy > 0.95, "{m:?}");
}
