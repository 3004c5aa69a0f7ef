//! The per-vehicle update of the trainer-kernel streamer (`spikelane::stream::Predictor` as of
//! d16540f, copied below as [`TrainerKernel`]: a ring of the last 12 input currents and the
//! 12-step forward pass from rest per update, or one step per update in continuous mode)
//! against the engine's (`spikelane_engine::StreamNet`), side by side on the same network,
//! inputs and vehicles: the workload of `engine/benches/stream_update.rs` (included below), the
//! paper's 5-24-3 network with random trained-like weights, 1,000 vehicles round-robin, one
//! step each. Both give probabilities (the engine's logits through the models' softmax); they
//! are checked equal bit for bit before anything is timed. The copy keeps the comparison when
//! the root crate's streamer moves to the engine.
//!
//! `cargo bench -p spikelane-models --bench stream_kernels -- --warm-up-time 1 --measurement-time 3`:
//! criterion, then each side's thread CPU time per update (unaffected by descheduling on a
//! loaded machine) and the ratio. Instruction counts: with
//! `STREAM_KERNELS_PROBE=<trainer|engine>-<windowed|continuous>:<rounds>` the binary only runs
//! that many rounds inside `measure`, for
//! `valgrind --tool=callgrind --collect-atstart=no --toggle-collect='*measure*'`.

#[path = "../../engine/benches/stream_workload.rs"]
mod stream_workload;

use criterion::{Criterion, Throughput, criterion_group};
use spikelane_datasets::{N_CLASSES, N_FEATURES, WINDOW_STEPS};
use spikelane_engine::StreamMode;
use spikelane_models::numeric::softmax;
use spikelane_models::snn::{HIDDEN, HiddenRow, SnnForward};
use spikelane_models::{Snn, SnnConfig};
use std::hint::black_box;
use stream_workload::{FEATURES, Fleet, TRACE, VEHICLES, WINDOW, inputs, network, thread_cpu_ns};

/// The workload's network as the trainer's model.
fn snn() -> Snn {
    let net = network();
    let (fc1, fc2) = (&net.projections()[0], net.readout());
    let params = [&fc1.weights, &fc1.bias, &fc2.weights, &fc2.bias].map(|v| v.as_slice());
    Snn::from_params(SnnConfig::default(), params.concat()).expect("219 parameters")
}

/// How [`TrainerKernel`] runs.
#[derive(Clone, Copy)]
enum Mode {
    Windowed,
    Continuous,
}

/// The trainer-kernel streamer's per-vehicle state (`NetState` of `src/stream/predictor.rs`).
#[derive(Clone)]
struct NetState {
    currents: [HiddenRow; WINDOW_STEPS],
    head: usize,
    filled: usize,
    u: HiddenRow,
    s: HiddenRow,
    spike_bits: [u32; WINDOW_STEPS],
    spike_counts: [u8; HIDDEN],
}

impl Default for NetState {
    fn default() -> Self {
        NetState {
            currents: [[0.0; HIDDEN]; WINDOW_STEPS],
            head: 0,
            filled: 0,
            u: [0.0; HIDDEN],
            s: [0.0; HIDDEN],
            spike_bits: [0; WINDOW_STEPS],
            spike_counts: [0; HIDDEN],
        }
    }
}

/// The trainer-kernel streamer's update (`Predictor::step` of `src/stream/predictor.rs`).
struct TrainerKernel {
    forward: SnnForward,
    mode: Mode,
}

impl TrainerKernel {
    #[inline]
    fn step(&self, net: &mut NetState, x: &[f32; N_FEATURES]) -> Option<[f32; N_CLASSES]> {
        let current = self.forward.current(x);
        let slot = net.head;
        net.head = (net.head + 1) % WINDOW_STEPS;
        net.filled = (net.filled + 1).min(WINDOW_STEPS);
        match self.mode {
            Mode::Windowed => {
                net.currents[slot] = current;
                if net.filled < WINDOW_STEPS {
                    return None;
                }
                let (newer, older) = net.currents.split_at(net.head);
                Some(self.forward.proba_from_currents(older.iter().chain(newer)))
            }
            Mode::Continuous => {
                self.forward.step(&current, &mut net.u, &mut net.s);
                let leaving = net.spike_bits[slot];
                let mut bits = 0u32;
                for h in 0..HIDDEN {
                    let spiked = net.s[h] > 0.0;
                    bits |= u32::from(spiked) << h;
                    net.spike_counts[h] =
                        net.spike_counts[h] + u8::from(spiked) - ((leaving >> h) & 1) as u8;
                }
                net.spike_bits[slot] = bits;
                if net.filled < WINDOW_STEPS {
                    return None;
                }
                let steps = WINDOW_STEPS as f32;
                let rate = net.spike_counts.map(|c| f32::from(c) / steps);
                Some(self.forward.proba_from_rate(&rate))
            }
        }
    }
}

/// The trainer kernel's per-vehicle states and updates, over the same vehicles as [`Fleet`].
struct TrainerFleet {
    predictor: TrainerKernel,
    vehicles: Vec<NetState>,
    t: usize,
}

impl TrainerFleet {
    fn new(mode: Mode, xs: &[[f32; FEATURES]]) -> Self {
        let mut fleet = Self {
            predictor: TrainerKernel {
                forward: snn().forward(),
                mode,
            },
            vehicles: vec![NetState::default(); VEHICLES],
            t: 0,
        };
        for _ in 0..WINDOW {
            fleet.round(xs, |_| {});
        }
        fleet
    }

    #[inline(always)]
    fn round(&mut self, xs: &[[f32; FEATURES]], mut seen: impl FnMut([f32; N_CLASSES])) {
        let row = &xs[(self.t % TRACE) * VEHICLES..][..VEHICLES];
        for (vehicle, x) in self.vehicles.iter_mut().zip(row) {
            if let Some(p) = self.predictor.step(vehicle, x) {
                seen(p);
            }
        }
        self.t += 1;
    }
}

/// The engine's update, with the softmax that the predictor includes.
#[inline(always)]
fn engine_round(fleet: &mut Fleet, xs: &[[f32; FEATURES]], mut seen: impl FnMut([f32; N_CLASSES])) {
    fleet.round(xs, |out| {
        if let Some(z) = out.logits {
            seen(softmax(&<[f32; N_CLASSES]>::try_from(z).expect("3 logits")));
        }
    });
}

const MODES: [(Mode, StreamMode, &str); 2] = [
    (Mode::Windowed, StreamMode::Windowed, "windowed"),
    (Mode::Continuous, StreamMode::Continuous, "continuous"),
];

/// Both sides over the same rounds give the same probabilities, bit for bit.
fn check_equal(xs: &[[f32; FEATURES]]) {
    for (mode, stream_mode, name) in MODES {
        let (mut trainer, mut engine) = (TrainerFleet::new(mode, xs), Fleet::new(stream_mode, xs));
        for _ in 0..2 * TRACE {
            let (mut a, mut b) = (Vec::new(), Vec::new());
            trainer.round(xs, |p| a.push(p.map(f32::to_bits)));
            engine_round(&mut engine, xs, |p| b.push(p.map(f32::to_bits)));
            assert_eq!(a, b, "{name}: the engine and the trainer kernel differ");
        }
    }
}

#[inline(never)]
fn measure(rounds: usize, mut round: impl FnMut() -> f32) -> f32 {
    (0..rounds).map(|_| round()).sum()
}

/// Thread CPU ns per update of `rounds` rounds.
fn cpu_ns(rounds: usize, round: impl FnMut() -> f32) -> f64 {
    let before = thread_cpu_ns();
    black_box(measure(rounds, round));
    before.zip(thread_cpu_ns()).map_or(f64::NAN, |(a, b)| {
        (b - a) as f64 / (rounds * VEHICLES) as f64
    })
}

/// Runs one side's rounds: `side` = `trainer` or `engine`.
fn run(side: &str, mode: usize, rounds: usize, xs: &[[f32; FEATURES]]) -> f64 {
    let (mode, stream_mode, _) = MODES[mode];
    if side == "trainer" {
        let mut fleet = TrainerFleet::new(mode, xs);
        cpu_ns(rounds, || {
            let mut sum = 0.0;
            fleet.round(xs, |p| sum += p[0]);
            sum
        })
    } else {
        let mut fleet = Fleet::new(stream_mode, xs);
        cpu_ns(rounds, || {
            let mut sum = 0.0;
            engine_round(&mut fleet, xs, |p| sum += p[0]);
            sum
        })
    }
}

fn bench(c: &mut Criterion) {
    let xs = inputs();
    let mut g = c.benchmark_group("stream_kernels");
    g.throughput(Throughput::Elements(VEHICLES as u64));
    for (mode, stream_mode, name) in MODES {
        let mut trainer = TrainerFleet::new(mode, &xs);
        g.bench_function(format!("trainer_{name}"), |b| {
            b.iter(|| {
                trainer.round(&xs, |p| {
                    black_box(p);
                })
            })
        });
        let mut engine = Fleet::new(stream_mode, &xs);
        g.bench_function(format!("engine_{name}"), |b| {
            b.iter(|| {
                engine_round(&mut engine, &xs, |p| {
                    black_box(p);
                })
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);

fn main() {
    let xs = inputs();
    if let Ok(probe) = std::env::var("STREAM_KERNELS_PROBE") {
        let (case, rounds) = probe.split_once(':').unwrap_or((&probe, "20"));
        let (side, mode) = case.split_once('-').unwrap_or((case, "windowed"));
        let mode = MODES.iter().position(|m| m.2 == mode).unwrap_or(0);
        let ns = run(side, mode, rounds.parse().unwrap_or(20), &xs);
        println!("{case}: {ns:.1} ns on CPU per update");
        return;
    }
    check_equal(&xs);
    benches();
    Criterion::default().configure_from_args().final_summary();
    for (m, (_, _, name)) in MODES.iter().enumerate() {
        let trainer = run("trainer", m, 400, &xs);
        let engine = run("engine", m, 400, &xs);
        println!(
            "{name}: trainer kernel {trainer:.1} ns, engine {engine:.1} ns per update on CPU ({:.2} M/s vs {:.2} M/s): engine / trainer time = {:.2}",
            1e3 / trainer,
            1e3 / engine,
            engine / trainer
        );
    }
}
