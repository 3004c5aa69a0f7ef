//! Operation counts and energies of small networks, worked out by hand.

use spikelane_engine::*;

/// The default active-set strategy on [`real_input_case`] (`max_k` = steps left after `t`).
/// No neuron is active at rest (zero bias). t0: n0, n2 touched, so their block (all three)
/// steps: n0 = 1.2 spikes (active); n2 = 0.3, bound over the 3 steps left
/// `max(0.3, 0.5^3·0.3 + 1.75·0.3 = 0.5625) < 1`: quiet. t1: n0 active, the block steps:
/// n0 = 0.6 + 1.2 - 1 = 0.8, bound `0.25·0.8 + 1.5·1.2 = 2 > 1`: stays active; n2 = 0.45.
/// t2: x0 = 0 touches n0, n2: n0 steps to 0.4 (I = 0: quiet), n2 to 0.225 (quiet).
/// t3: nothing to do; the membranes are advanced one step when read.
#[test]
fn real_input_active_set_counts() {
    let (net, stim) = real_input_case();
    let mut event = EventExecutor::new(&net, Float).unwrap();
    let rec = event.run(&stim).unwrap().clone();
    assert_eq!(rec.logits, vec![0.25, 0.0]);
    assert_eq!(rec.spikes[0], vec![Spike { step: 0, neuron: 0 }]);
    let h = &rec.counts.populations[0];
    // The three neurons form one block, stepped whole at t0 (touched), t1 (n0 active after
    // its spike) and t2 (touched): 9 updates; at t3 nothing is touched or active, so nothing
    // steps. Bounds are evaluated for a stepped neuron that did not spike and was touched or
    // has just reset: n2 at t0, n0 at t1 (after its spike), n0 and n2 at t2; n0's spike at t0
    // keeps it active without one, and the untouched n1 keeps its status (inactive) without one.
    assert_eq!((h.membrane_updates, h.prediction_evals), (9, 4));
    assert_eq!((h.queue_ops, h.crossing_events, h.spikes), (0, 0, 1));
    assert_eq!(rec.counts.projections[0].effective_macs, 4);
    assert_eq!(rec.counts.events(), 3 + 1);
    let m = event.membranes(0);
    assert!(
        (m[0] - 0.2).abs() < 1e-7 && m[1] == 0.0 && (m[2] - 0.1125).abs() < 1e-7,
        "{m:?}"
    );
}

/// 2 real inputs -> 3 LIF (β = 0.5, θ = 1) -> rate readout 2 x 3, four steps:
/// x0 = 1 at t = 0, x1 = 0 at t = 0 (no change), x0 = 0 at t = 2.
/// Currents: n0 = 1.2 x0, n1 = 0, n2 = 0.3 x0 - 0.2 x1.
/// n0: 1.2 (spike), 0.6 + 1.2 - 1 = 0.8, 0.4, 0.2; n2: 0.3, 0.45, 0.225, 0.1125.
fn real_input_case() -> (Network, Stimulus) {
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
    let net = b.build().unwrap();
    let mut s = Stimulus::new(4);
    s.set(0, x, 0, 1.0).unwrap();
    s.set(0, x, 1, 0.0).unwrap();
    s.set(2, x, 0, 0.0).unwrap();
    (net, s)
}

#[test]
fn real_input_dense_counts() {
    let (net, stim) = real_input_case();
    let mut dense = DenseExecutor::new(&net, Float).unwrap();
    let rec = dense.run(&stim).unwrap();
    assert_eq!(rec.logits, vec![0.25, 0.0]);
    let c = &rec.counts;
    assert_eq!((c.runs, c.steps, c.input_events), (1, 4, 3));
    let fc1 = &c.projections[0];
    // 3 x 2 per step; x0 = 1 at t = 0, 1 times 2 non-zero weights in column 0.
    assert_eq!(
        (fc1.dense_synops, fc1.effective_macs, fc1.effective_acs),
        (24, 4, 0)
    );
    let h = &c.populations[0];
    assert_eq!(
        (h.neuron_steps, h.membrane_updates, h.spikes, h.queue_ops),
        (12, 12, 1, 0)
    );
    // Readout: 2 x 3 once; r = (1/4, 0, 0), one non-zero weight in column 0.
    assert_eq!((c.readout.dense_synops, c.readout.effective_macs), (6, 1));
    let m = dense.membranes(0);
    assert!(
        (m[0] - 0.2).abs() < 1e-7 && m[1] == 0.0 && (m[2] - 0.1125).abs() < 1e-7,
        "{m:?}"
    );
}

/// The queued (calendar) strategy on [`real_input_case`].
#[test]
fn real_input_event_counts() {
    let (net, stim) = real_input_case();
    let mut event = EventExecutor::with_scheduler(&net, Float, SchedulerKind::Calendar).unwrap();
    let rec = event.run(&stim).unwrap().clone();
    assert_eq!(rec.logits, vec![0.25, 0.0]);
    assert_eq!(rec.spikes[0], vec![Spike { step: 0, neuron: 0 }]);
    let c = &rec.counts;
    let fc1 = &c.projections[0];
    // Two changes of x0 (x1's event does not change it), 2 non-zero weights each.
    assert_eq!(
        (
            fc1.dense_synops,
            fc1.effective_macs,
            fc1.effective_acs,
            fc1.events
        ),
        (24, 4, 0, 2)
    );
    let h = &c.populations[0];
    // t0: n0, n2 stepped (2). t2: n0, n2 caught up one step (2) and stepped (2). n1 never.
    assert_eq!(h.membrane_updates, 6);
    // n0 after its spike: reset step (1) + one closed-form step finds the crossing at t = 2.
    assert_eq!(h.prediction_evals, 2);
    // schedule n0 at t = 2, pop it at t = 2 (it was touched anyway: no crossing event).
    assert_eq!((h.queue_ops, h.crossing_events, h.spikes), (2, 0, 1));
    assert_eq!(c.events(), 3 + 1);
    assert_eq!((c.readout.dense_synops, c.readout.effective_macs), (6, 1));
    let m = event.membranes(0);
    assert!(
        (m[0] - 0.2).abs() < 1e-7 && m[1] == 0.0 && (m[2] - 0.1125).abs() < 1e-7,
        "{m:?}"
    );
}

/// The default active-set strategy on [`spike_input_case`]. t0: a0 (1.5) and a1 (1.2) are
/// touched and spike, so both stay active; b0 (2) spikes, active. t1: a1 touched by s1, a0 active:
/// a0 resets to 0 with I = 0 (quiet), a1 resets to zero and takes 0.6 with held current 0
/// (quiet); b0 resets to 0 (quiet). t2: nothing to do.
#[test]
fn spike_input_active_set_counts() {
    let (net, stim) = spike_input_case();
    let mut event = EventExecutor::new(&net, Float).unwrap();
    let e = event.run(&stim).unwrap().clone();
    assert_eq!(
        e.spikes[0],
        vec![Spike { step: 0, neuron: 0 }, Spike { step: 0, neuron: 1 }]
    );
    assert_eq!(e.spikes[1], vec![Spike { step: 0, neuron: 0 }]);
    let (a, b) = (&e.counts.populations[0], &e.counts.populations[1]);
    // Bounds: none at t0 (every stepped neuron spiked); at t1 a0 and b0 have just reset and
    // a1 was touched: 2 in a, 1 in b.
    assert_eq!(
        (a.membrane_updates, a.prediction_evals, a.queue_ops),
        (4, 2, 0)
    );
    assert_eq!(
        (b.membrane_updates, b.prediction_evals, b.queue_ops),
        (2, 1, 0)
    );
    assert_eq!(e.counts.projections[0].effective_acs, 4);
}

/// Spike input (2) -> a (2, β = 0, reset to zero) -> b (1, same) -> rate readout, three steps:
/// spikes s0, s1 at t = 0 and s1 at t = 1. a0 = 1.5 s0, a1 = 0.6 (s0 + s1): both spike at t = 0;
/// b0 = 2 a0 spikes at t = 0.
fn spike_input_case() -> (Network, Stimulus) {
    let lif = LifParams::new(0.0, 1.0).with_reset(ResetMode::Zero);
    let mut b = NetworkBuilder::new();
    let s = b.input("s", 2, InputKind::Spike);
    let a = b.population("a", 2, lif);
    let out = b.population("b", 1, lif);
    b.projection(
        "s_a",
        Source::Input(s),
        a,
        vec![1.5, 0.0, 0.6, 0.6],
        vec![0.0; 2],
    );
    b.projection("a_b", Source::Population(a), out, vec![2.0, 0.0], vec![0.0]);
    b.readout("readout", out, ReadoutKind::SpikeRate, vec![1.0], vec![0.0]);
    let net = b.build().unwrap();
    let mut stim = Stimulus::new(3);
    stim.spike(0, s, 0).unwrap();
    stim.spike(0, s, 1).unwrap();
    stim.spike(1, s, 1).unwrap();
    (net, stim)
}

#[test]
fn spike_input_counts_dense_and_event() {
    let (net, stim) = spike_input_case();
    let mut dense = DenseExecutor::new(&net, Float).unwrap();
    let d = dense.run(&stim).unwrap().clone();
    let mut event = EventExecutor::with_scheduler(&net, Float, SchedulerKind::Calendar).unwrap();
    let e = event.run(&stim).unwrap().clone();
    for rec in [&d, &e] {
        assert_eq!(
            rec.spikes[0],
            vec![Spike { step: 0, neuron: 0 }, Spike { step: 0, neuron: 1 }]
        );
        assert_eq!(rec.spikes[1], vec![Spike { step: 0, neuron: 0 }]);
        assert_eq!(rec.logits, vec![1.0 / 3.0]);
        let (sa, ab) = (&rec.counts.projections[0], &rec.counts.projections[1]);
        // s0 at t0: 2 weights; s1 at t0 and t1: 1 weight each.
        assert_eq!(
            (sa.dense_synops, sa.effective_macs, sa.effective_acs),
            (12, 0, 4)
        );
        // a0's spike: 1 weight; a1's spike: weight 0.
        assert_eq!((ab.dense_synops, ab.effective_acs), (6, 1));
        assert_eq!(
            (
                rec.counts.readout.dense_synops,
                rec.counts.readout.effective_macs
            ),
            (1, 1)
        );
    }
    assert_eq!(d.counts.populations[0].membrane_updates, 6);
    assert_eq!(d.counts.populations[1].membrane_updates, 3);
    let (a, b) = (&e.counts.populations[0], &e.counts.populations[1]);
    // a: both stepped at t0, a1 again at t1. b: stepped at t0 only. Predictions are deferred
    // one step: a1 is touched again at t1, so only a0's (its reset step) is made after t0.
    assert_eq!(
        (a.membrane_updates, a.prediction_evals, a.queue_ops),
        (3, 1, 0)
    );
    assert_eq!(
        (b.membrane_updates, b.prediction_evals, b.queue_ops),
        (1, 1, 0)
    );
    assert_eq!(
        (
            e.counts.projections[0].events,
            e.counts.projections[1].events
        ),
        (3, 2)
    );
}

#[test]
fn counts_accumulate_over_runs() {
    let (net, stim) = real_input_case();
    let mut event = EventExecutor::new(&net, Float).unwrap();
    let once = event.run(&stim).unwrap().counts.clone();
    let mut total = OpCounts::default();
    for _ in 0..3 {
        total += &event.run(&stim).unwrap().counts;
    }
    assert_eq!(total.runs, 3);
    assert_eq!(
        total.projections[0].effective_macs,
        3 * once.projections[0].effective_macs
    );
    assert_eq!(
        total.populations[0].membrane_updates,
        3 * once.populations[0].membrane_updates
    );
    assert_eq!((total.clone() + once.clone()).runs, 4);
    let json = serde_json_like(&total);
    assert!(json.contains("effective_macs"));
}

fn serde_json_like(counts: &OpCounts) -> String {
    ron::to_string(counts).unwrap()
}

#[test]
fn energy_report_by_hand() {
    let (net, stim) = real_input_case();
    let mut event = EventExecutor::with_scheduler(&net, Float, SchedulerKind::Calendar).unwrap();
    let counts = event.run(&stim).unwrap().counts.clone();
    let fp32 = EnergyPreset::builtin("cmos45-fp32").unwrap();
    let report = EnergyReport::new(&counts, &fp32);
    let close = |a: f64, b: f64| assert!((a - b).abs() < 1e-9, "{a} vs {b}");
    // Layer h: 4 MACs x 4.6 + (6 updates + 2 predictions) x 5.5 + 2 queue ops x 0.9.
    close(report.layers[0].event_pj, 4.0 * 4.6 + 8.0 * 5.5 + 2.0 * 0.9);
    close(report.layers[0].dense_pj, 24.0 * 4.6 + 12.0 * 5.5);
    close(report.layers[0].ann_pj, 24.0 * 4.6);
    // Readout: 1 MAC in the event run, 6 MACs dense and ANN.
    close(report.layers[1].event_pj, 4.6);
    close(report.layers[1].dense_pj, 6.0 * 4.6);
    close(report.total_ann_pj, 30.0 * 4.6);
    let loihi = EnergyReport::new(&counts, &EnergyPreset::builtin("loihi").unwrap());
    // 4 synaptic ops, 8 active updates, 12 - 6 idle neuron-steps.
    close(
        loihi.layers[0].event_pj,
        4.0 * 23.6 + 8.0 * 81.0 + 6.0 * 52.0,
    );
}

#[test]
fn presets_load_by_name_and_from_user_ron() {
    let names: Vec<String> = EnergyPreset::builtins()
        .into_iter()
        .map(|p| p.name)
        .collect();
    assert_eq!(names, ["cmos45-fp32", "cmos45-int8", "loihi"]);
    let int8 = EnergyPreset::builtin("cmos45-int8").unwrap();
    assert!((int8.mac_pj - 0.23).abs() < 1e-12 && (int8.ac_pj - 0.03).abs() < 1e-12);
    assert!(int8.source.contains("Horowitz"));
    assert!(
        EnergyPreset::builtin("loihi")
            .unwrap()
            .source
            .contains("Davies")
    );
    let err = EnergyPreset::builtin("tpu").unwrap_err().to_string();
    assert!(err.contains("tpu") && err.contains("loihi"), "{err}");
    let user = "(name: \"mine\", source: \"me\", notes: \"\", mac_pj: 1.0, ac_pj: 0.5, neuron_update_pj: 2.0, neuron_idle_pj: 0.0, queue_op_pj: 0.1)";
    assert_eq!(EnergyPreset::from_ron(user).unwrap().ac_pj, 0.5);
    let negative = user.replace("ac_pj: 0.5", "ac_pj: -0.5");
    assert!(
        EnergyPreset::from_ron(&negative)
            .unwrap_err()
            .to_string()
            .contains("ac_pj")
    );
    assert!(EnergyPreset::from_ron("(name: \"x\")").is_err());
}

/// A synaptic population with a recurrent projection over four steps: both executors count
/// one synapse update per neuron and step, and the recurrent projection's dense synops for the
/// three steps it runs (it is skipped at step 0); its ACs are its source's spikes of the
/// steps before.
#[test]
fn synapse_and_recurrent_counts() {
    let mut b = NetworkBuilder::new();
    let x = b.input("x", 2, InputKind::Real);
    let lif = LifParams::new(0.5, 1.0).with_reset(ResetMode::Zero);
    let h = b.synaptic_population("h", 3, lif, 0.5);
    b.projection("fc1", Source::Input(x), h, vec![2.0; 6], vec![0.0; 3]);
    b.recurrent_projection("rec", h, h, vec![0.1; 9], vec![0.0; 3]);
    b.readout("fc2", h, ReadoutKind::SpikeRate, vec![1.0; 3], vec![0.0]);
    let net = b.build().unwrap();
    let mut s = Stimulus::new(4);
    s.set(0, x, 0, 1.0).unwrap();
    let mut dense = DenseExecutor::new(&net, Float).unwrap();
    let d = dense.run(&s).unwrap().clone();
    let mut event = EventExecutor::new(&net, Float).unwrap();
    let e = event.run(&s).unwrap().clone();
    assert_eq!(d.spikes, e.spikes);
    // I = 2 every step; syn = 2, 3, 3.5 + rec, ...: all three spike at t0 (v = 2 > 1).
    assert_eq!(d.spikes[0].iter().filter(|s| s.step == 0).count(), 3);
    for r in [&d, &e] {
        let (pop, rec) = (&r.counts.populations[0], &r.counts.projections[1]);
        assert_eq!(pop.synapse_updates, 12);
        assert_eq!(rec.dense_synops, 9 * 3);
        let earlier: u64 = r.spikes[0].iter().filter(|s| s.step < 3).count() as u64;
        assert_eq!(rec.effective_acs, 3 * earlier);
    }
    assert_eq!(e.counts.populations[0].membrane_updates, 12);
}

/// Data movement of [`real_input_case`], worked by hand from the rules of `memory.rs` and the
/// counts checked above (calendar event run: 4 MACs, 2 routed input changes, 6 membrane
/// updates, 2 queue ops, 1 spike; readout 1 MAC of 6 synops; dense run: 24 synops over 3
/// outputs, 12 neuron-steps, 1 spike). Footprint: (2·3 + 3) + (3·2 + 2) = 17 parameters
/// (68 B fp32) and 3·3 = 9 state words (36 B): both in the 8 KB SRAM, 10 pJ per 64-bit access,
/// so 5 pJ per fp32 word read or written; an event costs 20 pJ.
#[test]
fn memory_accesses_and_energy_by_hand() {
    let (net, stim) = real_input_case();
    let mut event = EventExecutor::with_scheduler(&net, Float, SchedulerKind::Calendar).unwrap();
    let ev = event.run(&stim).unwrap().counts.clone();
    let mut dense = DenseExecutor::new(&net, Float).unwrap();
    let de = dense.run(&stim).unwrap().counts.clone();
    assert_eq!(
        Footprint::of(&ev),
        Footprint {
            param_words: 17,
            state_words: 9
        }
    );
    let (el, dl) = (ev.layers(), de.layers());
    // Event h: reads 4 weights; state reads 2·6 (u, I) + 4 (I per MAC) + 2 (queue) + 1 (counter)
    // = 19, writes 6 + 4 + 2 + 1 = 13; 2 routed input changes.
    let h_event = Accesses {
        param_reads: 4,
        input_reads: 0,
        state_reads: 19,
        state_writes: 13,
        routed_events: 2,
    };
    assert_eq!(Accesses::event(&el[0]), h_event);
    // Readout: 1 weight (one non-zero rate) and the 3 rates, in both runs; dense reads 6 weights.
    let ro_event = Accesses {
        param_reads: 1,
        input_reads: 3,
        ..Accesses::default()
    };
    assert_eq!(Accesses::event(&el[1]), ro_event);
    // Dense h: 24 weights, 24 / 3 = 8 input values, 12 neuron-steps + 1 spike read and written.
    let h_dense = Accesses {
        param_reads: 24,
        input_reads: 8,
        state_reads: 13,
        state_writes: 13,
        routed_events: 0,
    };
    assert_eq!(Accesses::dense(&dl[0]), h_dense);
    assert_eq!(
        Accesses::ann(&dl[0]),
        Accesses {
            state_reads: 12,
            state_writes: 12,
            ..h_dense
        }
    );
    let ro_dense = Accesses {
        param_reads: 6,
        input_reads: 3,
        ..Accesses::default()
    };
    assert_eq!(Accesses::dense(&dl[1]), ro_dense);

    let close = |a: f64, b: f64| assert!((a - b).abs() < 1e-9, "{a} vs {b}");
    let fp32 = EnergyReport::new(&ev, &EnergyPreset::builtin("cmos45-fp32").unwrap());
    // h: 4·5 + (19 + 13)·5 + 2·20 = 220; readout: 1·5 + 3·5 = 20.
    let h = fp32.layers[0].event_memory;
    close(h.param_pj, 20.0);
    close(h.state_pj, 160.0);
    close(h.route_pj, 40.0);
    close(fp32.total_event_memory_pj, 240.0);
    let fp32_dense = EnergyReport::new(&de, &EnergyPreset::builtin("cmos45-fp32").unwrap());
    // h: 24·5 + (8 + 13)·5 + 13·5 = 290; readout 6·5 + 3·5 = 45.
    close(fp32_dense.total_dense_memory_pj, 335.0);
    // ANN: h 24·5 + (8 + 12)·5 + 12·5 = 280, readout 45.
    close(fp32_dense.total_ann_memory_pj, 325.0);
    // int8: 8-bit weights 1.25 pJ, 16-bit state 2.5 pJ, 10 pJ per event:
    // h 4·1.25 + 32·2.5 + 2·10 = 105; readout 1.25 + 3·2.5 = 8.75.
    let int8 = EnergyReport::new(&ev, &EnergyPreset::builtin("cmos45-int8").unwrap());
    close(int8.total_event_memory_pj, 113.75);
    // Loihi: memory is inside its per-op figures; 2 events at 1.7 pJ within a tile.
    let loihi = EnergyReport::new(&ev, &EnergyPreset::builtin("loihi").unwrap());
    close(loihi.total_event_memory_pj, 3.4);
    close(
        EnergyReport::new(&de, &EnergyPreset::builtin("loihi").unwrap()).total_dense_memory_pj,
        0.0,
    );
    // The compute figures are unchanged by the memory model.
    close(fp32.layers[0].event_pj, 4.0 * 4.6 + 8.0 * 5.5 + 2.0 * 0.9);
}

/// Memory levels chosen by footprint, reads and writes charged apart: 68 B of parameters fall
/// past the 64 B level into the 128 B one (7 pJ per 32-bit read), 36 B of state into the 64 B
/// one (3 pJ read, 4 pJ write). Event h: 4·7 + 19·3 + 13·4 + 2·0.5 = 138; readout 1·7 + 3·3 = 16.
#[test]
fn memory_levels_by_footprint() {
    let (net, stim) = real_input_case();
    let mut event = EventExecutor::with_scheduler(&net, Float, SchedulerKind::Calendar).unwrap();
    let ev = event.run(&stim).unwrap().counts.clone();
    let text = "(name: \"levels\", source: \"hand\", notes: \"\", mac_pj: 0.0, ac_pj: 0.0, \
        neuron_update_pj: 0.0, neuron_idle_pj: 0.0, queue_op_pj: 0.0, memory: (param_bits: 32, \
        state_bits: 32, route_pj: 0.5, source: \"hand\", levels: [\
        (name: \"a\", capacity_bytes: 32, access_bits: 32, read_pj: 1.0, write_pj: 2.0), \
        (name: \"b\", capacity_bytes: 64, access_bits: 32, read_pj: 3.0, write_pj: 4.0), \
        (name: \"c\", capacity_bytes: 128, access_bits: 32, read_pj: 7.0, write_pj: 11.0)]))";
    let preset = EnergyPreset::from_ron(text).unwrap();
    let r = EnergyReport::new(&ev, &preset);
    let close = |a: f64, b: f64| assert!((a - b).abs() < 1e-9, "{a} vs {b}");
    close(r.layers[0].event_memory.total(), 138.0);
    close(r.layers[1].event_memory.total(), 16.0);
    assert_eq!(preset.memory.level(1 << 20).unwrap().name, "c");
    // A preset without `memory` loads and charges none; a bad memory field is named.
    let old = "(name: \"old\", source: \"s\", notes: \"\", mac_pj: 1.0, ac_pj: 0.5, neuron_update_pj: 2.0, neuron_idle_pj: 0.0, queue_op_pj: 0.1)";
    let old = EnergyPreset::from_ron(old).unwrap();
    assert_eq!(EnergyReport::new(&ev, &old).total_event_memory_pj, 0.0);
    for (bad, field) in [
        (
            text.replace("route_pj: 0.5", "route_pj: -1.0"),
            "memory.route_pj",
        ),
        (
            text.replace("capacity_bytes: 64", "capacity_bytes: 16"),
            "memory.levels[1].capacity_bytes",
        ),
        (
            text.replace("write_pj: 4.0", "write_pj: NaN"),
            "memory.levels[1].write_pj",
        ),
        (
            text.replace("param_bits: 32", "param_bits: 0"),
            "memory.param_bits",
        ),
    ] {
        let err = EnergyPreset::from_ron(&bad).unwrap_err().to_string();
        assert!(err.contains(field) && err.contains("levels"), "{err}");
    }
}
