//! What a stream reports at the end: counts, throughput, update latency, and against ground
//! truth, anticipation time and false alarms (DESIGN §3.3).
//!
//! **Latency** of an update: from the arrival of the state (the call into the [`super::Streamer`])
//! to its probabilities, measured with `Instant` (two clock reads, about 20–40 ns each on Linux,
//! included in the figure), recorded in an HDR histogram (1 ns – 60 s, 3 significant digits).
//!
//! **Stable** prediction: the vehicle's last `k` updates (default 3 = 0.3 s at 0.1 s steps) all
//! predicted the same label.
//!
//! **Anticipation** of a lane change (direction `d`, initiation `t_s`, crossing `t_c`, from
//! [`spikelane_datasets::lanechange`] on the same trajectory): the first update at frame
//! `u ∈ [t_s − H, t_c)` at which the prediction is stable on `d`; anticipation `= (t_c − u) / rate`
//! seconds. A change with no such update is *missed*.
//!
//! **False alarm**: the onset of a stable left or right prediction (the update at which `k`
//! consecutive updates first agree on it) at frame `u`, unless the vehicle has a lane change in
//! that direction with `u ∈ [t_s − H, t_c + G]`, `G` the grace after the crossing (default 1 s,
//! while the vehicle settles in its new lane). Rate per vehicle-hour: false alarms divided by the
//! time covered by updates (`updates × step`), in hours.

use super::StreamCounts;
use hdrhistogram::Histogram;
use serde::Serialize;
use spikelane_datasets::Label;
use spikelane_datasets::lanechange::LaneChange;
use std::collections::HashMap;
use std::hash::Hash;
use std::time::Duration;

/// Update latencies (see the module docs).
#[derive(Debug, Clone)]
pub struct Latency {
    hist: Histogram<u64>,
}

impl Default for Latency {
    fn default() -> Self {
        Latency::new()
    }
}

/// Latency quantiles in nanoseconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct LatencySummary {
    pub p50_ns: u64,
    pub p99_ns: u64,
    pub max_ns: u64,
    pub mean_ns: f64,
}

impl Latency {
    pub fn new() -> Latency {
        Latency {
            hist: Histogram::new_with_bounds(1, 60_000_000_000, 3).expect("valid histogram bounds"),
        }
    }

    #[inline]
    pub fn record(&mut self, d: Duration) {
        self.hist.saturating_record(d.as_nanos().max(1) as u64);
    }

    /// Merges another histogram in.
    pub fn add(&mut self, other: &Latency) {
        self.hist
            .add(&other.hist)
            .expect("histograms of the same bounds merge");
    }

    pub fn summary(&self) -> LatencySummary {
        if self.hist.is_empty() {
            return LatencySummary::default();
        }
        LatencySummary {
            p50_ns: self.hist.value_at_quantile(0.5),
            p99_ns: self.hist.value_at_quantile(0.99),
            max_ns: self.hist.max(),
            mean_ns: self.hist.mean(),
        }
    }
}

/// Parameters of scoring against ground truth.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ScoreParams {
    /// Consecutive agreeing updates that make a prediction stable. Default 3.
    pub stable_updates: u32,
    /// Intention horizon `H` (s): the extraction's.
    pub horizon_s: f64,
    /// Grace `G` after the crossing (s). Default 1.
    pub grace_s: f64,
}

/// The result for one lane change.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Anticipation {
    pub vehicle: String,
    pub direction: Label,
    pub start_frame: i64,
    pub cross_frame: i64,
    /// Seconds before `t_c` of the first stable correct prediction; `None` when missed.
    pub anticipation_s: Option<f64>,
}

#[derive(Debug, Default)]
struct VehicleScore {
    changes: Vec<Anticipation>,
    run_label: Option<Label>,
    run_len: u32,
    false_alarms: u64,
    updates: u64,
}

/// What a [`Scorer`] found over its vehicles.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Scores {
    /// Every lane change with its anticipation, by crossing frame.
    pub changes: Vec<Anticipation>,
    pub false_alarms: u64,
    /// The scored vehicles and their updates (the time base of the false-alarm rate).
    pub vehicles: usize,
    pub updates: u64,
}

/// Scores a stream's updates against lane changes (see the module docs).
#[derive(Debug)]
pub struct Scorer<K> {
    params: ScoreParams,
    /// Frames per second of the recording.
    frame_rate: f64,
    vehicles: HashMap<K, VehicleScore>,
}

impl<K: Hash + Eq> Scorer<K> {
    /// Scores with `params` the updates of a recording at `frame_rate` frames per second.
    pub fn new(params: ScoreParams, frame_rate: f64) -> Scorer<K> {
        Scorer {
            params,
            frame_rate,
            vehicles: HashMap::new(),
        }
    }

    /// Declares vehicle `key` (named `name`) with its lane changes; only declared vehicles are
    /// scored.
    pub fn add_vehicle(&mut self, key: K, changes: &[LaneChange]) {
        let changes = changes
            .iter()
            .map(|c| Anticipation {
                vehicle: c.vehicle.clone(),
                direction: c.direction,
                start_frame: c.start_frame,
                cross_frame: c.cross_frame,
                anticipation_s: None,
            })
            .collect();
        self.vehicles.insert(
            key,
            VehicleScore {
                changes,
                ..VehicleScore::default()
            },
        );
    }

    /// Scores one update of `key` at `frame` predicting `label`.
    pub fn observe(&mut self, key: &K, frame: i64, label: Label) {
        let (p, rate) = (self.params, self.frame_rate);
        let Some(v) = self.vehicles.get_mut(key) else {
            return;
        };
        v.updates += 1;
        if v.run_label == Some(label) {
            v.run_len = v.run_len.saturating_add(1);
        } else {
            v.run_label = Some(label);
            v.run_len = 1;
        }
        if v.run_len < p.stable_updates {
            return;
        }
        let horizon = p.horizon_s * rate;
        let grace = p.grace_s * rate;
        let u = frame as f64;
        for c in v.changes.iter_mut().filter(|c| c.direction == label) {
            if c.anticipation_s.is_none()
                && u >= c.start_frame as f64 - horizon
                && frame < c.cross_frame
            {
                c.anticipation_s = Some((c.cross_frame - frame) as f64 / rate);
            }
        }
        let onset = v.run_len == p.stable_updates;
        if onset && label != Label::Keep {
            let explained = v.changes.iter().any(|c| {
                c.direction == label
                    && u >= c.start_frame as f64 - horizon
                    && u <= c.cross_frame as f64 + grace
            });
            if !explained {
                v.false_alarms += 1;
            }
        }
    }

    /// The scores of the declared vehicles.
    pub fn finish(self) -> Scores {
        let mut scores = Scores {
            vehicles: self.vehicles.len(),
            ..Scores::default()
        };
        for v in self.vehicles.into_values() {
            scores.changes.extend(v.changes);
            scores.false_alarms += v.false_alarms;
            scores.updates += v.updates;
        }
        scores
            .changes
            .sort_by(|a, b| (a.cross_frame, &a.vehicle).cmp(&(b.cross_frame, &b.vehicle)));
        scores
    }
}

/// Scores against ground truth, summarised.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GroundTruthSummary {
    /// Keys `stable_updates`, `horizon_s`, `grace_s`.
    #[serde(flatten)]
    pub params: ScoreParams,
    /// The vehicles scored (all of the recordings', or those of `--score-vehicles`).
    pub vehicles: usize,
    pub lane_changes: usize,
    pub anticipated: usize,
    pub mean_anticipation_s: Option<f64>,
    pub median_anticipation_s: Option<f64>,
    pub false_alarms: u64,
    pub vehicle_hours: f64,
    pub false_alarms_per_vehicle_hour: Option<f64>,
    pub per_lane_change: Vec<Anticipation>,
}

impl Scores {
    /// Adds the scores of other vehicles (another recording's).
    pub fn absorb(&mut self, other: Scores) {
        self.changes.extend(other.changes);
        self.false_alarms += other.false_alarms;
        self.vehicles += other.vehicles;
        self.updates += other.updates;
    }
}

impl GroundTruthSummary {
    /// The summary of `scores`, scored with `params`, whose updates are `step_s` apart.
    pub fn new(params: ScoreParams, scores: Scores, step_s: f64) -> GroundTruthSummary {
        let Scores {
            changes,
            false_alarms,
            vehicles,
            updates,
        } = scores;
        let mut times: Vec<f64> = changes.iter().filter_map(|c| c.anticipation_s).collect();
        times.sort_by(f64::total_cmp);
        let mean = (!times.is_empty()).then(|| times.iter().sum::<f64>() / times.len() as f64);
        let median = (!times.is_empty()).then(|| {
            let n = times.len();
            if n % 2 == 1 {
                times[n / 2]
            } else {
                (times[n / 2 - 1] + times[n / 2]) / 2.0
            }
        });
        let vehicle_hours = updates as f64 * step_s / 3600.0;
        GroundTruthSummary {
            params,
            vehicles,
            lane_changes: changes.len(),
            anticipated: times.len(),
            mean_anticipation_s: mean,
            median_anticipation_s: median,
            false_alarms,
            vehicle_hours,
            false_alarms_per_vehicle_hour: (vehicle_hours > 0.0)
                .then(|| false_alarms as f64 / vehicle_hours),
            per_lane_change: changes,
        }
    }
}

/// The final summary of `spikelane stream` (stable JSON keys).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StreamSummary {
    pub mode: String,
    pub counts: StreamCounts,
    /// Malformed input lines skipped.
    pub malformed_lines: u64,
    /// Wall time of the command after loading the model: reading the input, streaming and
    /// formatting the output lines (so `updates_per_second` is end to end, not the update alone;
    /// the benchmark measures that).
    pub seconds: f64,
    pub updates_per_second: f64,
    pub latency: LatencySummary,
    /// Present for recordings (which carry lane changes).
    pub ground_truth: Option<GroundTruthSummary>,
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

    #[test]
    fn latency_quantiles_of_known_durations() {
        // 1, 2, ..., 100 µs: the median is 50 µs, the 99th value 99 µs, the mean 50.5 µs; the
        // histogram keeps 3 significant digits (0.1 %).
        let mut l = Latency::new();
        for us in (1..=100).rev() {
            l.record(Duration::from_micros(us));
        }
        let s = l.summary();
        let near = |got: f64, want: f64| (got - want).abs() <= want * 1e-3;
        assert!(near(s.p50_ns as f64, 50_000.0), "{s:?}");
        assert!(near(s.p99_ns as f64, 99_000.0), "{s:?}");
        assert!(near(s.max_ns as f64, 100_000.0), "{s:?}");
        assert!(near(s.mean_ns, 50_500.0), "{s:?}");
        let mut merged = Latency::new();
        merged.record(Duration::from_millis(3));
        merged.add(&l);
        assert!(near(merged.summary().max_ns as f64, 3e6));
        assert_eq!(Latency::new().summary(), LatencySummary::default());
    }

    fn params() -> ScoreParams {
        ScoreParams {
            stable_updates: 3,
            horizon_s: 3.0,
            grace_s: 1.0,
        }
    }

    #[test]
    fn anticipation_is_the_first_stable_correct_update_in_the_interval() {
        // Change: t_s = 100, t_c = 150; interval [70, 150). Left from frame 60 on, one update
        // per frame: stable at 62 (before the interval: a false alarm), still stable at 70.
        let mut s = Scorer::new(params(), 10.0);
        s.add_vehicle(1u32, &[change(Label::Left, 100, 150)]);
        for f in 50..60 {
            s.observe(&1, f, Label::Keep);
        }
        for f in 60..170 {
            s.observe(&1, f, Label::Left);
        }
        let scores = s.finish();
        assert_eq!(scores.changes[0].anticipation_s, Some(8.0));
        assert_eq!(
            (scores.false_alarms, scores.vehicles, scores.updates),
            (1, 1, 120)
        );
    }

    #[test]
    fn flicker_is_not_stable_and_wrong_direction_is_missed_and_alarmed() {
        let mut s = Scorer::new(params(), 10.0);
        s.add_vehicle(1u32, &[change(Label::Left, 100, 150)]);
        for f in 100..150 {
            let l = if f % 2 == 0 { Label::Left } else { Label::Keep };
            s.observe(&1, f, l);
        }
        for f in 150..155 {
            s.observe(&1, f, Label::Right);
        }
        // Unknown vehicles are ignored.
        for f in 0..10 {
            s.observe(&2, f, Label::Right);
        }
        let scores = s.finish();
        assert_eq!(scores.changes[0].anticipation_s, None);
        assert_eq!(scores.false_alarms, 1);
        // Only the declared vehicle's 55 updates count.
        assert_eq!((scores.vehicles, scores.updates), (1, 55));
        let g = GroundTruthSummary::new(
            params(),
            Scores {
                updates: 36_000,
                ..scores
            },
            0.1,
        );
        assert_eq!(g.vehicle_hours, 1.0);
        assert_eq!(g.false_alarms_per_vehicle_hour, Some(1.0));
        assert_eq!(g.anticipated, 0);
    }
}
