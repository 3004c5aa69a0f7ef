//! The `model` target: `ModelFile::load` and the kind's loader on the committed model files
//! (`models/tests/fixtures/{snn,esn,lstm}.ron`). A file that loads must hold what the load
//! guarantees, checked here independently of the loader: a step in (0, 10] s, finite
//! normalisation with positive deviations, finite weights, an SNN's β in [0, 1] and θ finite
//! and > 0; and the model must give finite probabilities summing to 1 on a few windows.

use crate::{Case, Outcome, Seed, Target, kind_of_message};
use spikelane_models::model_file::Architecture;
use spikelane_models::{Dataset, ModelError, ModelFile};

pub const MODEL: Target = Target {
    name: "model",
    about: "model files (SNN, ESN, LSTM): load, validate, predict",
    seeds: model_seeds,
    run: run_model,
    file_named: true,
};

fn model_seeds() -> Vec<Seed> {
    let fixture =
        |kind: &str, bytes: &[u8]| Seed::one(kind, &format!("{kind}.ron"), bytes.to_vec());
    vec![
        fixture("snn", include_bytes!("../../models/tests/fixtures/snn.ron")),
        fixture("esn", include_bytes!("../../models/tests/fixtures/esn.ron")),
        fixture(
            "lstm",
            include_bytes!("../../models/tests/fixtures/lstm.ron"),
        ),
    ]
}

fn run_model(case: &Case) -> Outcome {
    let path = &case.files[0];
    let refused = |e: ModelError| {
        let message = e.to_string();
        Outcome::refused(message.clone(), kind_of_message(&message, case))
    };
    let file = match ModelFile::load(path) {
        Ok(file) => file,
        Err(e) => return refused(e),
    };
    let mut model = match file.model(path) {
        Ok(model) => model,
        Err(e) => return refused(e),
    };
    let mut problems = held_values(&file);
    let windows = spikelane_models::dataset::synthetic_windows(6, 3);
    let ds = Dataset::select(&windows, &file.normalisation, |_| true);
    let mut probs = vec![0f32; ds.len() * 3];
    model.predict_proba(&ds.x, &mut probs);
    for p in probs.chunks_exact(3) {
        let sum: f32 = p.iter().sum();
        if !(p.iter().all(|v| v.is_finite() && *v >= 0.0) && (sum - 1.0).abs() < 1e-3) {
            problems.push(format!("loaded, but predicts {p:?}"));
            break;
        }
    }
    Outcome {
        error: None,
        problems,
    }
}

/// What a loaded file must hold (see the module docs).
fn held_values(file: &ModelFile) -> Vec<String> {
    let mut problems = Vec::new();
    let step = file.step_seconds;
    if !(step > 0.0 && step <= 10.0) {
        problems.push(format!("loaded with step_seconds {step}"));
    }
    let n = &file.normalisation;
    if !(n.mean.iter().all(|m| m.is_finite()) && n.std.iter().all(|s| s.is_finite() && *s > 0.0)) {
        problems.push("loaded with a non-finite or non-positive normalisation".into());
    }
    if let Some(w) = file
        .weights
        .iter()
        .find(|w| w.data.iter().any(|v| !v.is_finite()))
    {
        problems.push(format!("loaded with a non-finite value in `{}`", w.name));
    }
    if let Architecture::Snn(a) = &file.architecture {
        let (beta, theta) = (a.neuron.beta, a.neuron.threshold);
        if !((0.0..=1.0).contains(&beta) && theta.is_finite() && theta > 0.0) {
            problems.push(format!("loaded an SNN with β = {beta}, θ = {theta}"));
        }
    }
    problems
}
