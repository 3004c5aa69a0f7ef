//! The Intelligent Driver Model (Treiber, Hennecke & Helbing 2000), the car-following law of the
//! synthetic highway.
//!
//! `a = a_max [1 − (v/v0)^δ − (s*/s)²]`, `s* = s0 + max(0, v T + v Δv / (2 √(a_max b)))`, with `s`
//! the net gap to the leader (front bumper to rear bumper) and `Δv = v − v_leader` the approach
//! rate. Without a leader the interaction term is absent and `v` relaxes to `v0`.

use serde::{Deserialize, Serialize};

/// The strongest deceleration a vehicle can apply (m/s²): the IDM's output is clipped to it, since
/// its interaction term is unbounded when the gap closes.
pub const MAX_DECELERATION: f64 = 9.0;

/// One driver's IDM parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct IdmParams {
    /// Desired speed `v0` (m/s).
    pub desired_speed: f64,
    /// Safe time headway `T` (s).
    pub time_headway: f64,
    /// Maximum acceleration `a_max` (m/s²).
    pub max_acceleration: f64,
    /// Comfortable deceleration `b` (m/s², positive).
    pub comfortable_deceleration: f64,
    /// Jam distance `s0` (m).
    pub jam_distance: f64,
    /// Acceleration exponent `δ`.
    pub exponent: f64,
}

/// What a follower sees of its leader.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leader {
    /// Net gap, front bumper of the follower to rear bumper of the leader (m).
    pub gap: f64,
    /// The leader's speed (m/s).
    pub speed: f64,
}

/// Gaps below this are treated as this (m), so that an overlap still yields a finite, maximal
/// braking instead of a division by zero.
const MIN_GAP: f64 = 0.01;

impl IdmParams {
    /// The desired dynamic gap `s* = s0 + max(0, v T + v Δv / (2 √(a_max b)))`.
    pub fn desired_gap(&self, speed: f64, leader_speed: f64) -> f64 {
        let approach = speed - leader_speed;
        let dynamic = speed * self.time_headway
            + speed * approach
                / (2.0 * (self.max_acceleration * self.comfortable_deceleration).sqrt());
        self.jam_distance + dynamic.max(0.0)
    }

    /// The IDM acceleration at `speed` behind `leader` (none: free road), clipped below at
    /// `-MAX_DECELERATION`.
    pub fn acceleration(&self, speed: f64, leader: Option<Leader>) -> f64 {
        let free = 1.0 - (speed / self.desired_speed).powf(self.exponent);
        let interaction = leader.map_or(0.0, |l| {
            let ratio = self.desired_gap(speed, l.speed) / l.gap.max(MIN_GAP);
            ratio * ratio
        });
        (self.max_acceleration * (free - interaction)).max(-MAX_DECELERATION)
    }

    /// The gap at which a follower at `speed` behind a leader at the same speed is in equilibrium
    /// (zero acceleration): `s_e = s*(v, v) / √(1 − (v/v0)^δ)`; `None` at or above `v0`.
    pub fn equilibrium_gap(&self, speed: f64) -> Option<f64> {
        let free = 1.0 - (speed / self.desired_speed).powf(self.exponent);
        (free > 0.0).then(|| self.desired_gap(speed, speed) / free.sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn car() -> IdmParams {
        IdmParams {
            desired_speed: 33.0,
            time_headway: 1.4,
            max_acceleration: 1.2,
            comfortable_deceleration: 2.0,
            jam_distance: 2.0,
            exponent: 4.0,
        }
    }

    #[test]
    fn hand_computed_value() {
        // v = 20, v0 = 33: free = 1 - (20/33)^4 = 0.865084; s* = 2 + 20*1.4 + 20*5/(2*sqrt(2.4))
        // = 2 + 28 + 32.2749 = 62.2749; gap 50 -> (s*/s)^2 = 1.551263; a = 1.2 (0.865084 - 1.551263).
        let a = car().acceleration(
            20.0,
            Some(Leader {
                gap: 50.0,
                speed: 15.0,
            }),
        );
        let free = 1.0 - (20.0f64 / 33.0).powi(4);
        let s_star = 2.0 + 28.0 + 100.0 / (2.0 * 2.4f64.sqrt());
        let expected = 1.2 * (free - (s_star / 50.0).powi(2));
        assert!((a - expected).abs() < 1e-12);
        assert!((a - (-0.823415)).abs() < 1e-5, "{a}");
    }

    #[test]
    fn free_road_converges_to_desired_speed() {
        let p = car();
        let dt = 0.04;
        for v_start in [0.0, 20.0, 45.0] {
            let mut v: f64 = v_start;
            for _ in 0..(120.0 / dt) as usize {
                v = (v + p.acceleration(v, None) * dt).max(0.0);
            }
            assert!((v - p.desired_speed).abs() < 0.05, "from {v_start}: {v}");
        }
    }

    #[test]
    fn equilibrium_gap_gives_zero_acceleration() {
        let p = car();
        for v in [5.0, 15.0, 25.0, 32.0] {
            let gap = p.equilibrium_gap(v).unwrap();
            let a = p.acceleration(v, Some(Leader { gap, speed: v }));
            assert!(a.abs() < 1e-9, "v {v}: a {a}");
        }
        assert!(p.equilibrium_gap(33.0).is_none());
    }

    #[test]
    fn closing_gap_brakes_hard_but_bounded() {
        let a = car().acceleration(
            30.0,
            Some(Leader {
                gap: 0.0,
                speed: 0.0,
            }),
        );
        assert_eq!(a, -MAX_DECELERATION);
    }
}
