//! End-to-end: `spikelane train` then `spikelane eval` on a small synthetic windows CSV.

use spikelane_datasets::write_windows_csv;
use spikelane_models::dataset::synthetic_windows;
use std::process::Command;

fn spikelane(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_spikelane"))
        .args(args)
        .env("RUST_LOG", "warn")
        .output()
        .expect("run spikelane")
}

#[test]
fn train_then_eval_writes_model_metrics_and_predictions() {
    let dir = tempfile::tempdir().unwrap();
    let windows_path = dir.path().join("w.csv");
    let windows = synthetic_windows(1200, 5);
    write_windows_csv(&windows_path, &windows).unwrap();
    let w = windows_path.to_str().unwrap();
    let model = dir.path().join("snn.ron");
    let m = model.to_str().unwrap();
    let out = spikelane(&[
        "train",
        "--model",
        "snn",
        "--windows",
        w,
        "--out",
        m,
        "--epochs",
        "8",
        "--patience",
        "3",
        "--seed",
        "2",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["kind"], "snn");
    assert_eq!(summary["summary"]["n_params"], 219);
    assert!(summary["summary"]["epochs_run"].as_u64().unwrap() >= 1);
    assert!(summary["val"]["accuracy"].as_f64().unwrap() > 0.5);

    // Same seed, same model file weights.
    let model2 = dir.path().join("snn2.ron");
    let out = spikelane(&[
        "train",
        "--model",
        "snn",
        "--windows",
        w,
        "--out",
        model2.to_str().unwrap(),
        "--epochs",
        "8",
        "--patience",
        "3",
        "--seed",
        "2",
    ]);
    assert!(out.status.success());
    let weights = |p: &std::path::Path| {
        let text = std::fs::read_to_string(p).unwrap();
        let start = text.find("weights:").unwrap();
        let end = text.find("normalisation:").unwrap();
        text[start..end].to_string()
    };
    assert_eq!(weights(&model), weights(&model2));

    let preds = dir.path().join("p.csv");
    let out = spikelane(&[
        "eval",
        "--model",
        m,
        "--windows",
        w,
        "--json",
        "--predictions",
        preds.to_str().unwrap(),
        "--engine-check",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let eval: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let n_test = windows
        .iter()
        .filter(|w| w.split == spikelane_datasets::Split::Test)
        .count();
    assert_eq!(eval["split"], "test");
    assert_eq!(eval["metrics"]["n"], n_test);
    for key in ["accuracy", "balanced_accuracy", "macro_f1", "macro_auc"] {
        assert!(eval["metrics"][key].as_f64().is_some(), "{key}");
    }
    assert_eq!(eval["metrics"]["per_class"].as_array().unwrap().len(), 3);
    assert_eq!(eval["engine"]["windows"], n_test);
    assert_eq!(eval["engine"]["dense_identical"], n_test);
    assert_eq!(eval["engine"]["event_unexplained"], 0);
    let text = std::fs::read_to_string(&preds).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "split,source,vehicle,end_frame,label,p_keep,p_left,p_right"
    );
    assert_eq!(lines.count(), n_test);
}

#[test]
fn bad_inputs_fail_with_clear_messages() {
    let dir = tempfile::tempdir().unwrap();
    let windows_path = dir.path().join("w.csv");
    write_windows_csv(&windows_path, &synthetic_windows(200, 1)).unwrap();
    let w = windows_path.to_str().unwrap();
    let out = spikelane(&["train", "--model", "gru", "--windows", w, "--out", "x.ron"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("gru"));

    let bad = dir.path().join("bad.ron");
    std::fs::write(&bad, "(version: 9)").unwrap();
    let out = spikelane(&["eval", "--model", bad.to_str().unwrap(), "--windows", w]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.ron: model file version 9"), "{err}");

    // The messages the issue found unclear, each now printed once, without colour.
    let missing = dir.path().join("nonexist.csv");
    let m = missing.to_str().unwrap();
    let out = spikelane(&["train", "--model", "snn", "--windows", m, "--out", "x.ron"]);
    assert!(!out.status.success());
    assert_eq!(
        String::from_utf8_lossy(&out.stderr),
        format!("error: cannot open windows file {m}: No such file or directory (os error 2)\n")
    );
    let out = spikelane(&["eval", "--model", w, "--windows", w]);
    assert_eq!(
        String::from_utf8_lossy(&out.stderr),
        format!(
            "error: {w}: not a spikelane model file: it looks like a CSV file (first line \
             `split,source,vehicle,end_frame,label,dy_0,vx_0,ax_0,vy_0,ay_…`), \
             not RON written by `spikelane train` or `spikelane run`\n"
        )
    );
    let out = spikelane(&["train", "--model", "snn", "--windows", w, "--out", w]);
    assert_eq!(
        String::from_utf8_lossy(&out.stderr),
        format!("error: --out {w} is also an input ({w}): refusing to overwrite it\n")
    );
    let d = dir.path().to_str().unwrap();
    let out = spikelane(&["train", "--model", "snn", "--windows", w, "--out", d]);
    assert_eq!(
        String::from_utf8_lossy(&out.stderr),
        format!("error: --out {d} is a directory; give a file name\n")
    );
    let out = Command::new(env!("CARGO_BIN_EXE_spikelane"))
        .args([
            "train",
            "--model",
            "snn",
            "--alpha",
            "NaN",
            "--windows",
            w,
            "--out",
            "x.ron",
        ])
        .env("NO_COLOR", "1")
        .output()
        .unwrap();
    assert_eq!(
        String::from_utf8_lossy(&out.stderr),
        "error: --alpha is NaN, expected a finite number > 0\n"
    );
}

/// The baselines go through the same trainer, model files and evaluation as the SNN.
#[test]
fn esn_and_lstm_train_save_load_and_evaluate() {
    let dir = tempfile::tempdir().unwrap();
    let windows_path = dir.path().join("w.csv");
    write_windows_csv(&windows_path, &synthetic_windows(600, 3)).unwrap();
    let w = windows_path.to_str().unwrap();
    for (kind, params, extra) in [
        ("esn", 1503, vec!["--ridge", "--epochs", "2"]),
        ("lstm", 269_059, vec!["--epochs", "1"]),
    ] {
        let model = dir.path().join(format!("{kind}.ron"));
        let m = model.to_str().unwrap();
        let mut args = vec![
            "train",
            "--model",
            kind,
            "--windows",
            w,
            "--out",
            m,
            "--json",
        ];
        args.extend(extra);
        let out = spikelane(&args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(summary["kind"], kind);
        assert_eq!(summary["summary"]["n_params"], params);
        let train_val_accuracy = summary["val"]["accuracy"].as_f64().unwrap();

        let out = spikelane(&[
            "eval",
            "--model",
            m,
            "--windows",
            w,
            "--split",
            "val",
            "--json",
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let eval: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        // The reloaded model predicts exactly what the trained one did.
        assert_eq!(
            eval["metrics"]["accuracy"].as_f64().unwrap(),
            train_val_accuracy
        );
    }
}

/// A model trained on an extraction's windows records the step of its sidecar and the
/// sidecar itself; a `--step` that contradicts the sidecar is refused.
#[test]
fn train_takes_the_step_from_the_extraction() {
    let dir = tempfile::tempdir().unwrap();
    let fixture = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/datasets/tests/fixtures/us101-slice.csv"
    );
    let w = dir.path().join("w.csv");
    let w = w.to_str().unwrap();
    let out = spikelane(&[
        "extract", "--format", "ngsim", "--input", fixture, "--out", w, "--step", "0.2",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let m = dir.path().join("m.ron");
    let m = m.to_str().unwrap();
    let train = |extra: &[&str]| {
        let args = [
            "train",
            "--model",
            "snn",
            "--windows",
            w,
            "--out",
            m,
            "--epochs",
            "1",
        ];
        spikelane(&[&args[..], extra].concat())
    };
    let out = train(&[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let file = spikelane_models::ModelFile::load(m.as_ref()).unwrap();
    assert_eq!(file.step_seconds, 0.2);
    let sidecar = std::fs::read_to_string(format!("{w}.meta.ron")).unwrap();
    assert_eq!(file.provenance.extract_meta, Some(sidecar));

    let out = train(&["--step", "0.1"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--step 0.1 contradicts the step 0.2 s"),
        "{err}"
    );
}

#[test]
fn sparsity_flags_are_recorded_and_checked() {
    let dir = tempfile::tempdir().unwrap();
    let windows_path = dir.path().join("w.csv");
    write_windows_csv(&windows_path, &synthetic_windows(600, 8)).unwrap();
    let w = windows_path.to_str().unwrap();
    let model = dir.path().join("sparse.ron");
    let m = model.to_str().unwrap();
    let common = [
        "train",
        "--model",
        "snn",
        "--windows",
        w,
        "--epochs",
        "2",
        "--seed",
        "1",
    ];
    let out = spikelane(
        &[
            &common[..],
            &["--out", m, "--spike-penalty", "1.5", "--train-delta", "0.5"],
        ]
        .concat(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let file = spikelane_models::ModelFile::load(&model).unwrap();
    assert_eq!(file.provenance.sparsity.spike_penalty, 1.5);
    assert_eq!(file.provenance.sparsity.train_delta, Some(0.5));
    // Without the flags the provenance has no `sparsity` key at all.
    let plain = dir.path().join("plain.ron");
    let out = spikelane(&[&common[..], &["--out", plain.to_str().unwrap()]].concat());
    assert!(out.status.success());
    assert!(
        !std::fs::read_to_string(&plain)
            .unwrap()
            .contains("sparsity")
    );
    for (flag, says) in [
        ("--spike-penalty=-1", "--spike-penalty"),
        ("--train-delta=-0.5", "--train-delta"),
    ] {
        let out = spikelane(&[&common[..], &["--out", m, flag]].concat());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains(says), "{err}");
    }
    let out = spikelane(&[
        "train",
        "--model",
        "esn",
        "--windows",
        w,
        "--out",
        m,
        "--spike-penalty",
        "1",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("train an SNN"),
        "{err}"
    );
}
