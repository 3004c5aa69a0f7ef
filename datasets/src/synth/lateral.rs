//! Lateral motion in the driver's frame: the lane-change manoeuvre and lane-keeping wander.
//!
//! A lane change follows the minimum-jerk (quintic) profile of Flash & Hogan:
//! `d(τ) = D (10τ³ − 15τ⁴ + 6τ⁵)`, `τ = (t − t0) / T ∈ [0, 1]`, so lateral speed and acceleration
//! are zero at both ends and the peak lateral speed is `15 D / (8 T)` at `τ = 1/2`.
//! Lane keeping adds a slow wander, a sum of two sinusoids `Σ A_k sin(ω_k t + φ_k)` (smooth, a few
//! decimetres at most), which goes on unchanged through a lane change.

use serde::{Deserialize, Serialize};

/// Lateral position, speed and acceleration (m, m/s, m/s²), positive to the driver's left.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LateralState {
    pub position: f64,
    pub speed: f64,
    pub acceleration: f64,
}

impl std::ops::Add for LateralState {
    type Output = LateralState;
    fn add(self, o: LateralState) -> LateralState {
        LateralState {
            position: self.position + o.position,
            speed: self.speed + o.speed,
            acceleration: self.acceleration + o.acceleration,
        }
    }
}

/// Peak lateral speed of the minimum-jerk profile per unit of `D / T`.
pub const MIN_JERK_PEAK_FACTOR: f64 = 15.0 / 8.0;

/// One lane change, from lane `from` to the adjacent lane `to` (driver-frame lane indices,
/// 0 = rightmost), started at `start` (s) and lasting `duration` (s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Manoeuvre {
    pub from: usize,
    pub to: usize,
    pub start: f64,
    pub duration: f64,
}

impl Manoeuvre {
    /// The signed lateral displacement `D` (m): `+lane_width` to the left, `−lane_width` right.
    pub fn displacement(&self, lane_width: f64) -> f64 {
        if self.to > self.from {
            lane_width
        } else {
            -lane_width
        }
    }

    /// Whether the manoeuvre is over at time `t`.
    pub fn is_done(&self, t: f64) -> bool {
        t >= self.start + self.duration
    }

    /// Offset from the centre of lane `from` at time `t`: `D (10τ³ − 15τ⁴ + 6τ⁵)` and its
    /// derivatives, with `τ` clamped to `[0, 1]`.
    pub fn offset(&self, t: f64, lane_width: f64) -> LateralState {
        let d = self.displacement(lane_width);
        let tau = ((t - self.start) / self.duration).clamp(0.0, 1.0);
        let (t2, t3) = (tau * tau, tau * tau * tau);
        let inside = tau > 0.0 && tau < 1.0;
        let per_s = 1.0 / self.duration;
        LateralState {
            position: d * t3 * (10.0 - 15.0 * tau + 6.0 * t2),
            speed: if inside {
                d * 30.0 * t2 * (1.0 - tau) * (1.0 - tau) * per_s
            } else {
                0.0
            },
            acceleration: if inside {
                d * 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) * per_s * per_s
            } else {
                0.0
            },
        }
    }

    /// The peak lateral speed `15 |D| / (8 T)` (m/s).
    pub fn peak_speed(&self, lane_width: f64) -> f64 {
        MIN_JERK_PEAK_FACTOR * lane_width / self.duration
    }
}

/// Lane-keeping wander: `Σ_k A_k sin(ω_k t + φ_k)` over two components.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Wander {
    /// `A_k` (m).
    pub amplitude: [f64; 2],
    /// `ω_k` (rad/s).
    pub angular_frequency: [f64; 2],
    /// `φ_k` (rad).
    pub phase: [f64; 2],
}

impl Wander {
    /// The wander and its derivatives at time `t`.
    pub fn at(&self, t: f64) -> LateralState {
        let mut s = LateralState::default();
        for k in 0..2 {
            let (a, w) = (self.amplitude[k], self.angular_frequency[k]);
            let arg = w * t + self.phase[k];
            s.position += a * arg.sin();
            s.speed += a * w * arg.cos();
            s.acceleration -= a * w * w * arg.sin();
        }
        s
    }

    /// The largest offset it can reach, `Σ A_k` (m).
    pub fn max_offset(&self) -> f64 {
        self.amplitude.iter().sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const W: f64 = 3.75;

    fn left() -> Manoeuvre {
        Manoeuvre {
            from: 0,
            to: 1,
            start: 10.0,
            duration: 5.0,
        }
    }

    #[test]
    fn profile_starts_and_ends_at_rest_and_moves_one_lane() {
        let m = left();
        let start = m.offset(10.0, W);
        let end = m.offset(15.0, W);
        assert_eq!(start, LateralState::default());
        assert!((end.position - W).abs() < 1e-12);
        assert_eq!((end.speed, end.acceleration), (0.0, 0.0));
        assert!((m.offset(12.5, W).position - W / 2.0).abs() < 1e-12);
        let right = Manoeuvre {
            from: 2,
            to: 1,
            ..m
        };
        assert!((right.offset(15.0, W).position + W).abs() < 1e-12);
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let m = left();
        let h = 1e-5;
        for i in 1..50 {
            let t = 10.0 + 5.0 * i as f64 / 50.0;
            let s = m.offset(t, W);
            let fd_v = (m.offset(t + h, W).position - m.offset(t - h, W).position) / (2.0 * h);
            let fd_a = (m.offset(t + h, W).speed - m.offset(t - h, W).speed) / (2.0 * h);
            assert!((s.speed - fd_v).abs() < 1e-6, "t {t}");
            assert!((s.acceleration - fd_a).abs() < 1e-5, "t {t}");
        }
    }

    #[test]
    fn peak_speed_is_at_the_midpoint() {
        let m = left();
        let sampled = (0..=1000)
            .map(|i| m.offset(10.0 + 5.0 * i as f64 / 1000.0, W).speed)
            .fold(0.0, f64::max);
        assert!((sampled - m.peak_speed(W)).abs() < 1e-9);
        assert!((m.peak_speed(W) - 1.40625).abs() < 1e-12);
    }

    #[test]
    fn wander_derivatives_match_finite_differences() {
        let w = Wander {
            amplitude: [0.08, 0.05],
            angular_frequency: [0.3, 0.7],
            phase: [0.4, 2.0],
        };
        let h = 1e-5;
        for i in 0..40 {
            let t = i as f64 * 0.77;
            let s = w.at(t);
            assert!(s.position.abs() <= w.max_offset());
            let fd_v = (w.at(t + h).position - w.at(t - h).position) / (2.0 * h);
            let fd_a = (w.at(t + h).speed - w.at(t - h).speed) / (2.0 * h);
            assert!((s.speed - fd_v).abs() < 1e-7);
            assert!((s.acceleration - fd_a).abs() < 1e-7);
        }
    }
}
