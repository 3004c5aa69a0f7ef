//! Per-vehicle streaming updates ([`StreamNet::step`]), f32, the paper's 5-24-3 network with
//! random trained-like weights (about 16 % of hidden neuron-steps spike on these inputs; the
//! figure is printed): 1,000 vehicles updated round-robin, one step of direct encoding (5
//! `Set` events) each, windows of 12 steps.
//! `cargo bench -p spikelane-engine --bench stream_update -- --warm-up-time 1 --measurement-time 3`.
//!
//! Criterion times one step of all 1,000 vehicles (`windowed`, `continuous`); then a plain run
//! prints ns/update without timers (wall clock, and this thread's CPU time, which a loaded
//! machine does not inflate) and the latency quantiles of single updates (each timed with
//! `Instant`, whose own cost, also printed, is included). Instruction counts:
//! `examples/stream_probe.rs`.

mod stream_workload;

use criterion::{Criterion, Throughput, criterion_group};
use spikelane_engine::*;
use std::hint::black_box;
use std::time::Instant;
use stream_workload::{FEATURES, Fleet, G, TRACE, VEHICLES, inputs, thread_cpu_ns};

fn bench(c: &mut Criterion) {
    let xs = inputs();
    let mut g = c.benchmark_group("stream_update");
    g.throughput(Throughput::Elements(VEHICLES as u64));
    for mode in [StreamMode::Windowed, StreamMode::Continuous] {
        let mut fleet = Fleet::new(mode, &xs);
        let name = format!("{mode:?}_f32_1000_vehicles").to_lowercase();
        g.bench_function(name, |b| {
            b.iter(|| {
                fleet.round(&xs, |out| {
                    black_box(out.logits);
                })
            })
        });
    }
    g.finish();
}

fn report() {
    let xs = inputs();
    let timer = {
        let start = Instant::now();
        for _ in 0..100_000 {
            black_box(Instant::now());
        }
        start.elapsed().as_nanos() as f64 / 100_000.0
    };
    for mode in [StreamMode::Windowed, StreamMode::Continuous] {
        let mut fleet = Fleet::new(mode, &xs);
        let rounds = 400;
        let mut total = UpdateCounts::default();
        let (start, cpu) = (Instant::now(), thread_cpu_ns());
        for _ in 0..rounds {
            fleet.round(&xs, |out| {
                black_box(out.logits);
                total += out.counts;
            });
        }
        let ns = start.elapsed().as_nanos() as f64 / (rounds * VEHICLES) as f64;
        let cpu_ns = cpu.zip(thread_cpu_ns()).map_or(f64::NAN, |(a, b)| {
            (b - a) as f64 / (rounds * VEHICLES) as f64
        });
        let updates = (rounds * VEHICLES) as u64;
        let neuron_steps = total.membrane_updates;
        let spikes = total.events - FEATURES as u64 * updates;
        let mut lat = Vec::with_capacity(rounds * VEHICLES);
        for _ in 0..rounds {
            let row = &xs[(fleet.t % TRACE) * VEHICLES..][..VEHICLES];
            for (vehicle, x) in fleet.vehicles.iter_mut().zip(row) {
                let events: [StepEvent; FEATURES] =
                    std::array::from_fn(|f| StepEvent::set(G, f, x[f]));
                let start = Instant::now();
                let out = fleet.net.step(vehicle, &events).unwrap();
                black_box(out.logits);
                lat.push(start.elapsed().as_nanos() as u64);
            }
            fleet.t += 1;
        }
        lat.sort_unstable();
        let q = |p: f64| lat[((lat.len() - 1) as f64 * p) as usize];
        println!(
            "{mode:?}: {ns:.1} ns/update wall, {cpu_ns:.1} ns on CPU ({:.2} M updates/s on CPU); single updates p50 {} ns, p99 {} ns, max {} ns (Instant ≈ {timer:.0} ns included); {:.1} % of neuron-steps spike; per update {:.1} MACs, {:.1} membrane updates, {:.1} events",
            1e3 / cpu_ns,
            q(0.5),
            q(0.99),
            lat[lat.len() - 1],
            100.0 * spikes as f64 / neuron_steps as f64,
            total.macs as f64 / updates as f64,
            neuron_steps as f64 / updates as f64,
            total.events as f64 / updates as f64,
        );
    }
}

criterion_group!(benches, bench);

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    report();
}
