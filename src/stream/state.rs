//! The vehicle table: per-vehicle state with bounded memory.
//!
//! Vehicles are keyed by any `K` (a trajectory index when replaying a recording, the id string of
//! a JSON stream). A vehicle not seen for more than `evict_after` frames of the stream clock (the
//! newest frame seen) is evicted. Eviction is a periodic sweep: when the clock has advanced
//! `max(1, evict_after / 2)` frames since the last sweep, every vehicle is checked once, so the
//! sweep costs `O(1)` amortised per update while vehicles are updated every frame, and a vehicle
//! is dropped at most `1.5 × evict_after` frames after it was last seen. The table holds at most
//! the vehicles seen within the last `1.5 × evict_after` frames. Keys are hashed with FNV-1a
//! (fast on short ids; the ids are the operator's own vehicles, not an adversary's).
//!
//! One outlier frame must not move the clock: a state more than [`JUMP_FACTOR`]` × evict_after`
//! frames ahead of the clock is taken for its vehicle but leaves the clock where it is
//! (counted as a *clock jump*); [`REBASE_AFTER`] such states in a row mean the stream's time
//! base itself moved, and the clock follows (a *rebase*). A sweep also drops the vehicles whose
//! last frame lies that far ahead of the clock. So an outlier never evicts the live vehicles,
//! sweeps go on, and in a stream in time order nothing changes.

use super::predictor::NetState;
use spikelane_datasets::features::{FeatureTracker, FrameState};
use spikelane_models::alarm::AlarmState;
use std::borrow::Borrow;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hash, Hasher};

/// 64-bit FNV-1a of `bytes`.
#[inline]
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h = Fnv::default();
    h.write(bytes);
    h.0
}

/// The FNV-1a hasher.
#[derive(Debug, Clone, Copy)]
pub struct Fnv(u64);

impl Default for Fnv {
    fn default() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
}

impl Hasher for Fnv {
    #[inline]
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    #[inline]
    fn finish(&self) -> u64 {
        self.0
    }
}

/// A state more than `JUMP_FACTOR × evict_after` frames ahead of the clock is a clock jump.
pub const JUMP_FACTOR: i64 = 10;

/// Clock jumps in a row after which the clock follows them.
pub const REBASE_AFTER: u32 = 64;

/// Everything the stream keeps about one vehicle.
#[derive(Debug, Clone)]
pub struct VehicleState {
    /// The newest frame received.
    pub last_frame: i64,
    /// The state of `last_frame` (interpolation needs the frame before a step).
    pub prev: FrameState,
    /// The causal feature tracker, for vehicles whose raw positions are streamed.
    pub tracker: Option<FeatureTracker>,
    /// The next grid step to sample, once the features are warm.
    pub next_step: Option<i64>,
    pub net: NetState,
    /// The state of the model's alarm policy (unused without one).
    pub alarm: AlarmState,
}

/// The table of live vehicles (see the module docs).
#[derive(Debug)]
pub struct VehicleTable<K> {
    vehicles: HashMap<K, VehicleState, BuildHasherDefault<Fnv>>,
    evict_after: i64,
    clock: i64,
    next_sweep: i64,
    evicted: u64,
    peak: usize,
    /// Clock jumps so far, and in a row.
    jumps: u64,
    jumps_in_a_row: u32,
    rebases: u64,
}

impl<K: Hash + Eq> VehicleTable<K> {
    /// A table evicting vehicles unseen for more than `evict_after ≥ 1` frames.
    pub fn new(evict_after: i64) -> Self {
        VehicleTable {
            vehicles: HashMap::default(),
            evict_after: evict_after.max(1),
            clock: i64::MIN,
            next_sweep: i64::MIN,
            evicted: 0,
            peak: 0,
            jumps: 0,
            jumps_in_a_row: 0,
            rebases: 0,
        }
    }

    /// Frames ahead of the clock beyond which a state is a clock jump.
    fn max_jump(&self) -> i64 {
        self.evict_after.saturating_mul(JUMP_FACTOR)
    }

    /// Advances the stream clock to `frame` (never backwards; a clock jump only after
    /// [`REBASE_AFTER`] in a row) and sweeps when due.
    #[inline]
    pub fn advance(&mut self, frame: i64) {
        if frame <= self.clock {
            self.jumps_in_a_row = 0;
            return;
        }
        if self.clock != i64::MIN && frame - self.clock > self.max_jump() {
            self.jumps += 1;
            self.jumps_in_a_row += 1;
            if self.jumps_in_a_row < REBASE_AFTER {
                return;
            }
            self.rebases += 1;
        }
        self.jumps_in_a_row = 0;
        self.clock = frame;
        if frame >= self.next_sweep {
            let horizon = frame - self.evict_after;
            let ahead = frame.saturating_add(self.max_jump());
            let before = self.vehicles.len();
            self.vehicles
                .retain(|_, v| (horizon..=ahead).contains(&v.last_frame));
            self.evicted += (before - self.vehicles.len()) as u64;
            self.next_sweep = frame + (self.evict_after / 2).max(1);
        }
    }

    #[inline]
    pub fn get_mut<Q: Hash + Eq + ?Sized>(&mut self, key: &Q) -> Option<&mut VehicleState>
    where
        K: Borrow<Q>,
    {
        self.vehicles.get_mut(key)
    }

    /// Inserts a new vehicle (replacing any state of the same key).
    pub fn insert(&mut self, key: K, state: VehicleState) {
        self.vehicles.insert(key, state);
    }

    /// Peak of `len` so far (after sweeps and inserts).
    pub fn peak(&self) -> usize {
        self.peak.max(self.vehicles.len())
    }

    /// Records the current size into the peak.
    #[inline]
    pub fn note_size(&mut self) {
        self.peak = self.peak.max(self.vehicles.len());
    }

    /// Live vehicles.
    pub fn len(&self) -> usize {
        self.vehicles.len()
    }

    pub fn is_empty(&self) -> bool {
        self.vehicles.is_empty()
    }

    /// Allocated slots of the map.
    pub fn capacity(&self) -> usize {
        self.vehicles.capacity()
    }

    /// Vehicles evicted so far.
    pub fn evicted(&self) -> u64 {
        self.evicted
    }

    /// Clock jumps so far (states too far ahead of the clock to move it).
    pub fn clock_jumps(&self) -> u64 {
        self.jumps
    }

    /// Times the clock followed a run of clock jumps.
    pub fn rebases(&self) -> u64 {
        self.rebases
    }

    /// Drops every vehicle (e.g. between recordings, whose frame clocks differ) and the clock.
    pub fn clear(&mut self) {
        self.vehicles.clear();
        self.clock = i64::MIN;
        self.next_sweep = i64::MIN;
        self.jumps_in_a_row = 0;
    }
}
