//! The ESN through the shared trainer (Adam, early stopping, balancing) and in closed form, on a
//! small separable problem, evaluated with the shared metrics.

mod common;

use common::separable;
use spikelane_models::dataset::Dataset;
use spikelane_models::{Balance, Classifier, Esn, EsnConfig, Metrics, TrainConfig, train};

fn splits() -> (Dataset, Dataset, Dataset) {
    (separable(1500, 1), separable(300, 2), separable(300, 3))
}

fn test_metrics(model: &mut impl Classifier, test: &Dataset) -> Metrics {
    let mut probs = vec![0.0; test.len() * 3];
    model.predict_proba(&test.x, &mut probs);
    Metrics::compute(&test.y, &probs).unwrap()
}

#[test]
fn esn_readout_trained_by_the_shared_trainer_reaches_high_accuracy() {
    let (train_ds, val_ds, test_ds) = splits();
    let mut esn = Esn::new(&EsnConfig::default()).unwrap();
    esn.cache_states(&train_ds.x);
    esn.cache_states(&val_ds.x);
    let config = TrainConfig {
        epochs: 60,
        patience: 10,
        balance: Balance::Weights,
        ..TrainConfig::default()
    };
    let report = train(&mut esn, &train_ds, &val_ds, &config, |_| {}).unwrap();
    assert!(report.best_epoch > 0);
    let first = report.epochs[0].train_loss;
    let best = report.best_val_loss.unwrap();
    assert!(
        best < 0.6 * first,
        "val loss {best} vs first train loss {first}"
    );
    let m = test_metrics(&mut esn, &test_ds);
    assert!(m.accuracy > 0.95 && m.balanced_accuracy > 0.95, "{m:?}");
}

#[test]
fn esn_ridge_readout_reaches_high_accuracy_and_a_gradient_run_can_start_from_it() {
    let (train_ds, val_ds, test_ds) = splits();
    let mut esn = Esn::new(&EsnConfig::default()).unwrap();
    let lambda = esn.config().ridge_lambda;
    esn.fit_ridge(&train_ds.x, &train_ds.y, None, lambda)
        .unwrap();
    let m = test_metrics(&mut esn, &test_ds);
    assert!(m.accuracy > 0.95, "{m:?}");
    esn.cache_states(&train_ds.x);
    esn.cache_states(&val_ds.x);
    let config = TrainConfig {
        epochs: 20,
        patience: 5,
        ..TrainConfig::default()
    };
    train(&mut esn, &train_ds, &val_ds, &config, |_| {}).unwrap();
    let tuned = test_metrics(&mut esn, &test_ds);
    assert!(tuned.accuracy > 0.95, "{tuned:?}");
}
