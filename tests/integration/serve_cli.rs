//! `spikelane serve` end to end: the feed's update events are, byte for byte and in order, the
//! records `spikelane stream` writes for the same replay (run separately, without a server);
//! its frames place the vehicles; its last figures agree with the stream's summary; SIGINT
//! stops the server, ending the open feed.

use spikelane_datasets::{ExtractConfig, extract_ngsim};
use spikelane_models::model_file::Provenance;
use spikelane_models::{ModelFile, Normalisation, Snn, SnnConfig};
use std::collections::HashSet;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn fixture() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("datasets/tests/fixtures/us101-slice.csv")
}

/// An untrained SNN with the fixture's normalisation.
fn write_model(dir: &Path) -> PathBuf {
    let x = extract_ngsim(&[fixture()], &ExtractConfig::default()).unwrap();
    let norm = Normalisation::fit(&x.windows).unwrap();
    let path = dir.join("model.ron");
    let snn = Snn::new(SnnConfig::default(), 5);
    ModelFile::new(&snn, norm, 0.1, Provenance::untrained("test", 5))
        .save(&path)
        .unwrap();
    path
}

/// The feed over HTTP/1.0 (no chunked encoding: the body is the event stream).
struct Sse(BufReader<TcpStream>);

impl Sse {
    fn open(addr: &str) -> Sse {
        let mut stream = TcpStream::connect(addr).unwrap();
        stream
            .set_read_timeout(Some(Duration::from_secs(60)))
            .unwrap();
        stream.write_all(b"GET /events HTTP/1.0\r\n\r\n").unwrap();
        let mut reader = BufReader::new(stream);
        let mut head = String::new();
        loop {
            let mut line = String::new();
            reader.read_line(&mut line).unwrap();
            if line.trim().is_empty() {
                break;
            }
            head.push_str(&line.to_ascii_lowercase());
        }
        assert!(
            head.contains(" 200 ") && head.contains("text/event-stream"),
            "{head}"
        );
        Sse(reader)
    }

    /// The next event's type and data; `None` at the end of the stream.
    fn next(&mut self) -> Option<(Option<String>, String)> {
        let (mut kind, mut data) = (None, None);
        loop {
            let mut line = String::new();
            if self.0.read_line(&mut line).unwrap() == 0 {
                return None;
            }
            let line = line.trim_end();
            if line.is_empty() {
                if let Some(data) = data.take() {
                    return Some((kind, data));
                }
            } else if let Some(k) = line.strip_prefix("event: ") {
                kind = Some(k.to_string());
            } else if let Some(d) = line.strip_prefix("data: ") {
                data = Some(d.to_string());
            }
        }
    }
}

/// A server process, killed if a failed test leaves it running.
struct Server(Child);

impl Drop for Server {
    fn drop(&mut self) {
        if self.0.try_wait().ok().flatten().is_none() {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}

/// `spikelane serve ARGS` started in `cwd`, its stdin piped, and its feed's address.
fn serve(args: &[&str], cwd: &Path) -> (Server, String) {
    let mut server = Server(
        Command::new(env!("CARGO_BIN_EXE_spikelane"))
            .args(["serve", "--port", "0"])
            .args(args)
            .current_dir(cwd)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let mut first = String::new();
    BufReader::new(server.0.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    let addr = first
        .trim()
        .strip_prefix("spikelane serve: http://")
        .and_then(|a| a.strip_suffix('/'))
        .unwrap_or_else(|| panic!("no URL in {first:?}"))
        .to_string();
    (server, addr)
}

/// Sends SIGINT to `server`, checks that it exits with 130 and that `feed` ends; its log.
/// The feed's reads time out after 60 s.
fn interrupt(mut server: Server, mut feed: Sse) -> String {
    let pid = i32::try_from(server.0.id()).unwrap();
    // SAFETY: kill(2) on the child this test started.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGINT) }, 0);
    let started = Instant::now();
    let status = loop {
        if let Some(status) = server.0.try_wait().unwrap() {
            break status;
        }
        assert!(started.elapsed() < Duration::from_secs(30), "no exit");
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut stderr = String::new();
    server
        .0
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut stderr)
        .unwrap();
    assert_eq!(status.code(), Some(130), "{stderr}");
    // The feed ends once what was sent is read (a read timing out fails the test).
    while feed.next().is_some() {}
    stderr
}

/// JSON lines on stdin: the feed's records are `spikelane stream --stdin`'s for the same lines.
#[test]
fn stdin_lines_give_the_streams_records() {
    let dir = tempfile::tempdir().unwrap();
    let model = write_model(dir.path());
    let mut input = String::new();
    for f in 0..40 {
        for v in ["a", "b", "c"] {
            let dy = 0.01 * f as f64;
            input.push_str(&format!(
                "{{\"frame\": {f}, \"vehicle\": \"{v}\", \"features\": [{dy}, 30, 0, 0.1, 0]}}\n"
            ));
        }
    }
    let mut reference = Command::new(env!("CARGO_BIN_EXE_spikelane"))
        .args(["stream", "--stdin", "--threads", "1", "--model"])
        .arg(&model)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    reference
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = reference.wait_with_output().unwrap();
    let lines: Vec<String> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect();
    assert_eq!(lines.len(), 3 * (40 - 11));
    let model = model.to_str().unwrap();
    let (mut server, addr) = serve(&["--stdin", "--model", model], dir.path());
    let mut feed = Sse::open(&addr);
    let mut stdin = server.0.stdin.take().unwrap();
    stdin.write_all(input.as_bytes()).unwrap();
    drop(stdin);
    let mut records = Vec::new();
    loop {
        match feed.next().expect("the feed ends only after `end`") {
            (None, data) => records.push(data),
            (Some(kind), data) if kind == "end" => {
                let end: serde_json::Value = serde_json::from_str(&data).unwrap();
                assert_eq!(end["counts"]["updates"], lines.len());
                break;
            }
            (Some(kind), _) => assert!(["stats", "dropped"].contains(&kind.as_str()), "{kind}"),
        }
    }
    assert!(
        records == lines,
        "the feed's records differ from the stream's"
    );
    interrupt(server, feed);
}

#[test]
fn the_feed_carries_the_streams_records_and_sigint_stops_the_server() {
    let dir = tempfile::tempdir().unwrap();
    let model = write_model(dir.path());
    let reference = Command::new(env!("CARGO_BIN_EXE_spikelane"))
        .args(["stream", "--json", "--model"])
        .arg(&model)
        .args(["--format", "ngsim", "--input"])
        .arg(fixture())
        .output()
        .unwrap();
    assert!(reference.status.success());
    let mut lines: Vec<String> = String::from_utf8(reference.stdout)
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect();
    let summary: serde_json::Value = serde_json::from_str(&lines.pop().unwrap()).unwrap();
    let summary = &summary["summary"];

    let fixture = fixture();
    let (model, fixture) = (model.to_str().unwrap(), fixture.to_str().unwrap());
    let args = [
        "--speed", "50", "--model", model, "--format", "ngsim", "--input", fixture,
    ];
    let (server, addr) = serve(&args, dir.path());
    let mut feed = Sse::open(&addr);
    let (mut records, mut frames, mut placed) = (Vec::new(), 0, HashSet::new());
    let (mut road, mut stats, mut end) = (None, None, None);
    while end.is_none() {
        let (kind, data) = feed.next().expect("the feed ends only after `end`");
        match kind.as_deref() {
            None => records.push(data),
            Some("frame") => {
                frames += 1;
                let f: serde_json::Value = serde_json::from_str(&data).unwrap();
                for v in f["vehicles"].as_array().unwrap() {
                    assert!(v[1].as_f64().unwrap().is_finite() && v[2].as_f64().is_some());
                    placed.insert(v[0].as_str().unwrap().to_string());
                }
            }
            Some("road") => road = Some(data),
            Some("stats") => stats = Some(data),
            Some("end") => end = Some(data),
            Some("truth" | "dropped") => {}
            Some(other) => panic!("unknown event type {other}"),
        }
    }
    assert_eq!(records.len(), lines.len());
    assert!(
        records == lines,
        "the feed's records differ from the stream's"
    );
    let vehicles: HashSet<String> = records
        .iter()
        .map(|r| serde_json::from_str::<serde_json::Value>(r).unwrap()["vehicle"].to_string())
        .map(|v| v.trim_matches('"').to_string())
        .collect();
    assert!(
        frames > 100 && vehicles.is_subset(&placed),
        "{vehicles:?} {placed:?}"
    );
    let road: serde_json::Value = serde_json::from_str(&road.unwrap()).unwrap();
    assert_eq!(road["roadways"][0]["centres"].as_array().unwrap().len(), 5);
    let stats: serde_json::Value = serde_json::from_str(&stats.unwrap()).unwrap();
    let end: serde_json::Value = serde_json::from_str(&end.unwrap()).unwrap();
    assert_eq!(stats["updates"].as_u64().unwrap() as usize, lines.len());
    assert_eq!(end["counts"], summary["counts"]);
    let gt = |s: &serde_json::Value| s["ground_truth"]["false_alarms"].clone();
    assert_eq!(stats["false_alarms"], gt(summary));
    assert_eq!(gt(&end), gt(summary));
    let energy = &stats["energy_pj_per_update"];
    let want = summary["energy_pj_per_update"]["cmos45-fp32"]["mean"]
        .as_f64()
        .unwrap();
    let event = energy["event"].as_f64().unwrap();
    // The records' energies are rounded to 0.001 pJ.
    assert!((event - want).abs() < 1e-3, "{event} vs {want}");
    assert!(energy["dense"].as_f64().unwrap() > event);

    // SIGINT: the server stops, ending the open feed, with the stream's exit status.
    interrupt(server, feed);
}

/// With no source and no model, the embedded synthetic highway is replayed through the SNN
/// of `spikelane-out/snn.ron`, and the log says so: its road is two roadways of three lanes.
#[test]
fn with_no_arguments_the_synthetic_highway_is_replayed_through_the_run_s_snn() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("spikelane-out");
    std::fs::create_dir(&out).unwrap();
    let model = write_model(dir.path());
    std::fs::rename(&model, out.join("snn.ron")).unwrap();
    let (server, addr) = serve(&[], dir.path());
    let mut feed = Sse::open(&addr);
    let road = loop {
        match feed.next().unwrap() {
            (Some(kind), data) if kind == "road" => break data,
            _ => {}
        }
    };
    let road: serde_json::Value = serde_json::from_str(&road).unwrap();
    let ways = road["roadways"].as_array().unwrap();
    assert_eq!(ways.len(), 2, "{road}");
    assert!(
        ways.iter()
            .all(|w| w["centres"].as_array().unwrap().len() == 3)
    );
    let frame = loop {
        match feed.next().unwrap() {
            (Some(kind), data) if kind == "frame" => break data,
            _ => {}
        }
    };
    assert!(frame.contains("\"vehicles\":[["), "{frame}");
    let log = interrupt(server, feed);
    assert!(
        log.contains("replaying the embedded synthetic highway"),
        "{log}"
    );
    assert!(
        log.contains("streaming through the SNN of spikelane-out/snn.ron"),
        "{log}"
    );
}

/// With no model anywhere, an SNN is trained on the fly on the synthetic highway (the log
/// says so) before the server listens; its updates then come.
#[test]
fn with_no_model_an_snn_is_trained_first() {
    let dir = tempfile::tempdir().unwrap();
    let (server, addr) = serve(&[], dir.path());
    let mut feed = Sse::open(&addr);
    let update = loop {
        if let (None, data) = feed.next().unwrap() {
            break data;
        }
    };
    let u: serde_json::Value = serde_json::from_str(&update).unwrap();
    assert_eq!(u["p"].as_array().unwrap().len(), 3);
    let log = interrupt(server, feed);
    assert!(
        log.contains("no spikelane-out/snn.ron") && log.contains("training an SNN"),
        "{log}"
    );
    assert!(log.contains("training snn (219 parameters)"), "{log}");
}

/// A recording that cannot be found, or a speed that is not positive, stops `serve` before it
/// listens, with an error naming it.
#[test]
fn bad_arguments_fail_before_serving() {
    let dir = tempfile::tempdir().unwrap();
    let model = write_model(dir.path());
    for (args, want) in [
        (
            vec!["--format", "ngsim", "--input", "/nonexistent/us101.csv"],
            "cannot open recording /nonexistent/us101.csv",
        ),
        (
            vec!["--format", "highd", "--input", "/nonexistent/01"],
            "/nonexistent/01",
        ),
        (vec!["--speed", "0"], "--speed must be positive"),
        (
            vec!["--baseline", "MODEL"],
            "a baseline is an ESN or an LSTM, not an SNN",
        ),
    ] {
        let args: Vec<&str> = args
            .into_iter()
            .map(|a| {
                if a == "MODEL" {
                    model.to_str().unwrap()
                } else {
                    a
                }
            })
            .collect();
        let out = Command::new(env!("CARGO_BIN_EXE_spikelane"))
            .args(["serve", "--port", "0", "--model"])
            .arg(&model)
            .args(&args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(stderr.contains(want), "{args:?}: {stderr}");
        assert!(out.stdout.is_empty(), "{args:?} printed a URL");
    }
}

/// `--baseline`: one `baselines` event per SNN update, and on every offline window of the
/// recording the ESN's probabilities are, bit for bit, its own on that window.
#[test]
fn baseline_curves_are_the_models_own_on_the_same_windows() {
    use spikelane_models::{Classifier, Esn, EsnConfig};
    let dir = tempfile::tempdir().unwrap();
    let model = write_model(dir.path());
    let x = extract_ngsim(&[fixture()], &ExtractConfig::default()).unwrap();
    let norm = Normalisation::fit(&x.windows).unwrap();
    let mut esn = Esn::new(&EsnConfig {
        units: 40,
        ..EsnConfig::default()
    })
    .unwrap();
    let esn_path = dir.path().join("esn.ron");
    ModelFile::new(&esn, norm.clone(), 0.1, Provenance::untrained("test", 0))
        .save(&esn_path)
        .unwrap();
    let fixture = fixture();
    let (model, fixture, esn_file) = (
        model.to_str().unwrap(),
        fixture.to_str().unwrap(),
        esn_path.to_str().unwrap(),
    );
    let args = [
        "--speed",
        "50",
        "--model",
        model,
        "--baseline",
        esn_file,
        "--format",
        "ngsim",
        "--input",
        fixture,
    ];
    let (server, addr) = serve(&args, dir.path());
    let mut feed = Sse::open(&addr);
    let (mut updates, mut seen) = (0, std::collections::HashMap::new());
    loop {
        match feed.next().expect("the feed ends only after `end`") {
            (None, _) => updates += 1,
            (Some(kind), data) if kind == "baselines" => {
                let b: serde_json::Value = serde_json::from_str(&data).unwrap();
                let p: [f32; 3] = serde_json::from_value(b["esn"].clone()).unwrap();
                let key = (
                    b["vehicle"].as_str().unwrap().to_string(),
                    b["frame"].as_i64().unwrap(),
                );
                assert!(seen.insert(key, p).is_none(), "{data}");
            }
            (Some(kind), _) if kind == "end" => break,
            _ => {}
        }
    }
    interrupt(server, feed);
    assert_eq!(seen.len(), updates);
    for w in &x.windows {
        let mut input = vec![0.0; w.x.len() * w.x[0].len()];
        norm.apply(w, &mut input);
        let mut want = [0.0f32; 3];
        esn.predict_proba(&input, &mut want);
        let got = seen[&(w.vehicle.clone(), w.end_frame)];
        assert_eq!(got, want, "vehicle {} frame {}", w.vehicle, w.end_frame);
    }
}
