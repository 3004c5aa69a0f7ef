//! Criterion benchmarks for the engine's speed targets (keep runs short on a shared machine:
//! `cargo bench -p spikelane-engine --bench event_vs_dense -- --warm-up-time 1 --measurement-time 3`).
//!
//! - `paper_dense_frames`: dense f32 forward of one 12-step window of the 5-24-3 network (target < 1 µs);
//! - `paper/{dense,event}/p`: the same network, inputs changing with probability p per step
//!   (target: event ≥ 2x faster than dense at p ≤ 0.1);
//! - `paper_sparse/{dense,event}/p`: the trained-like sparse 5-24-3 network (2x is reached at p ≈ 0.01);
//! - `layer1024/{dense,event}/p`: a 1,024 x 1,024 layer (target: event ≥ 10x faster at p = 0.05);
//! - `scheduler/{active_set,calendar,priority_queue}`: the three strategies on the paper network at p = 0.1.

mod workload;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use spikelane_engine::*;
use std::hint::black_box;
use workload::{STEPS, layer, paper, paper_sparse, stimuli};

fn paper_dense_frames(c: &mut Criterion) {
    let net = paper(3);
    let mut dense = DenseExecutor::new(&net, Float).unwrap();
    let stims = stimuli(5, 1.0, 16, 5);
    let mut k = 0;
    c.bench_function("paper_dense_frames", |b| {
        b.iter(|| {
            k = (k + 1) % stims.len();
            black_box(dense.run_frames(STEPS, &stims[k].1).unwrap().logits[0])
        })
    });
}

fn sweep(c: &mut Criterion, name: &str, net: &Network, inputs: usize, probabilities: &[f64]) {
    let mut group = c.benchmark_group(name);
    let mut dense = DenseExecutor::new(net, Float).unwrap();
    let mut event = EventExecutor::new(net, Float).unwrap();
    for &p in probabilities {
        let stims = stimuli(inputs, p, 16, 9);
        let mut k = 0;
        group.bench_with_input(BenchmarkId::new("dense", p), &p, |b, _| {
            b.iter(|| {
                k = (k + 1) % stims.len();
                black_box(dense.run(&stims[k].0).unwrap().logits[0])
            })
        });
        group.bench_with_input(BenchmarkId::new("event", p), &p, |b, _| {
            b.iter(|| {
                k = (k + 1) % stims.len();
                black_box(event.run(&stims[k].0).unwrap().logits[0])
            })
        });
    }
    group.finish();
}

fn paper_sweep(c: &mut Criterion) {
    sweep(c, "paper", &paper(3), 5, &[0.0, 0.05, 0.1, 0.5, 1.0]);
    sweep(
        c,
        "paper_sparse",
        &paper_sparse(3),
        5,
        &[0.0, 0.01, 0.05, 0.1],
    );
}

fn layer_sweep(c: &mut Criterion) {
    sweep(c, "layer1024", &layer(1024, 1024, 3), 1024, &[0.05, 1.0]);
}

fn schedulers(c: &mut Criterion) {
    let net = paper(3);
    let stims = stimuli(5, 0.1, 16, 9);
    let mut group = c.benchmark_group("scheduler");
    for (name, kind) in [
        ("active_set", SchedulerKind::ActiveSet),
        ("calendar", SchedulerKind::Calendar),
        ("priority_queue", SchedulerKind::PriorityQueue),
    ] {
        let mut event = EventExecutor::with_scheduler(&net, Float, kind).unwrap();
        let mut k = 0;
        group.bench_function(name, |b| {
            b.iter(|| {
                k = (k + 1) % stims.len();
                black_box(event.run(&stims[k].0).unwrap().logits[0])
            })
        });
    }
    group.finish();
}

criterion_group!(
    benches,
    paper_dense_frames,
    paper_sweep,
    layer_sweep,
    schedulers
);
criterion_main!(benches);
