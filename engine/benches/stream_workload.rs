//! The streaming workload shared by `stream_update`, `examples/stream_probe.rs` and
//! `models/benches/stream_kernels.rs` (which includes this file by path, hence a generator of
//! its own rather than `rand`): the paper's 5-24-3 network with random trained-like weights,
//! 1,000 vehicles with smooth normalised features, updated round-robin, one step of direct
//! encoding (5 `Set` events) each.
#![allow(dead_code)]

use spikelane_engine::*;

/// Seeded uniform numbers (splitmix64).
struct Uniform(u64);

impl Uniform {
    /// Uniform in `[lo, hi)`.
    fn draw(&mut self, lo: f32, hi: f32) -> f32 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        lo + (hi - lo) * ((z >> 40) as f32 / (1u64 << 24) as f32)
    }
}

pub const VEHICLES: usize = 1_000;
/// Steps of input per vehicle, replayed cyclically.
pub const TRACE: usize = 256;
pub const WINDOW: usize = 12;
pub const FEATURES: usize = 5;
pub const G: InputId = InputId(0);

/// The paper's shape with weights of a trained model's magnitude (`|w1| ≲ 0.8`, as in a
/// trained `snn.ron`), biases tuned for about 16 % of hidden neuron-steps spiking on [`inputs`].
pub fn network() -> Network {
    let mut rng = Uniform(13);
    let mut draw =
        |n: usize, lo: f32, hi: f32| -> Vec<f32> { (0..n).map(|_| rng.draw(lo, hi)).collect() };
    let mut b = NetworkBuilder::new();
    let x = b.input("features", FEATURES, InputKind::Real);
    let h = b.population("lif", 24, LifParams::default());
    b.projection(
        "fc1",
        Source::Input(x),
        h,
        draw(24 * FEATURES, -0.8, 0.8),
        draw(24, -0.7, 0.0),
    );
    b.readout(
        "fc2",
        h,
        ReadoutKind::SpikeRate,
        draw(3 * 24, -1.0, 1.0),
        draw(3, -0.2, 0.2),
    );
    b.build().expect("benchmark network is valid")
}

/// Smooth normalised features (unit scale, per-vehicle phases), `[t · VEHICLES + v]`.
pub fn inputs() -> Vec<[f32; FEATURES]> {
    let mut rng = Uniform(7);
    let phases: Vec<[f32; FEATURES]> = (0..VEHICLES)
        .map(|_| std::array::from_fn(|_| rng.draw(0.0, 6.3)))
        .collect();
    (0..TRACE)
        .flat_map(|t| {
            phases.iter().map(move |ph| {
                std::array::from_fn(|f| {
                    let w = 0.05 * (1.0 + 0.3 * f as f32);
                    1.3 * (w * t as f32 + ph[f]).sin()
                })
            })
        })
        .collect()
}

pub struct Fleet {
    pub net: StreamNet,
    pub vehicles: Vec<VehicleNet>,
    pub t: usize,
}

impl Fleet {
    /// Every vehicle primed with a full window.
    pub fn new(mode: StreamMode, xs: &[[f32; FEATURES]]) -> Self {
        let net = StreamNet::new(&network(), Float, mode, WINDOW).unwrap();
        let vehicles = (0..VEHICLES).map(|_| net.state()).collect();
        let mut fleet = Self {
            net,
            vehicles,
            t: 0,
        };
        for _ in 0..WINDOW {
            fleet.round(xs, |_| {});
        }
        fleet
    }

    /// One step of every vehicle; `seen` gets each step's outcome.
    #[inline(always)]
    pub fn round(&mut self, xs: &[[f32; FEATURES]], mut seen: impl FnMut(StepOutcome<'_>)) {
        let row = &xs[(self.t % TRACE) * VEHICLES..][..VEHICLES];
        for (vehicle, x) in self.vehicles.iter_mut().zip(row) {
            let events: [StepEvent; FEATURES] = std::array::from_fn(|f| StepEvent::set(G, f, x[f]));
            seen(self.net.step(vehicle, &events).unwrap());
        }
        self.t += 1;
    }
}

/// Nanoseconds this thread has spent on a CPU (first field of `/proc/thread-self/schedstat`:
/// unaffected by time spent descheduled on a shared machine).
pub fn thread_cpu_ns() -> Option<u64> {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}
