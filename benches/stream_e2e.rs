//! `spikelane stream --stdin` end to end, as a process: `cargo bench --bench stream_e2e`
//! (`-- throughput` or `-- memory` for one part).
//!
//! - **throughput**: 1,000 vehicles × 1,000 frames of JSON lines (made here, in a file) on
//!   stdin, the update lines to `/dev/null`; `--threads 1` and `--threads 2`, five runs each,
//!   wall-clock updates/s (min, median, max) and the streamer's p99 update latency under that
//!   load (from `--summary`).
//! - **memory**: 100,000 vehicles × 30 frames and × 300 frames piped in by a thread; the peak
//!   resident memory (`VmHWM`) the stream reports, which must not grow with the length.

use spikelane_models::model_file::Provenance;
use spikelane_models::{ModelFile, Normalisation, Snn, SnnConfig};
use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Instant;

/// One state line of vehicle `v` at `frame`.
fn line(out: &mut Vec<u8>, v: u32, frame: u32) {
    let phase = f64::from(v) * 0.1 + f64::from(frame) * 0.05;
    let mut f = ryu::Buffer::new();
    out.extend_from_slice(b"{\"frame\":");
    out.extend_from_slice(itoa::Buffer::new().format(frame).as_bytes());
    out.extend_from_slice(b",\"vehicle\":");
    out.extend_from_slice(itoa::Buffer::new().format(v).as_bytes());
    out.extend_from_slice(b",\"features\":[");
    let features = [
        0.8 * phase.sin(),
        25.0 + 3.0 * phase.cos(),
        0.3 * phase.sin(),
        0.4 * phase.cos(),
        -0.2 * phase.sin(),
    ];
    for (i, x) in features.iter().enumerate() {
        if i > 0 {
            out.push(b',');
        }
        out.extend_from_slice(f.format(((x * 1e3).round() / 1e3) as f32).as_bytes());
    }
    out.extend_from_slice(b"]}\n");
}

/// `frames` frames of `vehicles` vehicles, frame by frame, to `w`.
fn write_states(w: &mut dyn Write, vehicles: u32, frames: u32) -> std::io::Result<()> {
    let mut buf = Vec::with_capacity(1 << 20);
    for frame in 0..frames {
        for v in 0..vehicles {
            line(&mut buf, v, frame);
            if buf.len() > 1 << 20 {
                w.write_all(&buf)?;
                buf.clear();
            }
        }
    }
    w.write_all(&buf)
}

/// Runs the stream on `stdin`; (wall seconds, the summary).
fn stream(model: &Path, threads: usize, stdin: Stdio, summary: &Path) -> (f64, serde_json::Value) {
    let started = Instant::now();
    let status = Command::new(env!("CARGO_BIN_EXE_spikelane"))
        .args(["stream", "--stdin", "--model"])
        .arg(model)
        .args(["--threads", &threads.to_string(), "--summary"])
        .arg(summary)
        .stdin(stdin)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .expect("run spikelane");
    let seconds = started.elapsed().as_secs_f64();
    assert!(status.success(), "spikelane stream failed");
    let text = std::fs::read_to_string(summary).expect("the summary");
    (seconds, serde_json::from_str(&text).expect("summary JSON"))
}

fn throughput(dir: &Path, model: &Path) {
    let input = dir.join("states.jsonl");
    let mut file = std::io::BufWriter::new(std::fs::File::create(&input).unwrap());
    write_states(&mut file, 1_000, 1_000).unwrap();
    file.flush().unwrap();
    drop(file);
    let mut medians = Vec::new();
    for threads in [1, 2] {
        let mut rates = Vec::new();
        let mut p99 = Vec::new();
        for _ in 0..6 {
            let stdin = std::fs::File::open(&input).unwrap();
            let (seconds, s) = stream(model, threads, stdin.into(), &dir.join("s.json"));
            rates.push(s["counts"]["updates"].as_f64().unwrap() / seconds);
            p99.push(s["latency"]["p99_ns"].as_u64().unwrap());
        }
        // The first run warms the page cache.
        rates.remove(0);
        p99.remove(0);
        rates.sort_by(f64::total_cmp);
        p99.sort_unstable();
        println!(
            "threads {threads}: {:.3} M updates/s (min {:.3}, max {:.3}), stdin -> stdout; update \
             latency p99 {} ns (median of runs)",
            rates[2] / 1e6,
            rates[0] / 1e6,
            rates[4] / 1e6,
            p99[2]
        );
        medians.push(rates[2]);
    }
    println!("2 threads / 1 thread: {:.2}x", medians[1] / medians[0]);
}

fn memory(dir: &Path, model: &Path) {
    let mut peaks = Vec::new();
    for frames in [30, 300] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_spikelane"))
            .args(["stream", "--stdin", "--model"])
            .arg(model)
            .arg("--summary")
            .arg(dir.join("m.json"))
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("run spikelane");
        let mut stdin = child.stdin.take().unwrap();
        write_states(&mut stdin, 100_000, frames).unwrap();
        drop(stdin);
        assert!(child.wait().unwrap().success());
        let text = std::fs::read_to_string(dir.join("m.json")).unwrap();
        let s: serde_json::Value = serde_json::from_str(&text).unwrap();
        let peak = s["peak_rss_bytes"].as_u64().unwrap();
        println!(
            "100,000 vehicles x {frames} frames: {} updates, peak RSS {:.1} MB",
            s["counts"]["updates"],
            peak as f64 / 1e6
        );
        peaks.push(peak as f64);
    }
    println!("peak RSS 300 / 30 frames: {:.3}", peaks[1] / peaks[0]);
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let want = |part: &str| {
        !args.iter().any(|a| a == "throughput" || a == "memory") || args.iter().any(|a| a == part)
    };
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("model.ron");
    let norm = Normalisation {
        mean: [0.0, 25.0, 0.0, 0.0, 0.0],
        std: [0.5, 3.0, 0.3, 0.3, 0.2],
    };
    let snn = Snn::new(SnnConfig::default(), 42);
    ModelFile::new(
        &snn,
        norm,
        0.1,
        Provenance::untrained("stream_e2e bench", 42),
    )
    .save(&model)
    .unwrap();
    if want("throughput") {
        throughput(dir.path(), &model);
    }
    if want("memory") {
        memory(dir.path(), &model);
    }
}
