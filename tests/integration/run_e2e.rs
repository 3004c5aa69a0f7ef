//! End to end: `spikelane run` with a tiny configuration writes the report, the summary and the
//! figures, and every number of the report's tables is the one in `summary.json`.

use serde_json::Value;
use std::path::{Path, PathBuf};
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

/// `spikelane run` on 2 minutes of synthetic highway, 1 LSTM epoch and the flags `extra`, into
/// `dir/out`; the output directory and its `summary.json`.
fn tiny_run(dir: &Path, extra: &[&str]) -> (PathBuf, Value) {
    let out = dir.join("out");
    let status = Command::new(env!("CARGO_BIN_EXE_spikelane"))
        .args(["run", "--minutes", "2", "--lstm-epochs", "1"])
        .args(extra)
        .arg("--out")
        .arg(&out)
        .env("RUST_LOG", "warn")
        .status()
        .unwrap();
    assert!(status.success());
    let summary =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    (out, summary)
}

#[test]
fn tiny_run_writes_a_consistent_report() {
    let dir = tempfile::tempdir().unwrap();
    let (out, summary) = tiny_run(dir.path(), &["--epochs", "3"]);
    let report = std::fs::read_to_string(out.join("REPORT.md")).unwrap();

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
        assert_eq!(
            report.matches(&format!("]({name})")).count(),
            1,
            "{name} not linked exactly once"
        );
        if name.starts_with("roc_") {
            assert!(svg.len() <= 100_000, "{name}: {} bytes", svg.len());
        }
    }

    // The paper's sample case, one per direction: three models, the marks, a scene.
    let cases = summary["sample_cases"].as_array().unwrap();
    assert!(!cases.is_empty());
    for c in cases {
        let svg = std::fs::read_to_string(out.join(c["figure"].as_str().unwrap())).unwrap();
        for text in ["SNN", "ESN", "LSTM", "t_s − H", "t_c", "top-down scene"] {
            assert!(svg.contains(text), "{c}: no {text}");
        }
    }
    // Every model carries its alarm figures; the stream's equal the SNN's on the test split.
    let alarms = &summary["models"][0]["alarms"];
    assert_eq!(alarms["at_fa"].as_array().unwrap().len(), 3);
    assert_eq!(
        summary["stream"]["summary"]["alarms"]["at_fa"], alarms["at_fa"],
        "stream and eval score the same updates"
    );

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
    // The accuracy–energy front: every preset, seven models, the SNN's accuracy its test
    // metrics, the ANN-equivalents' not measured, a cheapest model named, its models saved.
    assert!(report.contains("## Accuracy against energy"));
    let fronts = summary["front"].as_array().unwrap();
    assert_eq!(
        fronts.len(),
        summary["profile"]["energy"].as_array().unwrap().len()
    );
    for f in fronts {
        let points = f["points"].as_array().unwrap();
        assert_eq!(points.len(), 7);
        assert_eq!(
            points[0]["balanced_accuracy"],
            models[0]["test"]["balanced_accuracy"]
        );
        assert!(
            points[3]["balanced_accuracy"].is_null() && points[4]["balanced_accuracy"].is_null()
        );
        let cheapest = f["cheapest_within_one_point"].as_str().unwrap();
        assert!(points.iter().any(|p| p["model"] == cheapest));
        assert!(points.iter().any(|p| p["pareto"] == true));
    }
    let q8 = spikelane_models::ModelFile::load(&out.join("snn-q8.ron")).unwrap();
    assert_eq!(q8.quantisation.unwrap().bits, 8);
    let sparse = spikelane_models::ModelFile::load(&out.join("snn-sparse.ron")).unwrap();
    assert_eq!(sparse.provenance.sparsity.train_delta, Some(1.0));
    // The streaming section quotes the stream's own summary.
    let stream = &summary["stream"];
    let updates = stream["summary"]["counts"]["updates"].as_u64().unwrap();
    assert!(updates > 0);
    // Written for people: 12345 is "12,345".
    let digits = updates.to_string();
    let mut grouped = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i) % 3 == 0 {
            grouped.push(',');
        }
        grouped.push(c);
    }
    assert!(
        report.contains(&format!("{grouped} updates of")),
        "{report}"
    );
    let figure = stream["figure"].as_str().unwrap();
    assert!(out.join(figure).exists() && out.join("stream.jsonl").exists());

    let test_rows = row(&report, "## Windows per split", "test");
    let test_windows: u64 = test_rows[1..4]
        .iter()
        .map(|v| v.parse::<u64>().unwrap())
        .sum();
    assert_eq!(test_windows, models[0]["test"]["n"].as_u64().unwrap());
    // The model written by `run` records its windows' extraction, as one from `train` does.
    let snn = spikelane_models::ModelFile::load(&out.join("snn.ron")).unwrap();
    let sidecar = std::fs::read_to_string(out.join("windows.csv.meta.ron")).unwrap();
    assert_eq!(snn.provenance.extract_meta, Some(sidecar));
    let counted: usize = snn.provenance.split_counts.test.iter().sum();
    assert_eq!(counted as u64, test_windows);
    assert!(!out.read_dir().unwrap().any(|e| {
        let name = e.unwrap().file_name();
        name.to_string_lossy().starts_with(".tmp")
    }));
}

/// The stream's anticipation and false alarms of a vehicle's updates (`(frame, label)` in order)
/// against its lane changes (`(direction, start_frame, cross_frame)`), written from the rules
/// of `spikelane::stream::summary` with horizon `h` and grace `g` (s) at `rate` frames per
/// second: (anticipations in s, false alarms).
fn score(
    updates: &[(i64, String)],
    changes: &[(String, i64, i64)],
    stable: u32,
    (h, g, rate): (f64, f64, f64),
) -> (Vec<Option<f64>>, u64) {
    let mut anticipation = vec![None; changes.len()];
    let (mut alarms, mut run, mut last) = (0, 0u32, None::<&str>);
    for (frame, label) in updates {
        run = if last == Some(label.as_str()) {
            run + 1
        } else {
            1
        };
        last = Some(label);
        if run < stable {
            continue;
        }
        let u = *frame as f64;
        for (i, (dir, start, cross)) in changes.iter().enumerate() {
            if dir == label
                && anticipation[i].is_none()
                && u >= *start as f64 - h * rate
                && frame < cross
            {
                anticipation[i] = Some((cross - frame) as f64 / rate);
            }
        }
        let explained = changes.iter().any(|(dir, start, cross)| {
            dir == label && u >= *start as f64 - h * rate && u <= *cross as f64 + g * rate
        });
        if run == stable && label != "keep" && !explained {
            alarms += 1;
        }
    }
    (anticipation, alarms)
}

/// `run --horizon 0` labels its windows and scores its stream with H = 0: `summary.json` says
/// so, and its anticipations and false alarms are those of H = 0 recounted from `stream.jsonl`
/// (and not those of the default H = 3 s).
#[test]
fn run_scores_the_stream_with_the_extraction_horizon() {
    let dir = tempfile::tempdir().unwrap();
    let (out, summary) = tiny_run(dir.path(), &["--epochs", "5", "--horizon", "0"]);
    assert_eq!(summary["config"]["extract"]["window"]["horizon_s"], 0.0);
    let gt = &summary["stream"]["summary"]["ground_truth"];
    assert_eq!(gt["horizon_s"], 0.0);

    let rate =
        spikelane_datasets::highd::read_recording_meta(&out.join("data/01_recordingMeta.csv"))
            .unwrap()
            .frame_rate;
    let scored: Vec<String> = std::fs::read_to_string(out.join("test_vehicles.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().to_string())
        .collect();
    let mut updates: std::collections::HashMap<String, Vec<(i64, String)>> = Default::default();
    for line in std::fs::read_to_string(out.join("stream.jsonl"))
        .unwrap()
        .lines()
    {
        let u: Value = serde_json::from_str(line).unwrap();
        let vehicle = u["vehicle"].as_str().unwrap().to_string();
        // `ground_truth` scores the most probable class (the `label` is the alarm policy's).
        let p: Vec<f64> = serde_json::from_value(u["p"].clone()).unwrap();
        let best = (0..3).fold(0, |b, c| if p[c] > p[b] { c } else { b });
        let label = ["keep", "left", "right"][best].to_string();
        updates
            .entry(vehicle)
            .or_default()
            .push((u["frame"].as_i64().unwrap(), label));
    }
    let changes = gt["per_lane_change"].as_array().unwrap();
    // Per lane change (in `per_lane_change` order) its anticipation, and the false alarms.
    let recount = |h: f64| {
        let (mut anticipation, mut alarms) = (vec![None; changes.len()], 0);
        for vehicle in &scored {
            let own: Vec<usize> = (0..changes.len())
                .filter(|&i| changes[i]["vehicle"] == *vehicle.as_str())
                .collect();
            let spans: Vec<(String, i64, i64)> = own
                .iter()
                .map(|&i| {
                    let c = &changes[i];
                    let dir = c["direction"].as_str().unwrap().to_lowercase();
                    let frame = |key: &str| c[key].as_i64().unwrap();
                    (dir, frame("start_frame"), frame("cross_frame"))
                })
                .collect();
            let (a, f) = score(&updates[vehicle], &spans, 3, (h, 1.0, rate));
            for (&i, a) in own.iter().zip(a) {
                anticipation[i] = a;
            }
            alarms += f;
        }
        (anticipation, alarms)
    };
    let (anticipation, alarms) = recount(0.0);
    assert_eq!(gt["false_alarms"].as_u64().unwrap(), alarms);
    for (c, a) in changes.iter().zip(&anticipation) {
        assert_eq!(c["anticipation_s"].as_f64(), *a, "{c}");
    }
    assert_ne!(
        recount(3.0),
        (anticipation, alarms),
        "the test cannot tell H = 0 from H = 3"
    );
}

/// `run --format ngsim` on the US-101 fixture into `out` with `--epochs EPOCHS` (the LSTM 1).
fn fixture_command(out: &Path, epochs: &str) -> Command {
    let fixture =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("datasets/tests/fixtures/us101-slice.csv");
    let mut c = Command::new(env!("CARGO_BIN_EXE_spikelane"));
    c.args(["run", "--format", "ngsim", "--input"])
        .arg(&fixture)
        .args([
            "--epochs",
            epochs,
            "--patience",
            epochs,
            "--lstm-epochs",
            "1",
            "--out",
        ])
        .arg(out)
        .env("RUST_LOG", "warn");
    c
}

/// [`fixture_command`] with one epoch and the flags `extra`: its exit status and stderr.
fn fixture_run(out: &Path, extra: &[&str]) -> (bool, String) {
    let o = fixture_command(out, "1").args(extra).output().unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stderr).into(),
    )
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// `run` replaces its own previous output whole (no file of the earlier run survives), refuses
/// a directory it did not write unless `--force`, and a killed run leaves the previous output
/// as it was; its partial directory is removed by the next run.
#[test]
fn run_replaces_its_own_output_whole_and_nothing_else() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("thesis.tex"), "mine").unwrap();
    let (ok, err) = fixture_run(&out, &[]);
    assert!(
        !ok && err.contains("give --force to replace it whole"),
        "{err}"
    );
    assert_eq!(names(&out), ["thesis.tex"]);
    let (ok, err) = fixture_run(&out, &["--force"]);
    assert!(ok, "{err}");
    assert!(!out.join("thesis.tex").exists());

    // Files of an earlier (synthetic) run in the output: the next run leaves none of them.
    std::fs::write(out.join("sample_13.svg"), "<svg/>").unwrap();
    std::fs::create_dir(out.join("data")).unwrap();
    let (ok, err) = fixture_run(&out, &[]);
    assert!(ok, "{err}");
    let written = names(&out);
    assert!(!written.contains(&"sample_13.svg".into()) && !written.contains(&"data".into()));
    assert!(written.contains(&".spikelane-run".into()) && written.contains(&"REPORT.md".into()));
    assert_eq!(
        names(dir.path()),
        ["out"],
        "no partial or old directory left"
    );

    // Killed while running: the output is untouched, the partial directory removed next time.
    let report = std::fs::read(out.join("REPORT.md")).unwrap();
    let mut child = fixture_command(&out, "100000").spawn().unwrap();
    let partial = dir.path().join(format!("out.partial-{}", child.id()));
    let started = std::time::Instant::now();
    while !partial.join("windows.csv").exists() && started.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(partial.exists());
    assert_eq!(std::fs::read(out.join("REPORT.md")).unwrap(), report);
    let (ok, err) = fixture_run(&out, &[]);
    assert!(ok, "{err}");
    assert_eq!(names(dir.path()), ["out"]);
}
