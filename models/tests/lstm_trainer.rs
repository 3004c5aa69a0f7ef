//! The LSTM through the shared trainer on a small separable problem, evaluated with the shared
//! metrics. A reduced hidden size keeps the test fast; the paper-size cost is benchmarked.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spikelane_models::dataset::Dataset;
use spikelane_models::{Classifier, Lstm, LstmConfig, Metrics, TrainConfig, train};

/// A separable problem: the class sets the drift of `dy` and `vy` over the window (keep none,
/// left up, right down), plus noise; `n` windows with classes in turn.
fn separable(n: usize, seed: u64) -> Dataset {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut ds = Dataset::default();
    for i in 0..n {
        let class = (i % 3) as u8;
        let slope = [0.0f32, 1.0, -1.0][usize::from(class)] * rng.random_range(0.5..1.5f32);
        for t in 0..12 {
            for f in 0..5 {
                let noise = rng.random_range(-0.5..0.5f32);
                let signal = match f {
                    0 => slope * t as f32 / 6.0,
                    3 => slope,
                    _ => 0.0,
                };
                ds.x.push(signal + noise);
            }
        }
        ds.y.push(class);
        ds.index.push(i);
    }
    ds
}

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
