//! Random networks and stimuli for the engine's tests (seeded).
#![allow(dead_code)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spikelane_engine::*;

/// How the inputs of a random stimulus behave.
#[derive(Clone, Copy, Debug)]
pub enum InputPattern {
    /// Each real input changes with probability 0.1 per step.
    Sparse,
    /// Every real input takes a new value every step.
    Dense,
    /// Values set at step 0 and held.
    Constant,
    /// Spike inputs, Bernoulli(0.2) per input and step.
    Spikes,
}

/// What the NIR import needs beyond feed-forward LIF layers, drawn from their own seeded
/// stream (so that a case without extras is the network it always was).
#[derive(Clone, Copy, Debug, Default)]
pub struct Extras {
    /// Recurrent (delayed) projections: `h → h`, and with a second population `h2 → h` (a
    /// block run step-major by the event executor) and `h → h2`.
    pub recurrent: bool,
    /// A current-based synapse on the last population.
    pub synapse: bool,
    /// A second readout term over `h`, read as its membrane mean.
    pub membrane_mean: bool,
}

#[derive(Clone, Debug)]
pub struct Case {
    pub seed: u64,
    pub inputs: usize,
    pub hidden: usize,
    pub second: Option<usize>,
    pub outputs: usize,
    pub steps: u32,
    pub pattern: InputPattern,
    pub reset: ResetMode,
    pub timing: ResetTiming,
    pub readout: ReadoutKind,
    pub extras: Extras,
}

fn matrix(rng: &mut ChaCha8Rng, rows: usize, cols: usize, scale: f32) -> Vec<f32> {
    (0..rows * cols)
        .map(|_| {
            if rng.random_bool(0.1) {
                0.0
            } else {
                rng.random_range(-scale..scale)
            }
        })
        .collect()
}

fn lif(rng: &mut ChaCha8Rng, case: &Case) -> LifParams {
    LifParams::new(rng.random_range(0.0..=1.0), rng.random_range(0.2..2.0))
        .with_reset(case.reset)
        .with_timing(case.timing)
}

/// A random network for `case`: inputs -> LIF (-> LIF) -> readout, with `case.extras`.
pub fn network(case: &Case) -> Network {
    let mut rng = ChaCha8Rng::seed_from_u64(case.seed);
    let mut extra = ChaCha8Rng::seed_from_u64(case.seed ^ 0xe1ec7);
    let extras = case.extras;
    let alpha = extra.random_range(0.0..=1.0);
    let mut b = NetworkBuilder::new();
    let kind = if matches!(case.pattern, InputPattern::Spikes) {
        InputKind::Spike
    } else {
        InputKind::Real
    };
    let x = b.input("x", case.inputs, kind);
    let last_synaptic = extras.synapse && case.second.is_none();
    let h = if last_synaptic {
        b.synaptic_population("h", case.hidden, lif(&mut rng, case), alpha)
    } else {
        b.population("h", case.hidden, lif(&mut rng, case))
    };
    let scale = 2.0 / (case.inputs as f32).sqrt();
    let w1 = matrix(&mut rng, case.hidden, case.inputs, scale * 1.5);
    let b1 = matrix(&mut rng, case.hidden, 1, 0.6);
    b.projection("fc1", Source::Input(x), h, w1, b1);
    let mut last = h;
    if let Some(n2) = case.second {
        let h2 = if extras.synapse {
            b.synaptic_population("h2", n2, lif(&mut rng, case), alpha)
        } else {
            b.population("h2", n2, lif(&mut rng, case))
        };
        let w = matrix(&mut rng, n2, case.hidden, 2.0 / (case.hidden as f32).sqrt());
        let bias = matrix(&mut rng, n2, 1, 0.4);
        b.projection("fc2", Source::Population(h), h2, w, bias);
        last = h2;
    }
    let n_last = case.second.unwrap_or(case.hidden);
    let wo = matrix(&mut rng, case.outputs, n_last, 1.0);
    let bo = matrix(&mut rng, case.outputs, 1, 0.5);
    b.readout("out", last, case.readout, wo, bo);
    let n = case.hidden;
    if extras.recurrent {
        let w = matrix(&mut extra, n, n, 1.5 / (n as f32).sqrt());
        let bias = matrix(&mut extra, n, 1, 0.3);
        b.recurrent_projection("rec", h, h, w, bias);
        if let Some(n2) = case.second {
            let w = matrix(&mut extra, n, n2, 1.5 / (n2 as f32).sqrt());
            let bias = matrix(&mut extra, n, 1, 0.3);
            b.recurrent_projection("back", last, h, w, bias);
            let w = matrix(&mut extra, n2, n, 1.5 / (n as f32).sqrt());
            let bias = matrix(&mut extra, n2, 1, 0.3);
            b.recurrent_projection("late", h, last, w, bias);
        }
    }
    if extras.membrane_mean {
        let w = matrix(&mut extra, case.outputs, n, 1.0);
        b.readout_term(h, ReadoutKind::MembraneMean, w);
    }
    b.build().expect("random network is valid")
}

/// A random stimulus for `case` (seeded independently of the network).
pub fn stimulus(case: &Case) -> Stimulus {
    let mut rng = ChaCha8Rng::seed_from_u64(case.seed ^ 0x5eed);
    let mut s = Stimulus::new(case.steps);
    let g = InputId(0);
    for t in 0..case.steps {
        for j in 0..case.inputs {
            let value = rng.random_range(-1.5f32..1.5);
            let push = match case.pattern {
                InputPattern::Sparse => t == 0 || rng.random_bool(0.1),
                InputPattern::Dense => true,
                InputPattern::Constant => t == 0,
                InputPattern::Spikes => rng.random_bool(0.2),
            };
            if push {
                match case.pattern {
                    InputPattern::Spikes => s.spike(t, g, j).unwrap(),
                    _ => s.set(t, g, j, value).unwrap(),
                }
            }
        }
    }
    s
}

/// Property-test cases: `default`, or `PROPTEST_CASES` when set (e.g. `PROPTEST_CASES=3000` for
/// a deeper run than CI's).
pub fn cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}
