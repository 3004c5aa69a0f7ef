//! A generated recording as highD lays it out: recording meta, per-vehicle meta and per-frame
//! rows (the reader's own [`RecordingMeta`], [`TrackMeta`] and [`TrackRow`], so writer and reader
//! share one description of the files), plus the ground-truth lane changes. Values are already
//! rounded to the two decimals the files carry, so the in-memory recording and its files say
//! exactly the same.

use super::geometry::DrivingDirection;
use super::mobil::Side;
use serde::{Deserialize, Serialize};

use crate::highd::{RecordingMeta, TrackMeta, TrackRow};

/// Rounds to the files' two decimals (the nearest `f64` to the decimal written, so a reader
/// parses back exactly this value), without a negative zero.
pub fn round2(v: f64) -> f64 {
    let r = (v * 100.0).round() / 100.0;
    if r == 0.0 { 0.0 } else { r }
}

/// highD's vehicle classes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum VehicleClass {
    Car,
    Truck,
}

impl VehicleClass {
    /// As written in `class`: `Car` or `Truck`.
    pub fn name(self) -> &'static str {
        match self {
            VehicleClass::Car => "Car",
            VehicleClass::Truck => "Truck",
        }
    }
}

/// One vehicle's track: its meta and its rows, frame by frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    pub meta: TrackMeta,
    pub rows: Vec<TrackRow>,
}

/// A lane change as the simulator made it, restricted to those visible in a track: the frame
/// before `frame` is in lane `from_lane_id`, `frame` (highD's `t_c`) is the first in `to_lane_id`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LaneChangeEvent {
    /// The vehicle's track id.
    pub id: u32,
    /// First frame in the new lane.
    pub frame: u32,
    pub side: Side,
    pub driving_direction: DrivingDirection,
    pub from_lane_id: u32,
    pub to_lane_id: u32,
    /// Frame at which the manoeuvre started (may precede the track; may be ≤ 0).
    pub start_frame: i64,
    /// Frame at which the manoeuvre ended (may follow the track).
    pub end_frame: i64,
    /// Duration of the manoeuvre (s).
    pub duration: f64,
    /// Peak lateral speed of the manoeuvre, wander aside (m/s).
    pub peak_lateral_speed: f64,
    /// Consecutive frames of the track in the new lane from `frame` on.
    pub frames_in_new_lane: u32,
}

/// A complete recording.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    pub meta: RecordingMeta,
    /// Sorted by id.
    pub tracks: Vec<Track>,
    /// Sorted by (frame, id).
    pub lane_changes: Vec<LaneChangeEvent>,
}

/// Lane changes of one recording counted by driving direction and side.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct LaneChangeCounts {
    pub upper_left: u32,
    pub upper_right: u32,
    pub lower_left: u32,
    pub lower_right: u32,
}

impl LaneChangeCounts {
    /// Counts `events`.
    pub fn of(events: &[LaneChangeEvent]) -> Self {
        let mut c = LaneChangeCounts::default();
        for e in events {
            let slot = match (e.driving_direction, e.side) {
                (DrivingDirection::Upper, Side::Left) => &mut c.upper_left,
                (DrivingDirection::Upper, Side::Right) => &mut c.upper_right,
                (DrivingDirection::Lower, Side::Left) => &mut c.lower_left,
                (DrivingDirection::Lower, Side::Right) => &mut c.lower_right,
            };
            *slot += 1;
        }
        c
    }

    /// All four together.
    pub fn total(&self) -> u32 {
        self.upper_left + self.upper_right + self.lower_left + self.lower_right
    }

    /// The smallest of the four.
    pub fn min(&self) -> u32 {
        self.upper_left
            .min(self.upper_right)
            .min(self.lower_left)
            .min(self.lower_right)
    }

    /// Element-wise sum.
    pub fn add(&mut self, o: &LaneChangeCounts) {
        self.upper_left += o.upper_left;
        self.upper_right += o.upper_right;
        self.lower_left += o.lower_left;
        self.lower_right += o.lower_right;
    }
}
