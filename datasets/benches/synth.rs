//! Speed of the synthetic highway: simulating and building one recording, and writing it.
//! The default run (20 minutes) should take well under a minute; this measures one minute of
//! traffic (after the usual two-minute warm-up) and scales linearly in the recorded minutes.

use criterion::{Criterion, criterion_group, criterion_main};
use spikelane_datasets::synth::{self, SynthConfig};

fn one_minute() -> SynthConfig {
    SynthConfig {
        minutes: 1.0,
        ..SynthConfig::default()
    }
}

fn bench_generate(c: &mut Criterion) {
    let cfg = one_minute();
    c.bench_function("synth generate 1 min (+2 min warm-up)", |b| {
        b.iter(|| synth::generate(&cfg).unwrap())
    });
}

fn bench_write(c: &mut Criterion) {
    let rec = synth::generate(&one_minute()).unwrap().remove(0);
    let dir = tempfile::tempdir().unwrap();
    c.bench_function("synth write_highd 1 min", |b| {
        b.iter(|| synth::write_highd(dir.path(), &rec).unwrap())
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench_generate, bench_write
}
criterion_main!(benches);
