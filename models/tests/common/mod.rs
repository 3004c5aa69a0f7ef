//! Data shared by the baselines' trainer tests.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spikelane_models::dataset::Dataset;

/// A separable problem: the class sets the drift of `dy` and `vy` over the window (keep none,
/// left up, right down), plus noise; `n` windows with classes in turn.
pub fn separable(n: usize, seed: u64) -> Dataset {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut ds = Dataset::default();
    for i in 0..n {
        let class = (i % 3) as u8;
        let slope = [0.0f32, 1.0, -1.0][usize::from(class)] * rng.random_range(0.5..1.5f32);
        for t in 0..12 {
            for f in 0..5 {
                let noise = rng.random_range(-0.5..0.5f32);
                let signal = match f {
                    0 => slope * t as f32 / 6.0,
                    3 => slope,
                    _ => 0.0,
                };
                ds.x.push(signal + noise);
            }
        }
        ds.y.push(class);
        ds.index.push(i);
    }
    ds
}
