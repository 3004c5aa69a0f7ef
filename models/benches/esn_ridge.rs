//! ESN costs, one thread: the closed-form ridge fit on a US-101-sized training set (reservoir
//! states + Gram accumulation + Cholesky solve), the reservoir states alone, and one gradient
//! step of the readout on a batch of 128 (what the shared trainer pays per batch), with the
//! reservoir run on the batch and with its states memoised by `Esn::cache_states`.
//!
//! `spikelane extract --format ngsim` on the US-101 file (horizon 3 s, vehicle split 0.7/0.15/0.15,
//! seed 42) gives 83,200 labelled windows, 58,465 of them in the training split; the fit is
//! measured on that many random normalised windows (the reservoir's cost does not depend on the
//! values). Override with `ESN_BENCH_WINDOWS=N`. `*_cpu` variants report this thread's CPU time (see `common`).

mod common;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spikelane_models::{Batch, Classifier, Esn, EsnConfig};
use std::hint::black_box;

fn windows(n: usize) -> (Vec<f32>, Vec<u8>) {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let x = (0..n * 60)
        .map(|_| rng.random_range(-1.7..1.7f32))
        .collect();
    let y = (0..n).map(|_| rng.random_range(0..3u8)).collect();
    (x, y)
}

fn bench(c: &mut Criterion) {
    let n: usize = std::env::var("ESN_BENCH_WINDOWS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(58_465);
    let (x, y) = windows(n);
    let cfg = EsnConfig::default();
    let mut esn = Esn::new(&cfg).unwrap();

    let mut group = c.benchmark_group(format!("esn_n500_{n}_windows"));
    group.sample_size(10);
    group.throughput(Throughput::Elements(n as u64));
    group.bench_function("ridge_fit", |b| {
        b.iter(|| esn.fit_ridge(&x, &y, None, cfg.ridge_lambda).unwrap())
    });
    group.bench_function("ridge_fit_cpu", |b| {
        b.iter_custom(|iters| {
            common::cpu_time(iters, || {
                esn.fit_ridge(&x, &y, None, cfg.ridge_lambda).unwrap()
            })
        })
    });
    group.bench_function("reservoir_states", |b| {
        b.iter(|| black_box(esn.features(&x)))
    });
    group.finish();

    let mut group = c.benchmark_group("esn_n500_batch128");
    group.throughput(Throughput::Elements(128));
    let mut grad = vec![0.0f32; esn.n_params()];
    let batch = Batch {
        x: &x[..128 * 60],
        y: &y[..128],
        weight: None,
    };
    group.bench_function("loss_grad", |b| {
        b.iter(|| black_box(esn.loss_grad(&batch, &mut grad)))
    });
    esn.cache_states(&x[..128 * 60]);
    group.bench_function("loss_grad_cached", |b| {
        b.iter(|| black_box(esn.loss_grad(&batch, &mut grad)))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
