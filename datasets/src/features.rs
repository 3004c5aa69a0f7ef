//! Per-frame vehicle state and its causal computation (DESIGN §2.2).
//!
//! A [`FeatureTracker`] is a per-trajectory state machine: [`FeatureTracker::push`] an
//! [`Observation`] (one frame of one vehicle, already in the driver's frame, SI units) and get
//! the [`FrameState`] of that frame. It never looks at future frames, so the offline extraction
//! and a streaming predictor that feeds frames as they arrive compute identical features.
//!
//! Quantities a source does not measure are estimated by [`CausalSlope`]: the least-squares slope
//! of the last `W` samples (a first-degree causal Savitzky–Golay differentiator),
//!
//! `ẋ_n = Σ_{i=0}^{W-1} (i − (W−1)/2) x_{n−W+1+i} / (Δt Σ_i (i − (W−1)/2)²)`,
//!
//! which is exact for a straight line and estimates the derivative at the window's centre, i.e.
//! with a delay of `(W−1)/2` frames. Lateral acceleration from positions applies it twice
//! (delay `W−1` frames). NGSIM uses it for `vy` and `ay` (and for `vx`/`ax` when `v_Vel`/`v_Acc`
//! are absent); highD measures all four, so nothing is estimated there.

/// One frame of one vehicle as a reader sees it, in the driver's frame (left positive), SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Frame number in the recording's own numbering.
    pub frame: i64,
    /// Lateral position of the vehicle centre (m), increasing to the driver's left.
    pub lat: f64,
    /// Index of the lane the centre is in, 0 = the driver's leftmost lane.
    pub lane: u16,
    /// Centre of that lane in the `lat` coordinate (m).
    pub lane_centre: f64,
    /// Longitudinal position (m) along the direction of travel, when known.
    pub lon: Option<f64>,
    /// Longitudinal speed (m/s), when measured.
    pub vx: Option<f64>,
    /// Longitudinal acceleration (m/s²), when measured.
    pub ax: Option<f64>,
    /// Lateral speed (m/s, left positive), when measured.
    pub vy: Option<f64>,
    /// Lateral acceleration (m/s², left positive), when measured.
    pub ay: Option<f64>,
}

/// The state of one vehicle at one frame: the five features and what labelling needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameState {
    pub frame: i64,
    /// Lateral position (m, left positive) of the vehicle centre.
    pub lat: f64,
    /// Longitudinal position (m, along the direction of travel), when the source gives it
    /// (for figures and the live demo's road; no feature uses it).
    pub lon: Option<f64>,
    /// Lane index, 0 = leftmost for the driver.
    pub lane: u16,
    /// Centre of `lane` in the `lat` coordinate (m); `dy = lat − lane_centre`.
    pub lane_centre: f64,
    /// Longitudinal speed (m/s).
    pub vx: f64,
    /// Longitudinal acceleration (m/s²).
    pub ax: f64,
    /// Lateral speed (m/s, left positive).
    pub vy: f64,
    /// Lateral acceleration (m/s², left positive).
    pub ay: f64,
    /// True once every estimator has a full window (the features are no longer start-up values).
    pub warm: bool,
}

impl FrameState {
    /// Lateral offset from the lane centre (m, left positive).
    pub fn dy(&self) -> f64 {
        self.lat - self.lane_centre
    }

    /// The five features in [`crate::FEATURE_NAMES`] order: `dy, vx, ax, vy, ay`.
    pub fn features(&self) -> [f64; crate::N_FEATURES] {
        [self.dy(), self.vx, self.ax, self.vy, self.ay]
    }
}

/// Causal least-squares slope over the last `window` samples at a fixed period.
#[derive(Debug, Clone)]
pub struct CausalSlope {
    /// The samples held, oldest first (at most `window`).
    samples: Vec<f64>,
    window: usize,
    /// `weights[n - 2]`: the `n` weights of the slope over `n` samples (oldest first), `n ≥ 2`.
    weights: Vec<Vec<f64>>,
}

impl CausalSlope {
    /// A differentiator over `window ≥ 2` samples taken every `dt` seconds.
    pub fn new(window: usize, dt: f64) -> Self {
        let window = window.max(2);
        let weights = (2..=window)
            .map(|n| {
                let mid = (n as f64 - 1.0) / 2.0;
                let denom: f64 = (0..n).map(|i| (i as f64 - mid).powi(2)).sum::<f64>() * dt;
                (0..n).map(|i| (i as f64 - mid) / denom).collect()
            })
            .collect();
        CausalSlope {
            samples: Vec::with_capacity(window),
            window,
            weights,
        }
    }

    /// Adds a sample and returns the slope over the samples held (0 after the first one).
    pub fn push(&mut self, x: f64) -> f64 {
        if self.samples.len() == self.window {
            self.samples.copy_within(1.., 0);
            self.samples.pop();
        }
        self.samples.push(x);
        let n = self.samples.len();
        if n < 2 {
            return 0.0;
        }
        self.weights[n - 2]
            .iter()
            .zip(&self.samples)
            .map(|(w, x)| w * x)
            .sum()
    }

    /// True when the window is full.
    pub fn is_full(&self) -> bool {
        self.samples.len() == self.window
    }

    /// The delay of the estimate (s): half the window span.
    pub fn delay(&self, dt: f64) -> f64 {
        (self.window as f64 - 1.0) / 2.0 * dt
    }
}

/// The number of samples of the causal differentiator for a window of `window_s` seconds at
/// `frame_rate` Hz: `round(window_s × frame_rate) + 1`, at least 2.
pub fn slope_samples(window_s: f64, frame_rate: f64) -> usize {
    ((window_s * frame_rate).round() as usize + 1).max(2)
}

/// A chain `x -> ẋ -> ẍ` of two differentiators; used where a source lacks a derivative.
#[derive(Debug, Clone)]
struct Chain {
    first: CausalSlope,
    second: CausalSlope,
}

impl Chain {
    fn new(window: usize, dt: f64) -> Self {
        Chain {
            first: CausalSlope::new(window, dt),
            second: CausalSlope::new(window, dt),
        }
    }

    /// `(ẋ, ẍ, warm)`; the second differentiator starts once the first is full, so `warm`
    /// holds from the `2W − 1`-th sample on.
    fn push(&mut self, x: f64) -> (f64, f64, bool) {
        let d1 = self.first.push(x);
        if !self.first.is_full() {
            return (d1, 0.0, false);
        }
        let d2 = self.second.push(d1);
        (d1, d2, self.second.is_full())
    }
}

/// The per-trajectory feature state machine (see the module docs).
#[derive(Debug, Clone)]
pub struct FeatureTracker {
    lateral: Chain,
    longitudinal: Chain,
    /// Differentiates a measured speed when its acceleration is not measured.
    speed_only: CausalSlope,
    lateral_speed_only: CausalSlope,
}

impl FeatureTracker {
    /// A tracker for frames every `dt` seconds with differentiators of `window` samples.
    pub fn new(window: usize, dt: f64) -> Self {
        FeatureTracker {
            lateral: Chain::new(window, dt),
            longitudinal: Chain::new(window, dt),
            speed_only: CausalSlope::new(window, dt),
            lateral_speed_only: CausalSlope::new(window, dt),
        }
    }

    /// Consumes the next frame of the trajectory and returns its state.
    /// Frames must be pushed in order, one per frame period, with no gaps.
    pub fn push(&mut self, o: &Observation) -> FrameState {
        let mut warm = true;
        let (vy, ay) = match (o.vy, o.ay) {
            (Some(vy), Some(ay)) => (vy, ay),
            (Some(vy), None) => {
                let ay = self.lateral_speed_only.push(vy);
                warm &= self.lateral_speed_only.is_full();
                (vy, ay)
            }
            (None, measured_ay) => {
                let (vy, ay, full) = self.lateral.push(o.lat);
                warm &= full;
                (vy, measured_ay.unwrap_or(ay))
            }
        };
        let (vx, ax) = match (o.vx, o.ax) {
            (Some(vx), Some(ax)) => (vx, ax),
            (Some(vx), None) => {
                let ax = self.speed_only.push(vx);
                warm &= self.speed_only.is_full();
                (vx, ax)
            }
            (None, measured_ax) => {
                let (vx, ax, full) = self.longitudinal.push(o.lon.unwrap_or(0.0));
                warm &= full;
                (vx, measured_ax.unwrap_or(ax))
            }
        };
        FrameState {
            frame: o.frame,
            lat: o.lat,
            lon: o.lon,
            lane: o.lane,
            lane_centre: o.lane_centre,
            vx,
            ax,
            vy,
            ay,
            warm,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slope_is_exact_on_a_line_and_causal() {
        let dt = 0.1;
        let mut s = CausalSlope::new(5, dt);
        let mut out = Vec::new();
        for i in 0..10 {
            out.push(s.push(3.0 + 0.7 * i as f64 * dt));
        }
        assert_eq!(out[0], 0.0);
        for v in &out[1..] {
            assert!((v - 0.7).abs() < 1e-12, "{v}");
        }
        assert!(s.is_full());
        assert!((s.delay(dt) - 0.2).abs() < 1e-12);
    }

    #[test]
    fn slope_matches_hand_computed_value() {
        // Samples 0, 1, 4 at dt = 0.5: centred times -1, 0, 1 (in samples);
        // slope = (−1·0 + 0·1 + 1·4) / (0.5 · 2) = 4.
        let mut s = CausalSlope::new(3, 0.5);
        s.push(0.0);
        s.push(1.0);
        assert!((s.push(4.0) - 4.0).abs() < 1e-12);
        // Window slides: samples 1, 4, 9 -> (9 − 1) / 1 = 8.
        assert!((s.push(9.0) - 8.0).abs() < 1e-12);
    }

    #[test]
    fn parabola_gives_constant_second_derivative_once_warm() {
        let dt = 0.1;
        let mut t = FeatureTracker::new(4, dt);
        let mut last = None;
        for i in 0..20 {
            let time = i as f64 * dt;
            let o = Observation {
                frame: i,
                lat: 0.5 * 0.8 * time * time,
                lane: 0,
                lane_centre: 0.0,
                lon: None,
                vx: Some(20.0),
                ax: Some(0.0),
                vy: None,
                ay: None,
            };
            last = Some(t.push(&o));
            if i < 6 {
                assert!(!last.unwrap().warm, "frame {i}");
            }
        }
        let s = last.unwrap();
        assert!(s.warm);
        assert!((s.ay - 0.8).abs() < 1e-9, "{}", s.ay);
        // vy estimates the speed at the window centre: 0.8 · (1.9 − 0.15).
        assert!((s.vy - 0.8 * (1.9 - 0.15)).abs() < 1e-9, "{}", s.vy);
    }

    #[test]
    fn samples_from_seconds() {
        assert_eq!(slope_samples(0.6, 10.0), 7);
        assert_eq!(slope_samples(0.0, 10.0), 2);
        assert_eq!(slope_samples(0.6, 25.0), 16);
    }
}
