//! Scoring alarm policies against lane changes, online: a [`Sweep`] runs several policies at
//! once over every scored vehicle's updates, in time order, and keeps per policy the
//! false alarms and the first alarm of each lane change (constant memory per vehicle).
//!
//! For a lane change of direction `d` (initiation `t_s`, crossing `t_c`, frames) and a policy:
//! - its *lead* is `(t_c − u) / rate` seconds for the first scored update at frame
//!   `u ∈ [t_s − H·rate, t_c)` at which the `d` alarm is on; none when there is no such update;
//! - it is *anticipated* when its lead is at least `lead_s` (1 s by default).
//!
//! A *false alarm* is a rise of the `d` alarm at frame `u` unless the vehicle has a lane change
//! of direction `d` with `u ∈ [t_s − H·rate, t_c + G·rate]` (`G` the grace after the crossing).
//! Rates are per vehicle-hour of scored updates (`updates × step_s / 3600`).
//!
//! A vehicle's updates form *segments*: an update more than `max_gap` frames after the previous
//! scored one starts a new segment and every policy's state restarts (no alarm, no count).
//! `eval` feeds the windows of a split (their `end_frame`s) and `stream` the updates whose
//! window the extraction labels, so both score the same sequence the same way.

use super::policy::{AlarmPolicy, AlarmState, DIRECTIONS};
use serde::Serialize;
use spikelane_datasets::lanechange::LaneChange;
use spikelane_datasets::{Label, N_CLASSES};
use std::collections::HashMap;
use std::hash::Hash;

/// What scoring needs besides the policies.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AlarmParams {
    /// Intention horizon `H` (s): the extraction's.
    pub horizon_s: f64,
    /// Grace `G` after the crossing (s). Default 1.
    pub grace_s: f64,
    /// Minimum lead of an anticipated change (s). Default 1.
    pub lead_s: f64,
}

impl AlarmParams {
    /// Horizon `horizon_s`, 1 s grace, 1 s lead.
    pub fn new(horizon_s: f64) -> AlarmParams {
        AlarmParams {
            horizon_s,
            grace_s: 1.0,
            lead_s: 1.0,
        }
    }
}

/// The largest frame difference between two consecutive scored updates of one segment: the
/// windows' spacing, `⌈stride × step_s × rate⌉` frames (at least 1).
pub fn max_gap_frames(step_s: f64, stride: usize, rate: f64) -> i64 {
    ((stride.max(1) as f64 * step_s * rate - 1e-9).ceil() as i64).max(1)
}

#[derive(Debug, Clone, Copy)]
struct Change {
    /// 0 left, 1 right.
    dir: usize,
    /// `t_s − H` in frames.
    from: f64,
    cross: i64,
    /// `t_c + G` in frames.
    until: f64,
}

#[derive(Debug)]
struct VehicleRun {
    rate: f64,
    max_gap: i64,
    changes: Vec<Change>,
    last: Option<i64>,
    /// Per policy.
    states: Vec<AlarmState>,
    /// `first_on[p * changes + c]`: the frame of the first update of change `c`'s interval with
    /// policy `p`'s alarm of its direction on.
    first_on: Vec<Option<i64>>,
    /// Per policy, per direction.
    false_alarms: Vec<[u64; 2]>,
    updates: u64,
}

/// One lane change as scored: its direction and, per policy, its lead (s).
#[derive(Debug, Clone, PartialEq)]
pub struct ScoredChange {
    pub direction: Label,
    /// `leads[p]`: the lead under policy `p`, `None` when never alarmed in its interval.
    pub leads: Vec<Option<f64>>,
}

/// What a [`Sweep`] found, per policy (mergeable across recordings).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AlarmTally {
    pub changes: Vec<ScoredChange>,
    /// `false_alarms[p][d]`: rises of direction `d` (0 left, 1 right) not explained.
    pub false_alarms: Vec<[u64; 2]>,
    pub updates: u64,
    pub vehicles: usize,
}

/// Several policies scored at once over vehicles (see the module docs).
#[derive(Debug)]
pub struct Sweep<K> {
    policies: Vec<AlarmPolicy>,
    params: AlarmParams,
    vehicles: HashMap<K, VehicleRun>,
}

impl<K: Hash + Eq> Sweep<K> {
    pub fn new(policies: Vec<AlarmPolicy>, params: AlarmParams) -> Sweep<K> {
        Sweep {
            policies,
            params,
            vehicles: HashMap::new(),
        }
    }

    /// Declares vehicle `key`, recorded at `rate` frames/s, its consecutive scored updates at
    /// most `max_gap` frames apart, with its lane changes; only declared vehicles are scored.
    pub fn add_vehicle(&mut self, key: K, rate: f64, max_gap: i64, changes: &[LaneChange]) {
        let (h, g) = (self.params.horizon_s * rate, self.params.grace_s * rate);
        let changes: Vec<Change> = changes
            .iter()
            .filter_map(|c| {
                let dir = DIRECTIONS.iter().position(|d| *d == c.direction)?;
                Some(Change {
                    dir,
                    from: c.start_frame as f64 - h,
                    cross: c.cross_frame,
                    until: c.cross_frame as f64 + g,
                })
            })
            .collect();
        let n = self.policies.len();
        self.vehicles.insert(
            key,
            VehicleRun {
                rate,
                max_gap,
                first_on: vec![None; n * changes.len()],
                changes,
                last: None,
                states: vec![AlarmState::default(); n],
                false_alarms: vec![[0; 2]; n],
                updates: 0,
            },
        );
    }

    /// Whether `key` is scored.
    pub fn scores(&self, key: &K) -> bool {
        self.vehicles.contains_key(key)
    }

    /// One scored update of `key` at `frame` with probabilities `p`; frames of a vehicle must
    /// come in increasing order. Undeclared vehicles are ignored.
    pub fn observe(&mut self, key: &K, frame: i64, p: &[f32; N_CLASSES]) {
        let Some(v) = self.vehicles.get_mut(key) else {
            return;
        };
        v.updates += 1;
        let restart = v.last.is_some_and(|last| frame - last > v.max_gap);
        v.last = Some(frame);
        let u = frame as f64;
        let nc = v.changes.len();
        for (i, policy) in self.policies.iter().enumerate() {
            let s = &mut v.states[i];
            if restart {
                s.reset();
            }
            let rose = policy.step(s, p);
            for (d, rose) in rose.into_iter().enumerate() {
                if !s.on[d] {
                    continue;
                }
                for (c, ch) in v.changes.iter().enumerate() {
                    let slot = &mut v.first_on[i * nc + c];
                    if ch.dir == d && slot.is_none() && u >= ch.from && frame < ch.cross {
                        *slot = Some(frame);
                    }
                }
                if rose
                    && !v
                        .changes
                        .iter()
                        .any(|ch| ch.dir == d && u >= ch.from && u <= ch.until)
                {
                    v.false_alarms[i][d] += 1;
                }
            }
        }
    }

    /// The tally of the declared vehicles, changes in the order of the vehicles' keys
    /// (`Ord`), each vehicle's in the order given.
    pub fn finish(self) -> AlarmTally
    where
        K: Ord,
    {
        let n = self.policies.len();
        let mut t = AlarmTally {
            false_alarms: vec![[0; 2]; n],
            vehicles: self.vehicles.len(),
            ..AlarmTally::default()
        };
        let mut vehicles: Vec<(K, VehicleRun)> = self.vehicles.into_iter().collect();
        vehicles.sort_by(|a, b| a.0.cmp(&b.0));
        for (_, v) in vehicles {
            let nc = v.changes.len();
            for (c, ch) in v.changes.iter().enumerate() {
                t.changes.push(ScoredChange {
                    direction: DIRECTIONS[ch.dir],
                    leads: (0..n)
                        .map(|i| v.first_on[i * nc + c].map(|u| (ch.cross - u) as f64 / v.rate))
                        .collect(),
                });
            }
            for (a, b) in t.false_alarms.iter_mut().zip(&v.false_alarms) {
                a[0] += b[0];
                a[1] += b[1];
            }
            t.updates += v.updates;
        }
        t
    }
}

impl AlarmTally {
    /// Adds another tally of the same policies (another recording's vehicles).
    pub fn absorb(&mut self, other: AlarmTally) {
        if self.false_alarms.is_empty() {
            self.false_alarms = vec![[0; 2]; other.false_alarms.len()];
        }
        for (a, b) in self.false_alarms.iter_mut().zip(&other.false_alarms) {
            a[0] += b[0];
            a[1] += b[1];
        }
        self.changes.extend(other.changes);
        self.updates += other.updates;
        self.vehicles += other.vehicles;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn change(direction: Label, start: i64, cross: i64) -> LaneChange {
        LaneChange {
            source: "s".into(),
            vehicle: "1".into(),
            vehicle_id: 1,
            direction,
            from_lane: 1,
            to_lane: 0,
            start_frame: start,
            cross_frame: cross,
            split: None,
        }
    }

    fn left(p: f32) -> [f32; 3] {
        [1.0 - p, p, 0.0]
    }

    #[test]
    fn leads_and_false_alarms_of_a_hand_worked_sequence() {
        // 10 frames/s, H = 3 s: change left t_s = 100, t_c = 150, interval [70, 150), grace
        // until 160. Policy A: on 0.5 (off 0.4), 2 updates; policy B: on 0.9 (off 0.8), 2.
        // p_left 0.6 on frames 40..=42 (A rises at 41: a false alarm, ends at 43), 0.6 from
        // 120 to 150 (A rises at 121: explained; first on in the interval at 121 → lead
        // 2.9 s), a dip at 151-152, 0.6 from 153 to 170 (A rises at 154, within the grace:
        // explained), then 0.6 again at 180, 181 (A rises at 181, after the grace: a false
        // alarm).
        // B never rises. Updates every frame from 0 to 199: 200 updates.
        let pols = vec![
            AlarmPolicy::symmetric(0.5, 0.1, 2),
            AlarmPolicy::symmetric(0.9, 0.1, 2),
        ];
        let mut s = Sweep::new(pols, AlarmParams::new(3.0));
        s.add_vehicle(1u32, 10.0, 1, &[change(Label::Left, 100, 150)]);
        for f in 0..200 {
            let on = (40..=42).contains(&f)
                || (120..=150).contains(&f)
                || (153..=170).contains(&f)
                || (180..=181).contains(&f);
            s.observe(&1, f, &left(if on { 0.6 } else { 0.1 }));
        }
        let t = s.finish();
        assert_eq!(t.updates, 200);
        assert_eq!(t.false_alarms, vec![[2, 0], [0, 0]]);
        assert_eq!(t.changes.len(), 1);
        let a = t.changes[0].leads[0].unwrap();
        assert!((a - 2.9).abs() < 1e-12, "{a}");
        assert_eq!(t.changes[0].leads[1], None);
    }

    #[test]
    fn a_hole_restarts_the_state_and_an_alarm_before_the_interval_carries_in() {
        // One update per frame, max gap 1. Left alarm on from frame 60 (rises at 61, before
        // the interval [70, 150): a false alarm) and held: first on in the interval at 70,
        // lead (150 − 70)/10 = 8 s. A second vehicle with a hole: frames 0..=10 at 0.6 (rises
        // at 1), then a jump to 20: restart, rises again at 21 (2 false alarms).
        let pols = vec![AlarmPolicy::symmetric(0.5, 0.1, 2)];
        let mut s = Sweep::new(pols, AlarmParams::new(3.0));
        s.add_vehicle(1u32, 10.0, 1, &[change(Label::Left, 100, 150)]);
        s.add_vehicle(2u32, 10.0, 1, &[]);
        for f in 50..160 {
            s.observe(&1, f, &left(if f >= 60 { 0.6 } else { 0.0 }));
        }
        for f in (0..=10).chain(20..=30) {
            s.observe(&2, f, &left(0.6));
        }
        s.observe(&3, 5, &left(0.9));
        let t = s.finish();
        assert_eq!(t.changes[0].leads[0], Some(8.0));
        assert_eq!(t.false_alarms[0], [3, 0]);
        assert_eq!((t.vehicles, t.updates), (2, 110 + 22));
    }

    #[test]
    fn wrong_direction_is_a_false_alarm_and_a_miss() {
        let mut s = Sweep::new(
            vec![AlarmPolicy::symmetric(0.5, 0.0, 1)],
            AlarmParams::new(3.0),
        );
        s.add_vehicle(1u32, 10.0, 1, &[change(Label::Left, 100, 150)]);
        for f in 100..150 {
            s.observe(&1, f, &[0.2, 0.0, 0.8]);
        }
        let t = s.finish();
        assert_eq!(t.changes[0].leads[0], None);
        assert_eq!(t.false_alarms[0], [0, 1]);
        assert_eq!(max_gap_frames(0.1, 1, 25.0), 3);
        assert_eq!(max_gap_frames(0.1, 1, 10.0), 1);
        assert_eq!(max_gap_frames(0.1, 2, 25.0), 5);
    }
}
