//! Event vs dense executors over random networks (proptest): bit for bit in fixed point; in
//! f32, identical spikes up to the first near-threshold membrane and outputs within tolerance.

mod common;

use common::{Case, Extras, InputPattern, network, stimulus};
use proptest::prelude::*;
use spikelane_engine::*;

fn pattern() -> impl Strategy<Value = InputPattern> {
    prop_oneof![
        Just(InputPattern::Sparse),
        Just(InputPattern::Dense),
        Just(InputPattern::Constant),
        Just(InputPattern::Spikes)
    ]
}

fn reset() -> impl Strategy<Value = ResetMode> {
    prop_oneof![
        Just(ResetMode::Subtract),
        Just(ResetMode::Zero),
        Just(ResetMode::None)
    ]
}

fn timing() -> impl Strategy<Value = ResetTiming> {
    prop_oneof![Just(ResetTiming::Delayed), Just(ResetTiming::Immediate)]
}

fn readout() -> impl Strategy<Value = ReadoutKind> {
    prop_oneof![
        Just(ReadoutKind::SpikeRate),
        Just(ReadoutKind::MembraneFinal)
    ]
}

prop_compose! {
    fn sized_case(timings: BoxedStrategy<ResetTiming>, hidden: std::ops::RangeInclusive<usize>)(
        seed in any::<u64>(),
        inputs in 1usize..=64,
        hidden in hidden,
        second in proptest::option::of(1usize..=16),
        outputs in 1usize..=4,
        steps in 1u32..=50,
        pattern in pattern(),
        reset in reset(),
        timing in timings,
        readout in readout(),
    ) -> Case {
        Case { seed, inputs, hidden, second, outputs, steps, pattern, reset, timing, readout, extras: Extras::default() }
    }
}

/// Networks of 1 to 64 inputs and neurons (the range).
fn case(timings: BoxedStrategy<ResetTiming>) -> impl Strategy<Value = Case> {
    sized_case(timings, 1..=64)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(common::cases(128)))]

    #[test]
    fn fixed_point_event_equals_dense_bit_for_bit(case in case(timing().boxed()), frac_bits in 6u32..=20) {
        fixed_point_agrees(&case, frac_bits)?;
    }

    #[test]
    fn f32_event_agrees_with_dense(case in case(Just(ResetTiming::Delayed).boxed())) {
        f32_agrees(&case)?;
    }
}

fn extras() -> impl Strategy<Value = Extras> {
    (any::<bool>(), any::<bool>(), any::<bool>()).prop_map(|(recurrent, synapse, membrane_mean)| {
        Extras {
            recurrent,
            synapse,
            membrane_mean,
        }
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(common::cases(128)))]

    /// Recurrent projections, synapses and a membrane-mean readout term (what NIR graphs need).
    #[test]
    fn fixed_point_event_equals_dense_with_nir_extras(case in case(timing().boxed()), extras in extras(), frac_bits in 6u32..=20) {
        fixed_point_agrees(&Case { extras, ..case }, frac_bits)?;
    }

    #[test]
    fn f32_event_agrees_with_dense_with_nir_extras(case in case(Just(ResetTiming::Delayed).boxed()), extras in extras()) {
        f32_agrees(&Case { extras, ..case })?;
    }
}

/// Fixed point: event (every scheduler) and dense executors agree bit for bit on `case`.
fn fixed_point_agrees(case: &Case, frac_bits: u32) -> Result<(), TestCaseError> {
    let net = network(case);
    let stim = stimulus(case);
    let fixed = Fixed::new(frac_bits).unwrap();
    let (Ok(mut dense), Ok(mut event)) = (
        DenseExecutor::new(&net, fixed),
        EventExecutor::new(&net, fixed),
    ) else {
        // Only a threshold that rounds to 0 is rejected; β, θ ≥ 0.2 keep that from happening.
        return Err(TestCaseError::fail("fixed-point compile failed"));
    };
    let d = dense.run(&stim).unwrap().clone();
    let e = event.run(&stim).unwrap().clone();
    prop_assert_eq!(&d.spikes, &e.spikes);
    prop_assert_eq!(&d.spike_counts, &e.spike_counts);
    for (a, b) in d.counts.projections.iter().zip(&e.counts.projections) {
        prop_assert_eq!(a.dense_synops, b.dense_synops);
        prop_assert_eq!(a.effective_acs, b.effective_acs);
    }
    for (a, b) in d.counts.populations.iter().zip(&e.counts.populations) {
        prop_assert_eq!(a.synapse_updates, b.synapse_updates);
    }
    prop_assert_eq!(
        d.logits.iter().map(|z| z.to_bits()).collect::<Vec<_>>(),
        e.logits.iter().map(|z| z.to_bits()).collect::<Vec<_>>()
    );
    for p in 0..net.populations().len() {
        prop_assert_eq!(dense.membranes(p), event.membranes(p));
    }
    // The queued strategies: the same spikes, and the same work as each other except
    // scheduler bookkeeping (the calendar also counts skipped stale entries).
    let mut calendar = EventExecutor::with_scheduler(&net, fixed, SchedulerKind::Calendar).unwrap();
    let cal = calendar.run(&stim).unwrap().clone();
    prop_assert_eq!(&cal.spikes, &e.spikes);
    for p in 0..net.populations().len() {
        prop_assert_eq!(dense.membranes(p), calendar.membranes(p));
    }
    let mut queue =
        EventExecutor::with_scheduler(&net, fixed, SchedulerKind::PriorityQueue).unwrap();
    let q = queue.run(&stim).unwrap();
    prop_assert_eq!(&q.spikes, &e.spikes);
    let mut qc = q.counts.clone();
    for (a, b) in qc.populations.iter_mut().zip(&cal.counts.populations) {
        a.queue_ops = b.queue_ops;
    }
    prop_assert_eq!(&qc, &cal.counts);
    Ok(())
}

/// f32: spikes agree unless a membrane lies within the tolerance of θ, membranes agree within
/// the tolerance, and equal spikes give a bit-identical rate readout.
fn f32_agrees(case: &Case) -> Result<(), TestCaseError> {
    let net = network(case);
    let stim = stimulus(case);
    let mut dense = DenseExecutor::new(&net, Float).unwrap();
    dense.set_trace(true);
    let mut event = EventExecutor::new(&net, Float).unwrap();
    let d = dense.run(&stim).unwrap().clone();
    let e = event.run(&stim).unwrap().clone();
    // The documented f32 tolerance, relative to the largest membrane magnitude reached (plus θ).
    let scale = membrane_scale(&dense, &net);
    let tolerance = F32_TOLERANCE * scale;
    match first_divergence(&d, &e) {
        None => {
            if case.readout == ReadoutKind::SpikeRate && !case.extras.membrane_mean {
                prop_assert_eq!(
                    &d.logits,
                    &e.logits,
                    "same spikes give the same rate readout bit for bit"
                );
            }
            for p in 0..net.populations().len() {
                for (a, b) in dense.membranes(p).iter().zip(event.membranes(p)) {
                    prop_assert!(
                        (a - b).abs() <= tolerance,
                        "membrane {a} vs {b}, tolerance {tolerance}"
                    );
                }
            }
        }
        Some((p, t, neurons)) => {
            let n = net.populations()[p].size;
            let theta = net.populations()[p].lif.threshold;
            for i in neurons {
                let u = dense.membrane_trace(p)[t as usize * n + i as usize];
                prop_assert!(
                    (u - theta).abs() <= tolerance,
                    "population {p} step {t} neuron {i}: spikes differ but u = {u} is {} from θ = {theta} (tolerance {tolerance})",
                    (u - theta).abs()
                );
            }
        }
    }
    Ok(())
}

fn membrane_scale(dense: &DenseExecutor<Float>, net: &Network) -> f32 {
    (0..net.populations().len())
        .flat_map(|p| {
            dense
                .membrane_trace(p)
                .iter()
                .map(|u| u.abs())
                .chain(std::iter::once(net.populations()[p].lif.threshold))
        })
        .fold(1.0, f32::max)
}

/// The first `(population, step, neurons)` whose spikes differ (earliest step, then population).
fn first_divergence(d: &RunRecord, e: &RunRecord) -> Option<(usize, u32, Vec<u32>)> {
    let steps = d.counts.steps as u32;
    for t in 0..steps {
        for p in 0..d.spikes.len() {
            let at = |r: &RunRecord| {
                r.spikes[p]
                    .iter()
                    .filter(|s| s.step == t)
                    .map(|s| s.neuron)
                    .collect::<Vec<_>>()
            };
            let (a, b) = (at(d), at(e));
            if a != b {
                let differing = a
                    .iter()
                    .filter(|n| !b.contains(n))
                    .chain(b.iter().filter(|n| !a.contains(n)))
                    .copied()
                    .collect();
                return Some((p, t, differing));
            }
        }
    }
    None
}

/// The trainer's forward pass written the straightforward way (DESIGN §3.1).
fn trainer_forward(
    w1: &[f32],
    b1: &[f32],
    w2: &[f32],
    b2: &[f32],
    x: &[f32],
    steps: usize,
) -> Vec<f32> {
    let (n_in, n_h, n_out) = (5, 24, 3);
    let (beta, theta) = (0.9f32, 1.0f32);
    let mut u = vec![0.0f32; n_h];
    let mut count = vec![0.0f32; n_h];
    for t in 0..steps {
        for i in 0..n_h {
            let mut current = b1[i];
            for j in 0..n_in {
                current += w1[i * n_in + j] * x[t * n_in + j];
            }
            let reset = if u[i] - theta > 0.0 { 1.0 } else { 0.0 };
            u[i] = beta * u[i] + current - reset * theta;
            if u[i] - theta > 0.0 {
                count[i] += 1.0;
            }
        }
    }
    let r: Vec<f32> = count.iter().map(|c| c / steps as f32).collect();
    (0..n_out)
        .map(|k| {
            let mut z = b2[k];
            for j in 0..n_h {
                z += w2[k * n_h + j] * r[j];
            }
            z
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(common::cases(64)))]

    #[test]
    fn dense_f32_matches_the_trainer_bit_for_bit(seed in any::<u64>()) {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut draw = |n: usize, s: f32| (0..n).map(|_| rng.random_range(-s..s)).collect::<Vec<f32>>();
        let (w1, b1, w2, b2, x) = (draw(120, 1.2), draw(24, 0.6), draw(72, 1.0), draw(3, 0.3), draw(60, 2.0));
        let mut b = NetworkBuilder::new();
        let input = b.input("x", 5, InputKind::Real);
        let h = b.population("lif", 24, LifParams::default());
        b.projection("fc1", Source::Input(input), h, w1.clone(), b1.clone());
        b.readout("fc2", h, ReadoutKind::SpikeRate, w2.clone(), b2.clone());
        let net = b.build().unwrap();
        let want = trainer_forward(&w1, &b1, &w2, &b2, &x, 12);
        let mut dense = DenseExecutor::new(&net, Float).unwrap();
        prop_assert_eq!(&dense.run_frames(12, &x).unwrap().logits, &want);
        let mut stim = Stimulus::new(12);
        stim.push_frames(input, 5, &x, FrameEvents::EveryStep).unwrap();
        prop_assert_eq!(&dense.run(&stim).unwrap().logits, &want);
        let mut event = EventExecutor::new(&net, Float).unwrap();
        prop_assert_eq!(event.run(&stim).unwrap().predicted_class(), argmax(&want));
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(common::cases(32)))]

    /// A reused executor gives exactly what a fresh one gives, whatever ran before.
    #[test]
    fn executors_are_reusable(a in case(timing().boxed()), seed_b in any::<u64>()) {
        let net = network(&a);
        let b = Case { seed: seed_b, ..a.clone() };
        let (first, second) = (stimulus(&a), stimulus(&b));
        let mut event = EventExecutor::new(&net, Float).unwrap();
        let mut dense = DenseExecutor::new(&net, Float).unwrap();
        let fresh_event = event.run(&first).unwrap().clone();
        let fresh_dense = dense.run(&first).unwrap().clone();
        event.run(&second).unwrap();
        dense.run(&second).unwrap();
        prop_assert_eq!(event.run(&first).unwrap(), &fresh_event);
        prop_assert_eq!(dense.run(&first).unwrap(), &fresh_dense);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(common::cases(32)))]

    /// Populations of several 64-neuron words (bit sets, lanes and padding across words).
    #[test]
    fn wide_populations_agree(case in sized_case(timing().boxed(), 65..=200), frac_bits in 8u32..=16) {
        fixed_point_agrees(&case, frac_bits)?;
        if case.timing == ResetTiming::Delayed {
            f32_agrees(&case)?;
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(common::cases(64)))]

    /// A reset to zero gives the same spikes delayed (the trainer's) and immediate (snnTorch's
    /// import of NIR): the immediate form's `v_t` is the delayed form's `u_t`. This is why a
    /// model trained with `--reset zero` exports to NIR exactly.
    #[test]
    fn zero_reset_spikes_do_not_depend_on_the_timing(case in case(Just(ResetTiming::Delayed).boxed()), extras in extras(), frac_bits in 6u32..=20) {
        let run = |timing: ResetTiming| {
            let case = Case { reset: ResetMode::Zero, timing, extras, ..case.clone() };
            let (net, stim) = (network(&case), stimulus(&case));
            let float = DenseExecutor::new(&net, Float).unwrap().run(&stim).unwrap().clone();
            let fixed = Fixed::new(frac_bits).unwrap();
            let fixed = DenseExecutor::new(&net, fixed).unwrap().run(&stim).unwrap().clone();
            (float.spikes, float.logits, fixed.spikes)
        };
        let (delayed, immediate) = (run(ResetTiming::Delayed), run(ResetTiming::Immediate));
        prop_assert_eq!(&delayed.0, &immediate.0);
        prop_assert_eq!(&delayed.2, &immediate.2);
        if case.readout == ReadoutKind::SpikeRate && !extras.membrane_mean {
            prop_assert_eq!(&delayed.1, &immediate.1);
        }
    }
}
