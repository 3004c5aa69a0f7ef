//! Every executor against an independent reference: a plain scalar implementation written here
//! from the equations of the crate docs, `lif` and `precision` (it does not call the engine's
//! kernel), in f64 and in fixed point (`i32` values with `F` fractional bits, exact `i64`
//! accumulation, round to nearest with ties towards +∞, saturation), for every reset mode and
//! timing; and hand-worked traces for every reset mode and timing, a membrane exactly at θ and
//! saturation.
//!
//! One kernel makes executor-against-executor equality true by construction; these tests are
//! what checks the kernel itself.

mod common;

use common::{Case, Extras, InputPattern, network, stimulus};
use proptest::prelude::*;
use spikelane_engine::*;

/// The reference's arithmetic: f64, or fixed point with `F` fractional bits.
trait Arith: Copy {
    type V: Copy + PartialOrd + std::fmt::Debug;
    /// `x` as a value (a weight, bias, input, β or θ).
    fn value(&self, x: f32) -> Self::V;
    /// The current `Σ_p b_p + Σ_j W[i][j] x_j` of `(weights, inputs)` terms.
    fn current(&self, bias: &[Self::V], terms: &[(Self::V, Self::V)]) -> Self::V;
    /// One step `(u_{t-1}, s_{t-1}, I_t) -> (v_t, u_t, s_t)`, `v_t` the value compared to θ.
    fn step(
        &self,
        lif: &RefLif<Self::V>,
        u: Self::V,
        s: bool,
        i: Self::V,
    ) -> (Self::V, Self::V, bool);
    /// A synaptic current's step `α syn + I` (fixed point: `sat(round(α syn) + I)`).
    fn synapse(&self, alpha: Self::V, syn: Self::V, i: Self::V) -> Self::V;
    /// A membrane as f32 (what `membranes()` reports).
    fn to_f32(&self, v: Self::V) -> f32;
    fn zero(&self) -> Self::V;
    fn one(&self) -> Self::V;
}

#[derive(Clone, Copy, Debug)]
struct RefLif<V> {
    beta: V,
    theta: V,
    reset: ResetMode,
    timing: ResetTiming,
}

/// f64 arithmetic, written from the equations.
#[derive(Clone, Copy)]
struct F64;

impl Arith for F64 {
    type V = f64;
    fn value(&self, x: f32) -> f64 {
        f64::from(x)
    }
    fn current(&self, bias: &[f64], terms: &[(f64, f64)]) -> f64 {
        bias.iter().sum::<f64>() + terms.iter().map(|(w, x)| w * x).sum::<f64>()
    }
    fn step(&self, lif: &RefLif<f64>, u: f64, s: bool, i: f64) -> (f64, f64, bool) {
        let h = |x: f64| x > 0.0; // H(x) = 1 iff x > 0
        let (beta, theta) = (lif.beta, lif.theta);
        match lif.timing {
            ResetTiming::Delayed => {
                let r = if s { 1.0 } else { 0.0 };
                let u = match lif.reset {
                    ResetMode::Subtract => beta * u + i - r * theta,
                    ResetMode::Zero => beta * (1.0 - r) * u + i,
                    ResetMode::None => beta * u + i,
                };
                (u, u, h(u - theta))
            }
            ResetTiming::Immediate => {
                let v = beta * u + i;
                let s = h(v - theta);
                let r = if s { 1.0 } else { 0.0 };
                let u = match lif.reset {
                    ResetMode::Subtract => v - r * theta,
                    ResetMode::Zero => (1.0 - r) * v,
                    ResetMode::None => v,
                };
                (v, u, s)
            }
        }
    }
    fn synapse(&self, alpha: f64, syn: f64, i: f64) -> f64 {
        alpha * syn + i
    }
    fn to_f32(&self, v: f64) -> f32 {
        v as f32
    }
    fn zero(&self) -> f64 {
        0.0
    }
    fn one(&self) -> f64 {
        1.0
    }
}

/// Fixed point with `f` fractional bits, as documented in `precision`: values
/// `sat_i32(round(x · 2^F))` (ties away from zero), currents `sat_i32(round(acc / 2^F))` of the
/// exact `i64` sum `acc = Σ b·2^F + Σ w·x`, `round(β u / 2^F)`, one saturation per step.
#[derive(Clone, Copy)]
struct Q {
    f: u32,
}

impl Q {
    /// `round(x / 2^F)` with ties towards +∞: `floor((x + 2^F / 2) / 2^F)`.
    fn round(&self, x: i64) -> i64 {
        if self.f == 0 {
            return x;
        }
        (x + (1i64 << (self.f - 1))).div_euclid(1i64 << self.f)
    }

    fn sat(x: i64) -> i32 {
        x.max(i64::from(i32::MIN)).min(i64::from(i32::MAX)) as i32
    }
}

impl Arith for Q {
    type V = i32;
    fn value(&self, x: f32) -> i32 {
        let scaled = (f64::from(x) * 2f64.powi(self.f as i32)).round();
        scaled.max(f64::from(i32::MIN)).min(f64::from(i32::MAX)) as i32
    }
    fn current(&self, bias: &[i32], terms: &[(i32, i32)]) -> i32 {
        let scale = 1i64 << self.f;
        let acc: i64 = bias.iter().map(|&b| i64::from(b) * scale).sum::<i64>()
            + terms
                .iter()
                .map(|&(w, x)| i64::from(w) * i64::from(x))
                .sum::<i64>();
        Q::sat(self.round(acc))
    }
    fn step(&self, lif: &RefLif<i32>, u: i32, s: bool, i: i32) -> (i32, i32, bool) {
        let (beta, theta) = (i64::from(lif.beta), i64::from(lif.theta));
        let (u, i) = (i64::from(u), i64::from(i));
        match lif.timing {
            ResetTiming::Delayed => {
                let r = i64::from(s);
                let sum = match lif.reset {
                    ResetMode::Subtract => self.round(beta * u) + i - r * theta,
                    ResetMode::Zero => self.round(beta * ((1 - r) * u)) + i,
                    ResetMode::None => self.round(beta * u) + i,
                };
                let u = Q::sat(sum);
                (u, u, i64::from(u) > theta)
            }
            ResetTiming::Immediate => {
                let v = Q::sat(self.round(beta * u) + i);
                let s = i64::from(v) > theta;
                let r = i64::from(s);
                let u = match lif.reset {
                    ResetMode::Subtract => i64::from(v) - r * theta,
                    ResetMode::Zero => (1 - r) * i64::from(v),
                    ResetMode::None => i64::from(v),
                };
                (v, Q::sat(u), s)
            }
        }
    }
    fn synapse(&self, alpha: i32, syn: i32, i: i32) -> i32 {
        Q::sat(self.round(i64::from(alpha) * i64::from(syn)) + i64::from(i))
    }
    fn to_f32(&self, v: i32) -> f32 {
        (f64::from(v) / 2f64.powi(self.f as i32)) as f32
    }
    fn zero(&self) -> i32 {
        0
    }
    fn one(&self) -> i32 {
        1 << self.f
    }
}

/// What the reference computes for a run.
struct RefRun<V> {
    /// Per population, `[t][i]`: the value compared to θ, the membrane after the step, the spike.
    v: Vec<Vec<Vec<V>>>,
    u: Vec<Vec<Vec<V>>>,
    s: Vec<Vec<Vec<bool>>>,
    logits: Vec<f32>,
}

impl<V> RefRun<V> {
    /// Spikes in `(step, neuron)` order, as a [`RunRecord`] lists them.
    fn spikes(&self, p: usize) -> Vec<Spike> {
        let mut out = Vec::new();
        for (t, row) in self.s[p].iter().enumerate() {
            for (n, &s) in row.iter().enumerate() {
                if s {
                    out.push(Spike {
                        step: t as u32,
                        neuron: n as u32,
                    });
                }
            }
        }
        out
    }
}

/// The inputs of every step, from the stimulus: a `Set` holds its value from its step on
/// (`x_{-1} = 0`), a `Spike` is 1 in its step only.
fn input_frames(net: &Network, stim: &Stimulus) -> Vec<Vec<Vec<f32>>> {
    let steps = stim.steps() as usize;
    let mut held: Vec<Vec<f32>> = net.inputs().iter().map(|g| vec![0.0; g.size]).collect();
    let mut frames = Vec::with_capacity(steps);
    let mut events = stim.events().iter().peekable();
    for t in 0..steps {
        let mut frame = held.clone();
        for (g, group) in net.inputs().iter().enumerate() {
            if group.kind == InputKind::Spike {
                frame[g].fill(0.0);
            }
        }
        while let Some(e) = events.next_if(|e| e.step as usize == t) {
            match e.kind {
                EventKind::Set(x) => {
                    held[e.group.0][e.index] = x;
                    frame[e.group.0][e.index] = x;
                }
                EventKind::Spike => frame[e.group.0][e.index] = 1.0,
            }
        }
        frames.push(frame);
    }
    frames
}

/// Runs `net` on `stim` in arithmetic `a`, step by step and neuron by neuron. A delayed
/// projection reads its source's spikes of the step before and adds nothing (no bias) at
/// step 0; a synapse integrates the current before the membrane does.
fn reference<A: Arith>(a: A, net: &Network, stim: &Stimulus) -> RefRun<A::V> {
    let frames = input_frames(net, stim);
    let pops = net.populations();
    let lifs: Vec<RefLif<A::V>> = pops
        .iter()
        .map(|p| RefLif {
            beta: a.value(p.lif.beta),
            theta: a.value(p.lif.threshold),
            reset: p.lif.reset,
            timing: p.lif.timing,
        })
        .collect();
    let mut run = RefRun {
        v: pops.iter().map(|_| Vec::new()).collect(),
        u: pops.iter().map(|_| Vec::new()).collect(),
        s: pops.iter().map(|_| Vec::new()).collect(),
        logits: Vec::new(),
    };
    let mut u: Vec<Vec<A::V>> = pops.iter().map(|p| vec![a.zero(); p.size]).collect();
    let mut s: Vec<Vec<bool>> = pops.iter().map(|p| vec![false; p.size]).collect();
    let mut syn: Vec<Vec<A::V>> = pops.iter().map(|p| vec![a.zero(); p.size]).collect();
    for (t, frame) in frames.iter().enumerate() {
        let previous = s.clone();
        for (p, pop) in pops.iter().enumerate() {
            let incoming: Vec<&ProjectionSpec> = net
                .projections()
                .iter()
                .filter(|k| k.target.0 == p && (t > 0 || !k.delayed))
                .collect();
            let (mut vs, mut us, mut ss) = (Vec::new(), Vec::new(), Vec::new());
            for i in 0..pop.size {
                let bias: Vec<A::V> = incoming.iter().map(|k| a.value(k.bias[i])).collect();
                let mut terms = Vec::new();
                for k in &incoming {
                    let spikes = |fired: &[bool]| -> Vec<A::V> {
                        fired
                            .iter()
                            .map(|&f| if f { a.one() } else { a.zero() })
                            .collect()
                    };
                    let source: Vec<A::V> = match k.source {
                        Source::Input(g) => frame[g.0].iter().map(|&x| a.value(x)).collect(),
                        Source::Population(q) if k.delayed => spikes(&previous[q.0]),
                        Source::Population(q) => spikes(&s[q.0]),
                    };
                    let n_in = source.len();
                    for (j, &x) in source.iter().enumerate() {
                        terms.push((a.value(k.weights[i * n_in + j]), x));
                    }
                }
                let mut current = a.current(&bias, &terms);
                if let Some(synapse) = pop.synapse {
                    syn[p][i] = a.synapse(a.value(synapse.alpha), syn[p][i], current);
                    current = syn[p][i];
                }
                let (v, next, fired) = a.step(&lifs[p], u[p][i], s[p][i], current);
                (u[p][i], s[p][i]) = (next, fired);
                vs.push(v);
                us.push(next);
                ss.push(fired);
            }
            run.v[p].push(vs);
            run.u[p].push(us);
            run.s[p].push(ss);
        }
    }
    // z_k = b_k + Σ_terms Σ_j W[k][j] r_j in f32, terms in order, j ascending.
    let ro = net.readout();
    let steps = frames.len();
    let mut logits = ro.bias.clone();
    for (source, kind, weights) in ro.terms() {
        let src = source.0;
        let n = pops[src].size;
        let r: Vec<f32> = (0..n)
            .map(|j| match kind {
                ReadoutKind::SpikeRate => {
                    run.s[src].iter().filter(|row| row[j]).count() as f32 / steps as f32
                }
                ReadoutKind::MembraneFinal => a.to_f32(u[src][j]),
                ReadoutKind::MembraneMean => {
                    let sum: f64 = run.u[src]
                        .iter()
                        .map(|row| f64::from(a.to_f32(row[j])))
                        .sum();
                    (sum / steps as f64) as f32
                }
            })
            .collect();
        for (k, z) in logits.iter_mut().enumerate() {
            let row = &weights[k * n..(k + 1) * n];
            *z = row.iter().zip(&r).fold(*z, |z, (&w, &x)| z + w * x);
        }
    }
    run.logits = logits;
    run
}

/// The dense executor and the event executor with each scheduler.
fn executors<P: Precision>(net: &Network, precision: P) -> Vec<(&'static str, Box<dyn Executor>)> {
    let event = |kind| EventExecutor::with_scheduler(net, precision.clone(), kind).unwrap();
    vec![
        (
            "dense",
            Box::new(DenseExecutor::new(net, precision.clone()).unwrap()) as Box<dyn Executor>,
        ),
        (
            "event/active-set",
            Box::new(event(SchedulerKind::ActiveSet)),
        ),
        ("event/calendar", Box::new(event(SchedulerKind::Calendar))),
        (
            "event/priority-queue",
            Box::new(event(SchedulerKind::PriorityQueue)),
        ),
    ]
}

/// Fixed point: every executor equals the reference bit for bit (spikes, membranes, logits).
fn fixed_point_equals_reference(
    net: &Network,
    stim: &Stimulus,
    f: u32,
) -> Result<(), TestCaseError> {
    let q = Q { f };
    let want = reference(q, net, stim);
    for (name, mut exec) in executors(net, Fixed::new(f).unwrap()) {
        let got = exec.run(stim).unwrap().clone();
        for p in 0..net.populations().len() {
            prop_assert_eq!(
                &got.spikes[p],
                &want.spikes(p),
                "{} population {} spikes",
                name,
                p
            );
            let last = want.u[p].last().unwrap();
            let want_u: Vec<f32> = last.iter().map(|&u| q.to_f32(u)).collect();
            prop_assert_eq!(
                exec.membranes(p),
                want_u,
                "{} population {} membranes",
                name,
                p
            );
        }
        let bits = |z: &[f32]| z.iter().map(|z| z.to_bits()).collect::<Vec<_>>();
        prop_assert_eq!(bits(&got.logits), bits(&want.logits), "{} logits", name);
    }
    Ok(())
}

/// The earliest `(step, population)` whose spikes differ from the reference, and the neurons
/// that differ there.
fn divergence<V>(record: &RunRecord, want: &RefRun<V>) -> Option<(usize, usize, Vec<usize>)> {
    let steps = want.s.first().map_or(0, Vec::len);
    for t in 0..steps {
        for (p, spikes) in record.spikes.iter().enumerate() {
            let wanted = &want.s[p][t];
            let mut fired = vec![false; wanted.len()];
            for s in spikes.iter().filter(|s| s.step as usize == t) {
                fired[s.neuron as usize] = true;
            }
            let differ: Vec<usize> = (0..fired.len())
                .filter(|&n| fired[n] != wanted[n])
                .collect();
            if !differ.is_empty() {
                return Some((t, p, differ));
            }
        }
    }
    None
}

/// f32: every executor follows the f64 reference within the f32 tolerance
/// (`F32_TOLERANCE · max(1, θ, max|u|)`) up to the first spike that differs, and a spike may
/// only differ where the reference's `v` (the value the spike test compares) lies within that
/// tolerance of θ. Identical spikes give the reference's rate readout bit for bit.
fn f32_follows_reference(net: &Network, stim: &Stimulus) -> Result<(), TestCaseError> {
    let want = reference(F64, net, stim);
    let pops = net.populations();
    let scale = pops
        .iter()
        .enumerate()
        .flat_map(|(p, pop)| {
            let theta = f64::from(pop.lif.threshold);
            let values = want.v[p].iter().chain(&want.u[p]).flatten();
            values.map(|x| x.abs()).chain([theta])
        })
        .fold(1.0, f64::max);
    let tolerance = f64::from(F32_TOLERANCE) * scale;
    // Checks one executor's run; returns the step of its first differing spike.
    let check = |name: &str, exec: &mut dyn Executor| -> Result<Option<usize>, TestCaseError> {
        let record = exec.run(stim).unwrap().clone();
        let Some((t, p, neurons)) = divergence(&record, &want) else {
            for (p, last) in want.u.iter().map(|u| u.last().unwrap()).enumerate() {
                for (n, (g, &w)) in exec.membranes(p).into_iter().zip(last).enumerate() {
                    prop_assert!(
                        (f64::from(g) - w).abs() <= tolerance,
                        "{name}: population {p} neuron {n}: membrane {g} vs reference {w} (tolerance {tolerance})"
                    );
                }
            }
            if net
                .readout()
                .terms()
                .all(|(_, kind, _)| kind == ReadoutKind::SpikeRate)
            {
                prop_assert_eq!(&record.logits, &want.logits, "{}: same spikes", name);
            }
            return Ok(None);
        };
        let theta = f64::from(pops[p].lif.threshold);
        for n in neurons {
            let v = want.v[p][t][n];
            prop_assert!(
                (v - theta).abs() <= tolerance,
                "{name}: population {p} step {t} neuron {n}: the spike differs but v = {v} is {} from θ = {theta} (tolerance {tolerance})",
                (v - theta).abs()
            );
        }
        Ok(Some(t))
    };
    let mut dense = DenseExecutor::new(net, Float).unwrap();
    dense.set_trace(true);
    let diverged = check("dense", &mut dense)?;
    // The dense executor's whole trace, up to its first differing spike.
    let agreed = diverged.unwrap_or(stim.steps() as usize);
    for (p, pop) in pops.iter().enumerate() {
        let rows = dense.membrane_trace(p).chunks(pop.size);
        for (t, (row, want_row)) in rows.zip(&want.u[p]).take(agreed).enumerate() {
            for (i, (&g, &w)) in row.iter().zip(want_row).enumerate() {
                prop_assert!(
                    (f64::from(g) - w).abs() <= tolerance,
                    "dense trace: population {p} step {t} neuron {i}: {g} vs reference {w}"
                );
            }
        }
    }
    for (name, mut exec) in executors(net, Float).into_iter().skip(1) {
        check(name, exec.as_mut())?;
    }
    Ok(())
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

prop_compose! {
    fn case()(
        seed in any::<u64>(),
        inputs in 1usize..=24,
        hidden in 1usize..=24,
        second in proptest::option::of(1usize..=8),
        outputs in 1usize..=3,
        steps in 1u32..=30,
        pattern in prop_oneof![
            Just(InputPattern::Sparse),
            Just(InputPattern::Dense),
            Just(InputPattern::Constant),
            Just(InputPattern::Spikes)
        ],
        reset in reset(),
        timing in timing(),
        readout in prop_oneof![Just(ReadoutKind::SpikeRate), Just(ReadoutKind::MembraneFinal)],
    ) -> Case {
        Case { seed, inputs, hidden, second, outputs, steps, pattern, reset, timing, readout, extras: Extras::default() }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(common::cases(96)))]

    #[test]
    fn fixed_point_executors_equal_the_reference(case in case(), f in 4u32..=20) {
        fixed_point_equals_reference(&network(&case), &stimulus(&case), f)?;
    }

    /// Both reset timings (the immediate one included), every reset mode.
    #[test]
    fn f32_executors_follow_the_f64_reference(case in case()) {
        f32_follows_reference(&network(&case), &stimulus(&case))?;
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
    #![proptest_config(ProptestConfig::with_cases(common::cases(96)))]

    /// Recurrent projections (a step-major block with two populations), synapses and a
    /// membrane-mean readout term.
    #[test]
    fn fixed_point_executors_equal_the_reference_with_nir_extras(case in case(), extras in extras(), f in 4u32..=20) {
        let case = Case { extras, ..case };
        fixed_point_equals_reference(&network(&case), &stimulus(&case), f)?;
    }

    #[test]
    fn f32_executors_follow_the_f64_reference_with_nir_extras(case in case(), extras in extras()) {
        let case = Case { extras, ..case };
        f32_follows_reference(&network(&case), &stimulus(&case))?;
    }
}

/// A single neuron fed `I_t = x_t` (weight 1, bias 0) in fixed point with `f` fractional bits:
/// the reference's trace `(u_t, s_t)` in raw units, after checking every executor against it
/// at every prefix of the inputs.
fn fixed_neuron(f: u32, lif: LifParams, inputs: &[f32]) -> (Vec<i32>, Vec<bool>) {
    let mut b = NetworkBuilder::new();
    let x = b.input("x", 1, InputKind::Real);
    let h = b.population("h", 1, lif);
    b.projection("w", Source::Input(x), h, vec![1.0], vec![0.0]);
    b.readout("out", h, ReadoutKind::MembraneFinal, vec![1.0], vec![0.0]);
    let net = b.build().unwrap();
    for steps in 1..=inputs.len() {
        let mut stim = Stimulus::new(steps as u32);
        stim.push_frames(x, 1, &inputs[..steps], FrameEvents::EveryStep)
            .unwrap();
        fixed_point_equals_reference(&net, &stim, f).unwrap();
    }
    let mut stim = Stimulus::new(inputs.len() as u32);
    stim.push_frames(x, 1, inputs, FrameEvents::EveryStep)
        .unwrap();
    let run = reference(Q { f }, &net, &stim);
    let u = run.u[0].iter().map(|row| row[0]).collect();
    let s = run.s[0].iter().map(|row| row[0]).collect();
    (u, s)
}

/// F = 4 (units of 1/16): β = 0.75 → 12, θ = 1 → 16, I = 0.625 → 10; `round(12 u / 16)` is
/// `(12 u + 8) >> 4`.
fn hand(reset: ResetMode, timing: ResetTiming) -> (Vec<i32>, Vec<bool>) {
    let lif = LifParams::new(0.75, 1.0)
        .with_reset(reset)
        .with_timing(timing);
    fixed_neuron(4, lif, &[0.625; 6])
}

#[test]
fn fixed_point_delayed_subtract_by_hand() {
    // u0 = 10; u1 = (120+8)>>4 = 8, + 10 = 18 > 16: spike; u2 = (216+8)>>4 = 14, + 10 - 16 = 8;
    // u3 = (96+8)>>4 = 6, + 10 = 16 = θ exactly: no spike; u4 = (192+8)>>4 = 12, + 10 = 22: spike;
    // u5 = (264+8)>>4 = 17, + 10 - 16 = 11.
    let (u, s) = hand(ResetMode::Subtract, ResetTiming::Delayed);
    assert_eq!(u, [10, 18, 8, 16, 22, 11]);
    assert_eq!(s, [false, true, false, false, true, false]);
}

#[test]
fn fixed_point_delayed_zero_by_hand() {
    // u0 = 10; u1 = 18 (spike); u2 = round(12 · 0) + 10 = 10; u3 = 18 (spike); ...
    let (u, s) = hand(ResetMode::Zero, ResetTiming::Delayed);
    assert_eq!(u, [10, 18, 10, 18, 10, 18]);
    assert_eq!(s, [false, true, false, true, false, true]);
}

#[test]
fn fixed_point_no_reset_by_hand() {
    // u0 = 10; u1 = 18; u2 = (216+8)>>4 = 14, + 10 = 24; u3 = (288+8)>>4 = 18, + 10 = 28;
    // u4 = (336+8)>>4 = 21, + 10 = 31; u5 = (372+8)>>4 = 23, + 10 = 33; spikes from u1 on.
    // Without a reset the timing makes no difference.
    for timing in [ResetTiming::Delayed, ResetTiming::Immediate] {
        let (u, s) = hand(ResetMode::None, timing);
        assert_eq!(u, [10, 18, 24, 28, 31, 33]);
        assert_eq!(s, [false, true, true, true, true, true]);
    }
}

#[test]
fn fixed_point_immediate_subtract_by_hand() {
    // v0 = 10; v1 = 8 + 10 = 18 > 16: spike, u1 = 2; v2 = (24+8)>>4 = 2, + 10 = 12;
    // v3 = (144+8)>>4 = 9, + 10 = 19: spike, u3 = 3; v4 = (36+8)>>4 = 2, + 10 = 12; v5 = 19, u5 = 3.
    let (u, s) = hand(ResetMode::Subtract, ResetTiming::Immediate);
    assert_eq!(u, [10, 2, 12, 3, 12, 3]);
    assert_eq!(s, [false, true, false, true, false, true]);
}

#[test]
fn fixed_point_immediate_zero_by_hand() {
    // v0 = 10; v1 = 18: spike, u1 = 0; v2 = 0 + 10 = 10; v3 = 18: spike, u3 = 0; ...
    let (u, s) = hand(ResetMode::Zero, ResetTiming::Immediate);
    assert_eq!(u, [10, 0, 10, 0, 10, 0]);
    assert_eq!(s, [false, true, false, true, false, true]);
}

#[test]
fn fixed_point_rounds_ties_towards_plus_infinity() {
    // F = 4, β = 0.75 → 12, θ = 16, delayed subtract; I = 10, 10, -16, 0, 0:
    // u0 = 10; u1 = 18 (spike); u2 = (216+8)>>4 = 14, - 16 - 16 = -18;
    // u3 = round(12 · -18 / 16 = -13.5) = (-216+8)>>4 = -13 (a tie, towards +∞, not -14);
    // u4 = round(-156 / 16 = -9.75) = (-148)>>4 = -10.
    let lif = LifParams::new(0.75, 1.0);
    let (u, s) = fixed_neuron(4, lif, &[0.625, 0.625, -1.0, 0.0, 0.0]);
    assert_eq!(u, [10, 18, -18, -13, -10]);
    assert_eq!(s, [false, true, false, false, false]);
}

#[test]
fn fixed_point_membrane_exactly_at_threshold_does_not_spike() {
    // F = 4, β = 0, θ = 1 → 16: u_t = I_t. I = 1 → 16 = θ: H(0) = 0, no spike, in either
    // timing; I = 1.0625 → 17 > θ: spike.
    for timing in [ResetTiming::Delayed, ResetTiming::Immediate] {
        for reset in [ResetMode::Subtract, ResetMode::Zero, ResetMode::None] {
            let lif = LifParams::new(0.0, 1.0)
                .with_reset(reset)
                .with_timing(timing);
            let (_, s) = fixed_neuron(4, lif, &[1.0, 1.0, 1.0625, 1.0]);
            assert_eq!(s, [false, false, true, false], "{reset:?} {timing:?}");
        }
    }
}

#[test]
fn fixed_point_current_is_rounded_from_the_exact_sum() {
    // F = 4: w = 0.3 → round(4.8) = 5, x = 0.7 → round(11.2) = 11, b = 0.1 → round(1.6) = 2;
    // acc = 2·16 + 5·11 = 87 (1/256 units); I = round(87 / 16 = 5.4375) = (87+8)>>4 = 5.
    // β = 0, θ = 1: u = I = 5/16 every step, no spike.
    let mut b = NetworkBuilder::new();
    let x = b.input("x", 1, InputKind::Real);
    let h = b.population("h", 1, LifParams::new(0.0, 1.0));
    b.projection("w", Source::Input(x), h, vec![0.3], vec![0.1]);
    b.readout("out", h, ReadoutKind::MembraneFinal, vec![1.0], vec![0.0]);
    let net = b.build().unwrap();
    let mut stim = Stimulus::new(2);
    stim.set(0, x, 0, 0.7).unwrap();
    fixed_point_equals_reference(&net, &stim, 4).unwrap();
    assert_eq!(reference(Q { f: 4 }, &net, &stim).u[0][1], [5]);
}

#[test]
fn fixed_point_saturates_once_per_step() {
    // F = 0 (integers), β = 1, θ = 1e9, weight 1: x = 3e9 saturates to i32::MAX = 2147483647.
    // Delayed subtract: u0 = MAX (spike); u1 = sat(MAX + MAX - θ) = MAX (the sum is saturated
    // once, after subtracting θ): spike again. Immediate subtract: v0 = MAX (spike),
    // u0 = MAX - θ = 1147483647; v1 = sat(1147483647 + MAX) = MAX, u1 = 1147483647.
    // Zero (delayed): u1 = sat(0 + MAX) = MAX. Negative: x = -3e9 → i32::MIN, and
    // u1 = sat(MIN + MIN) = MIN.
    let max = i32::MAX;
    let theta = 1_000_000_000;
    let cases = [
        (ResetMode::Subtract, ResetTiming::Delayed, 3e9, [max, max]),
        (ResetMode::Zero, ResetTiming::Delayed, 3e9, [max, max]),
        (ResetMode::None, ResetTiming::Delayed, 3e9, [max, max]),
        (
            ResetMode::Subtract,
            ResetTiming::Immediate,
            3e9,
            [max - theta, max - theta],
        ),
        (ResetMode::Zero, ResetTiming::Immediate, 3e9, [0, 0]),
        (
            ResetMode::Subtract,
            ResetTiming::Delayed,
            -3e9,
            [i32::MIN, i32::MIN],
        ),
    ];
    for (reset, timing, x, want) in cases {
        let lif = LifParams::new(1.0, 1e9)
            .with_reset(reset)
            .with_timing(timing);
        let (u, _) = fixed_neuron(0, lif, &[x, x]);
        assert_eq!(u, want, "{reset:?} {timing:?} x = {x}");
    }
}

/// One neuron fed `x` (weight 1, bias 0), optionally behind a synapse and with a recurrent
/// projection `(weight, bias)` onto itself: every executor against the reference at F = 4,
/// and the reference's `(v_t, s_t)` in raw units.
fn fixed_cell(
    lif: LifParams,
    alpha: Option<f32>,
    recurrent: Option<(f32, f32)>,
    inputs: &[f32],
) -> (Vec<i32>, Vec<bool>) {
    let mut b = NetworkBuilder::new();
    let x = b.input("x", 1, InputKind::Real);
    let h = match alpha {
        Some(alpha) => b.synaptic_population("h", 1, lif, alpha),
        None => b.population("h", 1, lif),
    };
    b.projection("w", Source::Input(x), h, vec![1.0], vec![0.0]);
    if let Some((w, bias)) = recurrent {
        b.recurrent_projection("rec", h, h, vec![w], vec![bias]);
    }
    b.readout("out", h, ReadoutKind::MembraneMean, vec![1.0], vec![0.0]);
    let net = b.build().unwrap();
    let mut stim = Stimulus::new(inputs.len() as u32);
    stim.push_frames(x, 1, inputs, FrameEvents::EveryStep)
        .unwrap();
    fixed_point_equals_reference(&net, &stim, 4).unwrap();
    let run = reference(Q { f: 4 }, &net, &stim);
    let v = run.v[0].iter().map(|row| row[0]).collect();
    let s = run.s[0].iter().map(|row| row[0]).collect();
    (v, s)
}

#[test]
fn fixed_point_synapse_by_hand() {
    // F = 4: α = 0.5 → 8, β = 0.75 → 12, θ = 16, immediate reset to zero (NIR's CubaLIF as
    // snnTorch's Synaptic runs it), I = 0.625 → 10 every step.
    // syn0 = 10, v0 = 10; syn1 = (80+8)>>4 + 10 = 15, v1 = (120+8)>>4 + 15 = 23: spike, u1 = 0;
    // syn2 = (120+8)>>4 + 10 = 18, v2 = 0 + 18: spike; syn3 = (144+8)>>4 + 10 = 19: spike.
    let lif = LifParams::new(0.75, 1.0)
        .with_reset(ResetMode::Zero)
        .with_timing(ResetTiming::Immediate);
    let (v, s) = fixed_cell(lif, Some(0.5), None, &[0.625; 4]);
    assert_eq!(v, [10, 23, 18, 19]);
    assert_eq!(s, [false, true, true, true]);
}

#[test]
fn fixed_point_recurrent_projection_by_hand() {
    // F = 4, β = 0, θ = 16, no reset: v_t = I_t. x = 0.875 → 14; the recurrent projection
    // (w = -0.5 → -8, b = 0.25 → 4) adds nothing at step 0 (its bias neither), then
    // 4 - 8 s_{t-1}: v0 = 14; v1 = 14 + 4 = 18 (spike); v2 = 14 + 4 - 8 = 10; v3 = 18 (spike).
    let lif = LifParams::new(0.0, 1.0).with_reset(ResetMode::None);
    let (v, s) = fixed_cell(lif, None, Some((-0.5, 0.25)), &[0.875; 4]);
    assert_eq!(v, [14, 18, 10, 18]);
    assert_eq!(s, [false, true, false, true]);
}
