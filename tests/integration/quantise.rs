//! `spikelane quantise`, and the quantised model in `eval`, `profile` and `stream`: all run
//! it on the engine's integer mode and agree with `QuantisedSnn` (the dense executor in fixed
//! point) window for window.

use spikelane::stream::{StreamConfig, Streamer};
use spikelane_datasets::replay::{FrameOrder, ngsim_trajectories};
use spikelane_datasets::{ExtractConfig, Split, extract_ngsim, write_windows_csv};
use spikelane_models::dataset::{Dataset, synthetic_windows};
use spikelane_models::model_file::Provenance;
use spikelane_models::quantise::quantise;
use spikelane_models::{Classifier, ModelFile, Normalisation, Snn, SnnConfig};
use std::collections::HashMap;
use std::path::PathBuf;
use std::process::Command;

fn spikelane(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_spikelane"))
        .args(args)
        .env("RUST_LOG", "warn")
        .output()
        .expect("run spikelane")
}

fn json(out: &std::process::Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// A random SNN with weights large enough to spike.
fn model(seed: u64) -> Snn {
    let mut snn = Snn::new(SnnConfig::default(), seed);
    for p in snn.params_mut() {
        *p *= 3.0;
    }
    snn
}

#[test]
fn quantise_then_eval_profile_run_the_integer_mode() {
    let dir = tempfile::tempdir().unwrap();
    let windows = synthetic_windows(600, 9);
    let wpath = dir.path().join("w.csv");
    write_windows_csv(&wpath, &windows).unwrap();
    let norm = Normalisation::fit(windows.iter().filter(|w| w.split == Split::Train)).unwrap();
    let snn = model(5);
    let file = ModelFile::new(&snn, norm.clone(), 0.1, Provenance::untrained("test", 5));
    let (m, q) = (dir.path().join("snn.ron"), dir.path().join("snn-q8.ron"));
    file.save(&m).unwrap();
    let (w, ms, qs) = (
        wpath.to_str().unwrap(),
        m.to_str().unwrap(),
        q.to_str().unwrap(),
    );
    let summary = json(&spikelane(&[
        "quantise",
        "--model",
        ms,
        "--bits",
        "8",
        "--out",
        qs,
        "--windows",
        w,
        "--json",
    ]));
    assert_eq!(summary["bits"], 8);
    assert_eq!(summary["input_shift"], 3);
    let c = &summary["comparison"];
    let quantised_ba = c["quantised"]["balanced_accuracy"].as_f64().unwrap();

    // In process: the same quantisation, run by QuantisedSnn on the test split.
    let (qsnn, record) = quantise(&snn, 8, 16, 8.0, String::new()).unwrap();
    let test = Dataset::from_windows(&windows, Split::Test, &norm);
    let mut want = vec![0f32; test.len() * 3];
    spikelane_models::quantise::QuantisedSnn::new(&qsnn, record.mode())
        .unwrap()
        .predict_proba(&test.x, &mut want);

    let preds = dir.path().join("p.csv");
    let eval = json(&spikelane(&[
        "eval",
        "--model",
        qs,
        "--windows",
        w,
        "--predictions",
        preds.to_str().unwrap(),
        "--json",
    ]));
    assert_eq!(
        eval["metrics"]["balanced_accuracy"].as_f64().unwrap(),
        quantised_ba
    );
    let text = std::fs::read_to_string(&preds).unwrap();
    for (row, p) in text.lines().skip(1).zip(want.chunks_exact(3)) {
        let got: Vec<f32> = row.split(',').skip(5).map(|v| v.parse().unwrap()).collect();
        assert_eq!(got, p, "{row}");
    }
    assert_eq!(text.lines().count(), test.len() + 1);

    let profile = json(&spikelane(&[
        "profile",
        "--model",
        qs,
        "--windows",
        w,
        "--json",
    ]));
    assert_eq!(
        profile["accuracy"]["balanced_event"].as_f64().unwrap(),
        quantised_ba
    );
    assert_eq!(profile["accuracy"]["executors_agree"], 1.0);

    // A quantised model is refused by quantise and by eval --engine-check; a tampered
    // integer is named.
    let again = spikelane(&["quantise", "--model", qs, "--out", ms]);
    assert!(String::from_utf8_lossy(&again.stderr).contains("quantised already"));
    let check = spikelane(&["eval", "--model", qs, "--windows", w, "--engine-check"]);
    assert!(String::from_utf8_lossy(&check.stderr).contains("integer mode"));
    let tampered = std::fs::read_to_string(&q)
        .unwrap()
        .replace("threshold: 65536", "threshold: 65537");
    let bad = dir.path().join("bad.ron");
    std::fs::write(&bad, tampered).unwrap();
    let out = spikelane(&["eval", "--model", bad.to_str().unwrap(), "--windows", w]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("bad.ron") && err.contains("quantisation.threshold"),
        "{err}"
    );
}

#[test]
fn windowed_stream_of_a_quantised_model_equals_its_eval() {
    let fixture =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("datasets/tests/fixtures/us101-slice.csv");
    let cfg = ExtractConfig::default();
    let x = extract_ngsim(std::slice::from_ref(&fixture), &cfg).unwrap();
    let norm = Normalisation::fit(&x.windows).unwrap();
    let (qsnn, record) = quantise(&model(11), 8, 16, 8.0, String::new()).unwrap();
    let ds = Dataset::select(&x.windows, &norm, |_| true);
    let mut offline = vec![0f32; ds.len() * 3];
    spikelane_models::quantise::QuantisedSnn::new(&qsnn, record.mode())
        .unwrap()
        .predict_proba(&ds.x, &mut offline);
    let stream_cfg = StreamConfig {
        integer: Some(record.mode()),
        ..StreamConfig::new(10.0, 0.1)
    };
    let mut s: Streamer<String> =
        Streamer::new(&qsnn.to_network().unwrap(), norm, &stream_cfg).unwrap();
    let mut streamed: HashMap<(String, i64), [f32; 3]> = HashMap::new();
    let trajectories = ngsim_trajectories(&fixture, &cfg).unwrap();
    for f in FrameOrder::new(&trajectories) {
        s.push_state(&f.trajectory.vehicle, &f.state, |u| {
            streamed.insert((u.vehicle.clone(), u.frame), u.probs);
        });
    }
    let mut differ_from_float = 0;
    let mut float = vec![0f32; ds.len() * 3];
    qsnn.clone().predict_proba(&ds.x, &mut float);
    for (i, w) in x.windows.iter().enumerate() {
        let got = streamed[&(w.vehicle.clone(), w.end_frame)];
        assert_eq!(
            got,
            offline[i * 3..i * 3 + 3],
            "{} @ {}",
            w.vehicle,
            w.end_frame
        );
        differ_from_float += usize::from(got != float[i * 3..i * 3 + 3]);
    }
    // The integer mode is not the float forward pass of the same (grid) weights.
    assert!(differ_from_float > 0);
}
