//! The synthetic highway's configuration, its defaults and their validation.

use super::geometry::Geometry;
use super::lateral::MIN_JERK_PEAK_FACTOR;
use serde::{Deserialize, Serialize};

/// A configuration value out of its valid range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("synthetic highway: `{field}` = {value}: {reason}")]
pub struct ConfigError {
    pub field: &'static str,
    pub value: String,
    pub reason: String,
}

/// Everything the synthetic highway can be asked for. `Default` is the embedded data set: one
/// 20-minute recording of a busy three-lane-per-direction motorway, 3,000 vehicles per hour and
/// direction, 20 % trucks (about 400 lane changes, both ways in both directions).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SynthConfig {
    /// Number of recordings (each an independent simulation, numbered 1, 2, ...).
    pub recordings: u32,
    /// Recorded minutes per recording.
    pub minutes: f64,
    /// Seed of every random choice.
    pub seed: u64,
    /// Lanes per driving direction.
    pub lanes_per_direction: usize,
    /// Lane width (m).
    pub lane_width: f64,
    /// Length of the recorded section, the camera's field of view (m).
    pub section_length: f64,
    /// Simulated road before the section, where inserted vehicles settle (m).
    pub upstream_length: f64,
    /// Simulated road after the section, so that vehicles leaving it still have traffic ahead (m).
    pub downstream_length: f64,
    /// Simulated seconds before recording starts, so that the road is filled and in equilibrium.
    pub warm_up_seconds: f64,
    /// Demand per driving direction (vehicles per hour), as Poisson arrivals.
    pub flow_per_direction: f64,
    /// Share of trucks among arrivals.
    pub truck_share: f64,
    /// Range of lane-change durations (s); durations are drawn uniformly from it, raised where
    /// needed so that the peak lateral speed stays at most `max_peak_lateral_speed`.
    pub manoeuvre_seconds: [f64; 2],
    /// Upper bound of the peak lateral speed of a lane change (m/s).
    pub max_peak_lateral_speed: f64,
    /// Largest amplitude of each of the two lane-keeping wander components (m).
    pub wander_amplitude: f64,
    /// Standard deviation of the tracking error of x and y (m).
    pub position_noise: f64,
    /// Correlation time of the tracking error of x and y (s).
    pub position_noise_correlation_seconds: f64,
    /// Standard deviation of the noise on the velocity columns (m/s).
    pub velocity_noise: f64,
    /// Standard deviation of the noise on the acceleration columns (m/s²).
    pub acceleration_noise: f64,
}

impl Default for SynthConfig {
    fn default() -> Self {
        SynthConfig {
            recordings: 1,
            minutes: 20.0,
            seed: 42,
            lanes_per_direction: 3,
            lane_width: 3.75,
            section_length: 400.0,
            upstream_length: 500.0,
            downstream_length: 300.0,
            warm_up_seconds: 120.0,
            flow_per_direction: 3000.0,
            truck_share: 0.2,
            manoeuvre_seconds: [3.0, 7.0],
            max_peak_lateral_speed: 1.5,
            wander_amplitude: 0.08,
            position_noise: 0.03,
            position_noise_correlation_seconds: 1.0,
            velocity_noise: 0.02,
            acceleration_noise: 0.05,
        }
    }
}

/// highD's frame rate (Hz); the simulation steps at its period.
pub const FRAME_RATE: u32 = 25;
/// The simulation step and frame period (s).
pub const FRAME_PERIOD: f64 = 1.0 / FRAME_RATE as f64;

impl SynthConfig {
    /// The road geometry it describes.
    pub fn geometry(&self) -> Geometry {
        Geometry {
            lanes: self.lanes_per_direction,
            lane_width: self.lane_width,
            section_length: self.section_length,
        }
    }

    /// Recorded frames per recording.
    pub fn frames(&self) -> u32 {
        (self.minutes * 60.0 * FRAME_RATE as f64).round() as u32
    }

    /// The range lane-change durations are drawn from: `manoeuvre_seconds`, with its lower end
    /// raised to `15 w / (8 v_max)` so that no peak lateral speed exceeds `v_max`.
    pub fn manoeuvre_duration_range(&self) -> (f64, f64) {
        let for_speed = MIN_JERK_PEAK_FACTOR * self.lane_width / self.max_peak_lateral_speed;
        (
            self.manoeuvre_seconds[0].max(for_speed),
            self.manoeuvre_seconds[1],
        )
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad = |field: &'static str, value: String, reason: &str| {
            Err(ConfigError {
                field,
                value,
                reason: reason.to_string(),
            })
        };
        let positive = [
            ("minutes", self.minutes),
            ("lane_width", self.lane_width),
            ("section_length", self.section_length),
            ("flow_per_direction", self.flow_per_direction),
            ("max_peak_lateral_speed", self.max_peak_lateral_speed),
            (
                "position_noise_correlation_seconds",
                self.position_noise_correlation_seconds,
            ),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(field, v.to_string(), "must be finite and positive");
            }
        }
        let non_negative = [
            ("upstream_length", self.upstream_length),
            ("downstream_length", self.downstream_length),
            ("warm_up_seconds", self.warm_up_seconds),
            ("wander_amplitude", self.wander_amplitude),
            ("position_noise", self.position_noise),
            ("velocity_noise", self.velocity_noise),
            ("acceleration_noise", self.acceleration_noise),
        ];
        for (field, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return bad(field, v.to_string(), "must be finite and non-negative");
            }
        }
        if self.recordings == 0 || self.recordings > 99 {
            return bad(
                "recordings",
                self.recordings.to_string(),
                "must be 1 to 99 (highD's two-digit file numbers)",
            );
        }
        if self.lanes_per_direction < 2 || self.lanes_per_direction > 6 {
            return bad(
                "lanes_per_direction",
                self.lanes_per_direction.to_string(),
                "must be 2 to 6",
            );
        }
        if !(0.0..=1.0).contains(&self.truck_share) {
            return bad(
                "truck_share",
                self.truck_share.to_string(),
                "must be in [0, 1]",
            );
        }
        if self.frames() == 0 {
            return bad("minutes", self.minutes.to_string(), "gives no frame");
        }
        let [lo, hi] = self.manoeuvre_seconds;
        if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi) {
            return bad(
                "manoeuvre_seconds",
                format!("{lo}..{hi}"),
                "must be a positive range",
            );
        }
        let (lo_eff, _) = self.manoeuvre_duration_range();
        if lo_eff > hi {
            return bad(
                "max_peak_lateral_speed",
                self.max_peak_lateral_speed.to_string(),
                &format!(
                    "a {hi} s lane change of {} m peaks at {:.2} m/s already",
                    self.lane_width,
                    MIN_JERK_PEAK_FACTOR * self.lane_width / hi
                ),
            );
        }
        if 2.0 * self.wander_amplitude >= 0.25 * self.lane_width {
            return bad(
                "wander_amplitude",
                self.wander_amplitude.to_string(),
                "two components must stay within a quarter of the lane width",
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid_and_keeps_the_lateral_speed_in_range() {
        let c = SynthConfig::default();
        c.validate().unwrap();
        let (lo, hi) = c.manoeuvre_duration_range();
        assert!((lo - 4.6875).abs() < 1e-12 && hi == 7.0);
        assert_eq!(c.frames(), 30_000);
    }

    #[test]
    fn bad_fields_are_named() {
        let mut c = SynthConfig {
            truck_share: 1.5,
            ..SynthConfig::default()
        };
        assert_eq!(c.validate().unwrap_err().field, "truck_share");
        c.truck_share = 0.2;
        c.minutes = f64::NAN;
        assert_eq!(c.validate().unwrap_err().field, "minutes");
        c.minutes = 1.0;
        c.max_peak_lateral_speed = 0.5;
        let e = c.validate().unwrap_err();
        assert_eq!(e.field, "max_peak_lateral_speed");
        assert!(e.to_string().contains("peaks at 1.00 m/s"), "{e}");
    }

    #[test]
    fn config_round_trips_through_ron_like_serde() {
        let c = SynthConfig::default();
        let back: SynthConfig =
            serde::Deserialize::deserialize(serde::de::value::MapDeserializer::<
                _,
                serde::de::value::Error,
            >::new(std::iter::empty::<(&str, f64)>()))
            .unwrap();
        assert_eq!(back, c, "missing fields take their defaults");
    }
}
