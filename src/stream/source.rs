//! Vehicle states as JSON lines (one object per line; blank lines are ignored).
//!
//! ```text
//! {"frame": 120, "vehicle": "31", "features": [dy, vx, ax, vy, ay]}
//! {"t": 12.0, "vehicle": 31, "lat": 1.9, "lane": 1, "lane_centre": 1.85, "vx": 30.2}
//! ```
//!
//! - time: `frame` (integer, the source's frame number) or `t` (seconds; the frame is
//!   `round(t × frame_rate)`), exactly one of them;
//! - `vehicle`: a string or a non-negative integer;
//! - then either `features`: the five features in the driver's frame, SI units, as in the
//!   windows CSV (`dy` m from the lane centre, left positive; `vx` m/s; `ax` m/s²; `vy` m/s,
//!   left positive; `ay` m/s²), taken as warm;
//! - or the raw fields of [`Observation`], SI units, driver's frame: `lat` (m, left positive),
//!   `lane` (index, 0 = leftmost), `lane_centre` (m, same axis as `lat`), and optionally `lon`
//!   (m along the road), `vx`, `ax`, `vy`, `ay`; missing derivatives are estimated causally as
//!   in extraction (`vx` needs `vx` or `lon`).
//!
//! Unknown keys are errors (they are usually misspellings). Every error names its line.

use serde::Deserialize;
use serde::de::{self, SeqAccess, Visitor};
use spikelane_datasets::N_FEATURES;
use spikelane_datasets::features::{FrameState, Observation};
use std::borrow::Cow;
use std::fmt;

/// The largest frame number a line may carry (2^31 − 1: 6.8 years at 10 Hz); the stream's
/// step and eviction arithmetic stays exact and free of overflow below it.
pub const MAX_FRAME: i64 = i32::MAX as i64;

/// One parsed line; the vehicle id borrows from the line where it can.
#[derive(Debug, Clone, PartialEq)]
pub struct JsonState<'a> {
    pub vehicle: VehicleId<'a>,
    pub frame: i64,
    pub input: StateInput,
}

/// A vehicle id as given: a string, or a non-negative integer kept as its decimal digits (the
/// same vehicle as the string of those digits).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum VehicleId<'a> {
    Text(Cow<'a, str>),
    Number { digits: [u8; 20], len: u8 },
}

impl VehicleId<'_> {
    /// The id as text.
    pub fn as_str(&self) -> &str {
        match self {
            VehicleId::Text(s) => s,
            VehicleId::Number { digits, len } => {
                std::str::from_utf8(&digits[..usize::from(*len)]).expect("decimal digits")
            }
        }
    }

    fn number(n: u64) -> Self {
        let mut buf = itoa::Buffer::new();
        let text = buf.format(n).as_bytes();
        let mut digits = [0; 20];
        digits[..text.len()].copy_from_slice(text);
        VehicleId::Number {
            digits,
            len: text.len() as u8,
        }
    }
}

impl<'de: 'a, 'a> Deserialize<'de> for VehicleId<'a> {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<'a>(std::marker::PhantomData<&'a ()>);
        impl<'de: 'a, 'a> Visitor<'de> for V<'a> {
            type Value = VehicleId<'a>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a string or a non-negative integer")
            }
            fn visit_borrowed_str<E>(self, s: &'de str) -> Result<Self::Value, E> {
                Ok(VehicleId::Text(Cow::Borrowed(s)))
            }
            fn visit_str<E>(self, s: &str) -> Result<Self::Value, E> {
                Ok(VehicleId::Text(Cow::Owned(s.to_string())))
            }
            fn visit_u64<E>(self, n: u64) -> Result<Self::Value, E> {
                Ok(VehicleId::number(n))
            }
        }
        d.deserialize_any(V(std::marker::PhantomData))
    }
}

/// The `features` array: its first five values and how many it had (no allocation).
struct Features {
    values: [f64; N_FEATURES],
    len: usize,
}

impl<'de> Deserialize<'de> for Features {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Features;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an array of numbers")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Features, A::Error> {
                let mut f = Features {
                    values: [0.0; N_FEATURES],
                    len: 0,
                };
                while let Some(v) = seq.next_element::<f64>()? {
                    if let Some(slot) = f.values.get_mut(f.len) {
                        *slot = v;
                    }
                    f.len += 1;
                }
                Ok(f)
            }
        }
        d.deserialize_seq(V)
    }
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
struct Line<'a> {
    frame: Option<i64>,
    t: Option<f64>,
    #[serde(borrow)]
    vehicle: VehicleId<'a>,
    features: Option<Features>,
    lat: Option<f64>,
    lane: Option<u16>,
    lane_centre: Option<f64>,
    lon: Option<f64>,
    vx: Option<f64>,
    ax: Option<f64>,
    vy: Option<f64>,
    ay: Option<f64>,
}

/// Parses line number `line` (1-based) of a stream at `frame_rate` Hz; `Ok(None)` for a blank
/// line.
pub fn parse_line(
    text: &str,
    line: u64,
    frame_rate: f64,
) -> Result<Option<JsonState<'_>>, LineError> {
    if text.trim().is_empty() {
        return Ok(None);
    }
    let err = |message: String| LineError { line, message };
    let l: Line = serde_json::from_str(text).map_err(|e| err(e.to_string()))?;
    let frame = match (l.frame, l.t) {
        (Some(f), None) if (0..=MAX_FRAME).contains(&f) => f,
        (Some(f), None) => {
            return Err(err(format!(
                "field `frame` is {f}, expected a frame from 0 to {MAX_FRAME}"
            )));
        }
        (None, Some(t)) if t.is_finite() && t >= 0.0 && t * frame_rate <= MAX_FRAME as f64 => {
            (t * frame_rate).round() as i64
        }
        (None, Some(t)) => {
            return Err(err(format!(
                "field `t` is {t}, expected seconds from 0 to {} (frame {MAX_FRAME} at {frame_rate} Hz)",
                MAX_FRAME as f64 / frame_rate
            )));
        }
        (Some(_), Some(_)) => return Err(err("give `frame` or `t`, not both".into())),
        (None, None) => return Err(err("missing field `frame` (or `t`)".into())),
    };
    let vehicle = l.vehicle;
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
        if f.len != N_FEATURES {
            return Err(err(format!(
                "`features` has {} values, expected {N_FEATURES} (dy, vx, ax, vy, ay)",
                f.len
            )));
        }
        let f = f.values;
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
            ("{not json", "line 7"),
        ];
        for (text, want) in cases {
            let e = parse_line(text, 7, 10.0).unwrap_err();
            assert_eq!(e.line, 7);
            assert!(e.to_string().contains(want), "{text}: {e}");
        }
    }
}
