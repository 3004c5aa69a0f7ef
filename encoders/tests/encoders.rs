//! Each encoder's defining property, checked on its events.

use proptest::prelude::*;
use spikelane_encoders::{
    AdaptError, Direct, EncodeError, Encoder, Latency, Population, Rate, Samples, SendOnDelta,
    adapt_network, steps,
};
use spikelane_engine::{
    DenseExecutor, EventKind, Float, InputId, InputKind, LifParams, Network, NetworkBuilder,
    ReadoutKind, Source, Stimulus,
};

const G: InputId = InputId(0);

/// The value every input holds at every step (step-major), replaying `Set` events from 0.
fn held_values(stimulus: &Stimulus, width: usize) -> Vec<f32> {
    let steps = stimulus.steps() as usize;
    let mut held = vec![0.0; width];
    let mut out = Vec::with_capacity(steps * width);
    let mut events = stimulus.events().iter().peekable();
    for t in 0..steps {
        while let Some(e) = events.next_if(|e| e.step as usize == t) {
            if let EventKind::Set(v) = e.kind {
                held[e.index] = v;
            }
        }
        out.extend_from_slice(&held);
    }
    out
}

fn small_network(features: usize) -> Network {
    let mut b = NetworkBuilder::new();
    let input = b.input("features", features, InputKind::Real);
    let pop = b.population("lif", 3, LifParams::default());
    let w: Vec<f32> = (0..3 * features)
        .map(|k| (k as f32 * 0.37).sin() * 0.8)
        .collect();
    b.projection("fc1", Source::Input(input), pop, w, vec![0.1, -0.2, 0.3]);
    b.readout(
        "fc2",
        pop,
        ReadoutKind::SpikeRate,
        vec![1.0, -1.0, 0.5, 0.2, 0.4, -0.3],
        vec![0.0, 0.1],
    );
    b.build().unwrap()
}

fn window(values: &[f32]) -> Samples<'_> {
    Samples::new(values, 5).unwrap()
}

#[test]
fn direct_sends_every_value_every_step() {
    let x: Vec<f32> = (0..60).map(|k| k as f32 * 0.1 - 3.0).collect();
    let mut s = Stimulus::default();
    Direct.encode(0, &window(&x), G, &mut s).unwrap();
    assert_eq!(s.steps(), 12);
    assert_eq!(s.events().len(), 60);
    assert_eq!(held_values(&s, 5), x);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn send_on_delta_reconstructs_within_its_threshold(
        x in prop::collection::vec(-3.0f32..3.0, 60),
        deltas in prop::collection::vec(0.0f32..1.5, 5),
    ) {
        let enc = SendOnDelta::per_feature(deltas.clone()).unwrap();
        let mut s = Stimulus::default();
        enc.encode(0, &window(&x), G, &mut s).unwrap();
        let held = held_values(&s, 5);
        for (k, (&xv, &h)) in x.iter().zip(&held).enumerate() {
            prop_assert!((xv - h).abs() <= deltas[k % 5], "step {} feature {}", k / 5, k % 5);
        }
        prop_assert!(s.events().len() <= 60);
        // The held signal training sees is exactly the one the engine holds.
        prop_assert_eq!(enc.held(&window(&x)).unwrap(), held);
        // Every event is a real move: the value sent differs from the one held by more than δ.
        let mut prev = [0.0f32; 5];
        for e in s.events() {
            let EventKind::Set(v) = e.kind else { panic!("delta sends values") };
            prop_assert!((v - prev[e.index]).abs() > deltas[e.index]);
            prev[e.index] = v;
        }
    }

    #[test]
    fn latency_decodes_within_half_a_substep(
        x in prop::collection::vec(-2.0f32..2.0, 60),
        substeps in 2u32..16,
    ) {
        let enc = Latency::new(2.0, 0.05, substeps).unwrap();
        let mut s = Stimulus::default();
        enc.encode(0, &window(&x), G, &mut s).unwrap();
        prop_assert_eq!(s.steps(), 12 * substeps);
        let bound = 2.0 / (2.0 * (substeps - 1) as f32) + 1e-5;
        let mut seen = [false; 60];
        for e in s.events() {
            let (t, k) = (e.step / substeps, e.step % substeps);
            let (f, channel) = (e.index / 2, e.index % 2);
            let idx = t as usize * 5 + f;
            prop_assert!(!seen[idx], "one spike per sample and feature");
            seen[idx] = true;
            prop_assert!((enc.decode(channel, k) - x[idx]).abs() <= bound);
        }
        for (idx, &v) in x.iter().enumerate() {
            prop_assert_eq!(seen[idx], v.abs() > 0.05);
        }
    }
}

#[test]
fn delta_zero_sends_every_change_and_matches_direct_on_the_engine() {
    let mut x: Vec<f32> = (0..60).map(|k| (k as f32 * 0.7).cos()).collect();
    for t in 3..6 {
        x[t * 5 + 2] = x[2 * 5 + 2];
    }
    let mut direct = Stimulus::default();
    let mut delta = Stimulus::default();
    Direct.encode(0, &window(&x), G, &mut direct).unwrap();
    SendOnDelta::uniform(0.0)
        .unwrap()
        .encode(0, &window(&x), G, &mut delta)
        .unwrap();
    assert_eq!(delta.events().len(), 60 - 3);
    let net = small_network(5);
    let mut exec = DenseExecutor::new(&net, Float).unwrap();
    let a = exec.run(&direct).unwrap().clone();
    let b = exec.run(&delta).unwrap().clone();
    assert_eq!(a.spikes, b.spikes);
    assert_eq!(a.logits, b.logits);
}

#[test]
fn rate_mean_rate_matches_its_input() {
    let enc = Rate::new(2.0, 3, 7).unwrap();
    let values = [1.5f32, -0.5, 0.0, 2.5, -1.0];
    let steps = 4000;
    let x: Vec<f32> = (0..steps).flat_map(|_| values).collect();
    let mut s = Stimulus::default();
    enc.encode(0, &window(&x), G, &mut s).unwrap();
    let mut counts = [0u32; 30];
    for e in s.events() {
        counts[e.index] += 1;
    }
    for (f, &v) in values.iter().enumerate() {
        let (on, off) = enc.probabilities(v);
        for (channel, &n) in counts[f * 6..f * 6 + 6].iter().enumerate() {
            let p = if channel < 3 { on } else { off };
            let rate = n as f64 / steps as f64;
            let sd = (f64::from(p) * (1.0 - f64::from(p)) / steps as f64).sqrt();
            assert!(
                (rate - f64::from(p)).abs() <= 4.0 * sd + 1e-12,
                "feature {f} channel {channel}: rate {rate}, p {p}"
            );
        }
    }
    // The expected current of the adapted weights is the trained one: Σ_c w'_c p_c = w x.
    let w = [0.7f32, -1.3, 0.4, 2.0, 0.1];
    let adapted = enc.adapt_weights(&w, 1, 5);
    for (f, &v) in values.iter().enumerate() {
        let (on, off) = enc.probabilities(v);
        let expected: f32 = (0..6)
            .map(|c| adapted[f * 6 + c] * if c < 3 { on } else { off })
            .sum();
        assert!((expected - w[f] * v.clamp(-2.0, 2.0)).abs() < 1e-5);
    }
}

#[test]
fn random_encoders_are_seeded_per_window() {
    let x: Vec<f32> = (0..60).map(|k| (k as f32).sin()).collect();
    let encoders: [Box<dyn Encoder>; 2] = [
        Box::new(Rate::new(1.0, 2, 3).unwrap()),
        Box::new(Population::new(3.0, 9, 1.0, 3).unwrap()),
    ];
    for enc in &encoders {
        let run = |index| {
            let mut s = Stimulus::default();
            enc.encode(index, &window(&x), G, &mut s).unwrap();
            s
        };
        assert_eq!(run(4), run(4), "{}", enc.name());
        assert_ne!(run(4), run(5), "{}", enc.name());
    }
}

#[test]
fn population_expected_current_is_the_trained_one_inside_its_range() {
    let enc = Population::new(3.0, 13, 1.0, 1).unwrap();
    let sigma = 0.5; // width · Δ with Δ = 6 / 12
    let mut x = -3.0 + 3.0 * sigma;
    while x <= 3.0 - 3.0 * sigma {
        let decoded = enc.expected_decode(x);
        assert!((decoded - x).abs() < 2e-3, "x {x}: decoded {decoded}");
        x += 0.01;
    }
    // Empirically: the mean adapted current of many windows' spikes approaches w · x.
    let w = [1.0f32, 0.0, 0.0, 0.0, 0.0];
    let adapted = enc.adapt_weights(&w, 1, 5);
    let value = 0.8f32;
    let samples: Vec<f32> = (0..2000)
        .flat_map(|_| [value, 0.0, 0.0, 0.0, 0.0])
        .collect();
    let mut s = Stimulus::default();
    enc.encode(0, &window(&samples), G, &mut s).unwrap();
    let current: f32 = s
        .events()
        .iter()
        .filter(|e| e.index < 13)
        .map(|e| adapted[e.index])
        .sum::<f32>()
        / 2000.0;
    assert!((current - value).abs() < 0.05, "mean current {current}");
    let events_per_sample = s.events().iter().filter(|e| e.index < 13).count() as f32 / 2000.0;
    assert!((events_per_sample - enc.normaliser()).abs() < 0.1);
}

#[test]
fn adapted_networks_have_the_encoders_inputs_and_run() {
    let net = small_network(5);
    let x: Vec<f32> = (0..60).map(|k| (k as f32 * 0.3).sin() * 2.0).collect();
    let encoders: Vec<Box<dyn Encoder>> = vec![
        Box::new(Direct),
        Box::new(SendOnDelta::uniform(0.2).unwrap()),
        Box::new(Rate::new(2.0, 2, 0).unwrap()),
        Box::new(Latency::new(2.0, 0.1, 4).unwrap()),
        Box::new(Population::new(3.0, 7, 1.0, 0).unwrap()),
    ];
    for enc in &encoders {
        let adapted = adapt_network(&net, enc.as_ref()).unwrap();
        assert_eq!(adapted.inputs()[0].size, 5 * enc.channels());
        assert_eq!(adapted.inputs()[0].kind, enc.input_kind());
        let mut s = Stimulus::default();
        let samples = window(&x);
        enc.encode(0, &samples, G, &mut s).unwrap();
        assert_eq!(s.steps(), steps(enc.as_ref(), &samples));
        let max = enc.cost().max_per_sample_feature as usize * 60;
        assert!(s.events().len() <= max, "{}", enc.name());
        let mut exec = DenseExecutor::new(&adapted, Float).unwrap();
        exec.run(&s).unwrap();
    }
    assert_eq!(
        adapt_network(
            &adapt_network(&net, &Rate::new(1.0, 1, 0).unwrap()).unwrap(),
            &Direct
        ),
        Err(AdaptError::NoRealInput)
    );
}

#[test]
fn bad_parameters_and_samples_are_named() {
    assert!(matches!(
        SendOnDelta::uniform(-0.1),
        Err(EncodeError::Parameter {
            parameter: "threshold",
            ..
        })
    ));
    assert!(Rate::new(0.0, 1, 0).is_err());
    assert!(Rate::new(1.0, 0, 0).is_err());
    assert!(Latency::new(1.0, 1.0, 4).is_err());
    assert!(Latency::new(1.0, 0.0, 1).is_err());
    assert!(Population::new(1.0, 1, 1.0, 0).is_err());
    assert!(Population::new(1.0, 5, f32::NAN, 0).is_err());
    assert!(matches!(
        Samples::new(&[0.0; 7], 5),
        Err(EncodeError::Shape {
            len: 7,
            features: 5
        })
    ));
    let mut x = [0.0f32; 10];
    x[8] = f32::NAN;
    assert!(matches!(
        Samples::new(&x, 5),
        Err(EncodeError::NonFinite {
            step: 1,
            feature: 3,
            ..
        })
    ));
    let mut s = Stimulus::default();
    let enc = SendOnDelta::per_feature(vec![0.1; 4]).unwrap();
    assert!(matches!(
        enc.encode(0, &window(&[0.0; 60]), G, &mut s),
        Err(EncodeError::FeatureCount {
            given: 4,
            features: 5,
            ..
        })
    ));
}

/// One feature, δ = 0.5, x = 0.2, 0.8, 1.0, 0.1, −0.3: |0.2 − 0| ≤ δ holds 0; 0.8 is sent;
/// 1.0 stays within δ of 0.8; 0.1 is 0.7 away: sent; −0.3 is 0.4 away: held.
#[test]
fn delta_held_signal_by_hand() {
    let enc = SendOnDelta::uniform(0.5).unwrap();
    let x = [0.2, 0.8, 1.0, 0.1, -0.3];
    let samples = Samples::new(&x, 1).unwrap();
    assert_eq!(enc.held(&samples).unwrap(), vec![0.0, 0.8, 0.8, 0.1, 0.1]);
    let mut s = Stimulus::default();
    enc.encode(0, &samples, G, &mut s).unwrap();
    let sent: Vec<(u32, f32)> = s
        .events()
        .iter()
        .map(|e| match e.kind {
            EventKind::Set(v) => (e.step, v),
            EventKind::Spike => panic!("delta sends values"),
        })
        .collect();
    assert_eq!(sent, vec![(1, 0.8), (3, 0.1)]);
}
