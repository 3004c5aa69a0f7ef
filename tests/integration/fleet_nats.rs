//! The NATS fleet end to end, against a real `nats-server` on a free loopback port
//! (`spikelane_fleet::NatsServer`; the test fails, saying how to install it, when the binary is
//! missing): `spikelane fleet-replay` and `spikelane stream --nats --worker K/N` processes.
//!
//! Expected updates come from the single-process stdin run (`stream --stdin --threads 1`) on
//! the same states, which shares no code with the NATS path; partitions are checked against
//! FNV-1a-64 written out here from its definition.

use spikelane_datasets::replay::{FrameOrder, ngsim_trajectories};
use spikelane_datasets::{ExtractConfig, extract_ngsim};
use spikelane_fleet::{Bus, Inbox, NatsServer};
use spikelane_models::model_file::Provenance;
use spikelane_models::{ModelFile, Normalisation, Snn, SnnConfig};
use std::collections::HashMap;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// The partitions both sides use by default.
const PARTITIONS: u64 = 256;

/// FNV-1a-64 by its published definition (offset basis, prime), independent of the code.
fn fnv1a_64(s: &str) -> u64 {
    s.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

fn partition(id: &str) -> u64 {
    fnv1a_64(id) % PARTITIONS
}

fn spikelane() -> Command {
    Command::new(env!("CARGO_BIN_EXE_spikelane"))
}

/// Held by each test while it runs: the tests here do not overlap (each runs several processes;
/// two at once on a small machine starve each other's clients).
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn server() -> NatsServer {
    NatsServer::start().unwrap_or_else(|e| panic!("the NATS tests need a nats-server: {e}"))
}

/// An untrained SNN with the US-101 fixture's normalisation.
fn write_model(dir: &Path) -> PathBuf {
    let fixture =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("datasets/tests/fixtures/us101-slice.csv");
    let x = extract_ngsim(&[fixture], &ExtractConfig::default()).unwrap();
    let norm = Normalisation::fit(&x.windows).unwrap();
    let path = dir.join("model.ron");
    ModelFile::new(
        &Snn::new(SnnConfig::default(), 5),
        norm,
        0.1,
        Provenance::untrained("test", 5),
    )
    .save(&path)
    .unwrap();
    path
}

/// The update lines of the single-process stdin run on `states` (JSON lines).
fn stdin_run(model: &Path, states: &[u8]) -> Vec<String> {
    let mut child = spikelane()
        .args(["stream", "--stdin", "--threads", "1", "--model"])
        .arg(model)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let input = states.to_vec();
    let feeder = std::thread::spawn(move || stdin.write_all(&input).unwrap());
    let out = child.wait_with_output().unwrap();
    feeder.join().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect()
}

/// A running `stream --nats` worker, its stderr collected; killed if dropped unstopped (a
/// failing test leaves no worker behind).
struct Worker {
    child: Option<Child>,
    stderr: Option<std::thread::JoinHandle<String>>,
}

impl Drop for Worker {
    fn drop(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

impl Worker {
    /// Starts worker `slot` (`K/N`) with the `extra` flags and waits until it has subscribed.
    fn start(model: &Path, url: &str, slot: &str, extra: &[&str]) -> Worker {
        let mut child = spikelane()
            .args(["stream", "--json", "--nats", url, "--worker", slot])
            .args(extra)
            .arg("--model")
            .arg(model)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let (tx, rx) = mpsc::channel();
        let err = child.stderr.take().unwrap();
        let stderr = std::thread::spawn(move || {
            let mut all = String::new();
            for line in BufReader::new(err).lines() {
                let line = line.unwrap();
                if line.contains("listening on") {
                    let _ = tx.send(());
                }
                all.push_str(&line);
                all.push('\n');
            }
            all
        });
        if rx.recv_timeout(Duration::from_secs(30)).is_err() {
            let _ = child.kill();
            let _ = child.wait();
            panic!("worker {slot} did not start:\n{}", stderr.join().unwrap());
        }
        Worker {
            child: Some(child),
            stderr: Some(stderr),
        }
    }

    /// Stops it with SIGTERM; its summary (`--json`, stdout's last line).
    fn stop(mut self) -> serde_json::Value {
        let child = self.child.take().expect("running");
        // SAFETY: kill(2) on the pid of a child this test started and has not reaped.
        unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
        let out = child.wait_with_output().unwrap();
        let stderr = self.stderr.take().expect("running").join().unwrap();
        assert_eq!(out.status.code(), Some(143), "{stderr}");
        let stdout = String::from_utf8(out.stdout).unwrap();
        let last = stdout.lines().last().unwrap_or_else(|| panic!("{stderr}"));
        serde_json::from_str::<serde_json::Value>(last).unwrap()["summary"].clone()
    }
}

/// Update lines received on `spikelane.updates`, and the state messages seen.
struct Collector {
    bus: Bus,
    inbox: Inbox,
    updates: Vec<String>,
    /// Every message received on `spikelane.states.*`: subject and payload (read afterwards,
    /// so that the collector keeps up).
    states: Vec<(String, Vec<u8>)>,
}

impl Collector {
    fn new(url: &str, watch_states: bool) -> Collector {
        // One subscription takes every state of the fleet: room for all of them.
        let bus = Bus::connect_with_capacity(url, 1 << 20).unwrap();
        let mut subjects = vec!["spikelane.updates".to_string()];
        if watch_states {
            subjects.push("spikelane.states.*".to_string());
        }
        let inbox = bus.subscribe(&subjects).unwrap();
        Collector {
            bus,
            inbox,
            updates: Vec::new(),
            states: Vec::new(),
        }
    }

    /// Receives until `n` update lines are in (at most `within`), then for `settle` more, so
    /// that a duplicate would arrive too.
    fn until(&mut self, n: usize, within: Duration, settle: Duration) {
        let start = Instant::now();
        let mut done: Option<Instant> = None;
        loop {
            if done.is_none() && self.updates.len() >= n {
                done = Some(Instant::now());
            }
            if done.is_some_and(|d| d.elapsed() >= settle) || start.elapsed() >= within {
                break;
            }
            let next = match self.bus.try_recv(&mut self.inbox).unwrap() {
                Some(m) => Some(m),
                None => self
                    .bus
                    .recv(&mut self.inbox, Duration::from_millis(20))
                    .unwrap(),
            };
            let Some(m) = next else { continue };
            let text = std::str::from_utf8(m.payload()).unwrap();
            if m.subject() == "spikelane.updates" {
                assert!(text.ends_with('\n'), "{text}");
                self.updates.extend(text.lines().map(str::to_string));
            } else {
                self.states
                    .push((m.subject().to_string(), m.payload().to_vec()));
            }
        }
        assert_eq!(
            self.bus.slow_consumer_events(),
            0,
            "the collector fell behind"
        );
    }

    /// `(subject, vehicle)` of every state received.
    fn state_vehicles(&self) -> Vec<(String, String)> {
        let mut out = Vec::new();
        for (subject, payload) in &self.states {
            for line in std::str::from_utf8(payload).unwrap().lines() {
                let v: serde_json::Value = serde_json::from_str(line).unwrap();
                out.push((subject.clone(), v["vehicle"].as_str().unwrap().to_string()));
            }
        }
        out
    }
}

/// Lines by vehicle, in their order.
fn by_vehicle(lines: &[String]) -> HashMap<String, Vec<String>> {
    let mut map: HashMap<String, Vec<String>> = HashMap::new();
    for line in lines {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        map.entry(v["vehicle"].as_str().unwrap().to_string())
            .or_default()
            .push(line.clone());
    }
    map
}

fn frame_of(line: &str) -> i64 {
    let v: serde_json::Value = serde_json::from_str(line).unwrap();
    v["frame"].as_i64().unwrap()
}

/// An NGSIM file of `vehicles` vehicles, `frames` frames each (vehicle `v` from frame
/// `v mod 40`), five 12-ft lanes, every seventh vehicle changing lane to the left.
fn write_ngsim(path: &Path, vehicles: u32, frames: u32) {
    let mut text = String::from("Vehicle_ID,Frame_ID,Local_X,Local_Y,v_Vel,v_Acc,Lane_ID\n");
    for v in 1..=vehicles {
        let lane = v % 5;
        let start = v % 40;
        let speed = 30.0 + f64::from(v % 13);
        let changes = v % 7 == 0 && lane > 0;
        for i in 0..frames {
            let t = f64::from(i) / 10.0;
            let mut x = 6.0 + 12.0 * f64::from(lane) + 0.8 * (f64::from(v) + 3.0 * t).sin();
            if changes && i >= 8 {
                x -= 12.0 * (f64::from(i - 8) / 12.0).min(1.0);
            }
            let lane_id = (x / 12.0).floor().clamp(0.0, 4.0) as u32 + 1;
            let y = 100.0 + f64::from(v) * 3.0 + speed * t;
            let acc = 0.5 * (f64::from(v) + t).cos();
            text.push_str(&format!(
                "{v},{},{x:.3},{y:.3},{speed:.2},{acc:.3},{lane_id}\n",
                start + i
            ));
        }
    }
    std::fs::write(path, text).unwrap();
}

/// 3 workers, 10,000 vehicles × 30 frames replayed by `fleet-replay` (one state per message):
/// every update of the stdin run arrives exactly once, in each vehicle's order, equal byte for
/// byte (so the probabilities bit for bit); each state went to its vehicle's partition.
#[test]
fn three_workers_give_the_stdin_runs_updates_exactly_once() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    // First, so that a missing server fails the test at once.
    let nats = server();
    let dir = tempfile::tempdir().unwrap();
    let model = write_model(dir.path());
    let recording = dir.path().join("fleet.csv");
    write_ngsim(&recording, 10_000, 30);
    // The states the replay sends (from the first warm state on), as stdin lines.
    let trajectories = ngsim_trajectories(&recording, &ExtractConfig::default()).unwrap();
    assert_eq!(trajectories.len(), 10_000);
    let mut states = Vec::new();
    for f in FrameOrder::new(&trajectories).filter(|f| f.state.warm) {
        let s = &f.state;
        let line = serde_json::json!({
            "frame": s.frame, "vehicle": f.trajectory.vehicle, "lat": s.lat, "lane": s.lane,
            "lane_centre": s.lane_centre, "vx": s.vx, "ax": s.ax, "vy": s.vy, "ay": s.ay,
        });
        states.extend_from_slice(line.to_string().as_bytes());
        states.push(b'\n');
    }
    let expected = stdin_run(&model, &states);
    assert!(expected.len() >= 70_000, "{} updates", expected.len());

    let url = nats.url();
    let workers: Vec<Worker> = (0..3)
        .map(|k| Worker::start(&model, &url, &format!("{k}/3"), &[]))
        .collect();
    let mut collector = Collector::new(&url, true);
    let replay = spikelane()
        .args([
            "fleet-replay",
            "--speed",
            "0",
            "--batch",
            "1",
            "--json",
            "--format",
            "ngsim",
        ])
        .args(["--nats", &url, "--input"])
        .arg(&recording)
        .output()
        .unwrap();
    let replay_err = String::from_utf8_lossy(&replay.stderr);
    assert!(replay.status.success(), "{replay_err}");
    let sent: serde_json::Value =
        serde_json::from_str(std::str::from_utf8(&replay.stdout).unwrap().trim()).unwrap();
    let sent = &sent["summary"];
    assert_eq!(sent["vehicles"], 10_000);
    assert_eq!(sent["messages"], sent["states"]);
    collector.until(
        expected.len(),
        Duration::from_secs(60),
        Duration::from_millis(500),
    );
    let summaries: Vec<serde_json::Value> = workers.into_iter().map(Worker::stop).collect();

    // Each state on its vehicle's partition, all of them seen.
    let sent_states = sent["states"].as_u64().unwrap() as usize;
    let seen = collector.state_vehicles();
    assert_eq!(seen.len(), sent_states);
    assert_eq!(sent_states, states.iter().filter(|&&b| b == b'\n').count());
    for (subject, id) in &seen {
        assert_eq!(subject, &format!("spikelane.states.{}", partition(id)));
    }
    // Every expected update exactly once, in order, byte for byte.
    assert_eq!(collector.updates.len(), expected.len());
    let got = by_vehicle(&collector.updates);
    let want = by_vehicle(&expected);
    assert_eq!(got.len(), want.len());
    for (vehicle, lines) in &want {
        assert_eq!(got.get(vehicle), Some(lines), "vehicle {vehicle}");
    }
    // The workers shared the work by partition, and nothing was dropped or misrouted.
    let mut states_run = 0;
    for (k, s) in summaries.iter().enumerate() {
        let n = &s["nats"];
        let owned: Vec<u64> = serde_json::from_value(n["partitions"].clone()).unwrap();
        assert!(owned.iter().all(|p| p % 3 == k as u64), "{owned:?}");
        assert_eq!(owned.len(), (k..256).step_by(3).count());
        assert_eq!(n["misrouted"], 0);
        assert_eq!(n["slow_consumer_events"], 0);
        assert_eq!(s["malformed_lines"], 0);
        let vehicles = want.keys().filter(|v| partition(v) % 3 == k as u64).count();
        assert_eq!(s["counts"]["vehicles"].as_u64().unwrap() as usize, vehicles);
        states_run += s["counts"]["states"].as_u64().unwrap() as usize;
    }
    assert_eq!(states_run, sent_states);
}

/// Worker 0 of 2 stops after frame 14 and a new `--worker 0/2` takes its partitions over; frame
/// 15 is published in between. Worker 1's vehicles lose nothing; worker 0's lose frame 15
/// (nobody subscribed) and the updates of the 11 frames after it, while the new worker rebuilds
/// each vehicle from its next 12 steps: from frame 27 on their updates are the stdin run's
/// again, bit for bit. A malformed state and a misrouted one are counted and skipped.
#[test]
fn a_worker_taking_over_rebuilds_each_vehicle_from_its_next_12_steps() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    // First, so that a missing server fails the test at once.
    let nats = server();
    let dir = tempfile::tempdir().unwrap();
    let model = write_model(dir.path());
    let line = |v: u32, f: i64| {
        let x = f64::from(v) * 0.37 + f as f64 * 0.11;
        format!(
            "{{\"frame\":{f},\"vehicle\":\"car-{v}\",\"features\":[{},{},{},{},{}]}}\n",
            0.4 * x.sin(),
            25.0 + 5.0 * x.cos(),
            0.3 * (2.0 * x).sin(),
            0.2 * (3.0 * x).cos(),
            0.1 * x.sin()
        )
    };
    let vehicles = 1_000;
    let mut all = String::new();
    for f in 0..30 {
        for v in 0..vehicles {
            all.push_str(&line(v, f));
        }
    }
    let expected = by_vehicle(&stdin_run(&model, all.as_bytes()));

    let url = nats.url();
    let mut collector = Collector::new(&url, false);
    let producer = Bus::connect(&url).unwrap();
    // One message per partition and frame: a batch of that partition's states.
    let publish = |frames: std::ops::Range<i64>| {
        for f in frames {
            let mut batches: HashMap<u64, String> = HashMap::new();
            for v in 0..vehicles {
                let id = format!("car-{v}");
                batches
                    .entry(partition(&id))
                    .or_default()
                    .push_str(&line(v, f));
            }
            for (p, batch) in batches {
                producer
                    .publish(&format!("spikelane.states.{p}"), batch.into_bytes())
                    .unwrap();
            }
        }
        producer.flush().unwrap();
    };
    let w0 = Worker::start(&model, &url, "0/2", &[]);
    let w1 = Worker::start(&model, &url, "1/2", &[]);
    // A bad line and a state of another partition, both on worker 0's partition 0.
    let stranger = (0..)
        .map(|i| format!("stranger-{i}"))
        .find(|id| partition(id) != 0)
        .unwrap();
    let misrouted = format!("{{\"frame\":3,\"vehicle\":\"{stranger}\",\"features\":[0,1,0,0,0]}}");
    producer
        .publish("spikelane.states.0", b"{not json\n".to_vec())
        .unwrap();
    producer
        .publish("spikelane.states.0", misrouted.into_bytes())
        .unwrap();
    publish(0..15);
    let count = |keep: &dyn Fn(&str, i64) -> bool| -> usize {
        expected
            .iter()
            .map(|(v, lines)| lines.iter().filter(|l| keep(v, frame_of(l))).count())
            .sum()
    };
    let before = count(&|_, f| f <= 14);
    collector.until(before, Duration::from_secs(60), Duration::from_millis(200));
    let s0 = w0.stop();
    assert_eq!(collector.updates.len(), before, "worker 0: {s0}");
    assert_eq!(s0["malformed_lines"], 1);
    assert_eq!(s0["nats"]["misrouted"], 1);
    publish(15..16);
    let w0b = Worker::start(&model, &url, "0/2", &[]);
    publish(16..30);
    let of_w0 = |v: &str| partition(v).is_multiple_of(2);
    // What arrives: every update of worker 1's vehicles; worker 0's up to frame 14 and from
    // frame 16 + 11 = 27 on (the 12th state the new worker saw).
    let keep = |v: &str, f: i64| !of_w0(v) || f <= 14 || f >= 27;
    let total = count(&keep);
    collector.until(total, Duration::from_secs(60), Duration::from_millis(500));
    let (s0b, s1) = (w0b.stop(), w1.stop());
    assert_eq!(collector.updates.len(), total);
    let got = by_vehicle(&collector.updates);
    let mut taken_over = 0;
    for (v, lines) in &expected {
        let want: Vec<&String> = lines.iter().filter(|l| keep(v, frame_of(l))).collect();
        let have: Vec<&String> = got.get(v).map(|l| l.iter().collect()).unwrap_or_default();
        assert_eq!(have, want, "vehicle {v}");
        taken_over += usize::from(of_w0(v));
    }
    assert!(taken_over > 400 && taken_over < 600, "{taken_over}");
    // The new worker saw frames 16-29 of worker 0's vehicles, all of them new to it.
    assert_eq!(
        s0b["counts"]["vehicles"].as_u64().unwrap() as usize,
        taken_over
    );
    assert_eq!(
        s0b["counts"]["states"].as_u64().unwrap() as usize,
        taken_over * 14
    );
    assert_eq!(
        s1["counts"]["states"].as_u64().unwrap() as usize,
        (1000 - taken_over) * 30
    );
}

/// `fleet-replay` with its default batches, one worker (`--worker 0/1`) and one partition
/// (so that a frame's states share messages): the updates of a recording are those of
/// `stream --format F --input` on it, vehicle by vehicle, byte for byte. The US-101 fixture
/// (NGSIM, 10 Hz) and a minute of a synthetic highD recording (25 Hz: steps between frames, so
/// the lateral position is interpolated against each frame's lane, which publishing `dy` alone
/// would get wrong at a lane crossing; the worker runs at `--frame-rate 25`).
#[test]
fn batched_fleet_replay_gives_the_local_replays_updates() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    // First, so that a missing server fails the test at once.
    let nats = server();
    let dir = tempfile::tempdir().unwrap();
    let model = write_model(dir.path());
    let synth = dir.path().join("synth");
    let made = spikelane()
        .args(["synth", "--minutes", "1", "--out"])
        .arg(&synth)
        .output()
        .unwrap();
    assert!(made.status.success());
    let fixture =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("datasets/tests/fixtures/us101-slice.csv");
    for (format, input, rate) in [
        ("ngsim", fixture, "10"),
        ("highd", synth.join("01_tracks.csv"), "25"),
    ] {
        let local = spikelane()
            .args(["stream", "--format", format, "--model"])
            .arg(&model)
            .arg("--input")
            .arg(&input)
            .output()
            .unwrap();
        assert!(local.status.success());
        let expected: Vec<String> = String::from_utf8(local.stdout)
            .unwrap()
            .lines()
            .map(str::to_string)
            .collect();
        assert!(expected.len() > 1000, "{format}: {}", expected.len());
        let url = nats.url();
        let one = ["--partition-count", "1"];
        let w = Worker::start(
            &model,
            &url,
            "0/1",
            &[&one[..], &["--frame-rate", rate]].concat(),
        );
        let mut collector = Collector::new(&url, false);
        let replay = spikelane()
            .args(["fleet-replay", "--speed", "0", "--json", "--format", format])
            .args(one)
            .args(["--nats", &url, "--input"])
            .arg(&input)
            .output()
            .unwrap();
        assert!(replay.status.success());
        let sent: serde_json::Value =
            serde_json::from_str(std::str::from_utf8(&replay.stdout).unwrap().trim()).unwrap();
        let (states, messages) = (&sent["summary"]["states"], &sent["summary"]["messages"]);
        assert!(messages.as_u64() < states.as_u64(), "{sent}");
        collector.until(
            expected.len(),
            Duration::from_secs(60),
            Duration::from_millis(300),
        );
        let s = w.stop();
        assert_eq!(&s["counts"]["states"], states);
        assert_eq!(collector.updates.len(), expected.len(), "{format}");
        let (got, want) = (by_vehicle(&collector.updates), by_vehicle(&expected));
        assert_eq!(got.len(), want.len(), "{format}");
        for (vehicle, lines) in &want {
            let have = got.get(vehicle).map_or(&[][..], Vec::as_slice);
            let first = lines.iter().zip(have).position(|(a, b)| a != b);
            assert!(
                have.len() == lines.len() && first.is_none(),
                "{format} vehicle {vehicle}: {} updates, {} expected; first difference: {:?}",
                have.len(),
                lines.len(),
                first.map(|i| (&have[i], &lines[i]))
            );
        }
    }
}

/// `--speed 100` paces the replay at 100 × real time: the fixture's 1,469 frames at 10 Hz take
/// at least 1.468 s (the last frame is due 1,468 frames after the first).
#[test]
fn fleet_replay_is_paced_by_speed() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let nats = server();
    let fixture =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("datasets/tests/fixtures/us101-slice.csv");
    let started = Instant::now();
    let replay = spikelane()
        .args([
            "fleet-replay",
            "--speed",
            "100",
            "--json",
            "--format",
            "ngsim",
        ])
        .args(["--nats", &nats.url(), "--input"])
        .arg(&fixture)
        .output()
        .unwrap();
    let wall = started.elapsed().as_secs_f64();
    assert!(replay.status.success());
    let sent: serde_json::Value =
        serde_json::from_str(std::str::from_utf8(&replay.stdout).unwrap().trim()).unwrap();
    assert_eq!(sent["summary"]["frames"], 1469);
    let seconds = sent["summary"]["seconds"].as_f64().unwrap();
    assert!(
        seconds >= 1.468 && wall >= seconds,
        "{seconds} s, {wall} s wall"
    );
}

/// A worker whose server has gone stops on SIGTERM all the same, with its summary.
#[test]
fn a_worker_stops_when_its_server_is_gone() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let nats = server();
    let dir = tempfile::tempdir().unwrap();
    let model = write_model(dir.path());
    let w = Worker::start(&model, &nats.url(), "0/1", &[]);
    drop(nats);
    std::thread::sleep(Duration::from_millis(200));
    let started = Instant::now();
    let s = w.stop();
    assert_eq!(s["interrupted_by"], "SIGTERM");
    assert!(
        started.elapsed() < Duration::from_secs(8),
        "{:?}",
        started.elapsed()
    );
}

/// The NATS flags need `--nats` (and it needs a share); a bad share or an absent server is a
/// clear error. No server needed.
#[test]
fn nats_flags_are_checked() {
    let dir = tempfile::tempdir().unwrap();
    let model = write_model(dir.path());
    let cases: [(&[&str], &str); 6] = [
        (&["--stdin", "--worker", "0/2"], "cannot be used with"),
        (
            &["--stdin", "--partition-count", "8"],
            "cannot be used with",
        ),
        (
            &["--nats", "nats://127.0.0.1:1"],
            "--worker K/N or --partitions",
        ),
        (
            &["--nats", "nats://127.0.0.1:1", "--worker", "2/2"],
            "0 <= K < N",
        ),
        (
            &["--nats", "nats://127.0.0.1:1", "--partitions", "0-300"],
            "not a range within 0-255",
        ),
        (
            &["--nats", "nats://127.0.0.1:1", "--worker", "0/1"],
            "cannot connect to NATS at nats://127.0.0.1:1",
        ),
    ];
    for (flags, want) in cases {
        let out = spikelane()
            .args(["stream", "--model"])
            .arg(&model)
            .args(flags)
            .stdin(Stdio::null())
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{flags:?}");
        assert!(stderr.contains(want), "{flags:?}: {stderr}");
    }
}
