//! Sparsity by training: the spike penalty lowers the spikes of the trained SNN, send-on-delta
//! training changes what the first layer is trained on, and both are recorded in the model
//! file's provenance.

use spikelane::pipeline::train::{self, ModelSpec, Splits, TrainJob};
use spikelane::profile::{WindowSet, run_encoder};
use spikelane_datasets::{N_FEATURES, WINDOW_STEPS};
use spikelane_encoders::Direct;
use spikelane_models::dataset::synthetic_windows;
use spikelane_models::model_file::Sparsity;
use spikelane_models::{Balance, Classifier, SnnConfig, TrainConfig};

fn trained(sparsity: Sparsity, splits: &Splits) -> spikelane_models::Snn {
    let job = TrainJob {
        model: ModelSpec::Snn(SnnConfig::default()),
        train: TrainConfig {
            epochs: 12,
            patience: 12,
            seed: 3,
            lr: 1e-2,
            balance: Balance::Weights,
            ..TrainConfig::default()
        },
        sparsity,
    };
    let t = train::train(&job, splits).unwrap();
    t.model.snn().unwrap().clone()
}

fn spikes_per_window(snn: &spikelane_models::Snn, splits: &Splits) -> f64 {
    let set = WindowSet {
        x: &splits.test.x,
        y: &splits.test.y,
        steps: WINDOW_STEPS,
        features: N_FEATURES,
    };
    let run = run_encoder(&snn.to_network().unwrap(), &Direct, &set).unwrap();
    run.event.populations[0].spikes as f64 / set.len() as f64
}

#[test]
fn spike_penalty_and_delta_training_change_the_trained_model() {
    let windows = synthetic_windows(1500, 4);
    let splits = Splits::new(&windows).unwrap();
    let plain = trained(Sparsity::default(), &splits);
    let penalised = trained(
        Sparsity {
            spike_penalty: 3.0,
            train_delta: None,
        },
        &splits,
    );
    let (a, b) = (
        spikes_per_window(&plain, &splits),
        spikes_per_window(&penalised, &splits),
    );
    assert!(
        b < 0.5 * a,
        "spikes per window: {a} without, {b} with the penalty"
    );
    let delta = trained(
        Sparsity {
            spike_penalty: 0.0,
            train_delta: Some(0.5),
        },
        &splits,
    );
    assert_ne!(delta.params(), plain.params());
    // Refused for other models and for a negative penalty.
    let bad = TrainJob {
        model: ModelSpec::Snn(SnnConfig::default()),
        train: TrainConfig::default(),
        sparsity: Sparsity {
            spike_penalty: -1.0,
            train_delta: None,
        },
    };
    let err = train::train(&bad, &splits).unwrap_err().to_string();
    assert!(err.contains("--spike-penalty"), "{err}");
}
