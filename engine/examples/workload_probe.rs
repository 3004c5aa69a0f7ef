//! Runs one benchmark workload many times in a tight loop, for instruction counting and CPU
//! time on a shared machine:
//!
//! ```text
//! cargo build --release -p spikelane-engine --example workload_probe
//! valgrind --tool=callgrind --collect-atstart=no --toggle-collect='*measure*' \
//!     target/release/examples/workload_probe paper event 0.1 2000
//! ```
//!
//! Arguments: network (`paper`, `sparse`, `layer1024`), executor (`dense`, `frames`, `event`),
//! input-change probability, runs. Prints the thread CPU time per run (from
//! `/proc/thread-self/schedstat`, nanoseconds on CPU, unaffected by time spent descheduled) and
//! the spike rate of the workload.

#[path = "../benches/workload.rs"]
mod workload;

use spikelane_engine::*;
use std::hint::black_box;
use workload::{STEPS, layer, paper, paper_sparse, stimuli};

/// Nanoseconds this thread has spent on a CPU (first field of `/proc/thread-self/schedstat`).
fn thread_cpu_ns() -> Option<u64> {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

#[inline(never)]
fn measure(runs: usize, mut run: impl FnMut(usize) -> f32) -> f32 {
    let mut sum = 0.0;
    for k in 0..runs {
        sum += run(k);
    }
    sum
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let [_, net_name, executor, p, runs] = args.as_slice() else {
        return Err(
            "usage: workload_probe paper|sparse|layer1024 dense|frames|event p runs".into(),
        );
    };
    let (p, runs): (f64, usize) = (p.parse()?, runs.parse()?);
    let (net, inputs) = match net_name.as_str() {
        "paper" => (paper(3), 5),
        "sparse" => (paper_sparse(3), 5),
        "layer1024" => (layer(1024, 1024, 3), 1024),
        other => return Err(format!("unknown network {other}").into()),
    };
    let stims = stimuli(inputs, p, 16, 9);
    let mut dense = DenseExecutor::new(&net, Float)?;
    let mut event = EventExecutor::new(&net, Float)?;
    let neurons = net.populations()[0].size as f64;
    let spikes: u64 = stims
        .iter()
        .map(|s| dense.run(&s.0).map(|r| r.counts.populations[0].spikes))
        .sum::<Result<u64, _>>()?;
    let mut updates = 0;
    for s in &stims {
        updates += event.run(&s.0)?.counts.populations[0].membrane_updates;
    }
    let start = thread_cpu_ns();
    let sum = match executor.as_str() {
        "dense" => measure(runs, |k| {
            dense
                .run(&stims[k % stims.len()].0)
                .map_or(0.0, |r| r.logits[0])
        }),
        "frames" => measure(runs, |k| {
            dense
                .run_frames(STEPS, &stims[k % stims.len()].1)
                .map_or(0.0, |r| r.logits[0])
        }),
        "event" => measure(runs, |k| {
            event
                .run(&stims[k % stims.len()].0)
                .map_or(0.0, |r| r.logits[0])
        }),
        other => return Err(format!("unknown executor {other}").into()),
    };
    black_box(sum);
    if let (Some(a), Some(b)) = (start, thread_cpu_ns()) {
        println!(
            "{net_name} {executor} p={p}: {:.3} us CPU per run, spike rate {:.3}, event membrane updates per neuron-step {:.3}",
            (b - a) as f64 / runs.max(1) as f64 / 1e3,
            spikes as f64 / (stims.len() as f64 * neurons * f64::from(STEPS)),
            updates as f64 / (stims.len() as f64 * neurons * f64::from(STEPS))
        );
    }
    Ok(())
}
