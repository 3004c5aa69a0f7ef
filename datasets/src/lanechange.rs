//! Lane changes of a trajectory (DESIGN §2.3).
//!
//! The lane index of every frame is known (0 = the driver's leftmost lane). A *crossing* is any
//! frame whose lane differs from the previous frame's. A *lane change* is a crossing into a lane
//! that then persists for at least `persist_s` (`≥ round(persist_s × rate)` frames) and differs
//! from the lane held before; shorter excursions are crossings only (they still keep nearby
//! windows from being labelled keep). `t_c` is the first frame in the new lane. Its initiation
//! `t_s`: walking back from `t_c − 1`, the earliest frame `k ≥ t_c − max_initiation_s × rate`
//! (and within the trajectory) such that the lateral speed towards the new lane exceeds
//! `threshold` on every frame of `[k, t_c)`; `t_s = t_c` when already the frame before `t_c`
//! does not.

use crate::Label;
use crate::Split;
use crate::track::Trajectory;
use serde::{Deserialize, Serialize};

/// Parameters of lane-change detection.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LaneChangeParams {
    /// Minimum time in the new lane (s). Default 1.
    pub persist_s: f64,
    /// Lateral speed towards the new lane that marks the manoeuvre (m/s). Default 0.2.
    pub threshold: f64,
    /// How far back from `t_c` the initiation may lie (s). Default 5.
    pub max_initiation_s: f64,
}

impl Default for LaneChangeParams {
    fn default() -> Self {
        LaneChangeParams {
            persist_s: 1.0,
            threshold: 0.2,
            max_initiation_s: 5.0,
        }
    }
}

/// One lane change of one trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LaneChange {
    pub source: String,
    /// The trajectory's unique name in its source.
    pub vehicle: String,
    pub vehicle_id: u64,
    /// [`Label::Left`] or [`Label::Right`].
    pub direction: Label,
    pub from_lane: u16,
    pub to_lane: u16,
    /// Initiation frame `t_s`.
    pub start_frame: i64,
    /// First frame in the new lane, `t_c`.
    pub cross_frame: i64,
    /// The split of the vehicle (`None` when windows are split at random).
    pub split: Option<Split>,
}

/// Lane changes and all lane crossings of one trajectory.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LaneEvents {
    pub changes: Vec<LaneChange>,
    /// Frames whose lane differs from the previous frame's (includes every `t_c`).
    pub crossings: Vec<i64>,
}

/// Finds the lane changes and crossings of `traj` (see the module docs).
pub fn detect(traj: &Trajectory, p: &LaneChangeParams) -> LaneEvents {
    let f = &traj.frames;
    let mut events = LaneEvents::default();
    if f.is_empty() {
        return events;
    }
    let persist = ((p.persist_s * traj.frame_rate).round() as usize).max(1);
    let max_back = (p.max_initiation_s * traj.frame_rate).round() as usize;
    let mut stable = f[0].lane;
    let mut run_start = 0;
    for i in 1..=f.len() {
        if i < f.len() && f[i].lane == f[run_start].lane {
            continue;
        }
        // Run [run_start, i) of one lane has ended.
        let lane = f[run_start].lane;
        if run_start > 0 && lane != stable && i - run_start >= persist {
            let direction = if lane < stable {
                Label::Left
            } else {
                Label::Right
            };
            let towards = if direction == Label::Left { 1.0 } else { -1.0 };
            let earliest = run_start.saturating_sub(max_back);
            let mut start = run_start;
            while start > earliest && towards * f[start - 1].vy > p.threshold {
                start -= 1;
            }
            events.changes.push(LaneChange {
                source: traj.source.clone(),
                vehicle: traj.vehicle.clone(),
                vehicle_id: traj.vehicle_id,
                direction,
                from_lane: stable,
                to_lane: lane,
                start_frame: f[start].frame,
                cross_frame: f[run_start].frame,
                split: None,
            });
            stable = lane;
        }
        if i < f.len() {
            events.crossings.push(f[i].frame);
            run_start = i;
        }
    }
    events
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::FrameState;

    fn traj(lanes_vy: &[(u16, f64)]) -> Trajectory {
        let frames = lanes_vy
            .iter()
            .enumerate()
            .map(|(i, &(lane, vy))| FrameState {
                frame: 100 + i as i64,
                lat: 0.0,
                lon: None,
                lane,
                lane_centre: 0.0,
                vx: 30.0,
                ax: 0.0,
                vy,
                ay: 0.0,
                warm: true,
            })
            .collect();
        Trajectory {
            source: "s".into(),
            vehicle_id: 3,
            vehicle: "3".into(),
            frame_rate: 10.0,
            frames,
        }
    }

    #[test]
    fn left_change_with_initiation() {
        // 20 frames in lane 1 (last 6 moving left at 0.5 m/s, one at 0.1 before), 12 in lane 0.
        let mut v: Vec<(u16, f64)> = vec![(1, 0.0); 13];
        v.push((1, 0.1));
        v.extend(std::iter::repeat_n((1, 0.5), 6));
        v.extend(std::iter::repeat_n((0, 0.3), 12));
        let e = detect(&traj(&v), &LaneChangeParams::default());
        assert_eq!(e.changes.len(), 1);
        let c = &e.changes[0];
        assert_eq!(c.direction, Label::Left);
        assert_eq!((c.from_lane, c.to_lane), (1, 0));
        assert_eq!(c.cross_frame, 120);
        assert_eq!(c.start_frame, 114);
        assert_eq!(e.crossings, vec![120]);
    }

    #[test]
    fn short_excursion_is_a_crossing_not_a_change() {
        let mut v: Vec<(u16, f64)> = vec![(2, 0.0); 10];
        v.extend(std::iter::repeat_n((3, -0.4), 9)); // 0.9 s < 1 s
        v.extend(std::iter::repeat_n((2, 0.0), 10));
        let e = detect(&traj(&v), &LaneChangeParams::default());
        assert!(e.changes.is_empty());
        assert_eq!(e.crossings, vec![110, 119]);
    }

    #[test]
    fn right_change_initiation_is_capped_at_five_seconds() {
        let mut v: Vec<(u16, f64)> = vec![(0, -0.5); 70];
        v.extend(std::iter::repeat_n((1, -0.5), 10)); // exactly 1 s persists
        let e = detect(&traj(&v), &LaneChangeParams::default());
        assert_eq!(e.changes.len(), 1);
        let c = &e.changes[0];
        assert_eq!(c.direction, Label::Right);
        assert_eq!(c.cross_frame, 170);
        assert_eq!(c.start_frame, 120);
    }

    #[test]
    fn change_at_the_end_that_does_not_persist_is_not_counted() {
        let mut v: Vec<(u16, f64)> = vec![(0, -0.5); 30];
        v.extend(std::iter::repeat_n((1, -0.5), 5));
        let e = detect(&traj(&v), &LaneChangeParams::default());
        assert!(e.changes.is_empty());
        assert_eq!(e.crossings, vec![130]);
    }
}
