//! Alarms: `stream` scores the same anticipation and false alarms as `eval` on the same data,
//! and its `label` is the model's policy.

use spikelane::pipeline::alarms::{self, AlarmJob, LaneChanges};
use spikelane::pipeline::stream::{StreamJob, StreamModel, StreamSource, stream};
use spikelane::pipeline::synth::synthesize;
use spikelane::pipeline::{Format, Recordings};
use spikelane::stream::signal::Stop;
use spikelane::stream::sink::LiveOut;
use spikelane_datasets::extract::ExtractMeta;
use spikelane_datasets::synth::SynthConfig;
use spikelane_datasets::{ExtractConfig, Label, extract_highd, extract_ngsim};
use spikelane_models::alarm::{AlarmPolicy, AlarmState, Target};
use spikelane_models::dataset::Dataset;
use spikelane_models::{Classifier, Normalisation, Snn, SnnConfig};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

fn fixture() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("datasets/tests/fixtures/us101-slice.csv")
}

#[test]
fn stream_scores_the_alarms_eval_scores_and_labels_by_the_policy() {
    // The US-101 slice (10 Hz: one update per frame) and a synthetic highD recording (25 Hz:
    // 2.5 frames per step, so consecutive windows are 2 or 3 frames apart).
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let synth = SynthConfig {
        recordings: 1,
        minutes: 2.0,
        seed: 3,
        ..SynthConfig::default()
    };
    synthesize(&synth, &data).unwrap();
    for recordings in [
        Recordings {
            format: Format::Ngsim,
            inputs: vec![fixture()],
        },
        Recordings {
            format: Format::Highd,
            inputs: vec![data.clone()],
        },
    ] {
        stream_equals_eval(&recordings, dir.path());
    }
}

fn stream_equals_eval(recordings: &Recordings, dir: &Path) {
    let cfg = ExtractConfig::default();
    let inputs = &recordings.inputs;
    let (x, format) = match recordings.format {
        Format::Ngsim => (extract_ngsim(inputs, &cfg).unwrap(), "ngsim"),
        Format::Highd => (extract_highd(inputs, &cfg).unwrap(), "highd"),
    };
    let meta = ExtractMeta::new(format, inputs, &cfg, &x);
    let changes = LaneChanges::from_extraction(&x, &meta);
    let norm = Normalisation::fit(&x.windows).unwrap();
    let mut snn = Snn::new(SnnConfig::default(), 11);
    // What `eval` computes: every window's probabilities, scored in end-frame order.
    let ds = Dataset::select(&x.windows, &norm, |_| true);
    let mut probs = vec![0f32; ds.len() * 3];
    snn.predict_proba(&ds.x, &mut probs);
    let job = AlarmJob::default();
    let target = Target::FaPerHour(100.0);
    let cal = alarms::calibrate(&job, &changes, &x.windows, &ds, &probs, target).unwrap();
    let offline = alarms::report(&job, &changes, &x.windows, &ds, &probs, Some(&cal)).unwrap();
    let curve = &offline.alarm_curve;
    assert!(
        curve
            .iter()
            .any(|p| p.anticipated_share.is_some_and(|s| s > 0.0 && s < 1.0)),
        "{format}: a curve that moves: {curve:?}"
    );
    assert!(curve.iter().any(|p| p.fa_per_hour.is_some_and(|f| f > 0.0)));

    let lines = dir.join(format!("updates-{format}.jsonl"));
    let mut out = LiveOut::new(Box::new(std::fs::File::create(&lines).unwrap()));
    let network = snn.to_network().unwrap();
    let model = StreamModel {
        network: &network,
        norm: &norm,
        step_s: 0.1,
        integer: None,
        policy: Some(&cal),
    };
    let source = StreamSource::Recordings {
        recordings,
        extract: &cfg,
        scored: None,
        watch: None,
    };
    let streamed = stream(&StreamJob::default(), model, source, &mut out, &Stop::new()).unwrap();
    drop(out);
    let online = streamed.summary.alarms.unwrap();
    assert_eq!(online.alarm_curve, offline.alarm_curve, "{format}");
    assert_eq!(online.at_fa, offline.at_fa, "{format}");
    assert_eq!(online.policy, offline.policy, "{format}");
    assert!(online.policy.as_ref().unwrap().scored.lane_changes > 0);

    // Every update's label is the policy run over its vehicle's updates, restarted at a gap in
    // its frames (more than one step: 1 frame at 10 Hz, 3 at 25 Hz).
    let max_gap = if format == "ngsim" { 1 } else { 3 };
    let mut state: HashMap<String, (i64, AlarmState)> = HashMap::new();
    let mut alarmed = 0;
    for line in std::fs::read_to_string(&lines).unwrap().lines() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        let p: [f32; 3] = serde_json::from_value(v["p"].clone()).unwrap();
        let frame = v["frame"].as_i64().unwrap();
        let (last, s) = state
            .entry(v["vehicle"].as_str().unwrap().to_string())
            .or_insert((frame, AlarmState::default()));
        if frame > *last + max_gap {
            s.reset();
        }
        *last = frame;
        cal.policy.step(s, &p);
        let want = AlarmPolicy::decide(s, &p);
        assert_eq!(v["label"], want.name(), "{format}: {line}");
        alarmed += usize::from(want != Label::Keep);
    }
    assert!(alarmed > 0, "{format}: the policy raises some alarm");
}

fn spikelane(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_spikelane"))
        .args(args)
        .env("RUST_LOG", "warn")
        .output()
        .expect("run spikelane")
}

#[test]
fn train_calibrates_and_eval_reports_the_alarm_keys() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    let synth = SynthConfig {
        recordings: 1,
        minutes: 2.0,
        seed: 3,
        ..SynthConfig::default()
    };
    synthesize(&synth, &dir.path().join("data")).unwrap();
    let (data, w, m) = (p("data"), p("w.csv"), p("esn.ron"));
    let ok = |out: std::process::Output| {
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        out
    };
    ok(spikelane(&[
        "extract", "--format", "highd", "--input", &data, "--out", &w,
    ]));
    let train = |extra: &[&str]| {
        let mut args = vec!["train", "--model", "esn", "--ridge", "--epochs", "1"];
        args.extend(["--windows", &w, "--out", &m, "--json"]);
        args.extend(extra);
        spikelane(&args)
    };
    let out = train(&["--target-fa=-1"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--target-fa is -1"));
    let out = ok(train(&["--target-fa", "20", "--min-updates", "2"]));
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let policy = &summary["policy"];
    assert_eq!(policy["target"]["FaPerHour"], 20.0);
    assert_eq!(policy["policy"]["min_updates"], 2);
    assert!(policy["fa_per_hour"].as_f64().unwrap() <= 20.0);
    // The model file holds it; eval reports the alarm keys with it.
    assert!(std::fs::read_to_string(&m).unwrap().contains("policy:"));
    let plot = p("curve.svg");
    let out = ok(spikelane(&[
        "eval",
        "--model",
        &m,
        "--windows",
        &w,
        "--json",
        "--alarm-plot",
        &plot,
    ]));
    let e: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let curve = e["alarm_curve"].as_array().unwrap();
    assert_eq!(curve.len(), 52);
    assert_eq!(curve[51]["threshold"], 0.999);
    assert_eq!(curve[0]["threshold"], 0.02);
    let bounds: Vec<f64> = e["at_fa"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a["fa_per_hour"].as_f64().unwrap())
        .collect();
    assert_eq!(bounds, [1.0, 5.0, 10.0]);
    for a in e["at_fa"].as_array().unwrap() {
        if let Some(f) = a["achieved_fa_per_hour"].as_f64() {
            assert!(f <= a["fa_per_hour"].as_f64().unwrap());
        }
    }
    let bins: Vec<&str> = e["auc_by_ttc"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["bin"].as_str().unwrap())
        .collect();
    assert_eq!(bins, ["0-1", "1-2", "2-3", "3-5", "5+", "keep", "all"]);
    assert_eq!(
        e["auc_by_ttc"][6]["macro_auc"], e["metrics"]["macro_auc"],
        "row all is the split's macro AUC"
    );
    assert_eq!(e["policy"]["calibrated"], *policy);
    assert!(std::fs::read_to_string(&plot).unwrap().contains("<svg"));
}
