//! The anticipation–false-alarm trade-off of a policy family, and calibration.
//!
//! The *curve* runs the symmetric policies of [`thresholds`] (`on = θ` for both directions,
//! `off = max(θ − hysteresis, 0)`, the same minimum duration) and gives, per θ, the false alarms
//! per vehicle-hour and the share of lane changes anticipated by at least the lead (1 s).
//! *At ≤ N false alarms per vehicle-hour* ([`at_fa`]) is the curve's point with the largest
//! anticipated share among those with at most `N` (ties: fewer false alarms, then the higher
//! θ), with the mean and median lead of its anticipated changes.
//!
//! *Calibration* ([`calibrate`]) picks an on level per direction from the same grid on a
//! (validation) tally: the pair that anticipates the most changes with at most the target rate
//! of false alarms (ties: fewer false alarms, then higher levels), or for a target recall the
//! pair with the fewest false alarms whose anticipated share reaches it. Directions are scored
//! independently, so the pair's figures are the sums of the two directions' (exact).

use super::policy::AlarmPolicy;
use super::sweep::{AlarmTally, ScoredChange};
use serde::{Deserialize, Serialize};
use spikelane_datasets::Label;

/// The curve's on levels: 0.02, 0.04, ..., 0.98, then 0.99, 0.995, 0.999 (trained models'
/// probabilities crowd near 1, where the low false-alarm rates are).
pub fn thresholds() -> Vec<f32> {
    (1..=49)
        .map(|i| (f64::from(i) * 0.02) as f32)
        .chain([0.99, 0.995, 0.999])
        .collect()
}

/// A level as the decimal it was written as (`0.84`, not `0.8399999737739563`).
pub fn level_f64(x: f32) -> f64 {
    x.to_string().parse().unwrap_or(f64::from(x))
}

/// The symmetric policies of `levels` (the curve's family).
pub fn family(levels: &[f32], hysteresis: f32, min_updates: u32) -> Vec<AlarmPolicy> {
    levels
        .iter()
        .map(|&on| AlarmPolicy::symmetric(on, hysteresis, min_updates))
        .collect()
}

/// One point of the curve (`eval --json` key `alarm_curve`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CurvePoint {
    pub threshold: f64,
    /// `null` without scored updates.
    pub fa_per_hour: Option<f64>,
    /// `null` without lane changes.
    pub anticipated_share: Option<f64>,
}

/// Anticipation at a bound on false alarms (`eval --json` key `at_fa`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AtFa {
    /// The bound `N` (false alarms per vehicle-hour).
    pub fa_per_hour: f64,
    /// `null` fields when no point of the curve is within the bound.
    pub anticipated_share: Option<f64>,
    pub mean_lead_s: Option<f64>,
    pub median_lead_s: Option<f64>,
    /// The curve's threshold chosen and its false-alarm rate.
    pub threshold: Option<f64>,
    pub achieved_fa_per_hour: Option<f64>,
}

/// The figures of one policy of a tally.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PolicyScore {
    pub lane_changes: usize,
    /// Changes with a lead of at least the minimum lead.
    pub anticipated: usize,
    pub anticipated_share: Option<f64>,
    pub mean_lead_s: Option<f64>,
    pub median_lead_s: Option<f64>,
    pub false_alarms: u64,
    pub vehicle_hours: f64,
    pub fa_per_hour: Option<f64>,
}

/// The figures of policy `p` of `t` (updates `step_s` apart; anticipated: lead ≥ `lead_s`).
pub fn score(t: &AlarmTally, p: usize, step_s: f64, lead_s: f64) -> PolicyScore {
    let mut leads: Vec<f64> = anticipated_leads(&t.changes, p, lead_s, None);
    leads.sort_by(f64::total_cmp);
    let n = t.changes.len();
    let hours = t.updates as f64 * step_s / 3600.0;
    let fa = t.false_alarms.get(p).map_or(0, |f| f[0] + f[1]);
    PolicyScore {
        lane_changes: n,
        anticipated: leads.len(),
        anticipated_share: (n > 0).then(|| leads.len() as f64 / n as f64),
        mean_lead_s: (!leads.is_empty()).then(|| leads.iter().sum::<f64>() / leads.len() as f64),
        median_lead_s: median(&leads),
        false_alarms: fa,
        vehicle_hours: hours,
        fa_per_hour: (hours > 0.0).then(|| fa as f64 / hours),
    }
}

/// The leads of policy `p` that reach `lead_s`, of the changes of `direction` (all if `None`).
fn anticipated_leads(
    changes: &[ScoredChange],
    p: usize,
    lead_s: f64,
    direction: Option<Label>,
) -> Vec<f64> {
    changes
        .iter()
        .filter(|c| direction.is_none_or(|d| c.direction == d))
        .filter_map(|c| c.leads.get(p).copied().flatten())
        .filter(|&l| l >= lead_s - 1e-9)
        .collect()
}

/// The median of sorted values (mean of the middle two for an even count).
fn median(sorted: &[f64]) -> Option<f64> {
    let n = sorted.len();
    (n > 0).then(|| {
        if n % 2 == 1 {
            sorted[n / 2]
        } else {
            (sorted[n / 2 - 1] + sorted[n / 2]) / 2.0
        }
    })
}

/// The curve of a tally of [`family`]`(levels, ..)`.
pub fn curve(t: &AlarmTally, levels: &[f32], step_s: f64, lead_s: f64) -> Vec<CurvePoint> {
    levels
        .iter()
        .enumerate()
        .map(|(p, &th)| {
            let s = score(t, p, step_s, lead_s);
            CurvePoint {
                threshold: level_f64(th),
                fa_per_hour: s.fa_per_hour,
                anticipated_share: s.anticipated_share,
            }
        })
        .collect()
}

/// Anticipation at ≤ each of `bounds` false alarms per vehicle-hour, on the curve of a tally of
/// [`family`]`(levels, ..)` (see the module docs).
pub fn at_fa(
    t: &AlarmTally,
    levels: &[f32],
    step_s: f64,
    lead_s: f64,
    bounds: &[f64],
) -> Vec<AtFa> {
    let scores: Vec<PolicyScore> = (0..levels.len())
        .map(|p| score(t, p, step_s, lead_s))
        .collect();
    bounds
        .iter()
        .map(|&bound| {
            let best = scores
                .iter()
                .enumerate()
                .filter(|(_, s)| s.fa_per_hour.is_some_and(|f| f <= bound))
                .max_by(|(i, a), (j, b)| {
                    let share = |s: &PolicyScore| s.anticipated_share.unwrap_or(0.0);
                    share(a)
                        .total_cmp(&share(b))
                        .then(b.false_alarms.cmp(&a.false_alarms))
                        .then(i.cmp(j))
                });
            AtFa {
                fa_per_hour: bound,
                anticipated_share: best.and_then(|(_, s)| s.anticipated_share),
                mean_lead_s: best.and_then(|(_, s)| s.mean_lead_s),
                median_lead_s: best.and_then(|(_, s)| s.median_lead_s),
                threshold: best.map(|(i, _)| level_f64(levels[i])),
                achieved_fa_per_hour: best.and_then(|(_, s)| s.fa_per_hour),
            }
        })
        .collect()
}

/// What a calibration aims at.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Target {
    /// At most this many false alarms per vehicle-hour.
    FaPerHour(f64),
    /// At least this share of lane changes anticipated.
    Recall(f64),
}

/// A calibrated policy and how it was obtained (stored in the model file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Calibrated {
    pub policy: AlarmPolicy,
    pub target: Target,
    /// `off = max(on − hysteresis, 0)`.
    pub hysteresis: f32,
    /// The split it was calibrated on (`val`).
    pub split: String,
    /// Its figures there: false alarms per vehicle-hour and anticipated share (≥ 1 s).
    pub fa_per_hour: Option<f64>,
    pub anticipated_share: Option<f64>,
    /// Whether the target was reached (when not, the closest pair was kept).
    pub reached: bool,
}

/// Calibrates per-direction on levels from `levels` on a tally of
/// [`family`]`(levels, hysteresis, min_updates)` (see the module docs).
pub fn calibrate(
    t: &AlarmTally,
    levels: &[f32],
    hysteresis: f32,
    min_updates: u32,
    step_s: f64,
    lead_s: f64,
    target: Target,
) -> Calibrated {
    let hours = t.updates as f64 * step_s / 3600.0;
    let n = t.changes.len();
    // Per direction d and level i: anticipated changes and false alarms.
    let per_dir = |d: usize, dir: Label| -> Vec<(usize, u64)> {
        (0..levels.len())
            .map(|i| {
                let a = anticipated_leads(&t.changes, i, lead_s, Some(dir)).len();
                (a, t.false_alarms.get(i).map_or(0, |f| f[d]))
            })
            .collect()
    };
    let (l, r) = (per_dir(0, Label::Left), per_dir(1, Label::Right));
    // Candidates: (anticipated, false alarms, i, j).
    let mut cands = Vec::with_capacity(levels.len() * levels.len());
    for (i, &(al, fl)) in l.iter().enumerate() {
        for (j, &(ar, fr)) in r.iter().enumerate() {
            cands.push((al + ar, fl + fr, i, j));
        }
    }
    let meets = |a: usize, f: u64| match target {
        Target::FaPerHour(max) => hours > 0.0 && f as f64 / hours <= max + 1e-12,
        Target::Recall(min) => n > 0 && a as f64 / n as f64 >= min - 1e-12,
    };
    // The best candidate meeting the target: most anticipated then fewest false alarms (FA
    // target), fewest false alarms then most anticipated (recall target); then higher levels.
    let best = |c: &&(usize, u64, usize, usize)| match target {
        Target::FaPerHour(_) => (-(c.0 as i64), c.1 as i64, -((c.2 + c.3) as i64)),
        Target::Recall(_) => (c.1 as i64, -(c.0 as i64), -((c.2 + c.3) as i64)),
    };
    // When none meets it, the closest: fewest false alarms (FA target), most anticipated
    // (recall target).
    let closest = |c: &&(usize, u64, usize, usize)| match target {
        Target::FaPerHour(_) => (c.1 as i64, -(c.0 as i64), -((c.2 + c.3) as i64)),
        Target::Recall(_) => (-(c.0 as i64), c.1 as i64, -((c.2 + c.3) as i64)),
    };
    let reached = cands.iter().filter(|c| meets(c.0, c.1)).min_by_key(best);
    let fallback = || *cands.iter().min_by_key(closest).expect("a grid of levels");
    let chosen = reached.copied().unwrap_or_else(fallback);
    let (a, f, i, j) = chosen;
    let base = AlarmPolicy::symmetric(levels[i], hysteresis, min_updates);
    let right = AlarmPolicy::symmetric(levels[j], hysteresis, min_updates);
    Calibrated {
        policy: AlarmPolicy {
            on: [base.on[0], right.on[1]],
            off: [base.off[0], right.off[1]],
            min_updates,
        },
        target,
        hysteresis,
        split: "val".into(),
        fa_per_hour: (hours > 0.0).then(|| f as f64 / hours),
        anticipated_share: (n > 0).then(|| a as f64 / n as f64),
        reached: reached.is_some(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Levels 0.2, 0.5, 0.8 over one vehicle-hour (36,000 updates of 0.1 s). Leads per level:
    /// left 3.0/2.0/0.5 and 1.5/-/-, right 2.5/1.2/- and 1.1/-/-; false alarms (left, right)
    /// per level (6, 1), (2, 1), (0, 0).
    fn tally() -> AlarmTally {
        let ch = |direction, leads: [Option<f64>; 3]| ScoredChange {
            direction,
            leads: leads.into(),
        };
        AlarmTally {
            changes: vec![
                ch(Label::Left, [Some(3.0), Some(2.0), Some(0.5)]),
                ch(Label::Left, [Some(1.5), None, None]),
                ch(Label::Right, [Some(2.5), Some(1.2), None]),
                ch(Label::Right, [Some(1.1), None, None]),
            ],
            false_alarms: vec![[6, 1], [2, 1], [0, 0]],
            updates: 36_000,
            vehicles: 1,
        }
    }

    const LEVELS: [f32; 3] = [0.2, 0.5, 0.8];

    #[test]
    fn curve_and_anticipation_at_bounds_by_hand() {
        let t = tally();
        let c = curve(&t, &LEVELS, 0.1, 1.0);
        let fa: Vec<f64> = c.iter().map(|p| p.fa_per_hour.unwrap()).collect();
        let share: Vec<f64> = c.iter().map(|p| p.anticipated_share.unwrap()).collect();
        assert_eq!(fa, [7.0, 3.0, 0.0]);
        assert_eq!(share, [1.0, 0.5, 0.0]);
        let s = score(&t, 0, 0.1, 1.0);
        // Leads 3.0, 1.5, 2.5, 1.1: mean 2.025, median (1.5 + 2.5) / 2.
        assert!((s.mean_lead_s.unwrap() - 2.025).abs() < 1e-12);
        assert_eq!(s.median_lead_s, Some(2.0));
        let a = at_fa(&t, &LEVELS, 0.1, 1.0, &[1.0, 5.0, 10.0]);
        assert_eq!(a[0].anticipated_share, Some(0.0));
        assert_eq!(a[0].threshold, Some(0.8));
        assert_eq!(a[0].mean_lead_s, None);
        assert_eq!(a[1].anticipated_share, Some(0.5));
        assert_eq!(a[1].median_lead_s, Some(1.6));
        assert_eq!(a[2].anticipated_share, Some(1.0));
        assert_eq!(a[2].achieved_fa_per_hour, Some(7.0));
        // A tally without updates has no rate, so no point within any bound.
        let none = at_fa(&AlarmTally::default(), &LEVELS, 0.1, 1.0, &[10.0]);
        assert_eq!(none[0].anticipated_share, None);
    }

    #[test]
    fn calibration_picks_per_direction_levels() {
        let t = tally();
        // ≤ 5 per hour: left 0.5 (1 anticipated, 2 FA) with right 0.2 (2 anticipated, 1 FA)
        // anticipates 3 with 3 FA; every other pair within the bound anticipates at most 2.
        let c = calibrate(&t, &LEVELS, 0.1, 3, 0.1, 1.0, Target::FaPerHour(5.0));
        assert_eq!(c.policy.on, [0.5, 0.2]);
        assert!((c.policy.off[0] - 0.4).abs() < 1e-6 && (c.policy.off[1] - 0.1).abs() < 1e-6);
        assert_eq!(c.policy.min_updates, 3);
        assert_eq!(
            (c.fa_per_hour, c.anticipated_share, c.reached),
            (Some(3.0), Some(0.75), true)
        );
        // Recall ≥ 0.5: the pair with 2 anticipated and the fewest false alarms (0.8, 0.2: 1).
        let r = calibrate(&t, &LEVELS, 0.1, 3, 0.1, 1.0, Target::Recall(0.5));
        assert_eq!(r.policy.on, [0.8, 0.2]);
        // Unreachable recall: the most anticipating pair, flagged.
        let u = calibrate(&t, &LEVELS, 0.1, 3, 0.1, 1.0, Target::Recall(1.01));
        assert_eq!((u.policy.on, u.reached), ([0.2, 0.2], false));
    }
}
