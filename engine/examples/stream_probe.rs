//! Runs the streaming workload of `benches/stream_update.rs` (1,000 vehicles round-robin, the
//! paper's network, f32) for instruction counting and CPU time on a shared machine:
//!
//! ```text
//! cargo build --release -p spikelane-engine --example stream_probe
//! valgrind --tool=callgrind --collect-atstart=no --toggle-collect='*measure*' \
//!     target/release/examples/stream_probe windowed 20
//! ```
//!
//! Arguments: mode (`windowed`, `continuous`), rounds (each one step of every vehicle, after a
//! primed window). Instructions per update = callgrind's total / (rounds · 1,000). Prints the
//! thread CPU time per update and the share of hidden neuron-steps that spike.

#[path = "../benches/stream_workload.rs"]
mod stream_workload;

use spikelane_engine::{StreamMode, UpdateCounts};
use std::hint::black_box;
use stream_workload::{FEATURES, Fleet, VEHICLES, inputs, thread_cpu_ns};

#[inline(never)]
fn measure(fleet: &mut Fleet, xs: &[[f32; FEATURES]], rounds: usize) -> (f32, UpdateCounts) {
    let (mut sum, mut total) = (0.0, UpdateCounts::default());
    for _ in 0..rounds {
        fleet.round(xs, |out| {
            sum += out.logits.map_or(0.0, |z| z[0]);
            total += out.counts;
        });
    }
    (sum, total)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mode = match args.get(1).map(String::as_str) {
        Some("continuous") => StreamMode::Continuous,
        _ => StreamMode::Windowed,
    };
    let rounds: usize = args.get(2).and_then(|r| r.parse().ok()).unwrap_or(1_000);
    let xs = inputs();
    let mut fleet = Fleet::new(mode, &xs);
    let before = thread_cpu_ns();
    let (sum, total) = measure(&mut fleet, &xs, rounds);
    let after = thread_cpu_ns();
    black_box(sum);
    let updates = (rounds * VEHICLES) as f64;
    let spikes = total.events as f64 - FEATURES as f64 * updates;
    let activity = 100.0 * spikes / total.membrane_updates as f64;
    if let (Some(a), Some(b)) = (before, after) {
        let ns = (b - a) as f64 / updates;
        println!("{mode:?}: {ns:.1} ns on CPU per update; {activity:.1} % of neuron-steps spike");
    }
}
