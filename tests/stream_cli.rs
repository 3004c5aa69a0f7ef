//! `spikelane stream` end to end: a replayed US-101 recording with ground truth and a plot, and
//! JSON lines with malformed lines (skipped and counted, or fatal with `--strict`).

use spikelane_datasets::extract::ExtractMeta;
use spikelane_datasets::{ExtractConfig, extract_ngsim};
use spikelane_models::model_file::{Provenance, SplitCounts};
use spikelane_models::trainer::{StopReason, TrainConfig};
use spikelane_models::{ModelFile, Normalisation, Snn, SnnConfig};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn fixture() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("datasets/tests/fixtures/us101-slice.csv")
}

fn write_model(dir: &Path) -> PathBuf {
    write_model_recording(dir, None)
}

/// An untrained SNN's model file whose provenance records `extract_meta`.
fn write_model_recording(dir: &Path, extract_meta: Option<String>) -> PathBuf {
    let x = extract_ngsim(&[fixture()], &ExtractConfig::default()).unwrap();
    let norm = Normalisation::fit(&x.windows).unwrap();
    let snn = Snn::new(SnnConfig::default(), 3);
    let provenance = Provenance {
        created_by: "test".into(),
        windows_file: "us101-slice".into(),
        windows_rows: x.windows.len(),
        windows_fnv1a64: "0".repeat(16),
        split_counts: SplitCounts::default(),
        init_seed: 3,
        train: TrainConfig::default(),
        epochs: Vec::new(),
        best_epoch: 0,
        stop: StopReason::MaxEpochs,
        training_seconds: 0.0,
        peak_rss_bytes: None,
        extract_meta,
    };
    let path = dir.join("model.ron");
    ModelFile::new(&snn, norm, 0.1, provenance)
        .save(&path)
        .unwrap();
    path
}

fn spikelane() -> Command {
    Command::new(env!("CARGO_BIN_EXE_spikelane"))
}

#[test]
fn replayed_recording_gives_updates_summary_and_plot() {
    let dir = tempfile::tempdir().unwrap();
    let model = write_model(dir.path());
    let out = dir.path().join("updates.jsonl");
    let svg = dir.path().join("v.svg");
    // A vehicle of the fixture with a lane change (hand-checked list in datasets/tests/ngsim.rs).
    let x = extract_ngsim(&[fixture()], &ExtractConfig::default()).unwrap();
    let vehicle = x.lane_changes[0].vehicle.clone();
    let run = spikelane()
        .args(["stream", "--model"])
        .arg(&model)
        .args(["--format", "ngsim", "--input"])
        .arg(fixture())
        .arg("--out")
        .arg(&out)
        .args(["--json", "--plot", &vehicle, "--plot-out"])
        .arg(&svg)
        .output()
        .unwrap();
    assert!(run.status.success());
    // `--out` holds the updates; the summary is stdout's last (and only) line.
    let updates: Vec<serde_json::Value> = std::fs::read_to_string(&out)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let stdout = String::from_utf8(run.stdout).unwrap();
    assert_eq!(stdout.lines().count(), 1, "{stdout}");
    let summary: serde_json::Value = serde_json::from_str(stdout.trim_end()).unwrap();
    let s = &summary["summary"];
    assert_eq!(
        s["counts"]["updates"].as_u64().unwrap() as usize,
        updates.len()
    );
    assert_eq!(
        s["counts"]["updates"].as_u64().unwrap(),
        x.stats.windows.candidates
    );
    let gt = &s["ground_truth"];
    assert_eq!(
        gt["lane_changes"].as_u64().unwrap() as usize,
        x.lane_changes.len()
    );
    assert!(s["latency"]["p99_ns"].as_u64().unwrap() >= s["latency"]["p50_ns"].as_u64().unwrap());
    let u = &updates[0];
    let p: Vec<f64> = serde_json::from_value(u["p"].clone()).unwrap();
    assert_eq!(p.len(), 3);
    assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-5);
    assert!(["keep", "left", "right"].contains(&u["label"].as_str().unwrap()));
    let svg = std::fs::read_to_string(&svg).unwrap();
    assert!(svg.contains("<svg") && svg.contains("t_c"));
}

/// `--realtime` paces a replay at the recording's frame rate and changes nothing else: a 3-second
/// synthetic recording takes at least its 3 s and gives the same updates as at full speed.
#[test]
fn realtime_replay_is_paced_and_gives_the_same_updates() {
    let dir = tempfile::tempdir().unwrap();
    let model = write_model(dir.path());
    let data = dir.path().join("synth");
    let status = spikelane()
        .args(["synth", "--minutes", "0.05", "--out"])
        .arg(&data)
        .status()
        .unwrap();
    assert!(status.success());
    let run = |realtime: bool| {
        let out = dir.path().join(format!("u{realtime}.jsonl"));
        let mut cmd = spikelane();
        cmd.args(["stream", "--model"])
            .arg(&model)
            .args(["--format", "highd", "--input"])
            .arg(data.join("01_tracks.csv"))
            .arg("--out")
            .arg(&out);
        if realtime {
            cmd.arg("--realtime");
        }
        let started = std::time::Instant::now();
        assert!(cmd.status().unwrap().success());
        let seconds = started.elapsed().as_secs_f64();
        let updates: Vec<serde_json::Value> = std::fs::read_to_string(&out)
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        (updates, seconds)
    };
    let (fast, _) = run(false);
    let (paced, seconds) = run(true);
    assert!(!fast.is_empty());
    assert_eq!(fast, paced);
    // 75 frames at 25 Hz: the last frame is due 74/25 = 2.96 s after the first.
    assert!(
        seconds >= 2.96,
        "a realtime replay of 3 s took {seconds:.2} s"
    );
}

/// `--score-vehicles` scores the listed vehicles only; every vehicle is still streamed.
#[test]
fn scoring_can_be_restricted_to_listed_vehicles() {
    let dir = tempfile::tempdir().unwrap();
    let model = write_model(dir.path());
    let x = extract_ngsim(&[fixture()], &ExtractConfig::default()).unwrap();
    let chosen = &x.lane_changes[0];
    let expected = x
        .lane_changes
        .iter()
        .filter(|c| c.vehicle == chosen.vehicle)
        .count();
    let list = dir.path().join("vehicles.csv");
    std::fs::write(
        &list,
        format!("vehicle,source\n{},{}\n", chosen.vehicle, chosen.source),
    )
    .unwrap();
    let run = |list: &Path| {
        spikelane()
            .args(["stream", "--model"])
            .arg(&model)
            .args(["--format", "ngsim", "--input"])
            .arg(fixture())
            .arg("--out")
            .arg(dir.path().join("u.jsonl"))
            .arg("--json")
            .arg("--score-vehicles")
            .arg(list)
            .output()
            .unwrap()
    };
    let out = run(&list);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8(out.stdout).unwrap();
    let summary: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    let s = &summary["summary"];
    assert_eq!(
        s["counts"]["updates"].as_u64().unwrap(),
        x.stats.windows.candidates
    );
    let gt = &s["ground_truth"];
    assert_eq!(gt["vehicles"].as_u64(), Some(1));
    assert_eq!(gt["lane_changes"].as_u64().unwrap() as usize, expected);
    assert!(expected < x.lane_changes.len());
    // A list without a `vehicle` column is refused, naming the file and line.
    std::fs::write(&list, "source,id\nx,1\n").unwrap();
    let out = run(&list);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("vehicles.csv") && err.contains("line 1") && err.contains("vehicle"),
        "{err}"
    );
}

fn run_stdin(model: &Path, extra: &[&str], input: &str) -> (bool, String, String) {
    let mut child = spikelane()
        .args(["stream", "--model"])
        .arg(model)
        .args(["--stdin", "--json"])
        .args(extra)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let o = child.wait_with_output().unwrap();
    (
        o.status.success(),
        String::from_utf8(o.stdout).unwrap(),
        String::from_utf8(o.stderr).unwrap(),
    )
}

#[test]
fn json_lines_skip_or_stop_on_malformed_lines() {
    let dir = tempfile::tempdir().unwrap();
    let model = write_model(dir.path());
    let mut input = String::new();
    for f in 0..15 {
        input.push_str(&format!(
            "{{\"frame\": {f}, \"vehicle\": \"a\", \"features\": [0.1, 30, 0, 0.2, 0]}}\n"
        ));
        if f == 4 {
            input.push_str("{\"frame\": 5, \"vehicle\": \"a\", \"features\": [1, 2]}\n");
            input.push_str(
                "{\"frame\": 3, \"vehicle\": \"a\", \"features\": [0.1, 30, 0, 0.2, 0]}\n",
            );
        }
    }
    let (ok, stdout, stderr) = run_stdin(&model, &[], &input);
    assert!(ok, "{stderr}");
    assert!(stderr.contains("line 6"), "{stderr}");
    let last: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    let s = &last["summary"];
    assert_eq!(s["malformed_lines"], 1);
    assert_eq!(s["counts"]["out_of_order"], 1);
    assert_eq!(s["counts"]["updates"], 4, "frames 11..=14");
    assert_eq!(stdout.lines().count(), 5);

    let (ok, _, stderr) = run_stdin(&model, &["--strict"], &input);
    assert!(!ok);
    assert!(
        stderr.contains("line 6") && stderr.contains("has 2 values"),
        "{stderr}"
    );
}

/// A model that records the extraction of its windows is streamed with it: the replay's lane
/// changes are found with that extraction's rule and scored with its horizon H, not the
/// defaults.
#[test]
fn recordings_are_scored_with_the_models_extraction() {
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = ExtractConfig::default();
    cfg.window.horizon_s = 0.0;
    cfg.window.margin_s = 3.0;
    cfg.lane_change.persist_s = 2.0;
    let x = extract_ngsim(&[fixture()], &cfg).unwrap();
    let defaults = extract_ngsim(&[fixture()], &ExtractConfig::default()).unwrap();
    assert_ne!(x.lane_changes.len(), defaults.lane_changes.len());
    let meta = ExtractMeta::new("ngsim", &[fixture()], &cfg, &x);
    let text = ron::ser::to_string_pretty(&meta, ron::ser::PrettyConfig::default()).unwrap();
    let model = write_model_recording(dir.path(), Some(text));
    let out = spikelane()
        .args(["stream", "--json", "--model"])
        .arg(&model)
        .args(["--format", "ngsim", "--input"])
        .arg(fixture())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8(out.stdout).unwrap();
    let summary: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    let gt = &summary["summary"]["ground_truth"];
    assert_eq!(gt["horizon_s"], 0.0);
    assert_eq!(
        gt["lane_changes"].as_u64().unwrap() as usize,
        x.lane_changes.len()
    );
}
