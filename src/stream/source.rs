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
//! Every number is a finite value of magnitude at most 10^6 (SI units,
//! [`MAX_ABS_KINEMATIC`]); unknown keys are errors (they are usually misspellings). Every error
//! names its line.

use serde::Deserialize;
use serde::de::{self, SeqAccess, Visitor};
use spikelane_datasets::N_FEATURES;
use spikelane_datasets::features::{FrameState, Observation};
use spikelane_datasets::limits::MAX_ABS_KINEMATIC;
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

/// A scanner for well-formed lines of the schema's keys, values in their plain forms: numbers,
/// strings without escapes, the `features` array of numbers. Anything else (other keys,
/// duplicates, `null`, escapes, bad JSON) is `None`, and serde parses the line, with its errors.
mod fast {
    use super::{Features, Line, VehicleId};
    use std::borrow::Cow;

    pub(super) fn line(b: &[u8]) -> Option<Line<'_>> {
        let mut s = Scan { b, i: 0 };
        let mut l = Line {
            frame: None,
            t: None,
            vehicle: VehicleId::Text(Cow::Borrowed("")),
            features: None,
            lat: None,
            lane: None,
            lane_centre: None,
            lon: None,
            vx: None,
            ax: None,
            vy: None,
            ay: None,
        };
        let mut vehicle = false;
        s.byte(b'{')?;
        loop {
            let key = s.string()?;
            s.byte(b':')?;
            let fresh = match key {
                b"frame" => l.frame.replace(s.integer()?).is_none(),
                b"t" => l.t.replace(s.number()?).is_none(),
                b"vehicle" => {
                    l.vehicle = if s.peek()? == b'"' {
                        VehicleId::Text(Cow::Borrowed(std::str::from_utf8(s.string()?).ok()?))
                    } else {
                        VehicleId::number(u64::try_from(s.integer()?).ok()?)
                    };
                    !std::mem::replace(&mut vehicle, true)
                }
                b"features" => l.features.replace(s.features()?).is_none(),
                b"lane" => l.lane.replace(u16::try_from(s.integer()?).ok()?).is_none(),
                _ => {
                    let slot = match key {
                        b"lat" => &mut l.lat,
                        b"lane_centre" => &mut l.lane_centre,
                        b"lon" => &mut l.lon,
                        b"vx" => &mut l.vx,
                        b"ax" => &mut l.ax,
                        b"vy" => &mut l.vy,
                        b"ay" => &mut l.ay,
                        _ => return None,
                    };
                    slot.replace(s.number()?).is_none()
                }
            };
            if !fresh {
                return None;
            }
            match s.next()? {
                b',' => continue,
                b'}' => break,
                _ => return None,
            }
        }
        s.ws();
        (vehicle && s.i == b.len()).then_some(l)
    }

    struct Scan<'a> {
        b: &'a [u8],
        i: usize,
    }

    /// A scanned number.
    struct Number<'a> {
        text: &'a [u8],
        /// No fraction and no exponent.
        integer: bool,
        /// `(negative, digits, exp10)` when the value is `digits × 10^exp10` exactly, with
        /// `digits < 2^53` and `-15 ≤ exp10 ≤ 0`.
        short: Option<(bool, u64, i32)>,
    }

    /// `10^k`, exact in f64.
    const POW10: [f64; 16] = [
        1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
    ];

    impl<'a> Scan<'a> {
        fn ws(&mut self) {
            while self
                .b
                .get(self.i)
                .is_some_and(|c| matches!(c, b' ' | b'\t' | b'\r' | b'\n'))
            {
                self.i += 1;
            }
        }

        fn peek(&mut self) -> Option<u8> {
            self.ws();
            self.b.get(self.i).copied()
        }

        fn next(&mut self) -> Option<u8> {
            let c = self.peek()?;
            self.i += 1;
            Some(c)
        }

        fn byte(&mut self, want: u8) -> Option<()> {
            (self.next()? == want).then_some(())
        }

        /// A string without escapes or control characters.
        fn string(&mut self) -> Option<&'a [u8]> {
            self.byte(b'"')?;
            let rest = &self.b[self.i..];
            let end = rest
                .iter()
                .position(|&c| c == b'"' || c == b'\\' || c < 0x20)?;
            (rest[end] == b'"').then(|| {
                self.i += end + 1;
                &rest[..end]
            })
        }

        /// A JSON number (the grammar checked): its text and, when it is short, its value as
        /// `±digits × 10^exp10` with at most 15 digits (so `digits < 2^53`).
        fn token(&mut self) -> Option<Number<'a>> {
            self.ws();
            let b = self.b;
            let start = self.i;
            let negative = b.get(start) == Some(&b'-');
            let mut i = start + usize::from(negative);
            let mut digits = 0u64;
            // The digits from `i` on, appended to `digits` (wrapping: only short ones are used).
            let mut run = |i: &mut usize| {
                let from = *i;
                while let Some(d) = b.get(*i).map(|c| c.wrapping_sub(b'0')).filter(|&d| d < 10) {
                    digits = digits.wrapping_mul(10).wrapping_add(u64::from(d));
                    *i += 1;
                }
                *i - from
            };
            let int = i;
            let int_len = run(&mut i);
            if int_len == 0 || (int_len > 1 && b[int] == b'0') {
                return None;
            }
            let fraction = b.get(i) == Some(&b'.');
            let mut frac_len = 0;
            if fraction {
                i += 1;
                frac_len = run(&mut i);
                if frac_len == 0 {
                    return None;
                }
            }
            let exponent = matches!(b.get(i), Some(b'e' | b'E'));
            if exponent {
                i += 1;
                i += usize::from(matches!(b.get(i), Some(b'+' | b'-')));
                let from = i;
                while b.get(i).is_some_and(u8::is_ascii_digit) {
                    i += 1;
                }
                if i == from {
                    return None;
                }
            }
            self.i = i;
            let short = !exponent && int_len + frac_len <= 15;
            Some(Number {
                text: &b[start..i],
                integer: !fraction && !exponent,
                short: short.then_some((negative, digits, -(frac_len as i32))),
            })
        }

        /// A finite number (correctly rounded: exact `digits / 10^k`, else the standard parse).
        fn number(&mut self) -> Option<f64> {
            let n = self.token()?;
            if let Some((negative, digits, exp10)) = n.short {
                // Both exact in f64 (digits < 2^53, 10^k ≤ 10^15): one rounding, the correct one.
                let v = digits as f64 / POW10[(-exp10) as usize];
                return Some(if negative { -v } else { v });
            }
            let text = std::str::from_utf8(n.text).ok()?;
            text.parse().ok().filter(|v: &f64| v.is_finite())
        }

        /// An integer (no fraction, no exponent; serde reads `-0` as a float).
        fn integer(&mut self) -> Option<i64> {
            let n = self.token()?;
            if !n.integer || n.text == b"-0" {
                return None;
            }
            match n.short {
                Some((negative, digits, _)) => {
                    let v = digits as i64;
                    Some(if negative { -v } else { v })
                }
                None => std::str::from_utf8(n.text).ok()?.parse().ok(),
            }
        }

        fn features(&mut self) -> Option<Features> {
            self.byte(b'[')?;
            let mut f = Features {
                values: [0.0; super::N_FEATURES],
                len: 0,
            };
            if self.peek()? == b']' {
                self.i += 1;
                return Some(f);
            }
            loop {
                let v = self.number()?;
                if let Some(slot) = f.values.get_mut(f.len) {
                    *slot = v;
                }
                f.len += 1;
                match self.next()? {
                    b',' => continue,
                    b']' => return Some(f),
                    _ => return None,
                }
            }
        }
    }
}

/// Parses line number `line` (1-based) of a stream at `frame_rate` Hz; `Ok(None)` for a blank
/// line.
pub fn parse_line(
    text: &str,
    line: u64,
    frame_rate: f64,
) -> Result<Option<JsonState<'_>>, LineError> {
    parse_bytes(text.as_bytes(), line, frame_rate)
}

/// [`parse_line`] of a line's bytes (an error if they are not UTF-8).
pub fn parse_bytes(
    bytes: &[u8],
    line: u64,
    frame_rate: f64,
) -> Result<Option<JsonState<'_>>, LineError> {
    let err = |message: String| LineError { line, message };
    let l: Line = match fast::line(bytes) {
        Some(l) => l,
        None => {
            let text = std::str::from_utf8(bytes).map_err(|e| {
                err(format!(
                    "not UTF-8 (byte {} is invalid)",
                    e.valid_up_to() + 1
                ))
            })?;
            if text.trim().is_empty() {
                return Ok(None);
            }
            serde_json::from_str(text).map_err(|e| err(e.to_string()))?
        }
    };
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
    let bounded = |name: &str, v: Option<f64>| match v {
        Some(x) if !(-MAX_ABS_KINEMATIC..=MAX_ABS_KINEMATIC).contains(&x) => Err(err(format!(
            "field `{name}` is {x:e}, expected a number of magnitude at most {MAX_ABS_KINEMATIC:e} (SI units)"
        ))),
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
        bounded(name, v)?;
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
        if let Some(i) = f
            .iter()
            .position(|v| !(-MAX_ABS_KINEMATIC..=MAX_ABS_KINEMATIC).contains(v))
        {
            return Err(err(format!(
                "features[{i}] is {:e}, expected a number of magnitude at most {MAX_ABS_KINEMATIC:e} (SI units)",
                f[i]
            )));
        }
        StateInput::Features(FrameState {
            frame,
            lat: f[0],
            lon: None,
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
    fn the_scanner_reads_what_serde_reads_or_leaves_it_to_serde() {
        let lines = [
            r#"{"frame": 5, "vehicle": "a", "features": [0.1, 30, -1e-3, 2E2, 0]}"#,
            r#" { "t":1.25 ,"vehicle":31,"lat":1.9,"lane":1,"lane_centre":1.85,"vx":30.2 } "#,
            r#"{"frame":0,"vehicle":"é","lon":-12.5,"ax":0,"vy":0.1,"ay":-0.2,"lat":0,"lane":0,"lane_centre":0}"#,
            r#"{"frame": 5, "vehicle": "a", "features": []}"#,
            r#"{"frame": 5, "vehicle": "a", "features": [1, 2, 3, 4, 5, 6, 7]}"#,
        ];
        for text in lines {
            let fast = fast::line(text.as_bytes()).expect(text);
            let serde: Line = serde_json::from_str(text).unwrap();
            assert_eq!(fast.frame, serde.frame, "{text}");
            assert_eq!(fast.t.map(f64::to_bits), serde.t.map(f64::to_bits));
            assert_eq!(fast.vehicle, serde.vehicle);
            let feats = |f: &Option<Features>| f.as_ref().map(|f| (f.values, f.len));
            assert_eq!(feats(&fast.features), feats(&serde.features));
            let raw = |l: &Line| [l.lat, l.lane_centre, l.lon, l.vx, l.ax, l.vy, l.ay];
            assert_eq!(raw(&fast), raw(&serde));
            assert_eq!(fast.lane, serde.lane);
        }
        // Numbers are correctly rounded: the standard parser's value, bit for bit.
        for text in [
            "0.1",
            "-2.675",
            "30.2",
            "0.000123",
            "123456789.987654321",
            "1e-7",
            "7",
            "-0.0",
            "0.123456789012345",
            "-0.000000000000001",
            "999999999999999",
            "1234567890.123456",
            "9007199254740993",
        ] {
            let line = format!(r#"{{"frame": 1, "vehicle": 1, "t": {text}}}"#);
            let t = fast::line(line.as_bytes()).unwrap().t.unwrap();
            assert_eq!(
                t.to_bits(),
                text.parse::<f64>().unwrap().to_bits(),
                "{text}"
            );
        }
        // Left to serde: escapes, null, unknown or repeated keys, bad numbers and JSON.
        for text in [
            r#"{"frame": 5, "vehicle": "a\u0062"}"#,
            r#"{"frame": 5, "vehicle": "a", "vx": null}"#,
            r#"{"frame": 5, "vehicle": "a", "speed": 3}"#,
            r#"{"frame": 5, "frame": 6, "vehicle": "a"}"#,
            r#"{"frame": 5.0, "vehicle": "a"}"#,
            r#"{"frame": 05, "vehicle": "a"}"#,
            r#"{"frame": -0, "vehicle": "a"}"#,
            r#"{"frame": 5, "vehicle": -3}"#,
            r#"{"frame": 5, "vehicle": "a", "vx": 1e999}"#,
            r#"{"frame": 5, "vehicle": "a"} x"#,
            r#"{"frame": 5}"#,
            r#"{"frame": 5, "vehicle": "a",}"#,
        ] {
            assert!(fast::line(text.as_bytes()).is_none(), "{text}");
        }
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
            // Finite in f64 but infinite in f32 (the engine's precision): found by the fuzzer.
            (
                r#"{"frame": 1, "vehicle": "a", "features": [0, 30, 1e39, 0, 0]}"#,
                "features[2] is 1e39, expected a number of magnitude at most 1e6",
            ),
            (
                r#"{"frame": 1, "vehicle": "a", "lat": 1e300, "lane": 0, "lane_centre": 0, "vx": 3}"#,
                "field `lat` is 1e300, expected a number of magnitude at most 1e6",
            ),
        ];
        for (text, want) in cases {
            let e = parse_line(text, 7, 10.0).unwrap_err();
            assert_eq!(e.line, 7);
            assert!(e.to_string().contains(want), "{text}: {e}");
        }
    }
}
