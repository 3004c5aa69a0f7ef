//! LIF equations against values worked out by hand for snnTorch's `Leaky`.

use spikelane_engine::*;

/// Runs `u_t` of a single neuron fed `I_t = x_t` (weight 1, bias 0) through both executors in
/// f32 and returns the dense membrane trace and spikes after checking the event executor agrees.
fn single_neuron(lif: LifParams, inputs: &[f32]) -> (Vec<f32>, Vec<bool>) {
    let mut b = NetworkBuilder::new();
    let x = b.input("x", 1, InputKind::Real);
    let h = b.population("h", 1, lif);
    b.projection("w", Source::Input(x), h, vec![1.0], vec![0.0]);
    b.readout("out", h, ReadoutKind::MembraneFinal, vec![1.0], vec![0.0]);
    let net = b.build().unwrap();
    let mut stim = Stimulus::new(inputs.len() as u32);
    stim.push_frames(x, 1, inputs, FrameEvents::OnChange)
        .unwrap();
    let mut dense = DenseExecutor::new(&net, Float).unwrap();
    dense.set_trace(true);
    let spikes_dense = dense.run(&stim).unwrap().spikes[0].clone();
    let mut event = EventExecutor::new(&net, Float).unwrap();
    let rec = event.run(&stim).unwrap().clone();
    assert_eq!(rec.spikes[0], spikes_dense);
    let trace = dense.membrane_trace(0).to_vec();
    let fired = (0..inputs.len() as u32)
        .map(|t| spikes_dense.iter().any(|s| s.step == t))
        .collect();
    let last = *trace.last().unwrap();
    assert!(
        (event.membranes(0)[0] - last).abs() <= 1e-6,
        "event {} dense {last}",
        event.membranes(0)[0]
    );
    assert!((rec.logits[0] - last).abs() <= 1e-6);
    (trace, fired)
}

fn assert_close(got: &[f32], want: &[f32]) {
    assert_eq!(got.len(), want.len());
    for (t, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() < 1e-6,
            "step {t}: got {g}, want {w} (all: {got:?})"
        );
    }
}

#[test]
fn snntorch_leaky_example_beta_half() {
    // snn.Leaky(beta=0.5): input 1.2 then 0: u0 = 1.2 (spike), u1 = 0.5*1.2 - 1 = -0.4, u2 = -0.2.
    let (u, s) = single_neuron(LifParams::new(0.5, 1.0), &[1.2, 0.0, 0.0]);
    assert_close(&u, &[1.2, -0.4, -0.2]);
    assert_eq!(s, [true, false, false]);
}

#[test]
fn delayed_subtract_constant_current() {
    // β = 0.9, I = 0.5: 0.5, 0.95, 1.355 (spike), 0.9*1.355+0.5-1 = 0.7195,
    // 0.9*0.7195+0.5 = 1.14755 (spike), 0.9*1.14755+0.5-1 = 0.532795.
    let (u, s) = single_neuron(LifParams::default(), &[0.5; 6]);
    assert_close(&u, &[0.5, 0.95, 1.355, 0.7195, 1.14755, 0.532795]);
    assert_eq!(s, [false, false, true, false, true, false]);
}

#[test]
fn delayed_zero_reset() {
    // snnTorch _base_zero: u_t = β (1 - reset) u_{t-1} + I: after the spike at 2, u3 = I = 0.5.
    let (u, s) = single_neuron(LifParams::default().with_reset(ResetMode::Zero), &[0.5; 6]);
    assert_close(&u, &[0.5, 0.95, 1.355, 0.5, 0.95, 1.355]);
    assert_eq!(s, [false, false, true, false, false, true]);
}

#[test]
fn no_reset_keeps_integrating() {
    // 0.5, 0.95, 1.355, 1.7195, 2.04755, 2.342795: spikes from step 2 on.
    let (u, s) = single_neuron(LifParams::default().with_reset(ResetMode::None), &[0.5; 6]);
    assert_close(&u, &[0.5, 0.95, 1.355, 1.7195, 2.04755, 2.342795]);
    assert_eq!(s, [false, false, true, true, true, true]);
}

#[test]
fn immediate_subtract_reset() {
    // v2 = 1.355 spikes, u2 = 0.355; u3 = 0.8195; v4 = 1.23755 spikes, u4 = 0.23755; u5 = 0.713795.
    let (u, s) = single_neuron(
        LifParams::default().with_timing(ResetTiming::Immediate),
        &[0.5; 6],
    );
    assert_close(&u, &[0.5, 0.95, 0.355, 0.8195, 0.23755, 0.713795]);
    assert_eq!(s, [false, false, true, false, true, false]);
}

#[test]
fn immediate_zero_reset() {
    let lif = LifParams::default()
        .with_timing(ResetTiming::Immediate)
        .with_reset(ResetMode::Zero);
    let (u, s) = single_neuron(lif, &[0.5; 6]);
    assert_close(&u, &[0.5, 0.95, 0.0, 0.5, 0.95, 0.0]);
    assert_eq!(s, [false, false, true, false, false, true]);
}

#[test]
fn spike_needs_strictly_above_threshold() {
    // H(x) = 1 only for x > 0: u = θ exactly does not spike.
    let (u, s) = single_neuron(LifParams::new(0.0, 1.0), &[1.0, 1.5, 0.25]);
    assert_close(&u, &[1.0, 1.5, 0.25 - 1.0]);
    assert_eq!(s, [false, true, false]);
}

#[test]
fn changing_input_between_events() {
    // β = 0.8, θ = 1: I = 0.3, 0.3, 0.9, 0.9, -0.5, 0:
    // 0.3, 0.54, 1.332 (spike), 0.9*? no: 0.8*1.332+0.9-1 = 0.9656, 0.8*0.9656-0.5 = 0.27248, 0.217984.
    let (u, s) = single_neuron(LifParams::new(0.8, 1.0), &[0.3, 0.3, 0.9, 0.9, -0.5, 0.0]);
    assert_close(&u, &[0.3, 0.54, 1.332, 0.9656, 0.27248, 0.217984]);
    assert_eq!(s, [false, false, true, false, false, false]);
}

#[test]
fn fixed_point_matches_hand_rounding() {
    // F = 4 (1/16): β = 0.9 -> round(14.4) = 14; θ = 16; I = 0.5 -> 8.
    // u0 = 8; u1 = round(14*8/16) + 8 = 7 + 8 = 15; u2 = round(14*15/16 = 13.125) + 8 = 21 (spike);
    // u3 = round(14*21/16 = 18.375) + 8 - 16 = 10; u4 = round(8.75) + 8 = 17 (spike).
    let mut b = NetworkBuilder::new();
    let x = b.input("x", 1, InputKind::Real);
    let h = b.population("h", 1, LifParams::default());
    b.projection("w", Source::Input(x), h, vec![1.0], vec![0.0]);
    b.readout("out", h, ReadoutKind::MembraneFinal, vec![1.0], vec![0.0]);
    let net = b.build().unwrap();
    let fixed = Fixed::new(4).unwrap();
    let want = [8.0, 15.0, 21.0, 10.0, 17.0];
    for steps in 1..=5u32 {
        let mut stim = Stimulus::new(steps);
        stim.set(0, x, 0, 0.5).unwrap();
        let mut dense = DenseExecutor::new(&net, fixed).unwrap();
        let mut event = EventExecutor::new(&net, fixed).unwrap();
        let d = dense.run(&stim).unwrap().clone();
        let e = event.run(&stim).unwrap().clone();
        assert_eq!(dense.membranes(0), vec![want[steps as usize - 1] / 16.0]);
        assert_eq!(event.membranes(0), dense.membranes(0));
        assert_eq!(d.logits, e.logits);
        let fired: Vec<u32> = d.spikes[0].iter().map(|s| s.step).collect();
        assert_eq!(
            fired,
            [2, 4]
                .iter()
                .copied()
                .filter(|&t| t < steps)
                .collect::<Vec<_>>()
        );
    }
}

#[test]
fn beta_one_integrates_without_leak() {
    // β = 1, I = 0.25 (exact in binary): 0.25, 0.5, 0.75, 1.0 (= θ, no spike), 1.25 (spike),
    // 1.25 + 0.25 - 1 = 0.5, 0.75.
    let (u, s) = single_neuron(LifParams::new(1.0, 1.0), &[0.25; 7]);
    assert_close(&u, &[0.25, 0.5, 0.75, 1.0, 1.25, 0.5, 0.75]);
    assert_eq!(s, [false, false, false, false, true, false, false]);
}
