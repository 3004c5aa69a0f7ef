//! A trained SNN exported to the engine: the dense executor reproduces the trainer's forward
//! pass bit for bit on every test window; the event executor gives the same predictions except
//! where an f32 tie at threshold explains the difference (counted).

use spikelane_datasets::Split;
use spikelane_models::dataset::{Dataset, synthetic_windows};
use spikelane_models::engine_check::compare_with_engine;
use spikelane_models::{Normalisation, ResetMode, Snn, SnnConfig, TrainConfig, train};

fn trained(reset: ResetMode) -> (Snn, Dataset) {
    let windows = synthetic_windows(2500, 21);
    let norm = Normalisation::fit(windows.iter().filter(|w| w.split == Split::Train)).unwrap();
    let train_set = Dataset::from_windows(&windows, Split::Train, &norm);
    let val_set = Dataset::from_windows(&windows, Split::Val, &norm);
    let test_set = Dataset::from_windows(&windows, Split::Test, &norm);
    let mut snn = Snn::new(
        SnnConfig {
            reset,
            ..SnnConfig::default()
        },
        3,
    );
    let cfg = TrainConfig {
        epochs: 10,
        lr: 1e-2,
        ..TrainConfig::default()
    };
    train(&mut snn, &train_set, &val_set, &cfg, |_| {}).unwrap();
    (snn, test_set)
}

#[test]
fn engine_executors_agree_with_the_trainer() {
    for reset in [ResetMode::Subtract, ResetMode::Zero, ResetMode::None] {
        let (snn, test_set) = trained(reset);
        let a = compare_with_engine(&snn, &test_set).unwrap();
        eprintln!("{reset:?}: {a:?}");
        assert!(a.windows > 300);
        assert_eq!(a.dense_identical, a.windows, "{reset:?}: {a:?}");
        assert_eq!(a.dense_prediction_mismatches, 0);
        assert_eq!(a.event_unexplained, 0, "{reset:?}: {a:?}");
        assert_eq!(a.event_identical_spikes + a.event_ties, a.windows);
        assert!(a.event_prediction_mismatches <= a.event_ties, "{a:?}");
    }
}
