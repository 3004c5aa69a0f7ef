//! End to end: `spikelane run` with a tiny configuration writes the report, the summary and the
//! figures, and every number of the report's tables is the one in `summary.json`.

use serde_json::Value;
use std::process::Command;

fn row<'a>(report: &'a str, section: &str, model: &str) -> Vec<&'a str> {
    let start = report.find(section).expect("section present");
    let line = report[start..]
        .lines()
        .find(|l| l.starts_with(&format!("| {model} |")))
        .unwrap_or_else(|| panic!("no row for {model} under {section}"));
    line.trim_matches('|').split('|').map(str::trim).collect()
}

fn f4(v: &Value) -> String {
    format!("{:.4}", v.as_f64().expect("a number"))
}

#[test]
fn tiny_run_writes_a_consistent_report() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let status = Command::new(env!("CARGO_BIN_EXE_spikelane"))
        .args([
            "run",
            "--minutes",
            "2",
            "--epochs",
            "3",
            "--lstm-epochs",
            "1",
            "--out",
        ])
        .arg(&out)
        .env("RUST_LOG", "warn")
        .status()
        .unwrap();
    assert!(status.success());
    let report = std::fs::read_to_string(out.join("REPORT.md")).unwrap();
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();

    for section in [
        "## Windows per split",
        "## Table I",
        "## Honest metrics",
        "## Figures",
    ] {
        assert!(report.contains(section), "missing {section}");
    }
    let figures = summary["figures"].as_array().unwrap();
    assert!(figures.len() >= 5);
    for f in figures {
        let name = f.as_str().unwrap();
        let svg = std::fs::read_to_string(out.join(name)).unwrap();
        assert!(svg.starts_with("<svg"), "{name} is not an SVG");
        assert!(report.contains(&format!("]({name})")), "{name} not linked");
    }

    let models = summary["models"].as_array().unwrap();
    let kinds: Vec<&str> = models.iter().map(|m| m["kind"].as_str().unwrap()).collect();
    assert_eq!(kinds, ["snn", "esn", "lstm"]);
    let params: Vec<u64> = models
        .iter()
        .map(|m| m["n_params"].as_u64().unwrap())
        .collect();
    assert_eq!(params, [219, 1503, 269_059]);
    for m in models {
        let kind = m["kind"].as_str().unwrap();
        let t1 = row(&report, "## Table I", kind);
        assert_eq!(t1[1], m["n_params"].as_u64().unwrap().to_string());
        assert_eq!(t1[2], m["weight_bytes"].as_u64().unwrap().to_string());
        assert_eq!(t1[6], m["epochs_run"].as_u64().unwrap().to_string());
        assert_eq!(t1[8], f4(&m["test"]["accuracy"]));
        let honest = row(&report, "## Honest metrics", kind);
        assert_eq!(honest[1], m["test"]["n"].as_u64().unwrap().to_string());
        assert_eq!(honest[3], f4(&m["test"]["balanced_accuracy"]));
        assert_eq!(honest[4], f4(&m["test"]["macro_f1"]));
    }
    // The energy table of the report is the profile's, per preset.
    for preset in summary["profile"]["energy"].as_array().unwrap() {
        let name = preset["preset"].as_str().unwrap();
        assert!(
            report.contains(&format!("| {name} |")),
            "no energy row for {name}"
        );
    }
    assert!(out.join("snn.ron").exists() && out.join("profile/profile.json").exists());
    // The streaming section quotes the stream's own summary.
    let stream = &summary["stream"];
    let updates = stream["summary"]["counts"]["updates"].as_u64().unwrap();
    assert!(updates > 0);
    assert!(report.contains(&format!("{updates} updates of")));
    let figure = stream["figure"].as_str().unwrap();
    assert!(out.join(figure).exists() && out.join("stream.jsonl").exists());

    let test_rows = row(&report, "## Windows per split", "test");
    let test_windows: u64 = test_rows[1..4]
        .iter()
        .map(|v| v.parse::<u64>().unwrap())
        .sum();
    assert_eq!(test_windows, models[0]["test"]["n"].as_u64().unwrap());
    assert!(!out.read_dir().unwrap().any(|e| {
        let name = e.unwrap().file_name();
        name.to_string_lossy().starts_with(".tmp")
    }));
}
