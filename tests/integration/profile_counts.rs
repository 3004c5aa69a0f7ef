//! Two windows through `spikelane::profile`, every count worked out by hand.
//!
//! Network: 2 real inputs, `fc1` W1 = [[1, 0], [0.5, 0.5]], b1 = 0, 2 LIF neurons (β = 0.5,
//! θ = 1, delayed subtractive reset), readout `fc2` of the spike rates, W2 = [[1, −1], [0, 2]],
//! b2 = 0. T = 3 steps. Window A: x = (2, 0), (2, 0), (0, 0); window B: (0, 0), (0, 4), (0, 4).
//!
//! Window A. Currents I = (x0, 0.5 x0 + 0.5 x1).
//! - dense: t0 I = (2, 1): u = (2, 1), spikes n0. t1: u0 = 0.5·2 + 2 − 1 = 2 (spike),
//!   u1 = 0.5·1 + 1 = 1.5 (spike). t2 I = 0: u0 = 1 − 1 = 0, u1 = 0.75 − 1 = −0.25.
//!   3 spikes, r = (2/3, 1/3), z = (1/3, 2/3) → class 1. fc1 effective MACs: x0 ≠ 0 at t0, t1,
//!   column 0 has 2 non-zero weights → 4. Readout: r0 ≠ 0 (1 non-zero weight in column 0),
//!   r1 ≠ 0 (2) → 3.
//! - event: t0 x0 0 → 2 (one update of column 0: 2 MACs, touches n0 and n1); both stepped
//!   (2 membrane updates). x1 = 0 is no change (no work). t1: no input change; the neurons
//!   stepped at t0 get their next crossing predicted now (deferred by a step): n0 spiked, its
//!   reset step stays above θ (1 evaluation), n1 crosses after one closed-form step
//!   (1 evaluation); both cross at t1 itself, so they are due at once without a queue entry:
//!   2 crossing events, 2 updates, 2 spikes. t2: x0 2 → 0 (2 MACs, touches both, no catch-up,
//!   so no prediction): 2 updates, no spike. Totals: 6 updates, 2 evaluations, 0 queue ops.
//!
//! Window B. dense: t0 nothing; t1 I = (0, 2): u1 = 2 (spike); t2: u1 = 1 + 2 − 1 = 2 (spike).
//! r = (0, 2/3), z = (−2/3, 4/3) → class 1. fc1 effective MACs: x1 ≠ 0 at t1, t2, column 1 has
//! 1 non-zero weight → 2; readout 2. event: t0 nothing at all; t1 x1 0 → 4 touches only n1
//! (W1[0][1] = 0): 1 MAC, a one-step catch-up (1 update) and the step (1 update, spike); t2 its
//! deferred prediction (1 evaluation) makes it due at once: 1 crossing, 1 update, spike.
//! Totals: 3 updates, 1 evaluation, 0 queue ops; n0 is never touched in B.

use spikelane::profile::baselines::ann_equivalent;
use spikelane::profile::report::{ReportInputs, ReportMeta};
use spikelane::profile::{ProfileReport, WindowSet, run_encoder};
use spikelane_encoders::{Direct, SendOnDelta};
use spikelane_engine::{
    EnergyPreset, InputKind, LifParams, Network, NetworkBuilder, ReadoutKind, Source,
};

fn network() -> Network {
    let mut b = NetworkBuilder::new();
    let x = b.input("features", 2, InputKind::Real);
    let lif = b.population("lif", 2, LifParams::new(0.5, 1.0));
    b.projection(
        "fc1",
        Source::Input(x),
        lif,
        vec![1.0, 0.0, 0.5, 0.5],
        vec![0.0, 0.0],
    );
    b.readout(
        "fc2",
        lif,
        ReadoutKind::SpikeRate,
        vec![1.0, -1.0, 0.0, 2.0],
        vec![0.0, 0.0],
    );
    b.build().unwrap()
}

const X: [f32; 12] = [2.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 4.0, 0.0, 4.0];
const Y: [u8; 2] = [1, 0];

fn set() -> WindowSet<'static> {
    WindowSet {
        x: &X,
        y: &Y,
        steps: 3,
        features: 2,
    }
}

#[test]
fn every_count_of_two_windows_matches_the_hand_count() {
    let net = network();
    let run = run_encoder(&net, &Direct, &set()).unwrap();
    assert_eq!(run.predicted_event, vec![1, 1]);
    assert_eq!(run.predicted_dense, vec![1, 1]);
    assert_eq!(run.accuracy_event(&Y), 0.5);

    let e = &run.event;
    assert_eq!((e.runs, e.steps, e.input_events), (2, 6, 12));
    let fc1 = &e.projections[0];
    assert_eq!(
        (
            fc1.dense_synops,
            fc1.effective_macs,
            fc1.effective_acs,
            fc1.events
        ),
        (24, 5, 0, 3)
    );
    let lif = &e.populations[0];
    assert_eq!(lif.neuron_steps, 12);
    assert_eq!(lif.membrane_updates, 9);
    assert_eq!(lif.prediction_evals, 3);
    assert_eq!(lif.spikes, 5);
    assert_eq!(lif.crossing_events, 3);
    assert_eq!(lif.queue_ops, 0);
    assert_eq!((e.readout.dense_synops, e.readout.effective_macs), (8, 5));
    assert_eq!(e.events(), 12 + 5 + 3);

    let d = &run.dense;
    assert_eq!(d.input_events, 12);
    assert_eq!(
        (
            d.projections[0].dense_synops,
            d.projections[0].effective_macs
        ),
        (24, 6)
    );
    let lif = &d.populations[0];
    assert_eq!(
        (lif.membrane_updates, lif.spikes, lif.queue_ops),
        (12, 5, 0)
    );
    assert_eq!((d.readout.dense_synops, d.readout.effective_macs), (8, 5));

    let per_window: Vec<(u64, u64, u64, u64)> = run
        .per_window
        .iter()
        .map(|w| (w.events, w.effective_macs, w.membrane_updates, w.queue_ops))
        .collect();
    assert_eq!(
        per_window,
        vec![(6 + 3 + 2, 4 + 3, 6, 0), (6 + 2 + 1, 1 + 2, 3, 0)]
    );
}

#[test]
fn send_on_delta_sends_three_events_for_the_same_work() {
    let net = network();
    let delta = SendOnDelta::uniform(1.0).unwrap();
    let run = run_encoder(&net, &delta, &set()).unwrap();
    let direct = run_encoder(&net, &Direct, &set()).unwrap();
    // A: x0 at t0 (0 → 2) and t2 (2 → 0); B: x1 at t1 (0 → 4).
    assert_eq!(run.event.input_events, 3);
    assert_eq!(run.event.events(), 3 + 5 + 3);
    let mut same = run.event.clone();
    same.input_events = direct.event.input_events;
    assert_eq!(same, direct.event);
}

#[test]
fn energies_of_the_two_windows_match_the_hand_count() {
    let net = network();
    let run = run_encoder(&net, &Direct, &set()).unwrap();
    let presets = [
        EnergyPreset::builtin("cmos45-fp32").unwrap(),
        EnergyPreset::builtin("loihi").unwrap(),
    ];
    let report = ProfileReport::new(
        &run,
        ReportInputs {
            meta: ReportMeta {
                model_file: "hand".into(),
                windows_file: "hand".into(),
                split: "test".into(),
            },
            arithmetic: "f32".into(),
            encoder: &Direct,
            encoder_config: String::new(),
            trained: &net,
            samples: 3,
            labels: &Y,
            presets: &presets,
            baselines: vec![ann_equivalent(&net, 3)],
        },
    );
    assert_eq!(report.baselines[0].macs_per_window, 3 * 4 + 4);
    let close = |a: f64, b: f64| (a - b).abs() < 1e-9 * b.abs().max(1.0);
    // cmos45-fp32: MAC 4.6, update 5.5, queue 0.9, idle 0.
    let fp = &report.energy[0].total_pj;
    // event: lif 5·4.6 + (9 + 3)·5.5 + 0·0.9 = 89; readout 5·4.6 = 23.
    assert!(close(fp.event, 112.0), "{}", fp.event);
    // dense: lif 24·4.6 + 12·5.5 = 176.4; readout 8·4.6 = 36.8.
    assert!(close(fp.dense, 213.2), "{}", fp.dense);
    // dense with zero-skipping: lif 6·4.6 + 12·5.5 = 93.6; readout 5·4.6 = 23.
    assert!(close(fp.dense_zero_skip, 116.6), "{}", fp.dense_zero_skip);
    // ANN-equivalent: 2 windows · 16 MACs · 4.6.
    assert!(close(fp.ann, 147.2), "{}", fp.ann);
    let lif = &report.energy[0].layers[0];
    assert!(close(lif.event_breakdown.mac_pj, 23.0));
    assert!(close(lif.event_breakdown.update_pj, 66.0));
    assert_eq!(lif.event_breakdown.queue_pj, 0.0);
    assert!(close(lif.event_breakdown.total(), lif.event_pj));
    // loihi: MAC = AC = 23.6, update 81, idle 52: lif 5·23.6 + 12·81 + 3·52, readout 5·23.6.
    let loihi = &report.energy[1].total_pj;
    assert!(
        close(loihi.event, 118.0 + 972.0 + 156.0 + 118.0),
        "{}",
        loihi.event
    );
    assert!(close(report.energy[0].event_over_dense, 112.0 / 213.2));
    assert_eq!(report.accuracy.event, Some(0.5));
    assert_eq!(report.totals.event.activation_sparsity, 1.0 - 5.0 / 12.0);
    assert!(report.verdict.iter().any(|v| v.contains("cmos45-fp32")));
}

/// Data movement of the two windows (rules of `spikelane_engine::memory`), by hand from the
/// counts above. Footprint: (2·2 + 2) + (2·2 + 2) = 12 parameters, 2·3 = 6 state words, all in
/// the 8 KB SRAM: 5 pJ per fp32 word, 20 pJ per event.
/// - event lif: 5 weights; state reads 2·9 (u, I) + 5 (I per MAC) + 5 (spike counters) = 28,
///   writes 9 + 5 + 5 = 19; 3 routed changes: 25 + 47·5 + 60 = 320. Readout: 5 weights and
///   2·2 rates: 45. With compute 112: (112 + 365) / 2 = 238.5 per window.
/// - dense lif: 24 weights, 24 / 2 = 12 input reads, 12 + 5 state reads and writes:
///   120 + 29·5 + 17·5 = 350; readout 8 weights + 4 rates = 60. (213.2 + 410) / 2 = 311.6.
/// - ANN, one window: fc1 12 weights, 3·2 input reads, 6 neuron-steps read and written:
///   60 + 30 + 60 = 150, readout 4 weights + 2 inputs = 30; compute 16·4.6: 73.6 + 180 = 253.6.
///   int8 (1.25 pJ per weight, 2.5 per state word, MAC 0.23): 15 + 15 + 30 + 5 + 5 + 16·0.23.
#[test]
fn data_movement_of_the_two_windows_matches_the_hand_count() {
    let net = network();
    let run = run_encoder(&net, &Direct, &set()).unwrap();
    let presets = [
        EnergyPreset::builtin("cmos45-fp32").unwrap(),
        EnergyPreset::builtin("loihi").unwrap(),
    ];
    let report = ProfileReport::new(
        &run,
        ReportInputs {
            meta: ReportMeta {
                model_file: "hand".into(),
                windows_file: "hand".into(),
                split: "test".into(),
            },
            arithmetic: "f32".into(),
            encoder: &Direct,
            encoder_config: String::new(),
            trained: &net,
            samples: 3,
            labels: &Y,
            presets: &presets,
            baselines: vec![ann_equivalent(&net, 3)],
        },
    );
    let close = |a: f64, b: f64| (a - b).abs() < 1e-9 * b.abs().max(1.0);
    let d = &report.energy[0].deployment;
    assert!(close(d.event.compute_pj, 56.0), "{:?}", d.event);
    assert!(close(d.event.memory_pj, 182.5), "{:?}", d.event);
    assert!(close(d.event.total_pj, 238.5), "{:?}", d.event);
    assert!(close(d.dense.total_pj, 311.6), "{:?}", d.dense);
    assert!(close(d.ann.total_pj, 253.6), "{:?}", d.ann);
    assert!(close(d.ann_fp32.total_pj, 253.6), "{:?}", d.ann_fp32);
    assert!(
        close(d.ann_int8.total_pj, 70.0 + 16.0 * 0.23),
        "{:?}",
        d.ann_int8
    );
    assert!(close(d.event_over_ann_int8, 238.5 / 73.68));
    let lif = &report.energy[0].layers[0];
    assert!(close(lif.event_memory.route_pj, 60.0));
    assert!(close(lif.event_memory.state_pj, 235.0));
    assert!(close(lif.dense_memory.total(), 350.0));
    assert!(close(lif.ann_memory.total(), 300.0));
    // Loihi charges routing only: 3 events · 1.7 pJ over two windows; its ANN figures at
    // 45 nm are the same as under cmos45-fp32.
    let l = &report.energy[1].deployment;
    assert!(close(l.event.memory_pj, 2.55), "{:?}", l.event);
    assert!(close(l.ann_fp32.total_pj, 253.6));
    assert!(
        report
            .verdict
            .iter()
            .any(|v| v.starts_with("cmos45-fp32 with data movement") && v.contains("int8"))
    );
}
