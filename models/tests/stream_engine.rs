//! The engine's streaming executor against the trainer, on random SNNs (every reset mode,
//! random β and θ, weights scaled so that the neurons fire): windowed updates are the trainer's
//! forward pass on the window ending at the step (`predict_proba`, what `spikelane eval` runs)
//! bit for bit; continuous updates are the trainer-kernel streaming of today's
//! `spikelane::stream::Predictor` (one `SnnForward::step` per step, rate over the last 12
//! steps) bit for bit.

use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spikelane_datasets::{N_CLASSES, N_FEATURES, WINDOW_STEPS};
use spikelane_engine::{Float, InputId, StepEvent, StreamMode, StreamNet};
use spikelane_models::numeric::softmax;
use spikelane_models::snn::{HIDDEN, N_PARAMS};
use spikelane_models::{Classifier, ResetMode, Snn, SnnConfig};

fn random_snn(seed: u64, reset: ResetMode) -> Snn {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let config = SnnConfig {
        beta: rng.random_range(0.0..=1.0),
        threshold: rng.random_range(0.3..1.5),
        reset,
        ..SnnConfig::default()
    };
    let scale = rng.random_range(0.5..2.0);
    let params = (0..N_PARAMS)
        .map(|_| rng.random_range(-scale..scale))
        .collect();
    Snn::from_params(config, params).unwrap()
}

fn trajectory(seed: u64, steps: usize) -> Vec<[f32; N_FEATURES]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x7a);
    (0..steps)
        .map(|_| std::array::from_fn(|_| rng.random_range(-2.5..2.5)))
        .collect()
}

fn events(x: &[f32; N_FEATURES]) -> Vec<StepEvent> {
    (0..N_FEATURES)
        .map(|f| StepEvent::set(InputId(0), f, x[f]))
        .collect()
}

fn bits<const N: usize>(v: &[f32; N]) -> [u32; N] {
    v.map(f32::to_bits)
}

fn reset() -> impl Strategy<Value = ResetMode> {
    prop_oneof![
        Just(ResetMode::Subtract),
        Just(ResetMode::Zero),
        Just(ResetMode::None)
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn windowed_updates_are_the_trainers_forward_pass(seed in any::<u64>(), reset in reset()) {
        let mut snn = random_snn(seed, reset);
        let stream = StreamNet::new(&snn.to_network().unwrap(), Float, StreamMode::Windowed, WINDOW_STEPS).unwrap();
        let mut vehicle = stream.state();
        let xs = trajectory(seed, 40);
        for (k, x) in xs.iter().enumerate() {
            let out = stream.step(&mut vehicle, &events(x)).unwrap();
            if k + 1 < WINDOW_STEPS {
                prop_assert!(out.logits.is_none());
                continue;
            }
            let logits: [f32; N_CLASSES] = out.logits.unwrap().try_into().unwrap();
            let window = xs[k + 1 - WINDOW_STEPS..=k].concat();
            let trace = snn.trace(&window);
            prop_assert_eq!(bits(&logits), bits(&trace.logits), "step {}", k);
            let spikes = trace.spikes.iter().flatten().filter(|&&s| s > 0.0).count() as u64;
            prop_assert_eq!(out.counts.events, N_FEATURES as u64 + spikes);
            let mut want = [0f32; N_CLASSES];
            snn.predict_proba(&window, &mut want);
            prop_assert_eq!(bits(&softmax(&logits)), bits(&want), "step {}", k);
        }
    }

    #[test]
    fn continuous_updates_are_the_trainer_kernel_predictor(seed in any::<u64>(), reset in reset()) {
        let snn = random_snn(seed, reset);
        let fwd = snn.forward();
        let stream = StreamNet::new(&snn.to_network().unwrap(), Float, StreamMode::Continuous, WINDOW_STEPS).unwrap();
        let mut vehicle = stream.state();
        // Today's Predictor (src/stream/predictor.rs), continuous mode.
        let (mut u, mut s) = ([0f32; HIDDEN], [0f32; HIDDEN]);
        let mut rows: Vec<[f32; HIDDEN]> = Vec::new();
        for (k, x) in trajectory(seed, 60).iter().enumerate() {
            fwd.step(&fwd.current(x), &mut u, &mut s);
            rows.push(s);
            let out = stream.step(&mut vehicle, &events(x)).unwrap();
            let logits: Option<[f32; N_CLASSES]> = out.logits.map(|z| z.try_into().unwrap());
            prop_assert_eq!(stream.membranes(&vehicle, 0), u.to_vec());
            prop_assert_eq!(logits.is_some(), k + 1 >= WINDOW_STEPS);
            let Some(logits) = logits else { continue };
            let mut count = [0u8; HIDDEN];
            for row in &rows[k + 1 - WINDOW_STEPS..] {
                for h in 0..HIDDEN {
                    count[h] += u8::from(row[h] > 0.0);
                }
            }
            let want = fwd.proba_from_rate(&count.map(|c| f32::from(c) / WINDOW_STEPS as f32));
            prop_assert_eq!(bits(&softmax(&logits)), bits(&want), "step {}", k);
        }
    }
}
