//! MOBIL, "Minimizing Overall Braking Induced by Lane changes" (Kesting, Treiber & Helbing 2007):
//! the lane-change decision of the synthetic highway, with a keep-right bias.
//!
//! Safety: the new follower must not have to brake harder than `b_safe`, nor the changer itself:
//! `a'_n ≥ −b_safe` and `a'_c ≥ −b_safe`.
//! Incentive: `a'_c − a_c + p (a'_n − a_n + a'_o − a_o) > Δa_th + bias`, where `c` is the changer,
//! `n` the follower in the target lane, `o` the follower in the current lane, primes the
//! accelerations after the change and `p` the politeness. The bias is `+a_bias` for a change to
//! the left and `−a_bias` for a change to the right (keep right unless there is a reason not to).

use serde::{Deserialize, Serialize};

/// One driver's MOBIL parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MobilParams {
    /// Politeness `p` (0 = selfish, 1 = weighs others' braking like its own).
    pub politeness: f64,
    /// Switching threshold `Δa_th` (m/s²).
    pub threshold: f64,
    /// Keep-right bias `a_bias` (m/s²).
    pub keep_right_bias: f64,
    /// Safe deceleration `b_safe` (m/s², positive).
    pub safe_deceleration: f64,
}

/// The side of a lane change, in the driver's frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Side {
    Left,
    Right,
}

impl Side {
    /// `left` or `right`.
    pub fn name(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }
}

/// The accelerations MOBIL weighs, before and after a prospective change (m/s²). A follower that
/// does not exist contributes zero before and after.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Accelerations {
    /// `a_c`, `a'_c`: the changer.
    pub changer: (f64, f64),
    /// `a_n`, `a'_n`: the follower in the target lane.
    pub new_follower: (f64, f64),
    /// `a_o`, `a'_o`: the follower in the current lane.
    pub old_follower: (f64, f64),
}

impl MobilParams {
    /// The margin by which the change beats its threshold, `incentive − (Δa_th ± a_bias)`, if the
    /// change is safe; the change is made when the margin is positive.
    pub fn margin(&self, side: Side, acc: &Accelerations) -> Option<f64> {
        let b_safe = -self.safe_deceleration;
        if acc.new_follower.1 < b_safe || acc.changer.1 < b_safe {
            return None;
        }
        let gain = |(before, after): (f64, f64)| after - before;
        let incentive =
            gain(acc.changer) + self.politeness * (gain(acc.new_follower) + gain(acc.old_follower));
        let bias = match side {
            Side::Left => self.keep_right_bias,
            Side::Right => -self.keep_right_bias,
        };
        Some(incentive - (self.threshold + bias))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: MobilParams = MobilParams {
        politeness: 0.5,
        threshold: 0.1,
        keep_right_bias: 0.3,
        safe_deceleration: 4.0,
    };

    #[test]
    fn hand_computed_margin() {
        let acc = Accelerations {
            changer: (-0.5, 0.8),
            new_follower: (0.2, -0.4),
            old_follower: (-0.3, 0.1),
        };
        // incentive = 1.3 + 0.5 (-0.6 + 0.4) = 1.2; left: 1.2 - 0.4 = 0.8; right: 1.2 + 0.2 = 1.4.
        assert!((P.margin(Side::Left, &acc).unwrap() - 0.8).abs() < 1e-12);
        assert!((P.margin(Side::Right, &acc).unwrap() - 1.4).abs() < 1e-12);
    }

    #[test]
    fn unsafe_change_is_refused_whatever_the_gain() {
        let acc = Accelerations {
            changer: (-3.0, 1.0),
            new_follower: (0.0, -4.5),
            old_follower: (0.0, 0.0),
        };
        assert_eq!(P.margin(Side::Left, &acc), None);
        let acc = Accelerations {
            changer: (-5.0, -4.2),
            ..Accelerations::default()
        };
        assert_eq!(P.margin(Side::Right, &acc), None);
    }

    #[test]
    fn free_driver_keeps_right() {
        // Nothing to gain either way: the bias alone moves a driver right, never left.
        let acc = Accelerations::default();
        assert!(P.margin(Side::Right, &acc).unwrap() > 0.0);
        assert!(P.margin(Side::Left, &acc).unwrap() < 0.0);
    }
}
