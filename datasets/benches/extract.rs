//! Whole extraction pipeline on the real NGSIM US-101 file (both passes: lane inference, then
//! reading, features, lane changes, windows, vehicle split; not the CSV writing), reported in
//! rows per second. Skipped with a message when `../shared/data/ngsim-us101/us101-0750.csv` is
//! absent.
//!
//! Two measurements: `wall` (criterion's default clock) and `cpu`, the thread's own CPU time
//! from `/proc/thread-self/schedstat` (nanoseconds on the CPU), which is what "rows per second
//! on one core" means on a machine shared with other jobs, where wall time also counts the
//! time the thread waited for a core. `cpu` falls back to wall time where schedstat is absent.
//!
//! `cargo bench -p spikelane-datasets --bench extract -- --warm-up-time 1 --measurement-time 3`

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use spikelane_datasets::extract::{ExtractConfig, extract_ngsim};
use std::hint::black_box;
use std::path::PathBuf;
use std::time::{Duration, Instant};

fn us101() -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/data/ngsim-us101/us101-0750.csv");
    p.exists().then_some(p)
}

/// Nanoseconds this thread has spent on a CPU, if the kernel reports it.
fn thread_cpu_ns() -> Option<u64> {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

fn bench(c: &mut Criterion) {
    let Some(path) = us101() else {
        eprintln!(
            "skipping the extract benchmark: ../shared/data/ngsim-us101/us101-0750.csv not found"
        );
        return;
    };
    let cfg = ExtractConfig::default();
    let inputs = vec![path];
    let rows = extract_ngsim(&inputs, &cfg)
        .expect("US-101 extracts")
        .stats
        .read
        .rows;
    let mut g = c.benchmark_group("extract_us101");
    g.throughput(Throughput::Elements(rows));
    g.sample_size(10);
    g.bench_function("wall", |b| {
        b.iter(|| {
            black_box(
                extract_ngsim(black_box(&inputs), &cfg)
                    .unwrap()
                    .windows
                    .len(),
            )
        })
    });
    g.bench_function("cpu", |b| {
        b.iter_custom(|iters| {
            let wall = Instant::now();
            let cpu = thread_cpu_ns();
            for _ in 0..iters {
                black_box(
                    extract_ngsim(black_box(&inputs), &cfg)
                        .unwrap()
                        .windows
                        .len(),
                );
            }
            match (cpu, thread_cpu_ns()) {
                (Some(a), Some(b)) => Duration::from_nanos(b - a),
                _ => wall.elapsed(),
            }
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
