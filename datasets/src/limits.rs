//! The ranges every reader accepts for frame numbers, times and frame rates: one definition for
//! the highD and NGSIM readers and for any other source of frames (a streaming input, say), so
//! that a value refused by one is refused by all, with the same words.
//!
//! - Frame numbers: integers of magnitude at most [`MAX_FRAME`] (10^9: more than three years at
//!   10 Hz, eleven days at 1,000 Hz; highD and NGSIM frames stay below 10^6).
//! - Frame rates: [`MIN_FRAME_RATE`] to [`MAX_FRAME_RATE`] Hz (highD 25, NGSIM 10). Below 1 Hz a
//!   0.1 s window step would sample ten or more interpolated steps per frame.
//! - Times: `t` seconds is frame `round(t × rate)` ([`frame_at_time`]), so the range of times is
//!   `±MAX_FRAME / rate` seconds.

/// Largest magnitude of a kinematic value a streamed state may carry (positions in m, speeds in
/// m/s, accelerations in m/s²): far beyond any road, and small enough that every difference,
/// slope and feature computed from such values stays finite in f32 (whose largest is 3.4e38).
pub const MAX_ABS_KINEMATIC: f64 = 1e6;

/// Largest magnitude of a frame number.
pub const MAX_FRAME: i64 = 1_000_000_000;

/// What a frame number must be, as error messages say it.
pub const FRAME_RANGE_TEXT: &str =
    "expected an integer frame number of magnitude at most 1000000000 (10^9)";

/// Lowest frame rate accepted (Hz).
pub const MIN_FRAME_RATE: f64 = 1.0;

/// Highest frame rate accepted (Hz).
pub const MAX_FRAME_RATE: f64 = 1000.0;

/// What a frame rate must be, as error messages say it.
pub const FRAME_RATE_TEXT: &str = "expected a frame rate from 1 to 1000 Hz";

/// True if `frame` lies within `±MAX_FRAME`.
pub fn frame_in_range(frame: i64) -> bool {
    (-MAX_FRAME..=MAX_FRAME).contains(&frame)
}

/// True if `rate` is a frame rate in `[MIN_FRAME_RATE, MAX_FRAME_RATE]` Hz.
pub fn frame_rate_in_range(rate: f64) -> bool {
    (MIN_FRAME_RATE..=MAX_FRAME_RATE).contains(&rate)
}

/// The frame of time `t_s` seconds at `frame_rate` Hz, `round(t × rate)`, or `None` when `t_s`
/// is not finite or the frame lies outside `±MAX_FRAME`.
pub fn frame_at_time(t_s: f64, frame_rate: f64) -> Option<i64> {
    let f = (t_s * frame_rate).round();
    (f.is_finite() && f.abs() <= MAX_FRAME as f64).then_some(f as i64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges() {
        assert!(frame_in_range(MAX_FRAME) && frame_in_range(-MAX_FRAME));
        assert!(!frame_in_range(MAX_FRAME + 1) && !frame_in_range(i64::MIN));
        assert_eq!(frame_at_time(1.2, 10.0), Some(12));
        assert_eq!(frame_at_time(1e18, 10.0), None);
        assert_eq!(frame_at_time(f64::NAN, 10.0), None);
        assert_eq!(frame_at_time(1e8, 10.0), Some(MAX_FRAME));
        assert_eq!(frame_at_time(1e8 + 0.1, 10.0), None);
        assert!(frame_rate_in_range(25.0) && frame_rate_in_range(1.0));
        assert!(!frame_rate_in_range(0.5) && !frame_rate_in_range(f64::NAN));
    }
}
