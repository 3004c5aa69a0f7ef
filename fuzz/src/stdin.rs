//! The `stdin` target: `spikelane stream --stdin`'s line parser and streamer on JSON lines made
//! from the real US-101 slice (three vehicles: feature lines with `frame`, raw lines with `t`
//! and numeric ids). Each line goes through [`parse_bytes`] with its number and the parsed
//! states through a [`Streamer`], as a stream worker does. A malformed line is skipped (the
//! stream goes on); its message must start with `line N:` for its own number and stay short. The
//! case's first malformed line is its refusal (`file_named: false`: stdin has no file name).
//! Every update must hold the frame of the state that produced it, a frame from 0 to
//! [`MAX_FRAME`], and finite probabilities summing to 1.

use crate::{Case, Outcome, Seed, Target, check_message, kind_of_message};
use spikelane::stream::lines::MAX_LINE_BYTES;
use spikelane::stream::source::{MAX_FRAME, StateInput, parse_bytes};
use spikelane::stream::{StreamConfig, Streamer};
use spikelane_datasets::extract::ExtractConfig;
use spikelane_datasets::replay::{FrameOrder, ngsim_trajectories};
use spikelane_models::{Normalisation, Snn, SnnConfig};

pub const STDIN: Target = Target {
    name: "stdin",
    about: "stream --stdin JSON lines: parser and streamer",
    seeds: stdin_seeds,
    run: run_stdin,
    file_named: false,
};

/// Frames per second of the lines.
const FRAME_RATE: f64 = 10.0;

fn stdin_seeds() -> Vec<Seed> {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let slice = dir.path().join("us101-slice.csv");
    std::fs::write(&slice, crate::targets::US101_SLICE).expect("writing the slice");
    let trajectories =
        ngsim_trajectories(&slice, &ExtractConfig::default()).expect("the slice replays");
    let chosen: Vec<&str> = trajectories
        .iter()
        .map(|t| t.vehicle.as_str())
        .take(3)
        .collect();
    let (mut features, mut raw) = (String::new(), String::new());
    let mut per_vehicle = std::collections::HashMap::<&str, usize>::new();
    for f in FrameOrder::new(&trajectories) {
        let v = f.trajectory.vehicle.as_str();
        let n = per_vehicle.entry(v).or_default();
        if !chosen.contains(&v) || *n >= 40 {
            continue;
        }
        *n += 1;
        let s = &f.state;
        features += &format!(
            "{{\"frame\": {}, \"vehicle\": \"{v}\", \"features\": [{}, {}, {}, {}, {}]}}\n",
            f.frame,
            s.lat - s.lane_centre,
            s.vx,
            s.ax,
            s.vy,
            s.ay
        );
        raw += &format!(
            "{{\"t\": {:.1}, \"vehicle\": {v}, \"lat\": {}, \"lane\": {}, \"lane_centre\": {}, \"vx\": {}}}\n",
            f.frame as f64 / FRAME_RATE,
            s.lat,
            s.lane,
            s.lane_centre,
            s.vx
        );
    }
    vec![
        Seed::one("us101-features", "stdin.jsonl", features.into_bytes()),
        Seed::one("us101-raw", "stdin.jsonl", raw.into_bytes()),
    ]
}

fn run_stdin(case: &Case) -> Outcome {
    let bytes = match std::fs::read(&case.files[0]) {
        Ok(b) => b,
        Err(e) => return Outcome::refused(e.to_string(), "io".into()),
    };
    let snn = Snn::new(SnnConfig::default(), 1);
    let network = snn
        .to_network()
        .expect("the default SNN runs on the engine");
    let cfg = StreamConfig::new(FRAME_RATE, 0.1);
    let mut s: Streamer<String> =
        Streamer::new(&network, Normalisation::identity(), &cfg).expect("the default SNN streams");
    let mut out = Outcome::accepted();
    for (i, line) in bytes.split(|&b| b == b'\n').enumerate() {
        let n = i as u64 + 1;
        if line.len() > MAX_LINE_BYTES {
            continue;
        }
        let state = match parse_bytes(line, n, FRAME_RATE) {
            Ok(Some(state)) => state,
            Ok(None) => continue,
            Err(e) => {
                let message = e.to_string();
                if !message.starts_with(&format!("line {n}: ")) {
                    out.problems
                        .push(format!("line {n}'s error says {message:?}"));
                }
                // The harness checks the first (the case's refusal), this loop the others.
                if out.error.is_none() {
                    out.error = Some((message.clone(), kind_of_message(&message, case)));
                } else {
                    out.problems.extend(check_message(&message, case, false));
                }
                continue;
            }
        };
        let frame = state.frame;
        let mut check = |frame_out: i64, probs: [f32; 3]| {
            let sum: f32 = probs.iter().sum();
            if frame_out != frame || !(0..=MAX_FRAME).contains(&frame_out) {
                out.problems.push(format!(
                    "line {n} (frame {frame}) gave an update at frame {frame_out}"
                ));
            }
            if !(probs.iter().all(|p| p.is_finite()) && (sum - 1.0).abs() < 1e-3) {
                out.problems
                    .push(format!("line {n} gave probabilities {probs:?}"));
            }
        };
        let vehicle = state.vehicle.as_str();
        match &state.input {
            StateInput::Features(f) => s.push_state(vehicle, f, |u| check(u.frame, u.probs)),
            StateInput::Raw(o) => s.push_observation(vehicle, o, |u| check(u.frame, u.probs)),
        }
    }
    out.problems.truncate(5);
    out
}
