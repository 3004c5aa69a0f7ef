//! End-to-end: `spikelane extract` on the US-101 fixture slice: the windows CSV, its sidecar,
//! the per-split report on stdout, and clear errors with a non-zero exit code.

use spikelane_datasets::extract::{meta_path, read_meta};
use spikelane_datasets::read_windows_csv;
use std::path::PathBuf;
use std::process::Command;

fn spikelane(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_spikelane"))
        .args(args)
        .env("RUST_LOG", "warn")
        .output()
        .expect("run spikelane")
}

fn fixture() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("datasets/tests/fixtures/us101-slice.csv")
}

#[test]
fn extract_writes_windows_sidecar_and_report() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("w.csv");
    let input = fixture();
    let o = spikelane(&[
        "extract",
        "--format",
        "ngsim",
        "--input",
        input.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--lane-centres",
        "7.3,18.7,30.0,40.9,52.0",
        "--horizon",
        "2.5",
        "--split",
        "none",
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let windows = read_windows_csv(&out).unwrap();
    let meta = read_meta(&meta_path(&out)).unwrap();
    assert_eq!(meta.config.window.horizon_s, 2.5);
    assert_eq!(meta.config.window.margin_s, 5.5);
    assert_eq!(meta.windows, windows.len());
    // `none`: everything in test, with the fixture's 5 left and 7 right lane changes.
    let test_line = stdout.lines().find(|l| l.starts_with("test")).unwrap();
    let fields: Vec<&str> = test_line.split_whitespace().collect();
    let keep = windows.iter().filter(|w| w.label.index() == 0).count();
    assert_eq!(fields[1], keep.to_string(), "{stdout}");
    assert_eq!(&fields[4..], ["5", "7"], "{stdout}");
    assert!(stdout.contains("given"), "{stdout}");
}

#[test]
fn extract_errors_are_clear_and_fail() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("w.csv");
    let o = spikelane(&[
        "extract",
        "--format",
        "ngsim",
        "--input",
        "/nonexistent/x.csv",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("/nonexistent/x.csv"), "{err}");
    assert!(!out.exists());
}

/// An extraction never overwrites what it reads: the input, or a file of its recording.
#[test]
fn extract_refuses_to_overwrite_its_input() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("same.csv");
    std::fs::copy(fixture(), &input).unwrap();
    let before = std::fs::read(&input).unwrap();
    let i = input.to_str().unwrap();
    let o = spikelane(&["extract", "--format", "ngsim", "--input", i, "--out", i]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("is also an input"), "{err}");
    assert_eq!(std::fs::read(&input).unwrap(), before);

    let highd = dir.path().join("01_tracks.csv");
    for file in ["01_tracks.csv", "01_tracksMeta.csv", "01_recordingMeta.csv"] {
        std::fs::write(dir.path().join(file), "id\n").unwrap();
    }
    let meta = dir.path().join("01_recordingMeta.csv");
    let o = spikelane(&[
        "extract",
        "--format",
        "highd",
        "--input",
        highd.to_str().unwrap(),
        "--out",
        meta.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("01_recordingMeta.csv is also an input"),
        "{err}"
    );
}

#[test]
fn extract_json_summary_has_the_documented_keys() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("w.csv");
    let input = fixture();
    let o = spikelane(&[
        "extract",
        "--format",
        "ngsim",
        "--input",
        input.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--lane-centres",
        "7.3,18.7,30.0,40.9,52.0",
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["lane_changes"], 12);
    let per_split: u64 = ["train", "val", "test"]
        .iter()
        .map(|s| {
            v["summary"][s]["windows"]
                .as_array()
                .unwrap()
                .iter()
                .map(|n| n.as_u64().unwrap())
                .sum::<u64>()
        })
        .sum();
    assert_eq!(v["windows"].as_u64().unwrap(), per_split);
    assert_eq!(v["stats"]["read"]["rows"], 3475);
}
