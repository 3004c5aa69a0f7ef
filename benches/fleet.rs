//! The NATS fleet end to end: `cargo bench --bench fleet` (needs `nats-server`, see
//! `spikelane_fleet::NatsServer`; `-- throughput` or `-- latency` for one part).
//!
//! A real server on a loopback port, 1 or 2 `spikelane stream --nats --worker K/N` processes,
//! and in this process a producer thread publishing JSON states to the partitioned subjects
//! (`spikelane::fleet::partition`) and a collector receiving the updates on
//! `spikelane.updates`. Each state's publish time and each update's arrival are read on one
//! clock, so the latency is publish → update received, through the server twice.
//!
//! - **throughput**: 2,000 vehicles × 500 frames as fast as possible, one state per message or
//!   a batch per message (a partition's states of one frame, up to 64); updates/s from the
//!   first publish to the last update received, median of 3 runs.
//! - **latency**: 1,000 and 10,000 vehicles at 10 Hz (10,000 and 100,000 states/s, each frame
//!   published at once: in per-partition batches, or one state per message) for 5 s; p50 / p99
//!   / max of publish → update.

use hdrhistogram::Histogram;
use spikelane::fleet::partition::{DEFAULT_PARTITIONS, partition_of, subject};
use spikelane_fleet::{Bus, NatsServer};
use spikelane_models::model_file::Provenance;
use spikelane_models::{ModelFile, Normalisation, Snn, SnnConfig};
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// One state line of vehicle `v` at `frame` (features form).
fn line(out: &mut Vec<u8>, v: u32, frame: u32) {
    let phase = f64::from(v) * 0.1 + f64::from(frame) * 0.05;
    let f = [
        0.8 * phase.sin(),
        25.0 + 3.0 * phase.cos(),
        0.3 * phase.sin(),
        0.4 * phase.cos(),
        -0.2 * phase.sin(),
    ];
    out.extend_from_slice(
        format!(
            "{{\"frame\":{frame},\"vehicle\":\"{v}\",\"features\":[{:.3},{:.3},{:.3},{:.3},{:.3}]}}\n",
            f[0], f[1], f[2], f[3], f[4]
        )
        .as_bytes(),
    );
}

fn write_model(dir: &Path) -> std::path::PathBuf {
    let path = dir.join("model.ron");
    ModelFile::new(
        &Snn::new(SnnConfig::default(), 1),
        Normalisation::identity(),
        0.1,
        Provenance::untrained("bench", 1),
    )
    .save(&path)
    .unwrap();
    path
}

/// Starts worker `k` of `n` and waits until it has subscribed.
fn worker(model: &Path, url: &str, k: usize, n: usize) -> Child {
    let mut child = Command::new(env!("CARGO_BIN_EXE_spikelane"))
        .args(["stream", "--nats", url, "--worker", &format!("{k}/{n}")])
        .arg("--model")
        .arg(model)
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = BufReader::new(child.stderr.take().unwrap());
    let mut text = String::new();
    while err.read_line(&mut text).unwrap() > 0 {
        if text.contains("listening on") {
            std::thread::spawn(move || std::io::copy(&mut err, &mut std::io::sink()));
            return child;
        }
    }
    let _ = child.kill();
    let _ = child.wait();
    panic!("worker {k}/{n} did not start: {text}");
}

/// A load: `vehicles` × `frames`, `batch` states per message at most, `hz` frames per second
/// (`None`: as fast as possible).
#[derive(Clone, Copy)]
struct Load {
    vehicles: u32,
    frames: u32,
    batch: usize,
    hz: Option<f64>,
}

/// What one run measured.
struct Run {
    updates: u64,
    seconds: f64,
    latency: Histogram<u64>,
    dropped: u64,
    /// CPU seconds (user + system) of the workers, all their life, and of the server during
    /// the run.
    worker_cpu: f64,
    server_cpu: f64,
}

/// CPU seconds (user + system) process `pid` has used so far (Linux `/proc/PID/stat`).
fn cpu_seconds(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    // Fields after the command name in parentheses: state is field 3, utime 14, stime 15.
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| {
        fields
            .get(i)
            .and_then(|f| f.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    // SAFETY: sysconf has no preconditions.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64;
    (ticks(11) + ticks(12)) / hz
}

fn run(url: &str, load: Load) -> Run {
    let Load {
        vehicles,
        frames,
        batch,
        hz,
    } = load;
    let collector = Bus::connect_with_capacity(url, 1 << 22).unwrap();
    let mut inbox = collector
        .subscribe(&["spikelane.updates".to_string()])
        .unwrap();
    let expected = u64::from(vehicles) * u64::from(frames.saturating_sub(11));
    let origin = Instant::now();
    let url_p = url.to_string();
    let producer = std::thread::spawn(move || {
        let bus = Bus::connect(&url_p).unwrap();
        let count = DEFAULT_PARTITIONS;
        let subjects: Vec<String> = (0..count).map(|p| subject("spikelane.states", p)).collect();
        let home: Vec<usize> = (0..vehicles)
            .map(|v| partition_of(&v.to_string(), count) as usize)
            .collect();
        // Publish time of each frame's states, ns since `origin` (a batch: its publish).
        let mut sent = vec![0u64; (vehicles * frames) as usize];
        let mut pending: Vec<(Vec<u8>, Vec<u32>)> = vec![(Vec::new(), Vec::new()); count as usize];
        let start = Instant::now();
        for f in 0..frames {
            if let Some(hz) = hz {
                let due = Duration::from_secs_f64(f64::from(f) / hz);
                if let Some(wait) = due.checked_sub(start.elapsed()) {
                    std::thread::sleep(wait);
                }
            }
            let flush = |p: usize, pending: &mut (Vec<u8>, Vec<u32>), sent: &mut [u64]| {
                if pending.1.is_empty() {
                    return;
                }
                let now = origin.elapsed().as_nanos() as u64;
                bus.publish(&subjects[p], std::mem::take(&mut pending.0))
                    .unwrap();
                for v in pending.1.drain(..) {
                    sent[(f * vehicles + v) as usize] = now;
                }
            };
            for v in 0..vehicles {
                let p = home[v as usize];
                line(&mut pending[p].0, v, f);
                pending[p].1.push(v);
                if pending[p].1.len() >= batch {
                    flush(p, &mut pending[p], &mut sent);
                }
            }
            for (p, pend) in pending.iter_mut().enumerate() {
                flush(p, pend, &mut sent);
            }
        }
        bus.flush().unwrap();
        sent
    });
    let mut received: Vec<(u32, u32, u64)> = Vec::with_capacity(expected as usize);
    let mut last = Instant::now();
    while (received.len() as u64) < expected && last.elapsed() < Duration::from_secs(10) {
        let Some(m) = collector
            .recv(&mut inbox, Duration::from_millis(100))
            .unwrap()
        else {
            continue;
        };
        let now = origin.elapsed().as_nanos() as u64;
        last = Instant::now();
        for l in std::str::from_utf8(m.payload()).unwrap().lines() {
            let num = |key: &str| -> u32 {
                let i = l.find(key).unwrap() + key.len();
                let digits: String = l[i..].chars().take_while(char::is_ascii_digit).collect();
                digits.parse().unwrap()
            };
            received.push((num("\"vehicle\":\""), num("\"frame\":"), now));
        }
    }
    let sent = producer.join().unwrap();
    let mut latency = Histogram::<u64>::new(3).unwrap();
    let first = sent.iter().copied().filter(|&t| t > 0).min().unwrap_or(0);
    let mut end = first;
    for &(v, f, at) in &received {
        let t = sent[(f * vehicles + v) as usize];
        latency.record(at.saturating_sub(t).max(1)).unwrap();
        end = end.max(at);
    }
    Run {
        updates: received.len() as u64,
        seconds: (end - first) as f64 / 1e9,
        latency,
        dropped: expected - received.len() as u64 + collector.slow_consumer_events(),
        worker_cpu: 0.0,
        server_cpu: 0.0,
    }
}

/// Worker processes, stopped with SIGTERM when dropped (also when a run panics).
struct Workers(Vec<Child>);

impl Drop for Workers {
    fn drop(&mut self) {
        for c in &mut self.0 {
            // SAFETY: kill(2) on a child started here and not yet reaped.
            unsafe { libc::kill(c.id() as i32, libc::SIGTERM) };
            let _ = c.wait();
        }
    }
}

/// Starts `workers` workers, runs `load` through them, stops them (each run starts afresh).
fn with_workers(model: &Path, server: &NatsServer, workers: usize, load: Load) -> Run {
    let url = server.url();
    let children = Workers(
        (0..workers)
            .map(|k| worker(model, &url, k, workers))
            .collect(),
    );
    let server_before = cpu_seconds(server.pid());
    let mut r = run(&url, load);
    r.server_cpu = cpu_seconds(server.pid()) - server_before;
    r.worker_cpu = children.0.iter().map(|c| cpu_seconds(c.id())).sum();
    r
}

fn fleet(
    model: &Path,
    server: &NatsServer,
    workers: usize,
    name: &str,
    load: Load,
    repeats: usize,
) {
    let mut all: Vec<Run> = (0..repeats)
        .map(|_| with_workers(model, server, workers, load))
        .collect();
    let rate = |r: &Run| r.updates as f64 / r.seconds;
    all.sort_by(|a, b| rate(a).total_cmp(&rate(b)));
    let rates: Vec<String> = all.iter().map(|r| format!("{:.0}", rate(r))).collect();
    let m = &all[all.len() / 2];
    let l = &m.latency;
    println!(
        "{workers} worker(s), {name}: {} updates in {:.2} s, {:.0} updates/s (runs: {}); \
         publish → update p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms; lost {}; CPU per update: \
         workers {:.2} µs, server {:.2} µs",
        m.updates,
        m.seconds,
        rate(m),
        rates.join(", "),
        l.value_at_quantile(0.5) as f64 / 1e6,
        l.value_at_quantile(0.99) as f64 / 1e6,
        l.max() as f64 / 1e6,
        m.dropped,
        m.worker_cpu / m.updates as f64 * 1e6,
        m.server_cpu / m.updates as f64 * 1e6
    );
}

fn main() {
    let filter: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let wants = |part: &str| filter.is_empty() || filter.iter().any(|f| part.contains(f.as_str()));
    let dir = tempfile::tempdir().unwrap();
    let model = write_model(dir.path());
    let fast = |batch| Load {
        vehicles: 2_000,
        frames: 500,
        batch,
        hz: None,
    };
    let paced = |vehicles, batch| Load {
        vehicles,
        frames: 50,
        batch,
        hz: Some(10.0),
    };
    let server = NatsServer::start().unwrap_or_else(|e| panic!("{e}"));
    for workers in [1, 2] {
        if wants("throughput") {
            fleet(
                &model,
                &server,
                workers,
                "throughput, 1 state/message",
                fast(1),
                3,
            );
            fleet(
                &model,
                &server,
                workers,
                "throughput, batch/message",
                fast(64),
                3,
            );
        }
        if wants("latency") {
            for vehicles in [1_000, 10_000] {
                for (batch, per) in [(64, "batch"), (1, "1 state")] {
                    let name = format!("latency, {vehicles} vehicles at 10 Hz, {per}/message");
                    fleet(&model, &server, workers, &name, paced(vehicles, batch), 1);
                }
            }
        }
    }
}
