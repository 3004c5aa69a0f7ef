//! LSTM training cost per window: forward + backward (BPTT) on a batch of 128 normalised windows,
//! and the same plus an Adam update of all 269,059 parameters, one thread. Throughput is in
//! windows, so criterion's "time per iteration / 128" is the µs per window per epoch.
//! `*_cpu` variants report this thread's CPU time instead of wall time (see `common`), which is
//! what counts on a machine shared with other jobs.

mod common;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spikelane_models::{Batch, Classifier, Lstm, LstmConfig};
use std::hint::black_box;

const BATCH: usize = 128;

fn windows(n: usize) -> (Vec<f32>, Vec<u8>) {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let x = (0..n * 60)
        .map(|_| rng.random_range(-2.0..2.0f32))
        .collect();
    let y = (0..n).map(|_| rng.random_range(0..3u8)).collect();
    (x, y)
}

/// Adam (β1 0.9, β2 0.999, ε 1e-8), as the trainer applies it after every batch.
struct Adam {
    m: Vec<f32>,
    v: Vec<f32>,
    t: i32,
}

impl Adam {
    fn step(&mut self, params: &mut [f32], grad: &[f32], lr: f32) {
        self.t += 1;
        let (b1, b2) = (0.9f32, 0.999f32);
        let (c1, c2) = (1.0 - b1.powi(self.t), 1.0 - b2.powi(self.t));
        for (((p, g), m), v) in params
            .iter_mut()
            .zip(grad)
            .zip(&mut self.m)
            .zip(&mut self.v)
        {
            *m = b1 * *m + (1.0 - b1) * g;
            *v = b2 * *v + (1.0 - b2) * g * g;
            *p -= lr * (*m / c1) / ((*v / c2).sqrt() + 1e-8);
        }
    }
}

fn bench(c: &mut Criterion) {
    let (x, y) = windows(BATCH);
    let mut lstm: Lstm = Lstm::new(&LstmConfig::default()).unwrap();
    let mut grad = vec![0.0f32; lstm.n_params()];
    let mut group = c.benchmark_group("lstm_h256_batch128");
    group.throughput(Throughput::Elements(BATCH as u64));
    group.bench_function("forward_backward", |b| {
        b.iter(|| {
            black_box(lstm.loss_grad(
                &Batch {
                    x: &x,
                    y: &y,
                    weight: None,
                },
                &mut grad,
            ))
        })
    });
    group.bench_function("forward_backward_cpu", |b| {
        b.iter_custom(|iters| {
            common::cpu_time(iters, || {
                black_box(lstm.loss_grad(
                    &Batch {
                        x: &x,
                        y: &y,
                        weight: None,
                    },
                    &mut grad,
                ));
            })
        })
    });
    let mut adam = Adam {
        m: vec![0.0; grad.len()],
        v: vec![0.0; grad.len()],
        t: 0,
    };
    group.bench_function("forward_backward_adam", |b| {
        b.iter(|| {
            let loss = lstm.loss_grad(
                &Batch {
                    x: &x,
                    y: &y,
                    weight: None,
                },
                &mut grad,
            );
            adam.step(lstm.params_mut(), &grad, 1e-4);
            black_box(loss)
        })
    });
    group.bench_function("forward_backward_adam_cpu", |b| {
        b.iter_custom(|iters| {
            common::cpu_time(iters, || {
                let loss = lstm.loss_grad(
                    &Batch {
                        x: &x,
                        y: &y,
                        weight: None,
                    },
                    &mut grad,
                );
                adam.step(lstm.params_mut(), &grad, 1e-4);
                black_box(loss);
            })
        })
    });
    let mut probs = vec![0.0f32; BATCH * 3];
    group.bench_function("predict_proba", |b| {
        b.iter(|| lstm.predict_proba(&x, black_box(&mut probs)))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
