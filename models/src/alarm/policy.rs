//! The decision policy: per-direction probability thresholds with hysteresis and a minimum
//! duration.
//!
//! Each direction `d` (left, right) has its own two-state machine over a vehicle's updates,
//! with on level `on_d`, off level `off_d ≤ on_d` and a minimum duration `m` (updates):
//!
//! - *off*: counts the consecutive updates with `p_d ≥ on_d` (an update below resets the
//!   count to 0); at the `m`-th the alarm *rises* (its onset is that update) and is *on*;
//! - *on*: stays on while `p_d ≥ off_d`; the first update with `p_d < off_d` ends it (off,
//!   count 0).
//!
//! The decision of an update ([`AlarmPolicy::decide`]) is `keep` when no alarm is on, the
//! direction that is on otherwise, and when both are on the one of the larger probability
//! (left on a tie). Scoring ([`super::sweep`]) looks at each direction's alarm on its own.

use serde::{Deserialize, Serialize};
use spikelane_datasets::{Label, N_CLASSES};

/// Directions in the order of the thresholds: left, right.
pub const DIRECTIONS: [Label; 2] = [Label::Left, Label::Right];

/// On/off levels per direction (`[left, right]`) and the minimum duration (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AlarmPolicy {
    /// Probability at or above which an update counts towards raising the alarm.
    pub on: [f32; 2],
    /// Probability below which a raised alarm ends (`off ≤ on`).
    pub off: [f32; 2],
    /// Consecutive updates at or above `on` that raise the alarm (at least 1).
    pub min_updates: u32,
}

/// One vehicle's state of a policy: per direction, whether its alarm is on and the count of
/// consecutive updates at or above its on level.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct AlarmState {
    pub on: [bool; 2],
    run: [u32; 2],
}

impl AlarmState {
    /// Back to no alarm and no count (a new trajectory, or a hole in the updates).
    pub fn reset(&mut self) {
        *self = AlarmState::default();
    }
}

impl AlarmPolicy {
    /// The same levels for both directions: on `on`, off `max(on − hysteresis, 0)` (to 1e-6).
    pub fn symmetric(on: f32, hysteresis: f32, min_updates: u32) -> AlarmPolicy {
        // In f64, rounded to 1e-6, so that 0.88 − 0.1 is 0.78 (not 0.77999997).
        let off = ((f64::from(on) - f64::from(hysteresis)).max(0.0) * 1e6).round() / 1e6;
        let off = off as f32;
        AlarmPolicy {
            on: [on; 2],
            off: [off; 2],
            min_updates,
        }
    }

    /// Checks `0 ≤ off ≤ on ≤ 1` (finite) and `min_updates ≥ 1`; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        for (i, d) in DIRECTIONS.iter().enumerate() {
            let (on, off) = (self.on[i], self.off[i]);
            if !(0.0..=1.0).contains(&on) {
                return Err(format!("on[{i}] ({}): {on} is not in [0, 1]", d.name()));
            }
            if !(0.0..=on).contains(&off) {
                return Err(format!(
                    "off[{i}] ({}): {off} is not in [0, on = {on}]",
                    d.name()
                ));
            }
        }
        if self.min_updates == 0 {
            return Err("min_updates: must be at least 1".into());
        }
        Ok(())
    }

    /// Advances `s` by one update of probabilities `p` (keep, left, right); returns, per
    /// direction, whether its alarm rose at this update.
    #[inline]
    pub fn step(&self, s: &mut AlarmState, p: &[f32; N_CLASSES]) -> [bool; 2] {
        let mut rose = [false; 2];
        for d in 0..2 {
            let pd = p[1 + d];
            if s.on[d] {
                if pd < self.off[d] {
                    s.on[d] = false;
                    s.run[d] = 0;
                }
                continue;
            }
            s.run[d] = if pd >= self.on[d] { s.run[d] + 1 } else { 0 };
            if s.run[d] >= self.min_updates {
                s.on[d] = true;
                rose[d] = true;
            }
        }
        rose
    }

    /// The decision after an update of `p` that left the state `s` (see the module docs).
    pub fn decide(s: &AlarmState, p: &[f32; N_CLASSES]) -> Label {
        match s.on {
            [false, false] => Label::Keep,
            [true, false] => Label::Left,
            [false, true] => Label::Right,
            [true, true] if p[2] > p[1] => Label::Right,
            [true, true] => Label::Left,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(left: f32, right: f32) -> [f32; 3] {
        [1.0 - left - right, left, right]
    }

    #[test]
    fn rises_after_min_updates_and_falls_below_off_only() {
        // on 0.6, off 0.4, 2 updates. Left: 0.7 (count 1), 0.5 (below on: count 0), 0.7, 0.7
        // (rises at the 4th update), 0.45 (above off: on), 0.39 (off), 0.7 (count 1).
        let pol = AlarmPolicy {
            on: [0.6, 0.6],
            off: [0.4, 0.4],
            min_updates: 2,
        };
        let mut s = AlarmState::default();
        let seq = [0.7, 0.5, 0.7, 0.7, 0.45, 0.39, 0.7];
        let want_on = [false, false, false, true, true, false, false];
        let want_rise = [false, false, false, true, false, false, false];
        for (i, &l) in seq.iter().enumerate() {
            let rose = pol.step(&mut s, &p(l, 0.0));
            assert_eq!(rose[0], want_rise[i], "update {i}");
            assert_eq!(s.on[0], want_on[i], "update {i}");
            assert!(!s.on[1]);
            let label = AlarmPolicy::decide(&s, &p(l, 0.0));
            assert_eq!(label == Label::Left, want_on[i]);
        }
    }

    #[test]
    fn both_on_decides_by_the_larger_probability() {
        let pol = AlarmPolicy::symmetric(0.3, 0.1, 1);
        let mut s = AlarmState::default();
        pol.step(&mut s, &p(0.35, 0.4));
        assert_eq!(s.on, [true, true]);
        assert_eq!(AlarmPolicy::decide(&s, &p(0.35, 0.4)), Label::Right);
        assert_eq!(AlarmPolicy::decide(&s, &p(0.4, 0.4)), Label::Left);
        s.reset();
        assert_eq!(AlarmPolicy::decide(&s, &p(0.4, 0.4)), Label::Keep);
        // The on level itself counts (p ≥ on), the off level itself holds (falls below off).
        let pol = AlarmPolicy::symmetric(0.5, 0.25, 1);
        assert_eq!(pol.step(&mut s, &p(0.5, 0.0)), [true, false]);
        pol.step(&mut s, &p(0.25, 0.0));
        assert!(s.on[0]);
    }

    #[test]
    fn validate_names_the_field() {
        assert!(AlarmPolicy::symmetric(0.5, 0.1, 3).validate().is_ok());
        let bad = AlarmPolicy {
            off: [0.2, 0.7],
            ..AlarmPolicy::symmetric(0.5, 0.1, 3)
        };
        assert!(bad.validate().unwrap_err().starts_with("off[1] (right)"));
        let zero = AlarmPolicy::symmetric(0.5, 0.1, 0);
        assert!(zero.validate().unwrap_err().starts_with("min_updates"));
        let nan = AlarmPolicy::symmetric(f32::NAN, 0.1, 1);
        assert!(nan.validate().is_err());
    }
}
