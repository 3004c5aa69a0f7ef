//! `spikelane stream` end to end: a replayed US-101 recording with ground truth and a plot, and
//! JSON lines with malformed lines (skipped and counted, or fatal with `--strict`).

use spikelane_datasets::extract::ExtractMeta;
use spikelane_datasets::{ExtractConfig, extract_ngsim};
use spikelane_models::model_file::Provenance;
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
        windows_file: "us101-slice".into(),
        windows_rows: x.windows.len(),
        extract_meta,
        ..Provenance::untrained("test", 3)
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

/// The summary (with `--json`, stdout's last line) of a run that must have succeeded.
fn summary_of(out: &std::process::Output) -> serde_json::Value {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let stdout = std::str::from_utf8(&out.stdout).unwrap();
    let last: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    last["summary"].clone()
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
    // `--out` holds the updates; the summary is stdout's last (and only) line.
    let updates: Vec<serde_json::Value> = std::fs::read_to_string(&out)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(run.stdout.iter().filter(|&&b| b == b'\n').count(), 1);
    let s = &summary_of(&run);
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
    // Per update (arrival to probabilities), not since the stream started.
    let p50 = s["latency"]["p50_ns"].as_u64().unwrap();
    assert!(p50 > 0 && p50 < 1_000_000, "{p50} ns");
    let u = &updates[0];
    let p: Vec<f64> = serde_json::from_value(u["p"].clone()).unwrap();
    assert_eq!(p.len(), 3);
    assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-5);
    assert!(["keep", "left", "right"].contains(&u["label"].as_str().unwrap()));
    let svg = std::fs::read_to_string(&svg).unwrap();
    assert!(svg.contains("<svg") && svg.contains("t_c"));
}

/// `--realtime` paces a replay at the recording's frame rate and changes nothing else: a 3-second
/// synthetic recording takes at least its 3 s and gives the same updates as at full speed, and
/// prints them as it goes (the first long before the end).
#[test]
fn realtime_replay_is_paced_and_gives_the_same_updates() {
    use std::io::BufRead;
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
        let mut cmd = spikelane();
        cmd.args(["stream", "--model"])
            .arg(&model)
            .args(["--format", "highd", "--input"])
            .arg(data.join("01_tracks.csv"))
            .stdout(Stdio::piped());
        if realtime {
            cmd.arg("--realtime");
        }
        let started = std::time::Instant::now();
        let mut child = cmd.spawn().unwrap();
        let mut updates = Vec::new();
        let mut first = None;
        for line in std::io::BufReader::new(child.stdout.take().unwrap()).lines() {
            first.get_or_insert_with(|| started.elapsed().as_secs_f64());
            updates.push(serde_json::from_str::<serde_json::Value>(&line.unwrap()).unwrap());
        }
        assert!(child.wait().unwrap().success());
        (
            updates,
            first.unwrap_or(f64::NAN),
            started.elapsed().as_secs_f64(),
        )
    };
    let (fast, _, _) = run(false);
    let (paced, first, seconds) = run(true);
    assert!(!fast.is_empty());
    assert_eq!(fast, paced);
    // 75 frames at 25 Hz: the last frame is due 74/25 = 2.96 s after the first.
    assert!(
        seconds >= 2.96,
        "a realtime replay of 3 s took {seconds:.2} s"
    );
    assert!(
        first < seconds - 1.0,
        "the first update came at {first:.2} s of {seconds:.2} s"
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
    let s = &summary_of(&run(&list));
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

fn run_stdin(model: &Path, extra: &[&str], input: &[u8]) -> (bool, String, String) {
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
    child.stdin.take().unwrap().write_all(input).unwrap();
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
    let (ok, stdout, stderr) = run_stdin(&model, &[], input.as_bytes());
    assert!(ok, "{stderr}");
    assert!(stderr.contains("line 6"), "{stderr}");
    let last: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    let s = &last["summary"];
    assert_eq!(s["malformed_lines"], 1);
    assert_eq!(s["counts"]["out_of_order"], 1);
    assert_eq!(s["counts"]["updates"], 4, "frames 11..=14");
    assert_eq!(stdout.lines().count(), 5);

    let (ok, _, stderr) = run_stdin(&model, &["--strict"], input.as_bytes());
    assert!(!ok);
    assert!(
        stderr.contains("line 6") && stderr.contains("has 2 values"),
        "{stderr}"
    );
}

/// The lines the fuzzer found: a byte that is not UTF-8, frames and times far out of range.
/// Each is skipped and reported with its number; the updates before and after are all there,
/// no vehicle is evicted, and the messages carry no colour codes (stderr is a pipe).
#[test]
fn bad_bytes_and_out_of_range_frames_are_skipped_and_nothing_is_lost() {
    let dir = tempfile::tempdir().unwrap();
    let model = write_model(dir.path());
    let state = |f: i64| {
        format!("{{\"frame\": {f}, \"vehicle\": \"a\", \"features\": [0.1, 30, 0, 0.2, 0]}}\n")
    };
    let mut input: Vec<u8> = (0..8).flat_map(|f| state(f).into_bytes()).collect();
    input.extend_from_slice(b"{\"frame\": 8, \"vehicle\": \"\xff\"}\n");
    for bad in [
        r#"{"frame": 9223372036854775807, "vehicle": 1, "features": [0,30,0,0,0]}"#,
        r#"{"t": 1e18, "vehicle": 1, "features": [0,30,0,0,0]}"#,
        r#"{"frame": 1152921504606846976, "vehicle": "a", "features": [0,30,0,0,0]}"#,
    ] {
        input.extend_from_slice(bad.as_bytes());
        input.push(b'\n');
    }
    input.extend((8..15).flat_map(|f| state(f).into_bytes()));
    let (ok, stdout, stderr) = run_stdin(&model, &[], &input);
    assert!(ok, "{stderr}");
    for want in [
        "line 9: not UTF-8",
        "line 10: field `frame` is 9223372036854775807, expected a frame from 0 to 2147483647",
        "line 11: field `t` is 1000000000000000000, expected seconds",
        "line 12: field `frame` is 1152921504606846976",
    ] {
        assert!(stderr.contains(want), "missing {want:?} in {stderr}");
    }
    assert!(!stderr.contains('\x1b'), "colour codes: {stderr:?}");
    let last: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    let s = &last["summary"];
    assert_eq!(s["malformed_lines"], 4);
    assert_eq!(s["counts"]["states"], 15);
    assert_eq!(s["counts"]["evicted"], 0);
    assert_eq!(s["counts"]["gaps"], 0);
    assert_eq!(
        s["counts"]["updates"], 4,
        "frames 11..=14, as without the bad lines"
    );
}

/// Two lines give no update (a vehicle needs 12 steps first): the stream says so.
#[test]
fn a_stream_without_updates_says_what_a_vehicle_needs() {
    let dir = tempfile::tempdir().unwrap();
    let model = write_model(dir.path());
    let input = concat!(
        r#"{"frame": 120, "vehicle": "31", "features": [0.1, 30, 0, 0.2, 0]}"#,
        "\n",
        r#"{"t": 12.1, "vehicle": 31, "lat": 1.9, "lane": 1, "lane_centre": 1.85, "vx": 30.2, "ax": 0.1}"#,
        "\n"
    );
    let (ok, stdout, stderr) = run_stdin(&model, &[], input.as_bytes());
    assert!(ok, "{stderr}");
    assert_eq!(stdout.lines().count(), 1, "only the summary");
    assert!(
        stderr.contains("no update: a vehicle gives its first update once it has 12 model steps of warm states (1.2 s"),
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
    let gt = &summary_of(&out)["ground_truth"];
    assert_eq!(gt["horizon_s"], 0.0);
    assert_eq!(
        gt["lane_changes"].as_u64().unwrap() as usize,
        x.lane_changes.len()
    );
}

/// A state line of vehicle `v` at `frame` (warm features).
fn state_line(v: &str, frame: i64) -> String {
    let dy = 0.3 * (frame as f64 * 0.2).sin();
    format!("{{\"frame\": {frame}, \"vehicle\": \"{v}\", \"features\": [{dy}, 30, 0, 0.1, 0]}}\n")
}

/// `spikelane stream --stdin` with its stdin and stdout piped (stdin held open by the test).
fn spawn_stdin(model: &Path, extra: &[&str]) -> std::process::Child {
    spikelane()
        .args(["stream", "--model"])
        .arg(model)
        .arg("--stdin")
        .args(extra)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// SIGINT and SIGTERM: every update computed is written, the summary printed (the last stdout
/// line with `--json`, a short one on stderr) and the exit status is 130 / 143.
#[test]
fn a_signal_stops_the_stream_with_everything_written() {
    use std::io::{BufRead, Read};
    let dir = tempfile::tempdir().unwrap();
    let model = write_model(dir.path());
    for (signal, code) in [("INT", 130), ("TERM", 143)] {
        let mut child = spawn_stdin(&model, &["--json"]);
        let mut stdin = child.stdin.take().unwrap();
        let mut stdout = std::io::BufReader::new(child.stdout.take().unwrap());
        for f in 0..40 {
            stdin.write_all(state_line("a", f).as_bytes()).unwrap();
            stdin.write_all(state_line("b", f).as_bytes()).unwrap();
        }
        stdin.flush().unwrap();
        // 2 vehicles × 29 updates (frames 11..=39), read before the signal: computed.
        let mut line = String::new();
        for _ in 0..58 {
            line.clear();
            stdout.read_line(&mut line).unwrap();
        }
        let status = Command::new("kill")
            .arg(format!("-{signal}"))
            .arg(child.id().to_string())
            .status()
            .unwrap();
        assert!(status.success());
        let mut rest = String::new();
        stdout.read_to_string(&mut rest).unwrap();
        let mut stderr = String::new();
        child
            .stderr
            .take()
            .unwrap()
            .read_to_string(&mut stderr)
            .unwrap();
        let exit = child.wait().unwrap();
        assert_eq!(exit.code(), Some(code), "SIG{signal}: {stderr}");
        let summary: serde_json::Value = serde_json::from_str(rest.trim_end()).unwrap();
        let s = &summary["summary"];
        assert_eq!(s["interrupted_by"], format!("SIG{signal}"));
        assert_eq!(s["counts"]["updates"], 58);
        assert!(stderr.contains("58 updates of 2 vehicles"), "{stderr}");
        assert!(stderr.lines().count() < 10, "{stderr}");
        drop(stdin);
    }
}

/// `--out` is a stream: a FIFO and `/dev/null` are written through and stay what they are, a
/// regular file is appended to, a symlink is followed and kept.
#[test]
fn out_writes_through_fifos_devices_and_links() {
    use std::os::unix::fs::FileTypeExt;
    let dir = tempfile::tempdir().unwrap();
    let model = write_model(dir.path());
    let input: String = (0..20).map(|f| state_line("a", f)).collect();
    let run = |out: &Path| {
        let (ok, stdout, stderr) =
            run_stdin(&model, &["--out", out.to_str().unwrap()], input.as_bytes());
        assert!(ok, "{stderr}");
        // The summary is stdout's only line.
        assert_eq!(stdout.lines().count(), 1);
    };
    let fifo = dir.path().join("fifo");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read_to_string(fifo).unwrap())
    };
    run(&fifo);
    assert_eq!(reader.join().unwrap().lines().count(), 9);
    assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo());

    run(Path::new("/dev/null"));
    assert!(
        std::fs::metadata("/dev/null")
            .unwrap()
            .file_type()
            .is_char_device()
    );

    let file = dir.path().join("updates.jsonl");
    let link = dir.path().join("link.jsonl");
    std::os::unix::fs::symlink(&file, &link).unwrap();
    run(&file);
    run(&link);
    assert!(std::fs::symlink_metadata(&link).unwrap().is_symlink());
    assert_eq!(std::fs::read_to_string(&file).unwrap().lines().count(), 18);
}

/// `--threads N` gives the lines of one thread, in the same order, whatever N: vehicles are
/// sharded by id, each vehicle's order is kept, and the writer merges by input line. Bad lines
/// and a `--strict` stop are the same too.
#[test]
fn threads_give_the_output_of_one_thread() {
    let dir = tempfile::tempdir().unwrap();
    let model = write_model(dir.path());
    let mut input = String::new();
    for f in 0..30 {
        for v in 0..7 {
            input.push_str(&state_line(&format!("v{v}"), f));
        }
        // The same vehicle as an integer id, a duplicate, and a malformed line.
        input.push_str(&format!(
            "{{\"frame\": {f}, \"vehicle\": 42, \"features\": [0.1, 30, 0, 0, 0]}}\n"
        ));
        input.push_str(&format!(
            "{{\"frame\": {f}, \"vehicle\": \"42\", \"features\": [0.1, 30, 0, 0, 0]}}\n"
        ));
        if f == 20 {
            input.push_str("{\"frame\": 20, \"vehicle\": \"v1\", \"features\": [1]}\n");
        }
    }
    let run = |extra: &[&str]| {
        let (ok, stdout, stderr) = run_stdin(&model, extra, input.as_bytes());
        let mut lines: Vec<String> = stdout.lines().map(String::from).collect();
        let summary: serde_json::Value = serde_json::from_str(&lines.pop().unwrap()).unwrap();
        (ok, lines, summary["summary"].clone(), stderr)
    };
    let (ok, one, s1, err) = run(&["--threads", "1"]);
    assert!(ok, "{err}");
    assert_eq!(
        s1["counts"]["updates"].as_u64().unwrap() as usize,
        one.len()
    );
    assert_eq!(
        (
            s1["malformed_lines"].as_u64(),
            s1["counts"]["duplicates"].as_u64()
        ),
        (Some(1), Some(30))
    );
    for threads in ["2", "3"] {
        let (ok, many, s, err) = run(&["--threads", threads]);
        assert!(ok, "{err}");
        assert_eq!(many, one, "--threads {threads}");
        assert_eq!(s["counts"]["states"], s1["counts"]["states"]);
        assert_eq!(s["malformed_lines"], 1);
    }
    // --strict: the updates of the lines before the bad one (all of frame 20), none after.
    let bad_line = input.lines().position(|l| l.ends_with("[1]}")).unwrap() + 1;
    let before = one
        .iter()
        .position(|l| l.contains("\"frame\":21,"))
        .unwrap();
    for threads in ["1", "2"] {
        let mut child = spikelane()
            .args(["stream", "--model"])
            .arg(&model)
            .args(["--stdin", "--strict", "--threads", threads])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut stdin = child.stdin.take().unwrap();
        stdin.write_all(input.as_bytes()).unwrap();
        drop(stdin);
        let o = child.wait_with_output().unwrap();
        assert!(!o.status.success());
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(stderr.contains(&format!("line {bad_line}")), "{stderr}");
        let got: Vec<&str> = std::str::from_utf8(&o.stdout).unwrap().lines().collect();
        assert_eq!(got, one[..before], "--threads {threads}");
    }
}
