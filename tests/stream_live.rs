//! `spikelane stream --stdin` is live: alone in its test binary, so that no other test shares
//! the machine while it measures.

use spikelane_models::model_file::Provenance;
use spikelane_models::{ModelFile, Normalisation, Snn, SnnConfig};
use std::io::{BufRead, Write};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// With the producer's end held open and pausing after every line, each state line's update
/// comes out at once: p99 of line in → update out ≤ 1 ms, with one worker and with two. The
/// machine is shared: the best of three runs of 600 lines counts (a run's p99 can hold the
/// scheduler's pauses for other processes, which are not the stream's).
#[test]
fn a_state_line_in_gives_its_update_out_within_a_millisecond() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("model.ron");
    let snn = Snn::new(SnnConfig::default(), 3);
    ModelFile::new(
        &snn,
        Normalisation::identity(),
        0.1,
        Provenance::untrained("test", 3),
    )
    .save(&model)
    .unwrap();
    let line = |f: i64| {
        format!("{{\"frame\": {f}, \"vehicle\": \"a\", \"features\": [0.1, 30, 0, 0.1, 0]}}\n")
    };
    for threads in ["1", "2"] {
        let best = (0..3)
            .map(|_| p99_micros(&model, threads, &line))
            .min()
            .unwrap();
        assert!(best <= 1_000, "--threads {threads}: p99 {best} us");
    }
}

/// One run of 600 lines: p99 of line in → update out (µs).
fn p99_micros(model: &std::path::Path, threads: &str, line: &dyn Fn(i64) -> String) -> u128 {
    let mut child = Command::new(env!("CARGO_BIN_EXE_spikelane"))
        .args(["stream", "--stdin", "--threads", threads, "--model"])
        .arg(model)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let mut stdout = std::io::BufReader::new(child.stdout.take().unwrap());
    for f in 0..11 {
        stdin.write_all(line(f).as_bytes()).unwrap();
    }
    let mut got = String::new();
    let mut micros = Vec::new();
    for f in 11..611 {
        if f == 300 {
            // A long pause of the producer changes nothing.
            std::thread::sleep(Duration::from_millis(300));
        }
        let sent = Instant::now();
        stdin.write_all(line(f).as_bytes()).unwrap();
        stdin.flush().unwrap();
        got.clear();
        stdout.read_line(&mut got).unwrap();
        micros.push(sent.elapsed().as_micros());
        let u: serde_json::Value = serde_json::from_str(&got).unwrap();
        assert_eq!(u["frame"], f);
    }
    drop(stdin);
    assert!(child.wait().unwrap().success());
    micros.sort_unstable();
    let q = |p: usize| micros[micros.len() * p / 100];
    eprintln!(
        "--threads {threads}: line in -> update out p50 {} us, p99 {} us, max {} us",
        q(50),
        q(99),
        micros[micros.len() - 1]
    );
    q(99)
}
