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
//! thread CPU time per update.

#[path = "../benches/stream_workload.rs"]
mod stream_workload;

use spikelane_engine::StreamMode;
use std::hint::black_box;
use stream_workload::{Fleet, VEHICLES, inputs, thread_cpu_ns};

#[inline(never)]
fn measure(fleet: &mut Fleet, xs: &[[f32; 5]], rounds: usize) -> f32 {
    let mut sum = 0.0;
    for _ in 0..rounds {
        fleet.round(xs, |z, _| sum += z);
    }
    sum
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
    black_box(measure(&mut fleet, &xs, rounds));
    let updates = (rounds * VEHICLES) as f64;
    if let (Some(a), Some(b)) = (before, thread_cpu_ns()) {
        println!(
            "{mode:?}: {:.1} ns on CPU per update",
            (b - a) as f64 / updates
        );
    }
}
