//! Quantised SNNs on the engine's integer mode: the event executor equals the dense executor
//! bit for bit (spikes, membranes, logits) over random models and random windows on the
//! input grid, for every reset mode and bit width; `QuantisedSnn` is the dense executor.

use proptest::prelude::*;
use spikelane_datasets::{N_FEATURES, WINDOW_STEPS};
use spikelane_engine::{DenseExecutor, EventExecutor, FrameEvents, InputId, Stimulus, softmax};
use spikelane_models::quantise::{QuantisedSnn, quantise};
use spikelane_models::{Classifier, ResetMode, Snn, SnnConfig};

fn resets() -> impl Strategy<Value = ResetMode> {
    prop_oneof![
        Just(ResetMode::Subtract),
        Just(ResetMode::Zero),
        Just(ResetMode::None)
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn event_equals_dense_bit_for_bit_on_quantised_models(
        seed in 0u64..10_000,
        gain in 0.5f32..6.0,
        beta in 0.0f32..1.0,
        threshold in 0.2f32..2.0,
        reset in resets(),
        bits in 3u32..=12,
        frac_bits in 10u32..=20,
        x in prop::collection::vec(-12.0f32..12.0, WINDOW_STEPS * N_FEATURES),
    ) {
        let config = SnnConfig { beta, threshold, reset, ..SnnConfig::default() };
        let mut snn = Snn::new(config, seed);
        // Larger weights than the initialisation's, so that neurons spike.
        for p in snn.params_mut() {
            *p *= gain;
        }
        let (q, record) = quantise(&snn, bits, frac_bits, 8.0, String::new()).unwrap();
        let mode = record.mode();
        let frames: Vec<f32> = x.iter().map(|&v| mode.input(v)).collect();
        let network = q.to_network().unwrap();
        let mut dense = DenseExecutor::new(&network, mode.fixed()).unwrap();
        let d = dense.run_frames(WINDOW_STEPS as u32, &frames).unwrap().clone();
        let mut stimulus = Stimulus::new(WINDOW_STEPS as u32);
        stimulus.push_frames(InputId(0), N_FEATURES, &frames, FrameEvents::OnChange).unwrap();
        let mut event = EventExecutor::new(&network, mode.fixed()).unwrap();
        let e = event.run(&stimulus).unwrap().clone();
        prop_assert_eq!(&e.spikes, &d.spikes);
        prop_assert_eq!(&e.logits, &d.logits);
        prop_assert_eq!(event.membranes(0), dense.membranes(0));
        let mut probs = [0f32; 3];
        QuantisedSnn::new(&q, mode).unwrap().predict_proba(&x, &mut probs);
        prop_assert_eq!(probs.to_vec(), softmax(&d.logits));
    }
}
