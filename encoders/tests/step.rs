//! Per-step encoders: step by step from a fresh state they emit the window encoders' events;
//! streamed through the engine they give the offline windows of the held values.

use proptest::prelude::*;
use spikelane_encoders::{Direct, EncodeError, Encoder, Samples, SendOnDelta, StepEncoder};
use spikelane_engine::{
    DenseExecutor, EventKind, Float, InputId, InputKind, LifParams, NetworkBuilder, ReadoutKind,
    Source, StepEvent, Stimulus, StreamMode, StreamNet,
};

const G: InputId = InputId(0);

/// `(step, feature, value)` of a window encoder's events.
fn window_events(encoder: &dyn Encoder, x: &[f32], features: usize) -> Vec<(usize, usize, f32)> {
    let mut s = Stimulus::default();
    encoder
        .encode(0, &Samples::new(x, features).unwrap(), G, &mut s)
        .unwrap();
    s.events()
        .iter()
        .map(|e| match e.kind {
            EventKind::Set(v) => (e.step as usize, e.index, v),
            EventKind::Spike => unreachable!("real-valued encoders"),
        })
        .collect()
}

/// The same, from the step encoder run over the window's samples from a fresh state.
fn step_events(encoder: &StepEncoder, x: &[f32]) -> Vec<(usize, usize, f32)> {
    let mut state = encoder.state();
    let mut out = Vec::new();
    let mut events = Vec::new();
    for (t, sample) in x.chunks_exact(encoder.features()).enumerate() {
        encoder.encode(&mut state, sample, &mut out).unwrap();
        for e in &out {
            assert_eq!(e.group, G);
            let EventKind::Set(v) = e.kind else {
                unreachable!()
            };
            events.push((t, e.index, v));
        }
    }
    events
}

/// Samples that often repeat (so that "unchanged" and "moved by exactly δ" occur).
fn samples(features: usize) -> impl Strategy<Value = Vec<f32>> {
    (1usize..=20).prop_flat_map(move |steps| {
        proptest::collection::vec(
            prop_oneof![
                -3.0f32..3.0,
                Just(0.0),
                Just(0.5),
                Just(-0.25),
                (-4i8..4).prop_map(|k| f32::from(k) * 0.25)
            ],
            steps * features,
        )
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn delta_step_encoder_equals_the_window_encoder(
        (features, x) in (1usize..=6).prop_flat_map(|f| (Just(f), samples(f))),
        seed in any::<u64>(),
        per_feature in any::<bool>(),
    ) {
        let deltas: Vec<f32> = (0..features).map(|f| ((seed >> (4 * f)) & 3) as f32 * 0.25).collect();
        let window = if per_feature {
            SendOnDelta::per_feature(deltas).unwrap()
        } else {
            SendOnDelta::uniform(deltas[0]).unwrap()
        };
        let step = StepEncoder::send_on_delta(&window, G, features).unwrap();
        prop_assert_eq!(step.name(), window.name());
        prop_assert_eq!(step_events(&step, &x), window_events(&window, &x, features));
    }

    #[test]
    fn direct_step_encoder_equals_the_window_encoder(x in samples(5)) {
        let step = StepEncoder::direct(G, 5);
        prop_assert_eq!(step.name(), Direct.name());
        prop_assert_eq!(step_events(&step, &x), window_events(&Direct, &x, 5));
    }
}

#[test]
fn bad_samples_are_refused_and_leave_the_state_unchanged() {
    let delta = SendOnDelta::uniform(0.1).unwrap();
    let step = StepEncoder::send_on_delta(&delta, G, 2).unwrap();
    let mut state = step.state();
    let mut out = vec![StepEvent::set(G, 0, 9.0)];
    let err = step.encode(&mut state, &[1.0], &mut out).unwrap_err();
    assert_eq!(
        err,
        EncodeError::Shape {
            len: 1,
            features: 2
        }
    );
    assert!(out.is_empty());
    step.encode(&mut state, &[1.0, 0.0], &mut out).unwrap();
    let err = step
        .encode(&mut state, &[f32::NAN, 0.0], &mut out)
        .unwrap_err();
    assert!(err.to_string().contains("step 1, feature 0"), "{err}");
    // Unchanged: 1.0 was sent, so 1.05 is within δ.
    step.encode(&mut state, &[1.05, 0.0], &mut out).unwrap();
    assert!(out.is_empty());
    let per_feature = SendOnDelta::per_feature(vec![0.1; 3]).unwrap();
    let err = StepEncoder::send_on_delta(&per_feature, G, 2).unwrap_err();
    assert!(
        err.to_string()
            .contains("3 per-feature values given for 2 features"),
        "{err}"
    );
    state.reset();
    step.encode(&mut state, &[1.05, 0.0], &mut out).unwrap();
    assert_eq!(out, vec![StepEvent::set(G, 0, 1.05)]);
}

/// A vehicle streamed through send-on-delta: its encoder state carries `x̂` across windows,
/// and each windowed update is the dense executor on the window of held values `x̂`.
#[test]
fn delta_streamed_on_the_engine_gives_the_windows_of_held_values() {
    let features = 3;
    let mut b = NetworkBuilder::new();
    let input = b.input("features", features, InputKind::Real);
    let pop = b.population("lif", 10, LifParams::default());
    let w: Vec<f32> = (0..10 * features)
        .map(|k| (k as f32 * 0.71).sin())
        .collect();
    let bias: Vec<f32> = (0..10).map(|k| (k as f32 * 0.3).cos() * 0.3).collect();
    b.projection("fc1", Source::Input(input), pop, w, bias);
    let wo: Vec<f32> = (0..20).map(|k| (k as f32 * 0.13).cos()).collect();
    b.readout("fc2", pop, ReadoutKind::SpikeRate, wo, vec![0.0, 0.1]);
    let net = b.build().unwrap();
    let window = 6;
    let stream = StreamNet::new(&net, Float, StreamMode::Windowed, window).unwrap();
    let step =
        StepEncoder::send_on_delta(&SendOnDelta::uniform(0.3).unwrap(), G, features).unwrap();
    let mut dense = DenseExecutor::new(&net, Float).unwrap();
    let (mut vehicle, mut enc) = (stream.state(), step.state());
    let (mut events, mut held, mut frames) = (Vec::new(), vec![0.0f32; features], Vec::new());
    let mut sent = 0;
    for t in 0..60 {
        let x: Vec<f32> = (0..features)
            .map(|f| (t as f32 * 0.2 + f as f32).sin() * 1.5)
            .collect();
        step.encode(&mut enc, &x, &mut events).unwrap();
        sent += events.len();
        for e in &events {
            if let EventKind::Set(v) = e.kind {
                held[e.index] = v;
            }
        }
        frames.extend_from_slice(&held);
        let out = stream.step(&mut vehicle, &events).unwrap();
        assert!(out.counts.events as usize >= events.len());
        if t + 1 >= window {
            let last = &frames[(t + 1 - window) * features..];
            let rec = dense.run_frames(window as u32, last).unwrap();
            assert_eq!(out.logits.unwrap(), &rec.logits[..], "step {t}");
        }
    }
    assert!(
        sent < 60 * features,
        "send-on-delta sent {sent} of {} values",
        60 * features
    );
}
