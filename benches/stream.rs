//! Streaming update speed: one thread, windowed mode (and continuous for comparison), states
//! from memory. `cargo bench --bench stream -- --warm-up-time 1 --measurement-time 3`.
//!
//! Each iteration pushes one frame of `VEHICLES` warm vehicles, each giving exactly one update
//! (the stream is primed with 12 steps first). After criterion, a plain run of 2,000 frames
//! prints the throughput and the per-update latency quantiles the streamer recorded.

use criterion::{Criterion, Throughput, criterion_group};
use spikelane::stream::{Mode, StreamConfig, Streamer};
use spikelane_datasets::features::FrameState;
use spikelane_models::{Normalisation, Snn, SnnConfig};
use std::hint::black_box;
use std::time::Instant;

const VEHICLES: u32 = 1_000;

fn state(frame: i64, id: u32) -> FrameState {
    let phase = f64::from(id) * 0.1 + frame as f64 * 0.05;
    FrameState {
        frame,
        lat: 0.8 * phase.sin(),
        lon: None,
        lane: 1,
        lane_centre: 0.0,
        vx: 25.0 + 3.0 * phase.cos(),
        ax: 0.3 * phase.sin(),
        vy: 0.4 * phase.cos(),
        ay: -0.2 * phase.sin(),
        warm: true,
    }
}

/// A streamer primed with 12 frames of every vehicle, and the precomputed states of `frames`
/// further frames.
fn setup(mode: Mode, frames: i64) -> (Streamer<u32>, Vec<FrameState>) {
    let snn = Snn::new(SnnConfig::default(), 42);
    let norm = Normalisation {
        mean: [0.0, 25.0, 0.0, 0.0, 0.0],
        std: [0.5, 3.0, 0.3, 0.3, 0.2],
    };
    let cfg = StreamConfig {
        mode,
        ..StreamConfig::new(10.0, 0.1)
    };
    let mut s = Streamer::new(&snn.to_network().unwrap(), norm, &cfg).unwrap();
    for f in 0..12 {
        for id in 0..VEHICLES {
            s.push_state(&id, &state(f, id), |_| {});
        }
    }
    let states = (12..12 + frames)
        .flat_map(|f| (0..VEHICLES).map(move |id| state(f, id)))
        .collect();
    (s, states)
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("stream_update");
    g.throughput(Throughput::Elements(u64::from(VEHICLES)));
    for mode in [Mode::Windowed, Mode::Continuous] {
        let frames = 4_000;
        let (mut s, states) = setup(mode, frames);
        let mut frame = 0usize;
        g.bench_function(format!("{mode:?}_1000_vehicles_one_frame"), |b| {
            b.iter(|| {
                let base = (frame % frames as usize) * VEHICLES as usize;
                if frame > 0 && frame.is_multiple_of(frames as usize) {
                    // Out of precomputed frames: a fresh stream (rare; not a per-update cost).
                    (s, _) = setup(mode, 0);
                }
                for (id, st) in (0..VEHICLES).zip(&states[base..base + VEHICLES as usize]) {
                    s.push_state(&id, st, |u| {
                        black_box(u.probs);
                    });
                }
                frame += 1;
            })
        });
    }
    g.finish();
}

fn latency_report() {
    for mode in [Mode::Windowed, Mode::Continuous] {
        let (mut s, states) = setup(mode, 2_000);
        let before = s.counts().updates;
        let start = Instant::now();
        for (i, st) in states.iter().enumerate() {
            s.push_state(&(i as u32 % VEHICLES), st, |u| {
                black_box(u.probs);
            });
        }
        let secs = start.elapsed().as_secs_f64();
        let updates = s.counts().updates - before;
        let l = s.latency().summary();
        println!(
            "{mode:?}: {updates} updates in {secs:.3} s = {:.2} M updates/s; latency p50 {} ns, p99 {} ns, max {} ns",
            updates as f64 / secs / 1e6,
            l.p50_ns,
            l.p99_ns,
            l.max_ns
        );
    }
}

criterion_group!(benches, bench);

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    latency_report();
}
