//! Trajectories: contiguous runs of frames of one vehicle, assembled from a stream of rows.
//!
//! A [`TrajectoryAssembler`] receives one [`Observation`] per row, in the order of the file,
//! and emits each [`Trajectory`] as soon as it is complete, so a reader holds only the
//! trajectories still open (bounded memory on large files). The rows must be grouped by vehicle
//! (highD's and NGSIM's own order: vehicle, then frame) or be in frame order; an open trajectory
//! is complete when its vehicle's next row is not the next frame (the trajectory is split there:
//! a *gap*, a *backward* or a *duplicate* frame, each counted; a reused NGSIM `Vehicle_ID` shows
//! as a gap), when a row of another vehicle is more than one frame past its last frame, or at the
//! end of the file. Rows in any other order are detected and reported, never silently split:
//! a vehicle whose frames go down twice in a row (a file sorted in descending frame order, or
//! shuffled) is an [`OrderError::Descending`]; a row continuing a trajectory that an earlier
//! row of another vehicle closed is an [`OrderError::Interleaved`]. A single step back is a
//! *backward* split (counted), as real files hold the odd repeated or misplaced row.
//!
//! Pieces of one vehicle are named `ID`, `ID-2`, `ID-3`, ... in order of appearance.

use crate::features::{FeatureTracker, FrameState, Observation};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// One contiguous run of frames of one vehicle, with its per-frame states.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// The recording (highD recording id `01`, NGSIM file stem, ...).
    pub source: String,
    /// The vehicle id in the file.
    pub vehicle_id: u64,
    /// Unique name within the source: `ID`, or `ID-k` for the k-th piece of that id.
    pub vehicle: String,
    /// Frames per second.
    pub frame_rate: f64,
    /// States of consecutive frames (`frames[i].frame == frames[0].frame + i`).
    pub frames: Vec<FrameState>,
}

impl Trajectory {
    /// The first frame number.
    pub fn first_frame(&self) -> i64 {
        self.frames.first().map_or(0, |f| f.frame)
    }

    /// The last frame number.
    pub fn last_frame(&self) -> i64 {
        self.frames.last().map_or(0, |f| f.frame)
    }
}

/// Why trajectories were split, and how many frames were left out.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct AssemblyStats {
    /// Trajectories emitted.
    pub trajectories: u64,
    /// Splits at a jump forward of more than one frame (includes reused ids).
    pub gaps: u64,
    /// Splits at a frame earlier than the previous one of the same vehicle.
    pub backward: u64,
    /// Splits at a repeated frame.
    pub duplicates: u64,
    /// Splits at a skipped row (non-finite value or off the lanes), counted by the reader.
    pub skipped_rows: u64,
}

/// Rows in an order the assembler cannot follow (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OrderError {
    /// The row of `vehicle_id` at `frame` continues its trajectory, which was closed (as
    /// complete) when vehicle `closed_by_vehicle` reached `closed_by_frame`: the file is neither
    /// grouped by vehicle nor in frame order.
    Interleaved {
        vehicle_id: u64,
        frame: i64,
        closed_by_vehicle: u64,
        closed_by_frame: i64,
    },
    /// The rows of `vehicle_id` go down twice in a row: `frame` comes after `previous`, which
    /// came after `before`: the file is in descending frame order (or shuffled).
    Descending {
        vehicle_id: u64,
        frame: i64,
        previous: i64,
        before: i64,
    },
}

impl std::fmt::Display for OrderError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            OrderError::Interleaved {
                vehicle_id,
                frame,
                closed_by_vehicle,
                closed_by_frame,
            } => write!(
                f,
                "vehicle {vehicle_id} frame {frame} continues a trajectory closed earlier, when \
                 vehicle {closed_by_vehicle} reached frame {closed_by_frame}: rows must be \
                 grouped by vehicle (each vehicle's rows in ascending frame order) or in \
                 ascending frame order"
            ),
            OrderError::Descending {
                vehicle_id,
                frame,
                previous,
                before,
            } => write!(
                f,
                "vehicle {vehicle_id}: frame {frame} after {previous} after {before}: the rows \
                 run backwards in time; they must be grouped by vehicle with each vehicle's \
                 rows in ascending frame order, or in ascending frame order (sort the file by \
                 vehicle id, then frame)"
            ),
        }
    }
}

struct Open {
    vehicle: String,
    tracker: FeatureTracker,
    frames: Vec<FrameState>,
    /// The frame before this trajectory's first, when it began with a step back.
    after_backward: Option<i64>,
}

impl Open {
    fn last(&self) -> i64 {
        self.frames.last().map_or(i64::MIN, |f| f.frame)
    }
}

/// Groups rows into trajectories and computes their features (see the module docs).
pub struct TrajectoryAssembler {
    source: String,
    frame_rate: f64,
    slope_window: usize,
    open: HashMap<u64, Open>,
    pieces: HashMap<u64, u32>,
    /// Trajectories closed by a sweep: last frame, and the vehicle and frame that closed them.
    swept: HashMap<u64, (i64, u64, i64)>,
    min_open_last: i64,
    stats: AssemblyStats,
}

impl TrajectoryAssembler {
    /// An assembler for `source` at `frame_rate` Hz whose trackers differentiate over
    /// `slope_window` samples.
    pub fn new(source: &str, frame_rate: f64, slope_window: usize) -> Self {
        TrajectoryAssembler {
            source: source.to_string(),
            frame_rate,
            slope_window,
            open: HashMap::new(),
            pieces: HashMap::new(),
            swept: HashMap::new(),
            min_open_last: i64::MAX,
            stats: AssemblyStats::default(),
        }
    }

    /// Adds the row of vehicle `id`; completed trajectories go to `emit`.
    pub fn push(
        &mut self,
        id: u64,
        obs: &Observation,
        emit: &mut dyn FnMut(Trajectory),
    ) -> Result<(), OrderError> {
        let f = obs.frame;
        if f > self.min_open_last.saturating_add(1) {
            self.sweep(id, f, emit);
        }
        // The common case, a vehicle's next frame: one lookup.
        if let Some(open) = self.open.get_mut(&id)
            && f == open.last() + 1
        {
            let state = open.tracker.push(obs);
            open.frames.push(state);
            return Ok(());
        }
        let mut after_backward = None;
        if let Some(open) = self.open.get(&id) {
            let last = open.last();
            if f != last + 1 {
                if f > last + 1 {
                    self.stats.gaps += 1;
                } else if f == last {
                    self.stats.duplicates += 1;
                } else {
                    if let (Some(before), 1) = (open.after_backward, open.frames.len()) {
                        return Err(OrderError::Descending {
                            vehicle_id: id,
                            frame: f,
                            previous: last,
                            before,
                        });
                    }
                    self.stats.backward += 1;
                    after_backward = Some(last);
                }
                self.close(id, emit);
            }
        } else if let Some((last, by, at)) = self.swept.remove(&id)
            && f == last + 1
        {
            return Err(OrderError::Interleaved {
                vehicle_id: id,
                frame: f,
                closed_by_vehicle: by,
                closed_by_frame: at,
            });
        }
        let open = match self.open.entry(id) {
            std::collections::hash_map::Entry::Occupied(e) => e.into_mut(),
            std::collections::hash_map::Entry::Vacant(e) => {
                let piece = self.pieces.entry(id).or_insert(0);
                *piece += 1;
                let vehicle = if *piece == 1 {
                    id.to_string()
                } else {
                    format!("{id}-{piece}")
                };
                self.min_open_last = self.min_open_last.min(f);
                e.insert(Open {
                    vehicle,
                    tracker: FeatureTracker::new(self.slope_window, 1.0 / self.frame_rate),
                    frames: Vec::new(),
                    after_backward,
                })
            }
        };
        let state = open.tracker.push(obs);
        open.frames.push(state);
        Ok(())
    }

    /// Closes the open trajectory of `id` because its current row is skipped (counted).
    pub fn skip_row(&mut self, id: u64, emit: &mut dyn FnMut(Trajectory)) {
        if self.open.contains_key(&id) {
            self.stats.skipped_rows += 1;
            self.close(id, emit);
        }
    }

    /// Emits every open trajectory (end of file) in vehicle order and returns the statistics.
    pub fn finish(mut self, emit: &mut dyn FnMut(Trajectory)) -> AssemblyStats {
        let mut ids: Vec<u64> = self.open.keys().copied().collect();
        ids.sort_unstable();
        for id in ids {
            self.close(id, emit);
        }
        self.stats
    }

    /// Closes open trajectories of other vehicles that ended more than one frame before `f`.
    fn sweep(&mut self, current: u64, f: i64, emit: &mut dyn FnMut(Trajectory)) {
        let mut done: Vec<u64> = self
            .open
            .iter()
            .filter(|(id, o)| **id != current && o.last() + 1 < f)
            .map(|(id, _)| *id)
            .collect();
        done.sort_unstable();
        for id in done {
            if let Some(last) = self.open.get(&id).map(Open::last) {
                self.swept.insert(id, (last, current, f));
            }
            self.close(id, emit);
        }
        self.min_open_last = self.open.values().map(Open::last).min().unwrap_or(i64::MAX);
    }

    fn close(&mut self, id: u64, emit: &mut dyn FnMut(Trajectory)) {
        if let Some(open) = self.open.remove(&id) {
            self.stats.trajectories += 1;
            emit(Trajectory {
                source: self.source.clone(),
                vehicle_id: id,
                vehicle: open.vehicle,
                frame_rate: self.frame_rate,
                frames: open.frames,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obs(frame: i64) -> Observation {
        Observation {
            frame,
            lat: 0.0,
            lane: 0,
            lane_centre: 0.0,
            lon: None,
            vx: Some(1.0),
            ax: Some(0.0),
            vy: Some(0.0),
            ay: Some(0.0),
        }
    }

    fn assemble(rows: &[(u64, i64)]) -> (Vec<Trajectory>, AssemblyStats) {
        let mut a = TrajectoryAssembler::new("s", 10.0, 3);
        let mut out = Vec::new();
        for &(id, f) in rows {
            a.push(id, &obs(f), &mut |t| out.push(t)).unwrap();
        }
        let stats = a.finish(&mut |t| out.push(t));
        (out, stats)
    }

    fn summary(ts: &[Trajectory]) -> Vec<(String, i64, i64)> {
        let mut s: Vec<_> = ts
            .iter()
            .map(|t| (t.vehicle.clone(), t.first_frame(), t.last_frame()))
            .collect();
        s.sort();
        s
    }

    #[test]
    fn grouped_and_frame_order_give_the_same_trajectories() {
        let grouped = [(1, 1), (1, 2), (1, 3), (2, 2), (2, 3), (2, 4), (2, 5)];
        let mut by_frame = grouped.to_vec();
        by_frame.sort_by_key(|&(id, f)| (f, id));
        let (a, _) = assemble(&grouped);
        let (b, _) = assemble(&by_frame);
        assert_eq!(summary(&a), summary(&b));
        assert_eq!(summary(&a), vec![("1".into(), 1, 3), ("2".into(), 2, 5)]);
    }

    #[test]
    fn gaps_backward_and_duplicates_split_and_count() {
        let rows = [
            (7, 1),
            (7, 2),
            (7, 5),
            (7, 6),
            (7, 6),
            (7, 7),
            (7, 3),
            (7, 4),
        ];
        let (t, s) = assemble(&rows);
        assert_eq!(
            summary(&t),
            vec![
                ("7".into(), 1, 2),
                ("7-2".into(), 5, 6),
                ("7-3".into(), 6, 7),
                ("7-4".into(), 3, 4)
            ]
        );
        assert_eq!(
            (s.gaps, s.duplicates, s.backward, s.trajectories),
            (1, 1, 1, 4)
        );
    }

    #[test]
    fn frame_order_closes_trajectories_early() {
        let mut a = TrajectoryAssembler::new("s", 10.0, 3);
        let mut out = Vec::new();
        for (id, f) in [(1, 1), (2, 1), (2, 2), (2, 3)] {
            a.push(id, &obs(f), &mut |t| out.push(t)).unwrap();
        }
        assert_eq!(
            out.len(),
            1,
            "vehicle 1 ended at frame 1 and is emitted at frame 3"
        );
        assert_eq!(out[0].vehicle, "1");
    }

    #[test]
    fn interleaving_that_is_neither_order_is_an_error() {
        let mut a = TrajectoryAssembler::new("s", 10.0, 3);
        let mut out = Vec::new();
        for (id, f) in [(1, 1), (2, 3)] {
            a.push(id, &obs(f), &mut |t| out.push(t)).unwrap();
        }
        assert_eq!(
            a.push(1, &obs(2), &mut |t| out.push(t)),
            Err(OrderError::Interleaved {
                vehicle_id: 1,
                frame: 2,
                closed_by_vehicle: 2,
                closed_by_frame: 3
            })
        );
    }

    #[test]
    fn frames_going_down_twice_in_a_row_are_an_error() {
        // Grouped by vehicle, each vehicle's rows in descending order.
        let mut a = TrajectoryAssembler::new("s", 10.0, 3);
        let mut out = Vec::new();
        a.push(4, &obs(10), &mut |t| out.push(t)).unwrap();
        a.push(4, &obs(9), &mut |t| out.push(t)).unwrap();
        assert_eq!(
            a.push(4, &obs(8), &mut |t| out.push(t)),
            Err(OrderError::Descending {
                vehicle_id: 4,
                frame: 8,
                previous: 9,
                before: 10
            })
        );
        // In descending frame order across vehicles.
        let mut a = TrajectoryAssembler::new("s", 10.0, 3);
        let rows = [(1, 20), (2, 20), (1, 19), (2, 19), (1, 18)];
        let r: Vec<_> = rows
            .iter()
            .map(|&(id, f)| a.push(id, &obs(f), &mut |t| out.push(t)))
            .collect();
        assert!(r[..4].iter().all(Result::is_ok), "{r:?}");
        assert!(matches!(
            r[4],
            Err(OrderError::Descending { vehicle_id: 1, .. })
        ));
        // One step back, then forwards again, is a counted split (not an error).
        let (t, s) = assemble(&[(3, 5), (3, 6), (3, 7), (3, 2), (3, 3), (3, 1), (3, 2)]);
        assert_eq!(s.backward, 2);
        assert_eq!(t.len(), 3);
    }
}
