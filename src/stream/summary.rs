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

use super::{StreamCounts, UpdateCounts};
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

/// Mean and 99th percentile of a per-update figure.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct MeanP99 {
    pub mean: f64,
    pub p99: f64,
}

/// A per-update figure: exact sum, and the distribution of `round(value × scale)`: exact below
/// [`SMALL`], in an HDR histogram (3 significant digits) above.
#[derive(Debug, Clone)]
struct Figure {
    small: Box<[u64; SMALL]>,
    hist: Histogram<u64>,
    sum: f64,
    scale: f64,
}

/// Values counted one by one.
const SMALL: usize = 1024;

impl Figure {
    fn new(scale: f64) -> Figure {
        Figure {
            small: Box::new([0; SMALL]),
            hist: Histogram::new_with_bounds(1, 1 << 50, 3).expect("valid histogram bounds"),
            sum: 0.0,
            scale,
        }
    }

    /// Records `n` updates of value `v`.
    fn record_n(&mut self, v: f64, n: u64) {
        self.sum += v * n as f64;
        let x = (v * self.scale).round() as u64;
        match self.small.get_mut(x as usize) {
            Some(c) => *c += n,
            None => {
                let _ = self.hist.record_n(x.clamp(1, self.hist.high()), n);
            }
        }
    }

    fn add(&mut self, other: &Figure) {
        for (a, b) in self.small.iter_mut().zip(other.small.iter()) {
            *a += b;
        }
        self.hist
            .add(&other.hist)
            .expect("histograms of the same bounds merge");
        self.sum += other.sum;
    }

    fn summary(&self) -> MeanP99 {
        let n = self.small.iter().sum::<u64>() + self.hist.len();
        if n == 0 {
            return MeanP99::default();
        }
        // The rank of the 99th percentile, counted from the smallest values up.
        let rank = ((0.99 * n as f64).ceil() as u64).max(1);
        let mut seen = 0;
        let mut p99 = None;
        for (x, c) in self.small.iter().enumerate() {
            seen += c;
            if seen >= rank {
                p99 = Some(x as u64);
                break;
            }
        }
        let p99 = p99.unwrap_or_else(|| {
            let above = (rank - seen) as f64 / self.hist.len() as f64;
            self.hist.value_at_quantile(above.min(1.0))
        });
        MeanP99 {
            mean: self.sum / n as f64,
            p99: p99 as f64 / self.scale,
        }
    }
}

/// The operations and energy of every update, as histograms (constant memory).
#[derive(Debug, Clone)]
pub struct UpdateStats {
    ops: [Figure; 4],
    /// Per preset, in femtojoules.
    energy: Vec<(String, Figure)>,
}

/// Operations per update, mean and p99 of each count.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct OpsSummary {
    pub macs: MeanP99,
    pub acs: MeanP99,
    pub membrane_updates: MeanP99,
    pub events: MeanP99,
}

impl UpdateStats {
    /// Statistics for the presets named `presets` (the order of the energies recorded).
    pub fn new<'a>(presets: impl IntoIterator<Item = &'a str>) -> UpdateStats {
        UpdateStats {
            ops: std::array::from_fn(|_| Figure::new(1.0)),
            energy: presets
                .into_iter()
                .map(|n| (n.to_string(), Figure::new(1e3)))
                .collect(),
        }
    }

    /// Records `n` updates of counts `c` and energy per preset `energy_pj` (pJ, in the
    /// presets' order).
    pub fn record_n(&mut self, c: &UpdateCounts, energy_pj: &[f64], n: u64) {
        let ops = [c.macs, c.acs, c.membrane_updates, c.events];
        for (f, v) in self.ops.iter_mut().zip(ops) {
            f.record_n(v as f64, n);
        }
        for ((_, f), e) in self.energy.iter_mut().zip(energy_pj) {
            f.record_n(*e, n);
        }
    }

    /// Merges another worker's statistics (of the same presets).
    pub fn add(&mut self, other: &UpdateStats) {
        let pairs = self.ops.iter_mut().zip(&other.ops);
        let energy = self.energy.iter_mut().map(|(_, f)| f);
        for (a, b) in pairs.chain(energy.zip(other.energy.iter().map(|(_, f)| f))) {
            a.add(b);
        }
    }

    pub fn ops(&self) -> OpsSummary {
        let [macs, acs, membrane_updates, events] = self.ops.each_ref().map(Figure::summary);
        OpsSummary {
            macs,
            acs,
            membrane_updates,
            events,
        }
    }

    /// Energy per update (pJ) per preset, by preset name.
    pub fn energy_pj(&self) -> std::collections::BTreeMap<String, MeanP99> {
        self.energy
            .iter()
            .map(|(n, f)| (n.clone(), f.summary()))
            .collect()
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

/// What a [`Scorer`] found over its vehicles: counters and a histogram of the anticipation
/// times, and the list of lane changes (one record per change, none per update).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Scores {
    /// Every lane change with its anticipation, by crossing frame.
    pub changes: Vec<Anticipation>,
    /// Anticipation times of the anticipated changes.
    pub anticipation: Seconds,
    pub false_alarms: u64,
    /// The scored vehicles and their updates (the time base of the false-alarm rate).
    pub vehicles: usize,
    pub updates: u64,
}

/// A histogram of durations that are whole numbers of frames at one frame rate per recording:
/// exact mean and median in seconds, constant memory.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Seconds {
    /// `(frame rate, histogram of frames)` per frame rate seen.
    hists: Vec<(f64, Histogram<u64>)>,
    sum_s: f64,
    n: u64,
}

impl Seconds {
    /// Records `frames` frames at `rate` frames per second.
    pub fn record(&mut self, frames: i64, rate: f64) {
        let i = match self.hists.iter().position(|(r, _)| *r == rate) {
            Some(i) => i,
            None => {
                let h = Histogram::new_with_bounds(1, 1 << 40, 3).expect("valid bounds");
                self.hists.push((rate, h));
                self.hists.len() - 1
            }
        };
        // Exact: frames below 2048 (82 s at 25 Hz) are their own bucket.
        self.hists[i].1.saturating_record(frames.max(0) as u64 + 1);
        self.sum_s += frames as f64 / rate;
        self.n += 1;
    }

    /// Adds the durations of `other`.
    pub fn absorb(&mut self, other: &Seconds) {
        for (rate, h) in &other.hists {
            match self.hists.iter_mut().find(|(r, _)| r == rate) {
                Some((_, mine)) => mine.add(h).expect("histograms of the same bounds merge"),
                None => self.hists.push((*rate, h.clone())),
            }
        }
        self.sum_s += other.sum_s;
        self.n += other.n;
    }

    pub fn len(&self) -> u64 {
        self.n
    }

    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    pub fn mean(&self) -> Option<f64> {
        (self.n > 0).then(|| self.sum_s / self.n as f64)
    }

    /// The median (the mean of the two middle values for an even count).
    pub fn median(&self) -> Option<f64> {
        let n = self.n;
        (n > 0).then(|| {
            if n % 2 == 1 {
                self.nth(n / 2)
            } else {
                (self.nth(n / 2 - 1) + self.nth(n / 2)) / 2.0
            }
        })
    }

    /// The `k`-th smallest duration (0-based), in seconds.
    fn nth(&self, k: u64) -> f64 {
        let mut all: Vec<(f64, u64)> = self
            .hists
            .iter()
            .flat_map(|(rate, h)| {
                h.iter_recorded().map(move |v| {
                    (
                        (v.value_iterated_to() - 1) as f64 / rate,
                        v.count_at_value(),
                    )
                })
            })
            .collect();
        all.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut seen = 0;
        for (s, count) in all {
            seen += count;
            if seen > k {
                return s;
            }
        }
        f64::NAN
    }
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

    /// False alarms so far over the declared vehicles.
    pub fn false_alarms(&self) -> u64 {
        self.vehicles.values().map(|v| v.false_alarms).sum()
    }

    /// The scores of the declared vehicles.
    pub fn finish(self) -> Scores {
        let mut scores = Scores {
            vehicles: self.vehicles.len(),
            ..Scores::default()
        };
        for v in self.vehicles.into_values() {
            for c in &v.changes {
                if let Some(a) = c.anticipation_s {
                    scores
                        .anticipation
                        .record((a * self.frame_rate).round() as i64, self.frame_rate);
                }
            }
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
        self.anticipation.absorb(&other.anticipation);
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
            anticipation,
            false_alarms,
            vehicles,
            updates,
        } = scores;
        let vehicle_hours = updates as f64 * step_s / 3600.0;
        GroundTruthSummary {
            params,
            vehicles,
            lane_changes: changes.len(),
            anticipated: anticipation.len() as usize,
            mean_anticipation_s: anticipation.mean(),
            median_anticipation_s: anticipation.median(),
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
    /// Operations per update (mean, p99).
    pub ops_per_update: OpsSummary,
    /// Event-driven energy per update (pJ; mean, p99) per energy preset.
    pub energy_pj_per_update: std::collections::BTreeMap<String, MeanP99>,
    /// Worker threads the vehicles were sharded over.
    pub threads: usize,
    /// Peak resident memory of the process (`VmHWM`, Linux; in `run`, since the last model's
    /// training reset it), bytes.
    pub peak_rss_bytes: Option<u64>,
    /// The signal that stopped the stream (`SIGINT`, `SIGTERM`), if one did.
    pub interrupted_by: Option<String>,
    /// Present for recordings (which carry lane changes).
    pub ground_truth: Option<GroundTruthSummary>,
    /// Present for a NATS worker: its subjects, partitions and message counts.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub nats: Option<crate::fleet::worker::NatsCounts>,
    /// The alarm figures ([`crate::pipeline::alarms`]), for recordings.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub alarms: Option<crate::pipeline::alarms::AlarmReport>,
}

impl StreamSummary {
    /// A few lines for a person (stderr): counts, speed, latency, operations, anticipation.
    pub fn human(&self) -> String {
        use std::fmt::Write;
        let c = &self.counts;
        let l = &self.latency;
        let mut s = String::new();
        let _ = write!(
            s,
            "stream ({} mode, {} thread{}): {} updates of {} vehicle{} from {} states in {:.2} s \
             ({:.0} updates/s)",
            self.mode,
            self.threads,
            if self.threads == 1 { "" } else { "s" },
            c.updates,
            c.vehicles,
            if c.vehicles == 1 { "" } else { "s" },
            c.states,
            self.seconds,
            self.updates_per_second
        );
        if let Some(sig) = &self.interrupted_by {
            let _ = write!(s, ", stopped by {sig}");
        }
        let skipped = c.duplicates + c.out_of_order + self.malformed_lines;
        let _ = write!(
            s,
            "\n  latency p50 {} ns, p99 {} ns, max {} ns; skipped {} (malformed {}, duplicate {}, \
             out of order {}), gaps {}, evicted {}",
            l.p50_ns,
            l.p99_ns,
            l.max_ns,
            skipped,
            self.malformed_lines,
            c.duplicates,
            c.out_of_order,
            c.gaps,
            c.evicted
        );
        if c.clock_jumps > 0 {
            let _ = write!(
                s,
                ", clock jumps {} (the clock followed {} times)",
                c.clock_jumps, c.clock_rebases
            );
        }
        let o = &self.ops_per_update;
        let _ = write!(
            s,
            "\n  per update: {:.1} MACs, {:.1} ACs, {:.1} membrane updates, {:.1} events (mean)",
            o.macs.mean, o.acs.mean, o.membrane_updates.mean, o.events.mean
        );
        for (name, e) in &self.energy_pj_per_update {
            let _ = write!(s, "; {name} {:.1} pJ", e.mean);
        }
        if let Some(g) = &self.ground_truth {
            let opt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.2} s"));
            let _ = write!(
                s,
                "\n  lane changes: {} of {} anticipated (mean {}, median {}); false alarms {} \
                 ({} per vehicle-hour)",
                g.anticipated,
                g.lane_changes,
                opt(g.mean_anticipation_s),
                opt(g.median_anticipation_s),
                g.false_alarms,
                g.false_alarms_per_vehicle_hour
                    .map_or("-".to_string(), |v| format!("{v:.1}"))
            );
        }
        if let Some(n) = &self.nats {
            let _ = write!(
                s,
                "\n  NATS: {} partitions of {} on {}.*, {} messages in, {} out to {}; misrouted {}, \
                 slow-consumer drops {}, disconnects {}",
                n.partitions.len(),
                n.partition_count,
                n.subject_in,
                n.messages_in,
                n.messages_out,
                n.subject_out,
                n.misrouted,
                n.slow_consumer_events,
                n.disconnects
            );
        }
        s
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
