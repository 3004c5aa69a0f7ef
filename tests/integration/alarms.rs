//! Alarms: `stream` scores the same anticipation and false alarms as `eval` on the same data,
//! and its `label` is the model's policy.

use spikelane::pipeline::alarms::{self, AlarmJob, LaneChanges};
use spikelane::pipeline::stream::{StreamJob, StreamModel, StreamSource, stream};
use spikelane::pipeline::{Format, Recordings};
use spikelane::stream::signal::Stop;
use spikelane::stream::sink::LiveOut;
use spikelane_datasets::extract::ExtractMeta;
use spikelane_datasets::{ExtractConfig, Label, extract_ngsim};
use spikelane_models::alarm::{AlarmPolicy, AlarmState, Target};
use spikelane_models::dataset::Dataset;
use spikelane_models::{Classifier, Normalisation, Snn, SnnConfig};
use std::collections::HashMap;
use std::path::PathBuf;

fn fixture() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("datasets/tests/fixtures/us101-slice.csv")
}

#[test]
fn stream_scores_the_alarms_eval_scores_and_labels_by_the_policy() {
    let cfg = ExtractConfig::default();
    let path = fixture();
    let x = extract_ngsim(std::slice::from_ref(&path), &cfg).unwrap();
    let meta = ExtractMeta::new("ngsim", std::slice::from_ref(&path), &cfg, &x);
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
        "a curve that moves: {curve:?}"
    );
    assert!(curve.iter().any(|p| p.fa_per_hour.is_some_and(|f| f > 0.0)));

    let recordings = Recordings {
        format: Format::Ngsim,
        inputs: vec![path],
    };
    let dir = tempfile::tempdir().unwrap();
    let lines = dir.path().join("updates.jsonl");
    let mut out = LiveOut::new(Box::new(std::fs::File::create(&lines).unwrap()));
    let model = StreamModel {
        snn: &snn,
        norm: &norm,
        step_s: 0.1,
        policy: Some(&cal),
    };
    let source = StreamSource::Recordings {
        recordings: &recordings,
        extract: &cfg,
        scored: None,
    };
    let streamed = stream(&StreamJob::default(), model, source, &mut out, &Stop::new()).unwrap();
    drop(out);
    let online = streamed.summary.alarms.unwrap();
    assert_eq!(online.alarm_curve, offline.alarm_curve);
    assert_eq!(online.at_fa, offline.at_fa);
    assert_eq!(online.policy, offline.policy);
    assert!(online.policy.as_ref().unwrap().scored.lane_changes > 0);

    // Every update's label is the policy run over its vehicle's updates (restarted at a gap).
    let mut state: HashMap<String, (i64, AlarmState)> = HashMap::new();
    let mut alarmed = 0;
    for line in std::fs::read_to_string(&lines).unwrap().lines() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        let p: [f32; 3] = serde_json::from_value(v["p"].clone()).unwrap();
        let frame = v["frame"].as_i64().unwrap();
        let (last, s) = state
            .entry(v["vehicle"].as_str().unwrap().to_string())
            .or_insert((frame - 1, AlarmState::default()));
        if frame > *last + 1 {
            s.reset();
        }
        *last = frame;
        cal.policy.step(s, &p);
        let want = AlarmPolicy::decide(s, &p);
        assert_eq!(v["label"], want.name(), "{line}");
        alarmed += usize::from(want != Label::Keep);
    }
    assert!(alarmed > 0, "the policy raises some alarm");
}
