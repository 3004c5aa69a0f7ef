//! Seeded workloads shared by the benchmarks: the paper's 5-24-3 network and square layers,
//! driven by real-valued inputs that change with a given probability per input and step.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spikelane_engine::*;

/// Steps of one window (the paper's 12).
pub const STEPS: u32 = 12;

/// `inputs -> neurons` LIF layer (β = 0.9, θ = 1) with a rate readout of 3, seeded.
pub fn layer(inputs: usize, neurons: usize, seed: u64) -> Network {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let scale = 2.5 / (inputs as f32).sqrt();
    let mut b = NetworkBuilder::new();
    let x = b.input("x", inputs, InputKind::Real);
    let h = b.population("lif", neurons, LifParams::default());
    let w: Vec<f32> = (0..inputs * neurons)
        .map(|_| rng.random_range(-scale..scale))
        .collect();
    let bias: Vec<f32> = (0..neurons).map(|_| rng.random_range(-0.1..0.3)).collect();
    b.projection("fc1", Source::Input(x), h, w, bias);
    let w2: Vec<f32> = (0..3 * neurons)
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    b.readout("fc2", h, ReadoutKind::SpikeRate, w2, vec![0.0; 3]);
    b.build().expect("benchmark network is valid")
}

/// The paper's network shape: 5 inputs, 24 LIF neurons, 3 outputs.
pub fn paper(seed: u64) -> Network {
    layer(5, 24, seed)
}

/// `count` stimuli of [`STEPS`] steps where each input takes a new value (uniform in ±1.5)
/// with probability `p` per step (`x_{-1} = 0`), plus the same as dense frames.
pub fn stimuli(inputs: usize, p: f64, count: usize, seed: u64) -> Vec<(Stimulus, Vec<f32>)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|_| {
            let mut stim = Stimulus::new(STEPS);
            let mut frames = vec![0.0f32; STEPS as usize * inputs];
            let mut held = vec![0.0f32; inputs];
            for t in 0..STEPS {
                for (j, h) in held.iter_mut().enumerate() {
                    if rng.random_bool(p) {
                        *h = rng.random_range(-1.5..1.5);
                        stim.set(t, InputId(0), j, *h).expect("events in order");
                    }
                    frames[t as usize * inputs + j] = *h;
                }
            }
            (stim, frames)
        })
        .collect()
}

/// A "trained-like" 5-24-3 network with sparse activity: weights uniform in ±0.6, biases in
/// [-0.15, 0.05] (below θ = 1 even at their asymptote `b / (1 - β) ≤ 0.5`), so a neuron fires
/// only while its inputs drive it (about 5-15 % of neuron-steps under [`stimuli`]).
pub fn paper_sparse(seed: u64) -> Network {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut b = NetworkBuilder::new();
    let x = b.input("x", 5, InputKind::Real);
    let h = b.population("lif", 24, LifParams::default());
    let w: Vec<f32> = (0..5 * 24).map(|_| rng.random_range(-0.6..0.6)).collect();
    let bias: Vec<f32> = (0..24).map(|_| rng.random_range(-0.15..0.05)).collect();
    b.projection("fc1", Source::Input(x), h, w, bias);
    let w2: Vec<f32> = (0..3 * 24).map(|_| rng.random_range(-1.0..1.0)).collect();
    b.readout("fc2", h, ReadoutKind::SpikeRate, w2, vec![0.0; 3]);
    b.build().expect("benchmark network is valid")
}
