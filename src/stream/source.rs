//! Vehicle states as JSON lines (one object per line; blank lines are ignored).
//!
//! ```text
//! {"frame": 120, "vehicle": "31", "features": [dy, vx, ax, vy, ay]}
//! {"t": 12.0, "vehicle": 31, "lat": 1.9, "lane": 1, "lane_centre": 1.85, "vx": 30.2}
//! ```
//!
//! - time: `frame` (integer, the source's frame number, 0 to [`MAX_FRAME`]) or `t` (seconds
//!   from 0; the frame is `round(t × frame_rate)`, within the same range), exactly one of them;
//! - `vehicle`: a string or a non-negative integer;
//! - then either `features`: the five features in the driver's frame, SI units, as in the
//!   windows CSV (`dy` m from the lane centre, left positive; `vx` m/s; `ax` m/s²; `vy` m/s,
//!   left positive; `ay` m/s²), taken as warm;
//! - or the raw fields of [`Observation`], SI units, driver's frame: `lat` (m, left positive),
//!   `lane` (index, 0 = leftmost), `lane_centre` (m, same axis as `lat`), and optionally `lon`
//!   (m along the road), `vx`, `ax`, `vy`, `ay`; missing derivatives are estimated causally as
//!   in extraction (`vx` needs `vx` or `lon`).
//!
//! Unknown keys are errors (they are usually misspellings). Every error names its line, and
//! [`LineReader`] goes on after it: a line that is not UTF-8, not JSON, longer than
//! [`MAX_LINE_BYTES`] or out of range is one error, never the end of the stream. A line whose
//! frame lies more than [`MAX_JUMP_S`] ahead of the newest frame so far is refused as an
//! outlier (it would evict every vehicle), unless the next line ahead confirms the jump.

use serde::Deserialize;
use spikelane_datasets::N_FEATURES;
use spikelane_datasets::features::{FrameState, Observation};
use std::io::BufRead;

/// The largest frame number a line may carry (2^31 − 1: 6.8 years at 10 Hz); the stream's
/// step arithmetic stays exact below it.
pub const MAX_FRAME: i64 = i32::MAX as i64;
/// The longest line read (bytes); a longer line is an error and is skipped whole.
pub const MAX_LINE_BYTES: usize = 64 * 1024;
/// How far ahead of the newest frame so far a line may jump (s) unless a second line confirms.
pub const MAX_JUMP_S: f64 = 60.0;
/// The most model steps one frame may complete (a lower frame rate is refused).
pub const MAX_STEPS_PER_FRAME: f64 = 100.0;

/// One parsed line.
#[derive(Debug, Clone, PartialEq)]
pub struct JsonState {
    pub vehicle: String,
    pub frame: i64,
    pub input: StateInput,
}

/// What a line carries.
#[derive(Debug, Clone, PartialEq)]
pub enum StateInput {
    /// The five features, already computed.
    Features(FrameState),
    /// Raw positions and speeds, for the feature tracker.
    Raw(Observation),
}

/// A malformed line.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("line {line}: {message}")]
pub struct LineError {
    pub line: u64,
    pub message: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Line {
    frame: Option<i64>,
    t: Option<f64>,
    vehicle: serde_json::Value,
    features: Option<Vec<f64>>,
    lat: Option<f64>,
    lane: Option<u16>,
    lane_centre: Option<f64>,
    lon: Option<f64>,
    vx: Option<f64>,
    ax: Option<f64>,
    vy: Option<f64>,
    ay: Option<f64>,
}

/// Checks a stream's frame rate against the model's step: positive, and at most
/// [`MAX_STEPS_PER_FRAME`] steps per frame.
pub fn check_frame_rate(frame_rate: f64, step_s: f64) -> Result<(), String> {
    let lowest = 1.0 / (MAX_STEPS_PER_FRAME * step_s);
    if frame_rate.is_finite() && frame_rate >= lowest {
        Ok(())
    } else {
        Err(format!(
            "--frame-rate is {frame_rate}, expected at least {lowest} Hz (the model's step is \
             {step_s} s; one frame may complete at most {MAX_STEPS_PER_FRAME} steps)"
        ))
    }
}

/// The hint logged when a stream gave no update: what a vehicle needs first.
pub fn no_update_hint(step_s: f64) -> String {
    format!(
        "no update: a vehicle gives its first update once it has 12 model steps of warm states \
         ({:.1} s of its frames at the model's {step_s} s step; raw observations need the \
         differentiator's 0.6 s before they are warm)",
        12.0 * step_s
    )
}

/// Reads JSON lines one by one (see the module docs): each line is its own state or its own
/// error, and the reading goes on after an error.
pub struct LineReader<'a> {
    input: &'a mut dyn BufRead,
    frame_rate: f64,
    line: u64,
    buf: Vec<u8>,
    max_jump: i64,
    /// The newest frame accepted so far.
    newest: Option<i64>,
    /// The frame of the last line refused as a jump.
    jump: Option<i64>,
}

impl<'a> LineReader<'a> {
    /// Lines of `input` at `frame_rate` frames per second.
    pub fn new(input: &'a mut dyn BufRead, frame_rate: f64) -> LineReader<'a> {
        LineReader {
            input,
            frame_rate,
            line: 0,
            buf: Vec::new(),
            max_jump: (MAX_JUMP_S * frame_rate).ceil() as i64,
            newest: None,
            jump: None,
        }
    }

    /// The next state or the error of the next bad line; `None` at the end of the input.
    /// Only a failure to read the input is an `Err`.
    pub fn next_state(&mut self) -> std::io::Result<Option<Result<JsonState, LineError>>> {
        loop {
            let Some(too_long) = self.read_line()? else {
                return Ok(None);
            };
            let line = self.line;
            let err = |message: String| Some(Err(LineError { line, message }));
            if too_long {
                return Ok(err(format!("longer than {MAX_LINE_BYTES} bytes")));
            }
            let text = match std::str::from_utf8(&self.buf) {
                Ok(t) => t,
                Err(e) => {
                    let at = e.valid_up_to();
                    let byte = self.buf[at];
                    return Ok(err(format!(
                        "not UTF-8 (byte 0x{byte:02x} at column {})",
                        at + 1
                    )));
                }
            };
            match parse_line(text, line, self.frame_rate) {
                Ok(None) => continue,
                Ok(Some(state)) => return Ok(Some(self.check_jump(state))),
                Err(e) => return Ok(Some(Err(e))),
            }
        }
    }

    /// Refuses a frame more than `max_jump` ahead of the newest one, unless it confirms the
    /// last refused jump (the stream really moved on).
    fn check_jump(&mut self, state: JsonState) -> Result<JsonState, LineError> {
        let f = state.frame;
        let ahead = self.newest.map_or(0, |n| f - n);
        let confirms = self.jump.is_some_and(|j| (f - j).abs() <= self.max_jump);
        if ahead > self.max_jump && !confirms {
            self.jump = Some(f);
            return Err(LineError {
                line: self.line,
                message: format!(
                    "frame {f} is {:.1} s ahead of the newest frame {} (more than {MAX_JUMP_S} \
                     s): skipped as an outlier (a next line near it confirms the jump)",
                    ahead as f64 / self.frame_rate,
                    self.newest.unwrap_or_default()
                ),
            });
        }
        self.jump = None;
        self.newest = Some(self.newest.map_or(f, |n| n.max(f)));
        Ok(state)
    }

    /// Reads the next line into `buf` (at most [`MAX_LINE_BYTES`], the rest skipped); whether
    /// it was longer, or `None` at the end of the input.
    fn read_line(&mut self) -> std::io::Result<Option<bool>> {
        self.buf.clear();
        let (mut any, mut too_long) = (false, false);
        loop {
            let chunk = match self.input.fill_buf() {
                Ok(c) => c,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(e),
            };
            if chunk.is_empty() {
                break;
            }
            any = true;
            let end = chunk.iter().position(|&b| b == b'\n');
            let part = &chunk[..end.unwrap_or(chunk.len())];
            let room = MAX_LINE_BYTES.saturating_sub(self.buf.len());
            too_long |= part.len() > room;
            self.buf.extend_from_slice(&part[..part.len().min(room)]);
            let used = end.map_or(chunk.len(), |i| i + 1);
            self.input.consume(used);
            if end.is_some() {
                break;
            }
        }
        if any {
            self.line += 1;
        }
        Ok(any.then_some(too_long))
    }
}

/// Parses line number `line` (1-based) of a stream at `frame_rate` Hz; `Ok(None)` for a blank
/// line.
pub fn parse_line(text: &str, line: u64, frame_rate: f64) -> Result<Option<JsonState>, LineError> {
    if text.trim().is_empty() {
        return Ok(None);
    }
    let err = |message: String| LineError { line, message };
    let l: Line = serde_json::from_str(text).map_err(|e| {
        // serde_json's own position is within the line: keep its column only.
        let message = e.to_string();
        let message = message
            .rsplit_once(" at line ")
            .map_or(&*message, |(m, _)| m);
        err(format!("column {}: {message}", e.column()))
    })?;
    let max_t = MAX_FRAME as f64 / frame_rate;
    let frame = match (l.frame, l.t) {
        (Some(f), None) if (0..=MAX_FRAME).contains(&f) => f,
        (Some(f), None) => {
            return Err(err(format!(
                "field `frame` is {f}, expected a frame from 0 to {MAX_FRAME}"
            )));
        }
        (None, Some(t)) if (0.0..=max_t).contains(&t) => (t * frame_rate).round() as i64,
        (None, Some(t)) => {
            return Err(err(format!(
                "field `t` is {t}, expected seconds from 0 to {max_t:.0} (frame {MAX_FRAME} at \
                 {frame_rate} Hz)"
            )));
        }
        (Some(_), Some(_)) => return Err(err("give `frame` or `t`, not both".into())),
        (None, None) => return Err(err("missing field `frame` (or `t`)".into())),
    };
    let vehicle = match l.vehicle {
        serde_json::Value::String(s) => s,
        serde_json::Value::Number(n) if n.is_u64() => n.to_string(),
        v => {
            return Err(err(format!(
                "field `vehicle` is {v}, expected a string or a non-negative integer"
            )));
        }
    };
    let finite = |name: &str, v: Option<f64>| match v {
        Some(x) if !x.is_finite() => Err(err(format!("field `{name}` is {x}, not finite"))),
        _ => Ok(v),
    };
    let raw = [
        ("lat", l.lat),
        ("lane_centre", l.lane_centre),
        ("lon", l.lon),
        ("vx", l.vx),
        ("ax", l.ax),
        ("vy", l.vy),
        ("ay", l.ay),
    ];
    for (name, v) in raw {
        finite(name, v)?;
    }
    let input = if let Some(f) = l.features {
        if let Some((name, _)) = raw.iter().find(|(_, v)| v.is_some()) {
            return Err(err(format!("`features` and `{name}` cannot be mixed")));
        }
        if f.len() != N_FEATURES {
            return Err(err(format!(
                "`features` has {} values, expected {N_FEATURES} (dy, vx, ax, vy, ay)",
                f.len()
            )));
        }
        if let Some(i) = f.iter().position(|v| !v.is_finite()) {
            return Err(err(format!("features[{i}] is not finite")));
        }
        StateInput::Features(FrameState {
            frame,
            lat: f[0],
            lane: 0,
            lane_centre: 0.0,
            vx: f[1],
            ax: f[2],
            vy: f[3],
            ay: f[4],
            warm: true,
        })
    } else {
        let need = |name: &str| err(format!("missing field `{name}` (or give `features`)"));
        let lat = l.lat.ok_or_else(|| need("lat"))?;
        let lane = l.lane.ok_or_else(|| need("lane"))?;
        let lane_centre = l.lane_centre.ok_or_else(|| need("lane_centre"))?;
        if l.vx.is_none() && l.lon.is_none() {
            return Err(need("vx` (or `lon"));
        }
        StateInput::Raw(Observation {
            frame,
            lat,
            lane,
            lane_centre,
            lon: l.lon,
            vx: l.vx,
            ax: l.ax,
            vy: l.vy,
            ay: l.ay,
        })
    };
    Ok(Some(JsonState {
        vehicle,
        frame,
        input,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_forms_parse() {
        let a = parse_line(
            r#"{"frame": 5, "vehicle": "a", "features": [0.1, 30, 0, 0.2, 0]}"#,
            1,
            10.0,
        )
        .unwrap()
        .unwrap();
        assert_eq!(a.frame, 5);
        assert!(matches!(a.input, StateInput::Features(s) if s.dy() == 0.1 && s.vy == 0.2));
        let b = parse_line(
            r#"{"t": 1.2, "vehicle": 31, "lat": 1.9, "lane": 1, "lane_centre": 1.85, "vx": 30.2}"#,
            2,
            10.0,
        )
        .unwrap()
        .unwrap();
        assert_eq!((b.vehicle.as_str(), b.frame), ("31", 12));
        assert!(matches!(b.input, StateInput::Raw(o) if o.lane == 1 && o.vy.is_none()));
        assert_eq!(parse_line("  ", 3, 10.0), Ok(None));
    }

    #[test]
    fn errors_name_the_line_and_field() {
        let cases = [
            (
                r#"{"frame": 1, "vehicle": "a", "features": [1, 2, 3]}"#,
                "has 3 values",
            ),
            (
                r#"{"vehicle": "a", "features": [1, 2, 3, 4, 5]}"#,
                "missing field `frame`",
            ),
            (
                r#"{"frame": 1, "t": 0.1, "vehicle": "a", "features": [1, 2, 3, 4, 5]}"#,
                "not both",
            ),
            (
                r#"{"frame": 1, "vehicle": "a", "lat": 1.0, "lane": 0, "vx": 3}"#,
                "lane_centre",
            ),
            (
                r#"{"frame": 1, "vehicle": "a", "speed": 3}"#,
                "unknown field `speed`",
            ),
            (
                r#"{"frame": 1, "vehicle": "a", "features": [1, 2, 3, 4, 5], "vy": 1}"#,
                "mixed",
            ),
            ("{not json", "line 7: column 2: key must be a string"),
            (
                r#"{"frame": 1, "vehicle": -3, "features": [1, 2, 3, 4, 5]}"#,
                "field `vehicle` is -3, expected a string or a non-negative integer",
            ),
            (
                r#"{"frame": 1, "vehicle": [1], "features": [1, 2, 3, 4, 5]}"#,
                "field `vehicle` is [1], expected",
            ),
            (
                r#"{"frame": 1, "features": [1, 2, 3, 4, 5]}"#,
                "missing field `vehicle`",
            ),
            (
                r#"{"frame": 9223372036854775807, "vehicle": 1, "features": [0,30,0,0,0]}"#,
                "field `frame` is 9223372036854775807, expected a frame from 0 to 2147483647",
            ),
            (
                r#"{"frame": -1, "vehicle": 1, "features": [0,30,0,0,0]}"#,
                "field `frame` is -1",
            ),
            (
                r#"{"t": 1e18, "vehicle": 1, "features": [0,30,0,0,0]}"#,
                "field `t` is 1000000000000000000, expected seconds from 0 to 214748365 (frame \
                 2147483647 at 10 Hz)",
            ),
            (
                r#"{"t": -0.5, "vehicle": 1, "features": [0,30,0,0,0]}"#,
                "field `t` is -0.5",
            ),
        ];
        for (text, want) in cases {
            let e = parse_line(text, 7, 10.0).unwrap_err();
            assert_eq!(e.line, 7);
            assert!(e.to_string().contains(want), "{text}: {e}");
        }
    }

    fn read_all(input: &[u8]) -> Vec<Result<i64, String>> {
        let mut bytes = input;
        let mut reader = LineReader::new(&mut bytes, 10.0);
        let mut out = Vec::new();
        while let Some(line) = reader.next_state().unwrap() {
            out.push(line.map(|s| s.frame).map_err(|e| e.to_string()));
        }
        out
    }

    fn line(frame: i64) -> String {
        format!("{{\"frame\": {frame}, \"vehicle\": 1, \"features\": [0, 30, 0, 0, 0]}}\n")
    }

    #[test]
    fn bad_bytes_long_lines_and_blank_lines_are_one_line_each() {
        let mut input = line(1).into_bytes();
        input.extend_from_slice(b"{\"frame\": 2, \"vehicle\": \"\xff\"}\n\n  \n");
        input.extend_from_slice(&vec![b'x'; 3 * MAX_LINE_BYTES]);
        input.push(b'\n');
        input.extend_from_slice(line(3).as_bytes());
        input.extend_from_slice(line(4).trim_end().as_bytes()); // no final newline
        let got = read_all(&input);
        assert_eq!(
            got,
            [
                Ok(1),
                Err("line 2: not UTF-8 (byte 0xff at column 26)".into()),
                Err(format!("line 5: longer than {MAX_LINE_BYTES} bytes")),
                Ok(3),
                Ok(4),
            ]
        );
    }

    #[test]
    fn one_outlier_frame_is_refused_and_a_confirmed_jump_accepted() {
        // At 10 Hz a jump of more than 60 s is 600 frames.
        let frames = [100, 101, MAX_FRAME, 102, 700, 702, 5000, 5001, 5002];
        let input: String = frames.iter().map(|&f| line(f)).collect();
        let got = read_all(input.as_bytes());
        let ok: Vec<i64> = got.iter().filter_map(|r| r.clone().ok()).collect();
        assert_eq!(ok, [100, 101, 102, 700, 702, 5001, 5002]);
        let refused: Vec<&String> = got.iter().filter_map(|r| r.as_ref().err()).collect();
        assert_eq!(refused.len(), 2);
        assert!(
            refused[0].starts_with(
                "line 3: frame 2147483647 is 214748354.6 s ahead of the newest frame 101"
            ),
            "{}",
            refused[0]
        );
        assert!(refused[1].starts_with("line 7: frame 5000 is 429.8 s ahead"));
    }

    #[test]
    fn frame_rates_that_need_too_many_steps_per_frame_are_refused() {
        assert!(check_frame_rate(10.0, 0.1).is_ok());
        assert!(check_frame_rate(0.1, 0.1).is_ok());
        let e = check_frame_rate(1e-9, 0.1).unwrap_err();
        assert!(
            e.starts_with("--frame-rate is 0.000000001, expected at least 0.1 Hz"),
            "{e}"
        );
        assert!(check_frame_rate(f64::NAN, 0.1).is_err());
        assert!(check_frame_rate(f64::INFINITY, 0.1).is_err());
    }
}
