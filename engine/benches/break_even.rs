//! Prints event-driven vs dense run time over input-change probability and layer size, and the
//! break-even activity per size. `cargo bench -p spikelane-engine --bench break_even`
//! (`-- --quick` for a shorter sweep).

mod workload;

use spikelane_engine::*;
use std::hint::black_box;
use std::time::{Duration, Instant};
use workload::{layer, paper, paper_sparse, stimuli};

/// Fastest batch time per run over 9 batches filling about `budget` (the minimum is the
/// estimate least disturbed by other load on a shared machine).
fn time_per_run(budget: Duration, mut run: impl FnMut(usize)) -> Duration {
    let start = Instant::now();
    let mut n = 0;
    while start.elapsed() < budget / 10 {
        run(n);
        n += 1;
    }
    let batch = n.max(1);
    let mut samples = Vec::new();
    while samples.len() < 9 {
        let t = Instant::now();
        for k in 0..batch {
            run(k);
        }
        samples.push(t.elapsed() / batch as u32);
    }
    samples.into_iter().min().unwrap_or_default()
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let sizes: &[(usize, usize)] = if quick {
        &[(5, 24), (5, 0), (256, 256), (1024, 1024)]
    } else {
        &[
            (5, 24),
            (5, 0),
            (64, 256),
            (256, 256),
            (1024, 1024),
            (4096, 4096),
        ]
    };
    let probabilities = [0.0, 0.01, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0];
    let budget = Duration::from_millis(if quick { 60 } else { 150 });
    println!(
        "inputs x neurons, p(change), dense us, event us, dense/event, dense spikes/run, effective MACs event/dense"
    );
    for &(inputs, neurons) in sizes {
        // (5, 0) stands for the trained-like sparse 5-24-3 network.
        let (net, neurons, label) = match (inputs, neurons) {
            (5, 24) => (paper(7), 24, "5 x 24 random".to_string()),
            (5, 0) => (paper_sparse(7), 24, "5 x 24 sparse".to_string()),
            _ => (
                layer(inputs, neurons, 7),
                neurons,
                format!("{inputs} x {neurons}"),
            ),
        };
        let mut dense = DenseExecutor::new(&net, Float).expect("compiles");
        let mut event = EventExecutor::new(&net, Float).expect("compiles");
        let mut break_even = None;
        let mut previous: Option<(f64, f64)> = None;
        for &p in &probabilities {
            if neurons >= 4096 && !(p == 0.0 || p == 0.05 || p == 0.3 || p == 1.0) {
                continue;
            }
            let stims = stimuli(inputs, p, 16, 11);
            let d = time_per_run(budget, |k| {
                black_box(dense.run(&stims[k % stims.len()].0).expect("runs"));
            });
            let e = time_per_run(budget, |k| {
                black_box(event.run(&stims[k % stims.len()].0).expect("runs"));
            });
            let (rd, re) = (
                dense.run(&stims[0].0).expect("runs").clone(),
                event.run(&stims[0].0).expect("runs").clone(),
            );
            let ratio = d.as_secs_f64() / e.as_secs_f64();
            if ratio < 1.0 && break_even.is_none() {
                break_even = Some(match previous {
                    Some((p0, r0)) => p0 + (p - p0) * (r0 - 1.0) / (r0 - ratio),
                    None => 0.0,
                });
            }
            previous = Some((p, ratio));
            println!(
                "{label}, {p:.2}, {:.3}, {:.3}, {ratio:.2}, {}, {}/{}",
                d.as_secs_f64() * 1e6,
                e.as_secs_f64() * 1e6,
                rd.counts.populations[0].spikes,
                re.counts.projections[0].effective_macs,
                rd.counts.projections[0].effective_macs,
            );
        }
        match break_even {
            Some(p) if p > 0.0 => println!(
                "break-even {label}: event-driven is faster below p ≈ {p:.3} input changes per input and step"
            ),
            Some(_) => println!(
                "break-even {label}: event-driven is slower at every probability measured, even p = 0"
            ),
            None => {
                println!("break-even {label}: event-driven is faster at every probability measured")
            }
        }
    }
}
