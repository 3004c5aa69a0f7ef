//! The windows every model consumes, and their CSV form (DESIGN §2.4).
//!
//! A window is [`WINDOW_STEPS`] consecutive steps of the [`N_FEATURES`] features
//! `dy, vx, ax, vy, ay` (SI units, driver's frame, positive = left; raw, before normalisation).
//! The CSV header is `split,source,vehicle,end_frame,label,dy_0,vx_0,ax_0,vy_0,ay_0,...,ay_11`.

use crate::DataError;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::io::Write;
use std::path::Path;
use std::str::FromStr;

/// Steps per window (the paper's 12).
pub const WINDOW_STEPS: usize = 12;
/// Features per step.
pub const N_FEATURES: usize = 5;
/// Feature names in column order: lateral offset from lane centre (m), longitudinal speed (m/s),
/// longitudinal acceleration (m/s²), lateral speed (m/s), lateral acceleration (m/s²).
pub const FEATURE_NAMES: [&str; N_FEATURES] = ["dy", "vx", "ax", "vy", "ay"];
/// Number of classes.
pub const N_CLASSES: usize = 3;

/// Lane-change intention: 0 = keep, 1 = left, 2 = right.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[repr(u8)]
pub enum Label {
    Keep = 0,
    Left = 1,
    Right = 2,
}

impl Label {
    /// All labels in index order.
    pub const ALL: [Label; N_CLASSES] = [Label::Keep, Label::Left, Label::Right];
    /// Human-readable names in index order.
    pub const NAMES: [&'static str; N_CLASSES] = ["keep", "left", "right"];

    /// The class index (0, 1, 2).
    pub fn index(self) -> usize {
        self as usize
    }

    /// The label of class index `i`, if `i < 3`.
    pub fn from_index(i: usize) -> Option<Label> {
        Label::ALL.get(i).copied()
    }

    /// The label's name (`keep`, `left`, `right`).
    pub fn name(self) -> &'static str {
        Label::NAMES[self.index()]
    }
}

/// Which part of the data a window belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Split {
    Train,
    Val,
    Test,
}

impl Split {
    /// All splits in order.
    pub const ALL: [Split; 3] = [Split::Train, Split::Val, Split::Test];

    /// The split's name as written in the CSV (`train`, `val`, `test`).
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Val => "val",
            Split::Test => "test",
        }
    }
}

impl fmt::Display for Split {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Split {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "train" => Ok(Split::Train),
            "val" => Ok(Split::Val),
            "test" => Ok(Split::Test),
            _ => Err("expected train, val or test".into()),
        }
    }
}

/// One labelled 12-step window of one trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct Window {
    pub split: Split,
    /// The recording it comes from (highD recording id, NGSIM file stem, ...).
    pub source: String,
    /// The trajectory within `source` (unique within it: NGSIM's reused Vehicle_IDs get a suffix).
    pub vehicle: String,
    /// The frame (in the recording's own numbering) of the window's last step.
    pub end_frame: i64,
    pub label: Label,
    /// `x[t][f]`: feature `f` (see [`FEATURE_NAMES`]) at step `t`, oldest first.
    pub x: [[f32; N_FEATURES]; WINDOW_STEPS],
}

/// The exact CSV header of DESIGN §2.4.
pub fn csv_header() -> Vec<String> {
    let mut h: Vec<String> = ["split", "source", "vehicle", "end_frame", "label"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    for t in 0..WINDOW_STEPS {
        for name in FEATURE_NAMES {
            h.push(format!("{name}_{t}"));
        }
    }
    h
}

const META_COLUMNS: usize = 5;

/// Writes `windows` as CSV to `path`, atomically (temporary file, then rename).
pub fn write_windows_csv(path: &Path, windows: &[Window]) -> Result<(), DataError> {
    crate::io::write_atomic(path, |out| {
        write_windows(out, windows).map_err(|e| e.at(path))
    })
}

/// An error of the CSV writer that does not know its path yet.
struct WriteError(csv::Error);

impl WriteError {
    fn at(self, path: &Path) -> DataError {
        DataError::io(path, std::io::Error::other(self.0))
    }
}

/// Writes `windows` as CSV (header first) to `out`, which is not synced or renamed: for
/// in-memory buffers and pipes; files go through [`write_windows_csv`].
pub fn write_windows_to(out: &mut dyn Write, windows: &[Window]) -> std::io::Result<()> {
    write_windows(out, windows).map_err(|e| std::io::Error::other(e.0))
}

fn write_windows(out: &mut dyn Write, windows: &[Window]) -> Result<(), WriteError> {
    let mut w = csv::Writer::from_writer(out);
    w.write_record(csv_header()).map_err(WriteError)?;
    let mut record: Vec<String> = Vec::with_capacity(META_COLUMNS + WINDOW_STEPS * N_FEATURES);
    for win in windows {
        record.clear();
        record.push(win.split.name().to_string());
        record.push(win.source.clone());
        record.push(win.vehicle.clone());
        record.push(win.end_frame.to_string());
        record.push(win.label.index().to_string());
        for step in &win.x {
            for v in step {
                record.push(v.to_string());
            }
        }
        w.write_record(&record).map_err(WriteError)?;
    }
    w.flush().map_err(|e| WriteError(e.into()))?;
    Ok(())
}

/// Reads a windows CSV written by [`write_windows_csv`] (or by any tool with the same header).
/// The header must match [`csv_header`] exactly; every error names file, line and column and
/// says what was expected. The text rules (byte-order mark, blank lines, quoting) are those of
/// [`crate::text`].
pub fn read_windows_csv(path: &Path) -> Result<Vec<Window>, DataError> {
    let (mut rows, header) = crate::text::open(path)?;
    let header_line = rows.line();
    let expected = csv_header();
    let excerpt = crate::text::excerpt_str;
    for (i, want) in expected.iter().enumerate() {
        match header.get(i) {
            Some(got) if got == want => {}
            Some(got) => {
                return Err(DataError::Inconsistent {
                    path: path.to_path_buf(),
                    message: format!(
                        "line {header_line}: header column {} is {:?}, expected `{want}` (the \
                         header of a windows CSV is `{},...,{}`)",
                        i + 1,
                        excerpt(got),
                        expected[..6].join(","),
                        expected[expected.len() - 1]
                    ),
                });
            }
            None => {
                return Err(DataError::missing_column(path, header_line, want, &header));
            }
        }
    }
    if header.len() > expected.len() {
        return Err(DataError::Inconsistent {
            path: path.to_path_buf(),
            message: format!(
                "line {header_line}: header has {} columns, expected {} (extra column {:?})",
                header.len(),
                expected.len(),
                excerpt(&header[expected.len()])
            ),
        });
    }
    let mut windows = Vec::new();
    while rows.next_row()? {
        let split: Split = rows
            .str(0, &expected[0])?
            .parse()
            .map_err(|e: String| rows.parse_error(0, &expected[0], &e))?;
        let source = rows.str(1, &expected[1])?.to_string();
        let vehicle = rows.str(2, &expected[2])?.to_string();
        let end_frame = crate::text::parse_i64(rows.field(3)).ok_or_else(|| {
            rows.parse_error(
                3,
                &expected[3],
                "expected an integer frame of magnitude at most 2^53",
            )
        })?;
        let label = std::str::from_utf8(rows.field(4))
            .ok()
            .and_then(|s| s.parse::<usize>().ok())
            .and_then(Label::from_index)
            .ok_or_else(|| {
                rows.parse_error(4, &expected[4], "expected 0 (keep), 1 (left) or 2 (right)")
            })?;
        let mut x = [[0f32; N_FEATURES]; WINDOW_STEPS];
        for (t, step) in x.iter_mut().enumerate() {
            for (f, v) in step.iter_mut().enumerate() {
                let col = META_COLUMNS + t * N_FEATURES + f;
                *v = std::str::from_utf8(rows.field(col))
                    .ok()
                    .and_then(|s| s.parse::<f32>().ok())
                    .ok_or_else(|| rows.parse_error(col, &expected[col], "expected a number"))?;
                if !v.is_finite() {
                    return Err(rows.parse_error(
                        col,
                        &expected[col],
                        "expected a finite number (within ±3.4e38)",
                    ));
                }
            }
        }
        windows.push(Window {
            split,
            source,
            vehicle,
            end_frame,
            label,
            x,
        });
    }
    Ok(windows)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(i: usize) -> Window {
        let mut x = [[0f32; N_FEATURES]; WINDOW_STEPS];
        for (t, step) in x.iter_mut().enumerate() {
            for (f, v) in step.iter_mut().enumerate() {
                *v = (i * 100 + t * 10 + f) as f32 * 0.1 - 3.3;
            }
        }
        Window {
            split: Split::ALL[i % 3],
            source: "01".into(),
            vehicle: format!("{i}"),
            end_frame: 40 + i as i64,
            label: Label::ALL[i % 3],
            x,
        }
    }

    #[test]
    fn header_is_exact() {
        let h = csv_header();
        assert_eq!(h.len(), 5 + 60);
        assert_eq!(
            &h[..7],
            [
                "split",
                "source",
                "vehicle",
                "end_frame",
                "label",
                "dy_0",
                "vx_0"
            ]
        );
        assert_eq!(h.last().unwrap(), "ay_11");
    }

    #[test]
    fn round_trip_is_exact() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("w.csv");
        let windows: Vec<Window> = (0..7).map(sample).collect();
        write_windows_csv(&path, &windows).unwrap();
        assert_eq!(read_windows_csv(&path).unwrap(), windows);
    }

    #[test]
    fn bad_value_names_line_and_column() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("w.csv");
        write_windows_csv(&path, &[sample(0), sample(1)]).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let mut lines: Vec<String> = text.lines().map(String::from).collect();
        let mut fields: Vec<&str> = lines[2].split(',').collect();
        fields[5 + 2 * 5 + 3] = "abc"; // vy_2
        lines[2] = fields.join(",");
        std::fs::write(&path, lines.join("\n")).unwrap();
        let err = read_windows_csv(&path).unwrap_err().to_string();
        assert!(err.contains(":3:"), "{err}");
        assert!(err.contains("vy_2"), "{err}");
        assert!(err.contains("abc"), "{err}");
    }

    #[test]
    fn wrong_header_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("w.csv");
        std::fs::write(&path, "split,source,car,end_frame\n").unwrap();
        let err = read_windows_csv(&path).unwrap_err().to_string();
        assert!(err.contains("is \"car\", expected `vehicle`"), "{err}");
    }

    #[test]
    fn bad_label_is_rejected() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("w.csv");
        write_windows_csv(&path, &[sample(0)]).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let fixed = text.replacen(",40,0,", ",40,7,", 1);
        std::fs::write(&path, fixed).unwrap();
        let err = read_windows_csv(&path).unwrap_err().to_string();
        assert!(err.contains("label"), "{err}");
    }
}
