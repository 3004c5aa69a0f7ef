//! Sampling a trajectory into labelled 12-step windows (DESIGN §2.2–2.3).
//!
//! Time is the recording clock `t = frame / rate`. Window steps lie at multiples of the step `s`
//! of that clock (the same grid for every vehicle, as a streaming predictor ticking every `s`
//! would see them); a window ends at every `stride`-th grid point whose 12 steps lie within the
//! trajectory's *warm* frames (all estimators filled, see [`crate::features`]). A state at time
//! `t` is the linear interpolation of the two frames around it (plain decimation when `s` is a
//! multiple of the frame period); `dy` is the interpolated lateral position minus the centre of the
//! lane of the nearer frame, so it is never averaged across a lane boundary. `end_frame` is the
//! newest frame the window uses (`⌈t_e × rate⌉`), the frame at which a streaming predictor could
//! emit it.
//!
//! Labels, with the window's last step at `t_e` and first at `t_0 = t_e − 11 s`:
//! - left/right: `t_e ∈ [t_s − H, t_c)` of a lane change (the one with the earliest `t_c` when
//!   several qualify);
//! - keep: no lane crossing (see [`crate::lanechange`]) within `[t_0 − M, t_e + M]`, `M` the
//!   margin; nothing is known beyond the trajectory's ends, and nothing there is assumed;
//! - otherwise the window is dropped (counted).
//!
//! A window with a feature that is not a finite `f32` is dropped too (counted apart).

use crate::features::FrameState;
use crate::lanechange::LaneEvents;
use crate::track::Trajectory;
use crate::{Label, N_FEATURES, Split, WINDOW_STEPS, Window};
use serde::{Deserialize, Serialize};

/// Parameters of sampling and labelling.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WindowParams {
    /// Time between steps (s). Default 0.1.
    pub step_s: f64,
    /// Intention horizon `H` (s). Default 3; 0 labels only windows ending within `[t_s, t_c)`.
    pub horizon_s: f64,
    /// Margin `M` around keep windows free of lane crossings (s). Default `H + 3`.
    pub margin_s: f64,
    /// A window ends at every `stride`-th step of the grid. Default 1.
    pub stride: usize,
}

impl Default for WindowParams {
    fn default() -> Self {
        WindowParams {
            step_s: 0.1,
            horizon_s: 3.0,
            margin_s: 6.0,
            stride: 1,
        }
    }
}

/// Counts of the windows considered.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct WindowStats {
    /// Grid points with 12 warm steps.
    pub candidates: u64,
    /// Dropped: neither within an intention interval nor clear of crossings by the margin.
    pub dropped_ambiguous: u64,
    /// Dropped: a feature is not a finite `f32` (a value of the file beyond ±3.4e38, or a
    /// speed estimated from such positions); such a window could not be read back from the
    /// windows CSV.
    #[serde(default)]
    pub dropped_non_finite: u64,
}

const EPS: f64 = 1e-9;

/// Frames per step, rounded to 1e-9 so that `0.1 × 25` is exactly 2.5.
fn frames_per_step(step_s: f64, rate: f64) -> f64 {
    (step_s * rate * 1e9).round() / 1e9
}

/// The grid of window steps on a recording's frame clock: step `k` lies at fractional frame
/// `p_k = k × fps`. Shared by the offline windows and the streaming predictor, so both sample
/// the same points the same way.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepGrid {
    /// Frames per step.
    pub fps: f64,
}

impl StepGrid {
    /// The grid of steps of `step_s` seconds at `frame_rate` Hz.
    pub fn new(step_s: f64, frame_rate: f64) -> StepGrid {
        StepGrid {
            fps: frames_per_step(step_s, frame_rate),
        }
    }

    /// The fractional frame `p_k` of step `k`.
    pub fn position(&self, k: i64) -> f64 {
        k as f64 * self.fps
    }

    /// The first step at or after `frame`.
    pub fn first_step_from(&self, frame: i64) -> i64 {
        (frame as f64 / self.fps - EPS).ceil() as i64
    }

    /// The last step at or before `frame`.
    pub fn last_step_to(&self, frame: i64) -> i64 {
        (frame as f64 / self.fps + EPS).floor() as i64
    }

    /// The newest frame step `k` needs: `⌈p_k⌉` (the window's `end_frame` when `k` ends it).
    pub fn needs_frame(&self, k: i64) -> i64 {
        (self.position(k) - EPS).ceil() as i64
    }

    /// `(f0, frac)`: step `k` lies `frac ∈ [0, 1)` of the way from frame `f0` to `f0 + 1`.
    pub fn split(&self, k: i64) -> (i64, f64) {
        let p = self.position(k);
        let f0 = (p + EPS).floor();
        (f0 as i64, (p - f0).max(0.0))
    }
}

/// The five features `frac` of the way from state `a` to the next frame's state `b`: linear
/// interpolation of every quantity, `dy` against the centre of the nearer frame's lane; `a`'s
/// features when `frac < 1e-9` or there is no `b`.
pub fn interpolate(a: &FrameState, b: Option<&FrameState>, frac: f64) -> [f32; N_FEATURES] {
    let Some(b) = b.filter(|_| frac >= EPS) else {
        return a.features().map(|v| v as f32);
    };
    let lerp = |x: f64, y: f64| x + frac * (y - x);
    let centre = if frac < 0.5 {
        a.lane_centre
    } else {
        b.lane_centre
    };
    [
        lerp(a.lat, b.lat) - centre,
        lerp(a.vx, b.vx),
        lerp(a.ax, b.ax),
        lerp(a.vy, b.vy),
        lerp(a.ay, b.ay),
    ]
    .map(|v| v as f32)
}

/// The state at step `k` of `grid` (inside the trajectory): the five features.
fn sample(traj: &Trajectory, grid: &StepGrid, k: i64) -> [f32; N_FEATURES] {
    let (f0, frac) = grid.split(k);
    let i0 = (f0 - traj.first_frame()) as usize;
    interpolate(&traj.frames[i0], traj.frames.get(i0 + 1), frac)
}

/// The label of a window spanning fractional frames `[p0, pe]`, or `None` if it is dropped.
fn label(
    events: &LaneEvents,
    p0: f64,
    pe: f64,
    horizon_frames: f64,
    margin_frames: f64,
) -> Option<Label> {
    let intention = events
        .changes
        .iter()
        .filter(|c| {
            pe >= c.start_frame as f64 - horizon_frames - EPS && pe < c.cross_frame as f64 - EPS
        })
        .min_by_key(|c| c.cross_frame);
    if let Some(c) = intention {
        return Some(c.direction);
    }
    let clear = events.crossings.iter().all(|&x| {
        let x = x as f64;
        x < p0 - margin_frames - EPS || x > pe + margin_frames + EPS
    });
    clear.then_some(Label::Keep)
}

/// The label of the window ending at step `k` of `grid` (a trajectory at `rate` frames/s with
/// lane events `events`), as [`windows`] gives it: `None` when that window is dropped as
/// ambiguous or is not on the stride. Used by streaming to score the updates the offline
/// windows hold.
pub fn label_at(
    events: &LaneEvents,
    grid: &StepGrid,
    k: i64,
    p: &WindowParams,
    rate: f64,
) -> Option<Label> {
    if k.rem_euclid(p.stride.max(1) as i64) != 0 {
        return None;
    }
    let span = (WINDOW_STEPS - 1) as i64;
    let (p0, pe) = ((k - span) as f64 * grid.fps, k as f64 * grid.fps);
    label(events, p0, pe, p.horizon_s * rate, p.margin_s * rate)
}

/// The labelled windows of one trajectory (split set to `Train`; the splitter assigns it).
pub fn windows(
    traj: &Trajectory,
    events: &LaneEvents,
    p: &WindowParams,
    stats: &mut WindowStats,
) -> Vec<Window> {
    let mut out = Vec::new();
    windows_into(traj, events, p, stats, &mut out);
    out
}

/// [`windows`], appended to `out`.
pub fn windows_into(
    traj: &Trajectory,
    events: &LaneEvents,
    p: &WindowParams,
    stats: &mut WindowStats,
    out: &mut Vec<Window>,
) {
    let Some(warm) = traj.frames.iter().position(|f| f.warm) else {
        return;
    };
    let grid = StepGrid::new(p.step_s, traj.frame_rate);
    let span = (WINDOW_STEPS - 1) as i64;
    let k_min = grid.first_step_from(traj.frames[warm].frame) + span;
    let k_max = grid.last_step_to(traj.last_frame());
    let stride = p.stride.max(1) as i64;
    for k in k_min..=k_max {
        if k.rem_euclid(stride) != 0 {
            continue;
        }
        stats.candidates += 1;
        let Some(label) = label_at(events, &grid, k, p, traj.frame_rate) else {
            stats.dropped_ambiguous += 1;
            continue;
        };
        let mut x = [[0f32; N_FEATURES]; WINDOW_STEPS];
        for (j, step) in x.iter_mut().enumerate() {
            *step = sample(traj, &grid, k - span + j as i64);
        }
        if !x.iter().flatten().all(|v| v.is_finite()) {
            stats.dropped_non_finite += 1;
            continue;
        }
        out.push(Window {
            split: Split::Train,
            source: traj.source.clone(),
            vehicle: traj.vehicle.clone(),
            end_frame: grid.needs_frame(k),
            label,
            x,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lanechange::{LaneChangeParams, detect};

    /// A trajectory at `rate` Hz from frame `first`: lat = 0.01·frame, lane 1 then lane 0 from
    /// frame `cross`, vy = 0.3 everywhere.
    fn traj(rate: f64, first: i64, n: usize, cross: i64) -> Trajectory {
        let frames = (0..n)
            .map(|i| {
                let frame = first + i as i64;
                let lane = if frame >= cross { 0 } else { 1 };
                FrameState {
                    frame,
                    lat: 0.01 * frame as f64,
                    lon: None,
                    lane,
                    lane_centre: if lane == 0 { 3.5 } else { 0.0 },
                    vx: frame as f64,
                    ax: 0.0,
                    vy: 0.3,
                    ay: 0.0,
                    warm: i >= 2,
                }
            })
            .collect();
        Trajectory {
            source: "s".into(),
            vehicle_id: 1,
            vehicle: "1".into(),
            frame_rate: rate,
            frames,
        }
    }

    #[test]
    fn decimation_at_ten_hz_and_interpolation_at_25_hz() {
        let t = traj(10.0, 0, 40, 1000);
        let mut s = WindowStats::default();
        let e = detect(&t, &LaneChangeParams::default());
        let w = windows(&t, &e, &WindowParams::default(), &mut s);
        // Warm from frame 2: ends at frames 13..=39.
        assert_eq!(w.len(), 27);
        assert_eq!(w[0].end_frame, 13);
        assert_eq!(w[0].x[0][1], 2.0);
        assert_eq!(w[0].x[11][1], 13.0);

        let t = traj(25.0, 0, 60, 1000);
        let w = windows(&t, &e, &WindowParams::default(), &mut s);
        // Steps every 2.5 frames; first window's first step at frame 2.5 (grid point 1).
        assert_eq!(w[0].x[0][1], 2.5);
        assert_eq!(w[0].x[11][1], 30.0);
        assert_eq!(w[0].end_frame, 30);
        assert_eq!(w[1].x[11][1], 32.5);
        assert_eq!(w[1].end_frame, 33);
        assert!((w[1].x[11][0] - 0.325).abs() < 1e-6);
    }

    #[test]
    fn dy_is_not_averaged_across_the_lane_boundary() {
        let t = traj(25.0, 0, 80, 40);
        let mut s = WindowStats::default();
        let w = windows(&t, &LaneEvents::default(), &WindowParams::default(), &mut s);
        // Step at frame 37.5: nearer frame 38 is lane 1 (centre 0) -> dy = 0.375;
        // step at 40: lane 0 -> 0.40 − 3.5.
        let win = w.iter().find(|w| w.end_frame == 40).unwrap();
        assert!((win.x[10][0] - 0.375).abs() < 1e-6);
        assert!((win.x[11][0] - (0.40 - 3.5)).abs() < 1e-6);
    }

    #[test]
    fn labels_follow_horizon_and_margin() {
        // Lane change at frame 100 (10 Hz), vy = 0.3 towards the left since the start:
        // t_s = 100 − 50 = 50, intention from 50 − 30 = 20.
        let t = traj(10.0, 0, 200, 100);
        let e = detect(&t, &LaneChangeParams::default());
        assert_eq!(e.changes[0].start_frame, 50);
        let mut s = WindowStats::default();
        let w = windows(&t, &e, &WindowParams::default(), &mut s);
        for win in &w {
            let end = win.end_frame;
            let expect = if (20..100).contains(&end) {
                Some(Label::Left)
            } else if end + 60 < 100 || end - 11 - 60 > 100 {
                Some(Label::Keep)
            } else {
                None
            };
            assert_eq!(Some(win.label), expect, "end {end}");
        }
        assert_eq!(w.iter().filter(|w| w.label == Label::Left).count(), 80);
        assert_eq!(
            w.iter().filter(|w| w.label == Label::Keep).count(),
            200 - 171 - 1 + 7
        );
        assert_eq!(s.candidates, 187);
        assert_eq!(s.dropped_ambiguous, 187 - w.len() as u64);
    }

    #[test]
    fn zero_horizon_labels_only_the_manoeuvre() {
        let t = traj(10.0, 0, 200, 100);
        let e = detect(&t, &LaneChangeParams::default());
        let p = WindowParams {
            horizon_s: 0.0,
            margin_s: 3.0,
            ..WindowParams::default()
        };
        let mut s = WindowStats::default();
        let w = windows(&t, &e, &p, &mut s);
        let left: Vec<i64> = w
            .iter()
            .filter(|w| w.label == Label::Left)
            .map(|w| w.end_frame)
            .collect();
        assert_eq!(left, (50..100).collect::<Vec<_>>());
        // Keep: no crossing within 3 s: last step before 70, or first step after 130.
        assert!(
            w.iter()
                .filter(|w| w.label == Label::Keep)
                .all(|w| w.end_frame < 70 || w.end_frame - 11 > 130)
        );
    }

    #[test]
    fn windows_with_features_beyond_f32_are_dropped_and_counted() {
        let mut t = traj(10.0, 0, 40, 1000);
        t.frames[20].vx = 1e39; // finite in f64, infinite as f32
        let mut s = WindowStats::default();
        let w = windows(&t, &LaneEvents::default(), &WindowParams::default(), &mut s);
        // Warm from frame 2: ends 13..=39 (27); the 12 ending at 20..=31 hold frame 20.
        assert_eq!(w.len(), 27 - 12);
        assert!(w.iter().all(|w| !(20..=31).contains(&w.end_frame)));
        assert_eq!((s.candidates, s.dropped_non_finite), (27, 12));
    }

    #[test]
    fn stride_keeps_every_kth_grid_point() {
        let t = traj(10.0, 0, 40, 1000);
        let e = LaneEvents::default();
        let p = WindowParams {
            stride: 5,
            ..WindowParams::default()
        };
        let mut s = WindowStats::default();
        let ends: Vec<i64> = windows(&t, &e, &p, &mut s)
            .iter()
            .map(|w| w.end_frame)
            .collect();
        assert_eq!(ends, vec![15, 20, 25, 30, 35]);
    }
}
