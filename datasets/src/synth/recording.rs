//! A generated recording as highD lays it out: recording meta, per-vehicle meta and per-frame
//! rows, plus the ground-truth lane changes. Values are already rounded to the two decimals the
//! files carry, so the in-memory recording and its files say exactly the same.

use super::geometry::DrivingDirection;
use super::mobil::Side;
use serde::{Deserialize, Serialize};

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

/// One row of `NN_tracks.csv`. Ids are 0 where there is no such neighbour; `dhw`, `thw`, `ttc`
/// and `preceding_x_velocity` are 0 without a preceding vehicle (and `ttc` also when not closing).
#[derive(Debug, Clone, PartialEq)]
pub struct TrackRow {
    pub frame: u32,
    pub id: u32,
    pub x: f64,
    pub y: f64,
    /// Vehicle length (along x).
    pub width: f64,
    /// Vehicle width (along y).
    pub height: f64,
    pub x_velocity: f64,
    pub y_velocity: f64,
    pub x_acceleration: f64,
    pub y_acceleration: f64,
    pub front_sight_distance: f64,
    pub back_sight_distance: f64,
    pub dhw: f64,
    pub thw: f64,
    pub ttc: f64,
    pub preceding_x_velocity: f64,
    pub preceding_id: u32,
    pub following_id: u32,
    pub left_preceding_id: u32,
    pub left_alongside_id: u32,
    pub left_following_id: u32,
    pub right_preceding_id: u32,
    pub right_alongside_id: u32,
    pub right_following_id: u32,
    pub lane_id: u32,
}

/// One row of `NN_tracksMeta.csv`. Speeds are magnitudes; `min_dhw`, `min_thw` and `min_ttc` are
/// −1 when the vehicle never had a (closing, for `ttc`) preceding vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackMeta {
    pub id: u32,
    pub width: f64,
    pub height: f64,
    pub initial_frame: u32,
    pub final_frame: u32,
    pub num_frames: u32,
    pub class: VehicleClass,
    pub driving_direction: DrivingDirection,
    pub traveled_distance: f64,
    pub min_x_velocity: f64,
    pub max_x_velocity: f64,
    pub mean_x_velocity: f64,
    pub min_dhw: f64,
    pub min_thw: f64,
    pub min_ttc: f64,
    pub num_lane_changes: u32,
}

/// One vehicle's track: its meta and its rows, frame by frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    pub meta: TrackMeta,
    pub rows: Vec<TrackRow>,
}

/// `NN_recordingMeta.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingMeta {
    pub id: u32,
    pub frame_rate: u32,
    pub location_id: u32,
    /// m/s, −1 for none.
    pub speed_limit: f64,
    pub month: String,
    pub week_day: String,
    pub start_time: String,
    /// Seconds.
    pub duration: f64,
    pub total_driven_distance: f64,
    pub total_driven_time: f64,
    pub num_vehicles: u32,
    pub num_cars: u32,
    pub num_trucks: u32,
    pub upper_lane_markings: Vec<f64>,
    pub lower_lane_markings: Vec<f64>,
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
