//! Training speed of the paper's SNN: one epoch (batch 128, one thread, Adam) over 40,000
//! synthetic windows, about the number the US-101 extraction gives; also the fused
//! forward + backward pass of one batch and the forward pass alone.
//!
//! Target: at most 1.5 µs per window per epoch. Run:
//! `cargo bench -p spikelane-models --bench train_epoch -- --warm-up-time 1 --measurement-time 3`

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use spikelane_datasets::Split;
use spikelane_models::dataset::{Dataset, synthetic_windows};
use spikelane_models::{Batch, Classifier, Normalisation, Snn, SnnConfig, TrainConfig, train};
use std::hint::black_box;

const WINDOWS: usize = 40_000;

fn bench(c: &mut Criterion) {
    let windows: Vec<_> = synthetic_windows(WINDOWS, 1)
        .into_iter()
        .map(|mut w| {
            w.split = Split::Train;
            w
        })
        .collect();
    let norm = Normalisation::fit(&windows).expect("windows");
    let train_set = Dataset::from_windows(&windows, Split::Train, &norm);
    let val_set = Dataset::from_windows(&windows[..128], Split::Train, &norm);
    let config = TrainConfig {
        epochs: 1,
        ..TrainConfig::default()
    };

    let mut group = c.benchmark_group("snn");
    group.sample_size(10);
    group.throughput(Throughput::Elements(WINDOWS as u64));
    group.bench_function("train_epoch_40k_windows", |b| {
        b.iter(|| {
            let mut snn = Snn::new(SnnConfig::default(), 1);
            let report = train(&mut snn, &train_set, &val_set, &config, |_| {}).expect("train");
            black_box(report.epochs.len())
        })
    });

    let batch = Batch {
        x: &train_set.x[..128 * 60],
        y: &train_set.y[..128],
        weight: None,
    };
    let mut snn = Snn::new(SnnConfig::default(), 1);
    let mut grad = vec![0f32; snn.n_params()];
    group.throughput(Throughput::Elements(128));
    group.bench_function("loss_grad_batch_128", |b| {
        b.iter(|| black_box(snn.loss_grad(black_box(&batch), &mut grad)))
    });
    let mut probs = vec![0f32; 128 * 3];
    group.bench_function("predict_batch_128", |b| {
        b.iter(|| snn.predict_proba(black_box(batch.x), &mut probs))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
