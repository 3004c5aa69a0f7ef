//! The alarm stage: a model's probabilities on windows scored as a deployed alarm would be
//! ([`spikelane_models::alarm`]): the anticipation–false-alarm curve, anticipation at ≤ 1, 5
//! and 10 false alarms per vehicle-hour, AUC by time to crossing, the calibrated policy's
//! figures, and calibration itself.
//!
//! Anticipation needs whole trajectories, which windows are not: each vehicle's windows of the
//! set are taken in the order of their `end_frame` (the frame at which a stream emits that
//! window's update) and scored as that vehicle's updates, against the lane changes of the
//! extraction's sidecar ([`LaneChanges`]); a step whose window the extraction dropped is a hole
//! that restarts the policy. `stream` feeds the same updates to the same [`Sweep`], so the two
//! give the same figures on the same data.

use crate::plot::{LineChart, Series, render_line_chart};
use serde::Serialize;
use spikelane_datasets::extract::{ExtractMeta, Extraction};
use spikelane_datasets::lanechange::LaneChange;
use spikelane_datasets::{Label, N_CLASSES, Window};
use spikelane_models::Dataset;
use spikelane_models::alarm::curve::{self, AtFa, Calibrated, CurvePoint, PolicyScore, Target};
use spikelane_models::alarm::sweep::max_gap_frames;
use spikelane_models::alarm::{AlarmParams, AlarmPolicy, AlarmTally, Sweep, TtcAuc, auc_by_ttc};
use std::collections::{BTreeMap, HashMap};

/// The bounds of `at_fa` (false alarms per vehicle-hour).
pub const FA_BOUNDS: [f64; 3] = [1.0, 5.0, 10.0];

/// How alarms are decided and scored.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AlarmJob {
    /// `off = max(on − hysteresis, 0)` (probability). Default 0.1.
    pub hysteresis: f32,
    /// Consecutive updates at or above `on` that raise an alarm. Default 3 (0.3 s at 0.1 s).
    pub min_updates: u32,
    /// Grace after a crossing (s). Default 1.
    pub grace_s: f64,
    /// Minimum lead of an anticipated change (s). Default 1.
    pub lead_s: f64,
}

impl Default for AlarmJob {
    fn default() -> Self {
        AlarmJob {
            hysteresis: 0.1,
            min_updates: 3,
            grace_s: 1.0,
            lead_s: 1.0,
        }
    }
}

impl AlarmJob {
    /// The scoring parameters at horizon `horizon_s`.
    pub fn params(&self, horizon_s: f64) -> AlarmParams {
        AlarmParams {
            horizon_s,
            grace_s: self.grace_s,
            lead_s: self.lead_s,
        }
    }

    /// The curve's policies, then `extra` (a calibrated policy) if any.
    pub fn policies(&self, extra: Option<&AlarmPolicy>) -> Vec<AlarmPolicy> {
        let mut p = curve::family(&curve::thresholds(), self.hysteresis, self.min_updates);
        p.extend(extra.copied());
        p
    }
}

/// The lane changes of an extraction by vehicle, and what scoring needs of it.
#[derive(Debug, Clone)]
pub struct LaneChanges {
    by_vehicle: HashMap<(String, String), Vec<LaneChange>>,
    frame_rates: BTreeMap<String, f64>,
    pub step_s: f64,
    pub stride: usize,
    pub horizon_s: f64,
}

impl LaneChanges {
    /// From a windows CSV's sidecar; an error when it predates recorded frame rates.
    pub fn from_meta(meta: &ExtractMeta, origin: &str) -> anyhow::Result<LaneChanges> {
        anyhow::ensure!(
            !meta.frame_rates.is_empty() || meta.windows == 0,
            "{origin}: the sidecar records no frame rates (written by an older spikelane); \
             extract the windows again to score alarms"
        );
        Ok(Self::new(&meta.lane_changes, &meta.frame_rates, meta))
    }

    /// From an extraction in memory.
    pub fn from_extraction(x: &Extraction, meta: &ExtractMeta) -> LaneChanges {
        Self::new(&x.lane_changes, &x.frame_rates, meta)
    }

    fn new(changes: &[LaneChange], rates: &BTreeMap<String, f64>, meta: &ExtractMeta) -> Self {
        let mut by_vehicle: HashMap<(String, String), Vec<LaneChange>> = HashMap::new();
        for c in changes {
            by_vehicle
                .entry((c.source.clone(), c.vehicle.clone()))
                .or_default()
                .push(c.clone());
        }
        let w = &meta.config.window;
        LaneChanges {
            by_vehicle,
            frame_rates: rates.clone(),
            step_s: w.step_s,
            stride: w.stride,
            horizon_s: w.horizon_s,
        }
    }

    fn rate(&self, source: &str) -> anyhow::Result<f64> {
        self.frame_rates
            .get(source)
            .copied()
            .ok_or_else(|| anyhow::anyhow!("source {source:?} has no recorded frame rate"))
    }

    /// The time to crossing (s) of each window of `set` labelled left/right: `(t_c −
    /// end_frame) / rate` of the change it is labelled with (of its direction, the earliest
    /// `t_c ≥ end_frame` with `end_frame ≥ t_s − H`: the window's last step lies in
    /// `(end_frame − 1, end_frame]`); `None` for keep.
    pub fn ttc(&self, windows: &[Window], set: &Dataset) -> anyhow::Result<Vec<Option<f64>>> {
        set.index
            .iter()
            .map(|&i| {
                let w = &windows[i];
                if w.label == Label::Keep {
                    return Ok(None);
                }
                let rate = self.rate(&w.source)?;
                let e = w.end_frame as f64;
                let h = self.horizon_s * rate;
                let key = (w.source.clone(), w.vehicle.clone());
                Ok(self
                    .by_vehicle
                    .get(&key)
                    .into_iter()
                    .flatten()
                    .filter(|c| c.direction == w.label)
                    .filter(|c| e <= c.cross_frame as f64 && e >= c.start_frame as f64 - h - 1e-9)
                    .map(|c| c.cross_frame)
                    .min()
                    .map(|t_c| (t_c as f64 - e) / rate))
            })
            .collect()
    }

    /// Scores `policies` on the windows of `set` with probabilities `probs[i * 3 + c]`, each
    /// vehicle's windows in `end_frame` order (see the module docs).
    pub fn sweep(
        &self,
        policies: Vec<AlarmPolicy>,
        params: AlarmParams,
        windows: &[Window],
        set: &Dataset,
        probs: &[f32],
    ) -> anyhow::Result<AlarmTally> {
        let mut rows: Vec<usize> = (0..set.len()).collect();
        rows.sort_by_key(|&r| {
            let w = &windows[set.index[r]];
            (&w.source, &w.vehicle, w.end_frame)
        });
        let mut sweep: Sweep<(String, String)> = Sweep::new(policies, params);
        for &r in &rows {
            let w = &windows[set.index[r]];
            let key = (w.source.clone(), w.vehicle.clone());
            if !sweep.scores(&key) {
                let rate = self.rate(&w.source)?;
                let changes = self.by_vehicle.get(&key).map_or(&[][..], Vec::as_slice);
                let gap = max_gap_frames(self.step_s, self.stride, rate);
                sweep.add_vehicle(key.clone(), rate, gap, changes);
            }
            let p: &[f32; N_CLASSES] = probs[r * N_CLASSES..(r + 1) * N_CLASSES]
                .try_into()
                .expect("three probabilities per window");
            sweep.observe(&key, w.end_frame, p);
        }
        Ok(sweep.finish())
    }
}

/// The alarm figures of one model on one set (`eval --json` keys `alarm_curve`, `at_fa`,
/// `auc_by_ttc`, and `policy` when the model has one).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AlarmReport {
    pub alarm_curve: Vec<CurvePoint>,
    pub at_fa: Vec<AtFa>,
    /// Absent in a stream's summary (it has no labels per update).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub auc_by_ttc: Option<Vec<TtcAuc>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub policy: Option<PolicyReport>,
}

/// The model's calibrated policy and its figures on the scored set.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PolicyReport {
    pub calibrated: Calibrated,
    pub scored: PolicyScore,
}

impl AlarmReport {
    /// The report of a tally of `job.policies(policy)` over updates `step_s` apart.
    pub fn of_tally(
        job: &AlarmJob,
        tally: &AlarmTally,
        step_s: f64,
        policy: Option<&Calibrated>,
    ) -> AlarmReport {
        let levels = curve::thresholds();
        AlarmReport {
            alarm_curve: curve::curve(tally, &levels, step_s, job.lead_s),
            at_fa: curve::at_fa(tally, &levels, step_s, job.lead_s, &FA_BOUNDS),
            auc_by_ttc: None,
            policy: policy.map(|c| PolicyReport {
                calibrated: c.clone(),
                scored: curve::score(tally, levels.len(), step_s, job.lead_s),
            }),
        }
    }
}

/// The alarm report of probabilities `probs` on `set` (the windows `windows[set.index]`).
pub fn report(
    job: &AlarmJob,
    changes: &LaneChanges,
    windows: &[Window],
    set: &Dataset,
    probs: &[f32],
    policy: Option<&Calibrated>,
) -> anyhow::Result<AlarmReport> {
    let params = job.params(changes.horizon_s);
    let policies = job.policies(policy.map(|c| &c.policy));
    let tally = changes.sweep(policies, params, windows, set, probs)?;
    let mut r = AlarmReport::of_tally(job, &tally, changes.step_s, policy);
    r.auc_by_ttc = Some(auc_by_ttc(&set.y, probs, &changes.ttc(windows, set)?));
    Ok(r)
}

/// Calibrates a policy to `target` on `set` (the validation windows) with probabilities
/// `probs`.
pub fn calibrate(
    job: &AlarmJob,
    changes: &LaneChanges,
    windows: &[Window],
    set: &Dataset,
    probs: &[f32],
    target: Target,
) -> anyhow::Result<Calibrated> {
    let levels = curve::thresholds();
    let params = job.params(changes.horizon_s);
    let tally = changes.sweep(job.policies(None), params, windows, set, probs)?;
    let c = curve::calibrate(
        &tally,
        &levels,
        job.hysteresis,
        job.min_updates,
        changes.step_s,
        job.lead_s,
        target,
    );
    if !c.reached {
        tracing::warn!(
            "alarm calibration: {target:?} not reached on the validation split; kept on levels \
             {:?} ({} false alarms per vehicle-hour, {} anticipated)",
            c.policy.on,
            c.fa_per_hour.map_or("-".into(), |v| format!("{v:.1}")),
            c.anticipated_share
                .map_or("-".into(), |v| format!("{v:.3}"))
        );
    }
    Ok(c)
}

/// Where a rate of 0 is drawn on the curve's logarithmic axis (false alarms per vehicle-hour).
const FA_FLOOR: f64 = 0.1;

/// The anticipation–false-alarm curves of several models as an SVG (x false alarms per
/// vehicle-hour on a log axis, 0 at [`FA_FLOOR`]; y share anticipated ≥ the lead), each
/// curve's points in order of x.
pub fn curve_svg(title: &str, curves: &[(String, &[CurvePoint])]) -> anyhow::Result<String> {
    let series = curves
        .iter()
        .map(|(name, pts)| {
            // In order of the false-alarm rate, which is not monotone in the threshold.
            let mut points: Vec<(f64, f64)> = pts
                .iter()
                .filter_map(|p| Some((p.fa_per_hour?.max(FA_FLOOR), p.anticipated_share?)))
                .collect();
            points.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
            Series {
                name: name.clone(),
                points,
            }
        })
        .collect();
    render_line_chart(&LineChart {
        title: title.into(),
        x_label: format!("false alarms per vehicle-hour (log; 0 drawn at {FA_FLOOR})"),
        y_label: "share of lane changes anticipated ≥ 1 s".into(),
        series,
        y_range: Some((0.0, 1.0)),
        log_x: true,
        ..Default::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use spikelane_datasets::{ExtractConfig, extract_ngsim};

    #[test]
    fn a_sidecar_without_frame_rates_is_refused_by_name_and_ttc_is_measured_from_t_c() {
        let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("datasets/tests/fixtures/us101-slice.csv");
        let cfg = ExtractConfig::default();
        let x = extract_ngsim(std::slice::from_ref(&path), &cfg).unwrap();
        let mut meta = ExtractMeta::new("ngsim", &[path], &cfg, &x);
        let changes = LaneChanges::from_meta(&meta, "w.csv.meta.ron").unwrap();
        meta.frame_rates.clear();
        let err = LaneChanges::from_meta(&meta, "w.csv.meta.ron").unwrap_err();
        assert!(
            err.to_string()
                .starts_with("w.csv.meta.ron: the sidecar records no frame rates")
        );
        // A left/right window's time to crossing, recomputed from its change: (t_c − end) / 10.
        let set = Dataset::select(
            &x.windows,
            &spikelane_models::Normalisation::identity(),
            |_| true,
        );
        let ttc = changes.ttc(&x.windows, &set).unwrap();
        let mut seen = 0;
        for (i, t) in ttc.iter().enumerate() {
            let w = &x.windows[set.index[i]];
            match w.label {
                Label::Keep => assert_eq!(*t, None),
                _ => {
                    // At 10 Hz the last step is the end frame: the change of the window's
                    // direction whose [t_s − 3 s, t_c) holds it.
                    let c = x
                        .lane_changes
                        .iter()
                        .find(|c| {
                            c.vehicle == w.vehicle
                                && c.direction == w.label
                                && c.start_frame - 30 <= w.end_frame
                                && w.end_frame < c.cross_frame
                        })
                        .unwrap();
                    assert_eq!(*t, Some((c.cross_frame - w.end_frame) as f64 / 10.0));
                    seen += 1;
                }
            }
        }
        assert!(seen > 0);
    }
}
