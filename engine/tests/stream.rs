//! The streaming executor ([`StreamNet`]) against offline runs of the executors, over random
//! networks and inputs (every reset mode and timing, both readouts, one or two populations,
//! real and spike inputs, both precisions): windowed updates equal the dense executor on each
//! window bit for bit, continuous updates equal the dense executor on the prefix bit for bit
//! (and the event executor bit for bit in fixed point, within tolerance in f32); per-update
//! counts equal the offline counts by the identities of the module docs. Then hand-worked
//! counts, errors, reset and energy.

mod common;

use common::{Case, Extras, InputPattern, network, stimulus};
use proptest::prelude::*;
use spikelane_engine::*;

fn step_events(stim: &Stimulus, t: u32) -> Vec<StepEvent> {
    stim.events()
        .iter()
        .filter(|e| e.step == t)
        .map(|e| StepEvent {
            group: e.group,
            index: e.index,
            kind: e.kind,
        })
        .collect()
}

/// Step-major frames of the held inputs: real inputs hold their last value, spike inputs are 1
/// in the step of their spike.
fn held_frames(net: &Network, stim: &Stimulus) -> Vec<f32> {
    let width = net.input_width();
    let offsets: Vec<usize> = net
        .inputs()
        .iter()
        .scan(0, |o, g| {
            *o += g.size;
            Some(*o - g.size)
        })
        .collect();
    let mut held = vec![0.0f32; width];
    let mut frames = Vec::new();
    for t in 0..stim.steps() {
        for (g, group) in net.inputs().iter().enumerate() {
            if group.kind == InputKind::Spike {
                held[offsets[g]..offsets[g] + group.size].fill(0.0);
            }
        }
        for e in stim.events().iter().filter(|e| e.step == t) {
            held[offsets[e.group.0] + e.index] = match e.kind {
                EventKind::Set(v) => v,
                EventKind::Spike => 1.0,
            };
        }
        frames.extend_from_slice(&held);
    }
    frames
}

/// `(MACs, ACs)` of the projections from input groups in `counts`, and the ACs of the
/// projections from populations.
fn input_ops(net: &Network, counts: &OpCounts) -> (u64, u64, u64) {
    let mut out = (0, 0, 0);
    for (spec, c) in net.projections().iter().zip(&counts.projections) {
        match spec.source {
            Source::Input(_) => {
                out.0 += c.effective_macs;
                out.1 += c.effective_acs;
            }
            Source::Population(_) => out.2 += c.effective_acs,
        }
    }
    out
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn spikes(counts: &OpCounts) -> u64 {
    counts.populations.iter().map(|p| p.spikes).sum()
}

/// Whether step `t` computes its input part: it has an event, is the first, or follows a step
/// with spike inputs.
fn fresh(stim: &Stimulus, t: u32) -> bool {
    let has = |t: u32, spikes: bool| {
        stim.events()
            .iter()
            .any(|e| e.step == t && (!spikes || e.kind == EventKind::Spike))
    };
    t == 0 || has(t, false) || has(t - 1, true)
}

/// Windowed updates against the dense executor run on each window of held inputs.
fn windowed_agrees<P: StreamPrecision + Copy>(
    case: &Case,
    precision: P,
    window: usize,
) -> Result<(), TestCaseError> {
    let net = network(case);
    let stim = stimulus(case);
    let frames = held_frames(&net, &stim);
    let width = net.input_width();
    let stream = StreamNet::new(&net, precision, StreamMode::Windowed, window).unwrap();
    let mut vehicle = stream.state();
    let mut dense = DenseExecutor::new(&net, precision).unwrap();
    let mut one_step = DenseExecutor::new(&net, precision).unwrap();
    let n = stim.steps() as usize;
    let (mut step_ops, mut profile_input_ops) = (Vec::new(), 0);
    for k in 0..n {
        let events = step_events(&stim, k as u32);
        let counts = {
            let out = stream.step(&mut vehicle, &events).unwrap();
            if k + 1 >= window {
                let rec = dense
                    .run_frames(
                        window as u32,
                        &frames[(k + 1 - window) * width..(k + 1) * width],
                    )
                    .unwrap();
                prop_assert_eq!(bits(out.logits.unwrap()), bits(&rec.logits), "step {}", k);
            } else {
                prop_assert!(out.logits.is_none());
            }
            out.counts
        };
        // This step's input part, as the dense executor counts it at a step with these inputs.
        let rec = one_step
            .run_frames(1, &frames[k * width..(k + 1) * width])
            .unwrap();
        let (m, a, _) = input_ops(&net, &rec.counts);
        step_ops.push(m + a);
        let (m, a) = if fresh(&stim, k as u32) {
            (m, a)
        } else {
            (0, 0)
        };
        let mut want = UpdateCounts {
            macs: m,
            acs: a,
            membrane_updates: 0,
            events: events.len() as u64,
        };
        if k + 1 >= window {
            let rec = dense.record();
            let (im, ia, pop_acs) = input_ops(&net, &rec.counts);
            profile_input_ops += im + ia;
            want.macs += rec.counts.readout.effective_macs;
            want.acs += pop_acs;
            want.membrane_updates = rec.counts.membrane_updates();
            want.events += spikes(&rec.counts);
            for p in 0..net.populations().len() {
                prop_assert_eq!(
                    bits(&stream.membranes(&vehicle, p)),
                    bits(&dense.membranes(p))
                );
            }
        }
        prop_assert_eq!(counts, want, "step {}", k);
    }
    if n >= window {
        // Each step's part counted once per window that holds it.
        let c = |t: usize| (t + 1).min(window).min(n - t).min(n - window + 1) as u64;
        let weighted: u64 = step_ops.iter().enumerate().map(|(t, m)| c(t) * m).sum();
        prop_assert_eq!(profile_input_ops, weighted);
    }
    Ok(())
}

/// `z = b + Σ_j W[k][j] r_j`, `j` ascending, and its effective MACs.
fn readout(net: &Network, r: &[f32]) -> (Vec<f32>, u64) {
    let ro = net.readout();
    let n = r.len();
    let z = ro
        .bias
        .iter()
        .enumerate()
        .map(|(k, &b)| (0..n).fold(b, |acc, j| acc + ro.weights[k * n + j] * r[j]))
        .collect();
    let macs = (0..n)
        .filter(|&j| r[j] != 0.0)
        .map(|j| {
            (0..ro.outputs)
                .filter(|&k| ro.weights[k * n + j] != 0.0)
                .count() as u64
        })
        .sum();
    (z, macs)
}

/// The first `n` steps of `stim`.
fn prefix(stim: &Stimulus, n: u32) -> Stimulus {
    let mut s = Stimulus::new(n);
    for e in stim.events().iter().filter(|e| e.step < n) {
        match e.kind {
            EventKind::Set(v) => s.set(e.step, e.group, e.index, v).unwrap(),
            EventKind::Spike => s.spike(e.step, e.group, e.index).unwrap(),
        }
    }
    s
}

/// How a continuous run is held against the event executor.
#[derive(Clone, Copy, PartialEq)]
enum EventCheck {
    /// Spikes and membranes bit for bit (fixed point).
    Exact,
    /// With the same spikes, membranes within the f32 tolerance (delayed reset timing, as in
    /// `equivalence.rs`).
    Tolerance,
    None,
}

/// Continuous updates against the dense executor run on the prefix up to each step (bit for
/// bit), and the event executor on the same prefix (`check`).
fn continuous_agrees<P: StreamPrecision + Copy>(
    case: &Case,
    precision: P,
    window: usize,
    check: EventCheck,
) -> Result<(), TestCaseError> {
    let net = network(case);
    let stim = stimulus(case);
    let stream = StreamNet::new(&net, precision, StreamMode::Continuous, window).unwrap();
    let mut vehicle = stream.state();
    let mut dense = DenseExecutor::new(&net, precision).unwrap();
    dense.set_trace(true);
    let mut event = EventExecutor::new(&net, precision).unwrap();
    let ro = net.readout();
    let source = ro.source.0;
    let neurons: u64 = net.populations().iter().map(|p| p.size as u64).sum();
    let mut before = OpCounts::default();
    let mut total = UpdateCounts::default();
    let mut readout_macs = 0;
    for k in 0..stim.steps() {
        let events = step_events(&stim, k);
        let out = stream.step(&mut vehicle, &events).unwrap();
        let (logits, counts) = (out.logits.map(<[f32]>::to_vec), out.counts);
        total += counts;
        let head = prefix(&stim, k + 1);
        let rec = dense.run(&head).unwrap().clone();
        for p in 0..net.populations().len() {
            prop_assert_eq!(
                bits(&stream.membranes(&vehicle, p)),
                bits(&dense.membranes(p)),
                "step {}",
                k
            );
        }
        // This step's operations: the difference of the prefixes' counts.
        let (m1, a1, p1) = input_ops(&net, &rec.counts);
        let (m0, a0, p0) = input_ops(&net, &before);
        let step_macs = if fresh(&stim, k) { m1 - m0 } else { 0 };
        let step_spikes = spikes(&rec.counts) - spikes(&before);
        let mut want = UpdateCounts {
            macs: step_macs,
            acs: (a1 - a0) + (p1 - p0),
            membrane_updates: neurons,
            events: events.len() as u64 + step_spikes,
        };
        if k as usize + 1 >= window {
            let first = k + 1 - window as u32;
            let (z, macs) = match ro.kind {
                ReadoutKind::SpikeRate => {
                    let mut r = vec![0.0f32; net.populations()[source].size];
                    for s in rec.spikes[source].iter().filter(|s| s.step >= first) {
                        r[s.neuron as usize] += 1.0;
                    }
                    readout(
                        &net,
                        &r.iter().map(|c| c / window as f32).collect::<Vec<_>>(),
                    )
                }
                ReadoutKind::MembraneFinal => readout(&net, &dense.membranes(source)),
                ReadoutKind::MembraneMean => unreachable!("StreamNet refuses it"),
            };
            if ro.kind == ReadoutKind::MembraneFinal {
                prop_assert_eq!(bits(&z), bits(&rec.logits));
            }
            prop_assert_eq!(bits(logits.as_deref().unwrap()), bits(&z), "step {}", k);
            want.macs += macs;
            readout_macs += macs;
        } else {
            prop_assert!(logits.is_none());
        }
        prop_assert_eq!(counts, want, "step {}", k);
        before = rec.counts;
        // The event executor on the same prefix.
        let e = event.run(&head).unwrap().clone();
        if check == EventCheck::Exact {
            prop_assert_eq!(&e.spikes, &rec.spikes);
            for p in 0..net.populations().len() {
                prop_assert_eq!(
                    bits(&event.membranes(p)),
                    bits(&stream.membranes(&vehicle, p))
                );
            }
        } else if check == EventCheck::Tolerance && e.spikes == rec.spikes {
            let scale = (0..net.populations().len())
                .flat_map(|p| dense.membrane_trace(p).iter().map(|u| u.abs()))
                .chain(net.populations().iter().map(|p| p.lif.threshold))
                .fold(1.0f32, f32::max);
            for p in 0..net.populations().len() {
                for (a, b) in event.membranes(p).iter().zip(stream.membranes(&vehicle, p)) {
                    prop_assert!((a - b).abs() <= F32_TOLERANCE * scale, "{} vs {}", a, b);
                }
            }
        }
    }
    // Sums over the steps against one offline run of all of them.
    let full = &dense.run(&stim).unwrap().counts;
    let (m, a, p) = input_ops(&net, full);
    prop_assert_eq!(total.acs, a + p);
    prop_assert_eq!(total.membrane_updates, full.membrane_updates());
    prop_assert_eq!(total.events, full.events());
    let every_step = (0..stim.steps()).all(|t| !step_events(&stim, t).is_empty());
    if every_step {
        prop_assert_eq!(total.macs, m + readout_macs);
    } else {
        prop_assert!(total.macs <= m + readout_macs);
    }
    Ok(())
}

fn pattern() -> impl Strategy<Value = InputPattern> {
    prop_oneof![
        Just(InputPattern::Sparse),
        Just(InputPattern::Dense),
        Just(InputPattern::Constant),
        Just(InputPattern::Spikes)
    ]
}

prop_compose! {
    fn case()(
        seed in any::<u64>(),
        inputs in 1usize..=12,
        hidden in 1usize..=40,
        second in proptest::option::of(1usize..=12),
        outputs in 1usize..=4,
        steps in 1u32..=30,
        pattern in pattern(),
        reset in prop_oneof![Just(ResetMode::Subtract), Just(ResetMode::Zero), Just(ResetMode::None)],
        timing in prop_oneof![Just(ResetTiming::Delayed), Just(ResetTiming::Immediate)],
        readout in prop_oneof![Just(ReadoutKind::SpikeRate), Just(ReadoutKind::MembraneFinal)],
    ) -> Case {
        Case { seed, inputs, hidden, second, outputs, steps, pattern, reset, timing, readout, extras: Extras::default() }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(common::cases(96)))]

    #[test]
    fn windowed_f32_equals_dense_windows(case in case(), window in 1usize..=12) {
        windowed_agrees(&case, Float, window)?;
    }

    #[test]
    fn windowed_fixed_equals_dense_windows(case in case(), window in 1usize..=12, frac in 6u32..=16) {
        windowed_agrees(&case, Fixed::new(frac).unwrap(), window)?;
    }

    #[test]
    fn continuous_f32_equals_offline_runs(case in case(), window in 1usize..=12) {
        let check = if case.timing == ResetTiming::Delayed { EventCheck::Tolerance } else { EventCheck::None };
        continuous_agrees(&case, Float, window, check)?;
    }

    #[test]
    fn continuous_fixed_equals_offline_runs(case in case(), window in 1usize..=12, frac in 6u32..=16) {
        continuous_agrees(&case, Fixed::new(frac).unwrap(), window, EventCheck::Exact)?;
    }
}

/// 2 real inputs -> 3 LIF (β = 0.5, θ = 1) -> rate readout 2 x 3, windows of 2 steps, 3 steps:
/// x = (1, 0) at t0 (2 events), nothing at t1, x0 = 0 at t2 (1 event).
/// Currents `I = (1.2 x0, 0, 0.3 x0 - 0.2 x1)`: (1.2, 0, 0.3) at t0 and t1, 0 at t2; their MACs:
/// x0 ≠ 0 times the 2 non-zero weights of column 0 = 2 at t0, none at t1 (no event: reused),
/// 0 at t2 (x = 0).
fn hand_case() -> (Network, [Vec<StepEvent>; 3]) {
    let mut b = NetworkBuilder::new();
    let x = b.input("x", 2, InputKind::Real);
    let h = b.population("h", 3, LifParams::new(0.5, 1.0));
    b.projection(
        "fc1",
        Source::Input(x),
        h,
        vec![1.2, 0.0, 0.0, 0.0, 0.3, -0.2],
        vec![0.0; 3],
    );
    b.readout(
        "fc2",
        h,
        ReadoutKind::SpikeRate,
        vec![1.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        vec![0.0, 0.0],
    );
    let events = [
        vec![StepEvent::set(x, 0, 1.0), StepEvent::set(x, 1, 0.0)],
        vec![],
        vec![StepEvent::set(x, 0, 0.0)],
    ];
    (b.build().unwrap(), events)
}

/// Continuous: n0 = 1.2 (spike), 0.6 + 1.2 - 1 = 0.8, 0.4; n2 = 0.3, 0.45, 0.225.
/// t1: rate over t0, t1 = (1/2, 0, 0): z = (0.5, 0), 1 readout MAC (column 0 has one non-zero
/// weight). t2: rate over t1, t2 = 0: z = 0, no readout MAC.
#[test]
fn hand_counted_continuous() {
    let (net, events) = hand_case();
    let stream = StreamNet::new(&net, Float, StreamMode::Continuous, 2).unwrap();
    let mut v = stream.state();
    let counts = |macs, membrane_updates, events| UpdateCounts {
        macs,
        acs: 0,
        membrane_updates,
        events,
    };
    let out = stream.step(&mut v, &events[0]).unwrap();
    assert_eq!((out.logits, out.counts), (None, counts(2, 3, 2 + 1)));
    let out = stream.step(&mut v, &events[1]).unwrap();
    assert_eq!(out.logits, Some(&[0.5, 0.0][..]));
    assert_eq!(out.counts, counts(1, 3, 0));
    let out = stream.step(&mut v, &events[2]).unwrap();
    assert_eq!(out.logits, Some(&[0.0, 0.0][..]));
    assert_eq!(out.counts, counts(0, 3, 1));
    let u = stream.membranes(&v, 0);
    assert!((u[0] - 0.4).abs() < 1e-6 && u[1] == 0.0 && (u[2] - 0.225).abs() < 1e-6);
}

/// Windowed: t0 only computes its current (no window yet). t1: the window t0, t1 from rest is
/// the continuous run's first two steps: 1 spike, 6 membrane updates, z = (0.5, 0). t2: the
/// window t1, t2 from rest: n0 = 1.2 (spike), 0.6 - 1 = -0.4; n2 = 0.3, 0.15: 1 spike,
/// z = (0.5, 0), 1 readout MAC, and t2's current costs nothing (x = 0).
#[test]
fn hand_counted_windowed() {
    let (net, events) = hand_case();
    let stream = StreamNet::new(&net, Float, StreamMode::Windowed, 2).unwrap();
    let mut v = stream.state();
    let counts = |macs, membrane_updates, events| UpdateCounts {
        macs,
        acs: 0,
        membrane_updates,
        events,
    };
    let out = stream.step(&mut v, &events[0]).unwrap();
    assert_eq!((out.logits, out.counts), (None, counts(2, 0, 2)));
    let out = stream.step(&mut v, &events[1]).unwrap();
    assert_eq!(out.logits, Some(&[0.5, 0.0][..]));
    assert_eq!(out.counts, counts(1, 6, 1));
    let out = stream.step(&mut v, &events[2]).unwrap();
    assert_eq!(out.logits, Some(&[0.5, 0.0][..]));
    assert_eq!(out.counts, counts(1, 6, 1 + 1));
    let u = stream.membranes(&v, 0);
    assert!((u[0] + 0.4).abs() < 1e-6 && u[1] == 0.0 && (u[2] - 0.15).abs() < 1e-6);
}

/// Two-population network with spike inputs: ACs of both kinds, counted by hand.
/// Spike inputs s0, s1 -> 2 LIF (β = 0, θ = 0.5, W = [[1, 0], [1, 1]]) -> 1 LIF
/// (β = 0, θ = 0.5, W = [[0.6, 0]]) -> rate readout 1 x 1, continuous, window 1.
/// t0: s0 spikes: 1 event, ACs 2 (column 0 has 2 non-zero weights); h = (1, 1) spike (2);
/// h2 current 0.6 from h0's spike (1 AC; h1's column is zero) spikes; 3 spikes.
#[test]
fn hand_counted_spike_inputs_and_hidden_projection() {
    let mut b = NetworkBuilder::new();
    let x = b.input("s", 2, InputKind::Spike);
    let h = b.population("h", 2, LifParams::new(0.0, 0.5));
    let h2 = b.population("h2", 1, LifParams::new(0.0, 0.5));
    b.projection(
        "a",
        Source::Input(x),
        h,
        vec![1.0, 0.0, 1.0, 1.0],
        vec![0.0; 2],
    );
    b.projection("b", Source::Population(h), h2, vec![0.6, 0.0], vec![0.0]);
    b.readout("r", h2, ReadoutKind::SpikeRate, vec![2.0], vec![0.0]);
    let net = b.build().unwrap();
    let stream = StreamNet::new(&net, Float, StreamMode::Continuous, 1).unwrap();
    let mut v = stream.state();
    let out = stream.step(&mut v, &[StepEvent::spike(x, 0)]).unwrap();
    assert_eq!(out.logits, Some(&[2.0][..]));
    let want = UpdateCounts {
        macs: 1,
        acs: 3,
        membrane_updates: 3,
        events: 1 + 3,
    };
    assert_eq!(out.counts, want);
    // t1: no event, but the spike input is 0 again: the part is recomputed, nothing spikes.
    let out = stream.step(&mut v, &[]).unwrap();
    assert_eq!(out.logits, Some(&[0.0][..]));
    let want = UpdateCounts {
        membrane_updates: 3,
        ..UpdateCounts::default()
    };
    assert_eq!(out.counts, want);
}

#[test]
fn bad_events_are_refused_and_leave_the_state_unchanged() {
    let (net, events) = hand_case();
    let x = InputId(0);
    let stream = StreamNet::new(&net, Float, StreamMode::Windowed, 2).unwrap();
    let (mut v, mut fresh) = (stream.state(), stream.state());
    stream.step(&mut v, &events[0]).unwrap();
    stream.step(&mut fresh, &events[0]).unwrap();
    let bad = [
        vec![StepEvent::set(InputId(3), 0, 1.0)],
        vec![StepEvent::set(x, 2, 1.0)],
        vec![StepEvent::spike(x, 0)],
        vec![StepEvent::set(x, 0, f32::NAN)],
        vec![StepEvent::set(x, 1, 1.0), StepEvent::set(x, 0, 1.0)],
        vec![StepEvent::set(x, 0, 1.0), StepEvent::set(x, 0, 2.0)],
    ];
    let messages: Vec<String> = bad
        .iter()
        .map(|e| stream.step(&mut v, e).unwrap_err().to_string())
        .collect();
    assert!(
        messages[0].contains("input group #3 does not exist"),
        "{messages:?}"
    );
    assert!(messages[1].contains("index 2 is outside input group 'x' of size 2"));
    assert!(messages[2].contains("takes value (Set) events"));
    assert!(messages[3].contains("NaN") && messages[3].contains("not finite"));
    assert!(messages[4].contains("strictly increasing"));
    assert!(messages[5].contains("strictly increasing"));
    let a = stream.step(&mut v, &events[1]).unwrap();
    let (logits, counts) = (a.logits.map(<[f32]>::to_vec), a.counts);
    let b = stream.step(&mut fresh, &events[1]).unwrap();
    assert_eq!((logits.as_deref(), counts), (b.logits, b.counts));
}

#[test]
fn reset_is_a_fresh_state() {
    let (net, events) = hand_case();
    for mode in [StreamMode::Windowed, StreamMode::Continuous] {
        let stream = StreamNet::new(&net, Float, mode, 2).unwrap();
        let mut v = stream.state();
        for e in &events {
            stream.step(&mut v, e).unwrap();
        }
        v.reset();
        assert_eq!(v.steps(), 0);
        let mut fresh = stream.state();
        for e in &events {
            let a = stream.step(&mut v, e).unwrap();
            let (logits, counts) = (a.logits.map(<[f32]>::to_vec), a.counts);
            let b = stream.step(&mut fresh, e).unwrap();
            assert_eq!((logits.as_deref(), counts), (b.logits, b.counts));
        }
    }
}

#[test]
fn unsupported_networks_and_windows_are_refused() {
    let (net, _) = hand_case();
    let err = StreamNet::new(&net, Float, StreamMode::Windowed, 0)
        .err()
        .unwrap();
    assert!(err.to_string().contains("window_steps = 0"), "{err}");
    let mut b = NetworkBuilder::new();
    let x = b.input("x", 1, InputKind::Real);
    let h = b.population("h", 1, LifParams::default());
    let h2 = b.population("h2", 1, LifParams::default());
    b.projection("a", Source::Input(x), h, vec![1.0], vec![0.0]);
    b.projection("b", Source::Population(h), h2, vec![1.0], vec![0.0]);
    b.projection("c", Source::Input(x), h2, vec![1.0], vec![0.0]);
    b.readout("r", h2, ReadoutKind::SpikeRate, vec![1.0], vec![0.0]);
    let err = StreamNet::new(&b.build().unwrap(), Float, StreamMode::Continuous, 4)
        .err()
        .unwrap();
    assert!(
        err.to_string()
            .contains("projection 'c' from an input group comes after"),
        "{err}"
    );
}

#[test]
fn stream_nets_are_shared_between_threads() {
    fn shared<T: Send + Sync>() {}
    shared::<StreamNet<Float>>();
    shared::<StreamNet<Fixed>>();
    fn sent<T: Send>() {}
    sent::<VehicleNet<Float>>();
}

/// An update's energy is [`EnergyReport`]'s event energy of the same counts: on a dense run
/// (no idle neuron, no prediction or queue) both formulas see the same operations.
#[test]
fn update_energy_is_the_report_formula() {
    let case = Case {
        seed: 5,
        inputs: 5,
        hidden: 24,
        second: Some(4),
        outputs: 3,
        steps: 12,
        pattern: InputPattern::Dense,
        reset: ResetMode::Subtract,
        timing: ResetTiming::Delayed,
        readout: ReadoutKind::SpikeRate,
        extras: Extras::default(),
    };
    let net = network(&case);
    let mut dense = DenseExecutor::new(&net, Float).unwrap();
    let c = &dense.run(&stimulus(&case)).unwrap().counts;
    let (_, macs, acs) = c.synaptic_totals();
    let counts = UpdateCounts {
        macs,
        acs,
        membrane_updates: c.membrane_updates(),
        events: c.events(),
    };
    for preset in EnergyPreset::builtins() {
        let report = EnergyReport::new(c, &preset);
        let got = preset.update_energy_pj(&counts);
        assert!(
            (got - report.total_event_pj).abs() <= 1e-9 * report.total_event_pj,
            "{}: {got} vs {}",
            preset.name,
            report.total_event_pj
        );
    }
}
