//! End-to-end: `spikelane train`, then `spikelane profile` under several encoders, checked
//! against `spikelane eval` and against the report's own counts.

use serde_json::Value;
use spikelane_datasets::write_windows_csv;
use spikelane_models::dataset::synthetic_windows;
use std::path::Path;
use std::process::Command;

fn spikelane(args: &[&str]) -> Value {
    let out = Command::new(env!("CARGO_BIN_EXE_spikelane"))
        .args(args)
        .env("RUST_LOG", "warn")
        .output()
        .expect("run spikelane");
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

fn trained(dir: &Path) -> (String, String) {
    let windows = dir.join("w.csv");
    write_windows_csv(&windows, &synthetic_windows(1500, 11)).unwrap();
    let model = dir.join("snn.ron");
    let (w, m) = (
        windows.to_str().unwrap().to_owned(),
        model.to_str().unwrap().to_owned(),
    );
    spikelane(&[
        "train",
        "--model",
        "snn",
        "--windows",
        &w,
        "--out",
        &m,
        "--epochs",
        "6",
        "--seed",
        "3",
        "--json",
    ]);
    (w, m)
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

#[test]
fn profile_reports_counts_energies_and_accuracy_consistently() {
    let dir = tempfile::tempdir().unwrap();
    let (w, m) = trained(dir.path());
    let out_dir = dir.path().join("report");
    let p = spikelane(&[
        "profile",
        "--model",
        &m,
        "--windows",
        &w,
        "--json",
        "--sweep",
        "--thresholds",
        "0,0.5,2",
        "--out",
        out_dir.to_str().unwrap(),
        "--per-window",
        out_dir.join("windows.csv").to_str().unwrap(),
    ]);
    // The dense executor is the trained forward pass bit for bit: same accuracy as `eval`.
    let eval = spikelane(&["eval", "--model", &m, "--windows", &w, "--json"]);
    assert_eq!(p["accuracy"]["dense"], eval["metrics"]["accuracy"]);
    assert_eq!(p["windows"], eval["metrics"]["n"]);
    assert_eq!(p["encoder"]["name"], "direct");
    let n = f(&p["windows"]);
    let ev = &p["totals"]["event"];
    assert_eq!(f(&ev["input_events"]), 60.0 * n);
    assert_eq!(f(&ev["dense_synops"]), (12.0 * 120.0 + 72.0) * n);
    assert_eq!(f(&p["totals"]["dense"]["membrane_updates"]), 288.0 * n);
    // Energies: the dense figure follows from the dense run's per-layer counts.
    let presets = p["energy"].as_array().unwrap();
    assert_eq!(presets.len(), 3);
    for e in presets {
        let (mac, upd) = (f(&e["costs"]["mac_pj"]), f(&e["costs"]["neuron_update_pj"]));
        let dense: f64 = p["layers"]
            .as_array()
            .unwrap()
            .iter()
            .map(|l| {
                f(&l["dense"]["dense_real_synops"]) * mac + f(&l["dense"]["neuron_steps"]) * upd
            })
            .sum();
        let got = f(&e["total_pj"]["dense"]);
        assert!((got - dense).abs() < 1e-6 * dense, "{got} vs {dense}");
        assert_eq!(
            f(&e["per_window_pj"]["lstm"]),
            3_217_152.0 * mac,
            "LSTM MACs × MAC cost"
        );
        let ratio = f(&e["per_window_pj"]["event"]) / f(&e["per_window_pj"]["dense"]);
        assert!((f(&e["event_over_dense"]) - ratio).abs() < 1e-12);
    }
    assert!(p["verdict"].as_array().unwrap().len() >= 5);
    // The sweep: δ = 0 sends every change, larger δ fewer events.
    let sweep = p["sweep"].as_array().unwrap();
    assert_eq!(sweep.len(), 3);
    let events: Vec<f64> = sweep
        .iter()
        .map(|s| f(&s["input_events_per_window"]))
        .collect();
    assert!(events[0] <= 60.0 && events[1] < events[0] && events[2] < events[1]);
    assert!(sweep.iter().any(|s| s["pareto"] == true));
    for file in [
        "profile.json",
        "profile.md",
        "energy-cmos45-fp32.svg",
        "layers-loihi.svg",
        "sweep.json",
        "sweep-events.svg",
        "sweep-energy.svg",
    ] {
        let path = out_dir.join(file);
        assert!(std::fs::metadata(&path).unwrap().len() > 100, "{file}");
    }
    let rows = std::fs::read_to_string(out_dir.join("windows.csv")).unwrap();
    assert_eq!(rows.lines().count() as f64, n + 1.0);
    let events: f64 = rows
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(5).unwrap().parse::<f64>().unwrap())
        .sum();
    assert_eq!(events, f(&ev["events"]));
    let md = std::fs::read_to_string(out_dir.join("profile.md")).unwrap();
    assert!(md.contains("## Verdict"));
}

#[test]
fn spike_encoders_report_counts_and_only_measured_accuracy() {
    let dir = tempfile::tempdir().unwrap();
    let (w, m) = trained(dir.path());
    let rate = spikelane(&[
        "profile",
        "--model",
        &m,
        "--windows",
        &w,
        "--encoder",
        "rate",
        "--energy",
        "loihi",
        "--json",
    ]);
    assert_eq!(rate["encoder"]["input_kind"], "spike");
    assert_eq!(rate["encoder"]["inputs"], 5 * 2 * 4);
    assert!(rate["accuracy"]["event"].is_number());
    let t = &rate["totals"]["event"];
    assert_eq!(
        t["effective_macs"],
        rate["layers"][1]["event"]["effective_macs"]
    );
    assert!(f(&t["effective_acs"]) > 0.0);
    assert_eq!(rate["energy"].as_array().unwrap().len(), 1);

    let latency = spikelane(&[
        "profile",
        "--model",
        &m,
        "--windows",
        &w,
        "--encoder",
        "latency",
        "--substeps",
        "4",
        "--json",
    ]);
    assert!(latency["accuracy"]["event"].is_null());
    assert!(latency["accuracy"]["dense"].is_null());
    assert_eq!(latency["encoder"]["steps_per_window"], 48);
    assert_eq!(latency["encoder"]["fits_trained_model"], false);

    let population = spikelane(&[
        "profile",
        "--model",
        &m,
        "--windows",
        &w,
        "--encoder",
        "population",
        "--json",
    ]);
    assert_eq!(population["encoder"]["inputs"], 5 * 9);
    assert!(population["accuracy"]["event"].is_number());

    let bad = Command::new(env!("CARGO_BIN_EXE_spikelane"))
        .args([
            "profile",
            "--model",
            &m,
            "--windows",
            &w,
            "--energy",
            "nope",
        ])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("unknown energy preset"));
}
