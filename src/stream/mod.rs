//! Streaming intention prediction (DESIGN §6): vehicle states in, one update per vehicle per
//! model step out.
//!
//! A [`Streamer`] receives states one at a time, in any interleaving of vehicles, each vehicle's
//! frames in order: either computed [`FrameState`]s (a replayed recording, whose states come
//! from the same readers and causal [`spikelane_datasets::features::FeatureTracker`] as the
//! offline extraction, or the five features of a JSON line) or raw [`Observation`]s, which the
//! streamer runs through a per-vehicle `FeatureTracker` itself (the same code as offline).
//!
//! Resampling is the offline one ([`StepGrid`], [`windowing::interpolate`]): step `k` of the
//! model's grid lies at fractional frame `k × fps` and is sampled when its newer frame
//! arrives, from that frame and the one before; steps are taken only from warm states, as
//! offline windows are. Each step is z-scored with the model's statistics and fed to the
//! vehicle's [`Predictor`] state; from the 12th step on, every step gives an [`Update`]. In
//! windowed mode, the update of step `k` is exactly `spikelane eval` on the window ending at `k`
//! (its `end_frame` is the update's `frame`).
//!
//! Bad order is counted and skipped, never fatal: a frame equal to the vehicle's last one is a
//! *duplicate*, an earlier one *out of order*; a jump forward is a *gap*, after which the
//! vehicle starts afresh (offline, the reader splits the trajectory there too). Vehicles unseen
//! for `evict_after_s` are evicted ([`state`]).

pub mod lines;
pub mod predictor;
pub mod record;
pub mod signal;
pub mod sink;
pub mod source;
pub mod state;
pub mod summary;

pub use predictor::{Encoding, Mode, NetState, Predictor, UpdateCounts};
pub use state::{VehicleState, VehicleTable};
pub use summary::{Latency, Scorer, StreamSummary, UpdateStats};

use serde::Serialize;
use spikelane_datasets::features::{FeatureTracker, FrameState, Observation, slope_samples};
use spikelane_datasets::windowing::{self, StepGrid};
use spikelane_datasets::{Label, N_CLASSES};
use spikelane_engine::Network;
use spikelane_models::Normalisation;
use spikelane_models::alarm::{AlarmPolicy, AlarmState};
use spikelane_models::metrics::argmax;
use spikelane_models::quantise::IntegerMode;
use std::borrow::Borrow;
use std::hash::Hash;
use std::time::Instant;

/// Seconds after which an unseen vehicle is evicted, by default.
pub const DEFAULT_EVICT_AFTER_S: f64 = 2.0;

/// Parameters of a stream.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StreamConfig {
    pub mode: Mode,
    /// How each step enters the engine (direct by default).
    pub encoding: Encoding,
    /// Frames per second of the incoming states.
    pub frame_rate: f64,
    /// The model's step (s), from its file.
    pub step_s: f64,
    /// Vehicles unseen for longer than this are evicted (s). Default 2.
    pub evict_after_s: f64,
    /// Window of the causal differentiator for raw observations (s), as in extraction. 0.6.
    pub slope_window_s: f64,
    /// A quantised model's integer mode (`None`: f32): states go onto its input grid and the
    /// engine runs in its fixed point.
    pub integer: Option<IntegerMode>,
    /// The decision policy of the updates' `label`; `None`: the most probable class.
    pub policy: Option<AlarmPolicy>,
}

impl StreamConfig {
    /// Windowed mode, direct encoding, 2 s eviction, the extraction's 0.6 s differentiator, no
    /// policy.
    pub fn new(frame_rate: f64, step_s: f64) -> StreamConfig {
        StreamConfig {
            mode: Mode::Windowed,
            encoding: Encoding::Direct,
            frame_rate,
            step_s,
            evict_after_s: DEFAULT_EVICT_AFTER_S,
            slope_window_s: 0.6,
            integer: None,
            policy: None,
        }
    }
}

/// One intention update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Update<'a, K: ?Sized> {
    pub vehicle: &'a K,
    /// The frame whose arrival produced it (the window's `end_frame`).
    pub frame: i64,
    /// The grid step it is for; its time is `step × step_s`.
    pub step: i64,
    pub time_s: f64,
    /// Probabilities of keep, left, right.
    pub probs: [f32; N_CLASSES],
    /// The decision: the policy's ([`spikelane_models::alarm::policy`], its state carried over
    /// the vehicle's updates and restarted at a gap), or the most probable class without one.
    pub label: Label,
    /// The operations of this update.
    pub counts: UpdateCounts,
}

/// What the stream received and did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct StreamCounts {
    /// States received (accepted or not).
    pub states: u64,
    pub updates: u64,
    /// Vehicles that appeared (including reappearances after eviction).
    pub vehicles: u64,
    pub duplicates: u64,
    pub out_of_order: u64,
    /// Jumps forward in a vehicle's frames: its state restarts.
    pub gaps: u64,
    pub evicted: u64,
    /// States too far ahead of the stream clock to move it ([`state`]).
    pub clock_jumps: u64,
    /// Times the clock followed a run of clock jumps.
    pub clock_rebases: u64,
    /// Most vehicles held at once.
    pub peak_vehicles: u64,
}

impl StreamCounts {
    /// Adds the counts of a stream that ran at the same time (another shard): peaks add up.
    pub fn add_shard(&mut self, b: &StreamCounts) {
        let peak = self.peak_vehicles + b.peak_vehicles;
        self.add_after(b);
        self.peak_vehicles = peak;
    }

    /// Adds the counts of a stream that ran after this one (another recording): the peak is
    /// the larger.
    pub fn add_after(&mut self, b: &StreamCounts) {
        self.states += b.states;
        self.updates += b.updates;
        self.vehicles += b.vehicles;
        self.duplicates += b.duplicates;
        self.out_of_order += b.out_of_order;
        self.gaps += b.gaps;
        self.evicted += b.evicted;
        self.clock_jumps += b.clock_jumps;
        self.clock_rebases += b.clock_rebases;
        self.peak_vehicles = self.peak_vehicles.max(b.peak_vehicles);
    }
}

/// The resampling and prediction shared by every vehicle.
#[derive(Debug)]
struct Stepper {
    predictor: Predictor,
    norm: Normalisation,
    grid: StepGrid,
    step_s: f64,
    policy: Option<AlarmPolicy>,
}

/// The streaming predictor (see the module docs).
#[derive(Debug)]
pub struct Streamer<K> {
    stepper: Stepper,
    table: VehicleTable<K>,
    slope_window: usize,
    frame_rate: f64,
    counts: StreamCounts,
    latency: Latency,
}

impl<K: Hash + Eq + Clone> Streamer<K> {
    /// A stream running `network` on the engine, each step z-scored by `norm` first (a model
    /// file's normalisation; the identity for imported networks, which take raw features); an
    /// error when the network cannot be streamed ([`Predictor::new`]).
    pub fn new(
        network: &Network,
        norm: Normalisation,
        cfg: &StreamConfig,
    ) -> anyhow::Result<Streamer<K>> {
        Ok(Streamer {
            stepper: Stepper {
                predictor: Predictor::new(network, cfg.mode, cfg.encoding, cfg.integer)?,
                norm,
                grid: StepGrid::new(cfg.step_s, cfg.frame_rate),
                step_s: cfg.step_s,
                policy: cfg.policy,
            },
            table: VehicleTable::new((cfg.evict_after_s * cfg.frame_rate).ceil() as i64),
            slope_window: slope_samples(cfg.slope_window_s, cfg.frame_rate),
            frame_rate: cfg.frame_rate,
            counts: StreamCounts::default(),
            latency: Latency::new(),
        })
    }

    /// A vehicle's computed state; updates go to `emit`. The key is borrowed (a `&str` for
    /// `String` keys) and copied only when the vehicle is new.
    #[inline]
    pub fn push_state<Q>(&mut self, key: &Q, state: &FrameState, emit: impl FnMut(Update<'_, Q>))
    where
        K: Borrow<Q>,
        Q: Hash + Eq + ToOwned<Owned = K> + ?Sized,
    {
        let start = Instant::now();
        let predictor = &self.stepper.predictor;
        let Some((v, _)) = locate(
            &mut self.table,
            &mut self.counts,
            key,
            state.frame,
            predictor,
        ) else {
            return;
        };
        let n = self
            .stepper
            .advance(v, state, key, start, &mut self.latency, emit);
        self.counts.updates += n;
    }

    /// A vehicle's raw observation (its features are computed here); updates go to `emit`.
    pub fn push_observation<Q>(
        &mut self,
        key: &Q,
        obs: &Observation,
        emit: impl FnMut(Update<'_, Q>),
    ) where
        K: Borrow<Q>,
        Q: Hash + Eq + ToOwned<Owned = K> + ?Sized,
    {
        let start = Instant::now();
        let (window, dt) = (self.slope_window, 1.0 / self.frame_rate);
        let predictor = &self.stepper.predictor;
        let Some((v, fresh)) = locate(&mut self.table, &mut self.counts, key, obs.frame, predictor)
        else {
            return;
        };
        if fresh || v.tracker.is_none() {
            v.tracker = Some(FeatureTracker::new(window, dt));
        }
        let state = v
            .tracker
            .as_mut()
            .map(|t| t.push(obs))
            .expect("tracker set above");
        let n = self
            .stepper
            .advance(v, &state, key, start, &mut self.latency, emit);
        self.counts.updates += n;
    }

    /// Counts so far.
    pub fn counts(&self) -> StreamCounts {
        let mut c = self.counts;
        c.evicted = self.table.evicted();
        c.clock_jumps = self.table.clock_jumps();
        c.clock_rebases = self.table.rebases();
        c.peak_vehicles = self.table.peak() as u64;
        c
    }

    /// The latency of the updates so far.
    pub fn latency(&self) -> &Latency {
        &self.latency
    }

    /// The vehicle table (for inspection: size, capacity).
    pub fn table(&self) -> &VehicleTable<K> {
        &self.table
    }

    /// Forgets every vehicle (a new recording with its own frame clock); counts are kept.
    pub fn clear_vehicles(&mut self) {
        self.table.note_size();
        self.table.clear();
    }
}

/// The vehicle's state ready for `frame`, and whether it starts afresh; `None` (counted) for
/// a duplicate or out-of-order frame.
#[inline]
fn locate<'t, K, Q>(
    table: &'t mut VehicleTable<K>,
    counts: &mut StreamCounts,
    key: &Q,
    frame: i64,
    predictor: &Predictor,
) -> Option<(&'t mut VehicleState, bool)>
where
    K: Hash + Eq + Borrow<Q>,
    Q: Hash + Eq + ToOwned<Owned = K> + ?Sized,
{
    counts.states += 1;
    table.advance(frame);
    if table.get_mut(key).is_none() {
        counts.vehicles += 1;
        table.insert(key.to_owned(), fresh_vehicle(frame, predictor.state()));
        table.note_size();
        return table.get_mut(key).map(|v| (v, true));
    }
    let v = table.get_mut(key).expect("present");
    if frame == v.last_frame {
        counts.duplicates += 1;
        return None;
    }
    if frame < v.last_frame {
        counts.out_of_order += 1;
        return None;
    }
    let gap = frame > v.last_frame + 1;
    if gap {
        counts.gaps += 1;
        v.net.reset();
        v.alarm.reset();
        v.next_step = None;
    }
    Some((v, gap))
}

fn fresh_vehicle(frame: i64, net: NetState) -> VehicleState {
    VehicleState {
        last_frame: frame,
        prev: FrameState {
            frame,
            lat: 0.0,
            lon: None,
            lane: 0,
            lane_centre: 0.0,
            vx: 0.0,
            ax: 0.0,
            vy: 0.0,
            ay: 0.0,
            warm: false,
        },
        tracker: None,
        next_step: None,
        net,
        alarm: AlarmState::default(),
    }
}

impl Stepper {
    /// Samples every grid step that frame `state.frame` completes and runs the network on
    /// each; returns the number of updates emitted.
    #[inline]
    fn advance<K: ?Sized>(
        &mut self,
        v: &mut VehicleState,
        state: &FrameState,
        key: &K,
        start: Instant,
        latency: &mut Latency,
        mut emit: impl FnMut(Update<'_, K>),
    ) -> u64 {
        let f = state.frame;
        let mut n = 0;
        if state.warm {
            let mut k = *v
                .next_step
                .get_or_insert_with(|| self.grid.first_step_from(f));
            while self.grid.needs_frame(k) <= f {
                let (f0, frac) = self.grid.split(k);
                let x = if f0 >= f {
                    windowing::interpolate(state, None, frac)
                } else {
                    windowing::interpolate(&v.prev, Some(state), frac)
                };
                let out = self.predictor.step(&mut v.net, &self.norm.apply_step(&x));
                if let Some(probs) = out.probs {
                    let label = match &self.policy {
                        Some(policy) => {
                            policy.step(&mut v.alarm, &probs);
                            AlarmPolicy::decide(&v.alarm, &probs)
                        }
                        None => Label::ALL[argmax(&probs)],
                    };
                    latency.record(start.elapsed());
                    n += 1;
                    emit(Update {
                        vehicle: key,
                        frame: f,
                        step: k,
                        time_s: k as f64 * self.step_s,
                        probs,
                        label,
                        counts: out.counts,
                    });
                }
                k += 1;
            }
            v.next_step = Some(k);
        }
        v.prev = *state;
        v.last_frame = f;
        n
    }
}
