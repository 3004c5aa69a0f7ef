//! Streaming reader of delimited numeric text (comma-separated or whitespace-separated), one
//! reused buffer for the whole file: no allocation per row. Every error names the file, the line
//! (1-based, the header is line 1) and, for values, the column.

use crate::DataError;
use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};

/// How fields are separated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Separator {
    Comma,
    /// Runs of spaces and tabs (NGSIM's own text files).
    Whitespace,
}

enum Source {
    Csv {
        reader: csv::Reader<BufReader<File>>,
        record: csv::ByteRecord,
    },
    Whitespace {
        reader: BufReader<File>,
        line: Vec<u8>,
        fields: Vec<(usize, usize)>,
        line_no: u64,
    },
}

/// Rows of a delimited file, read one at a time into a reused buffer.
pub struct Rows {
    path: PathBuf,
    source: Source,
    width: usize,
}

/// Opens `path` and returns the reader, positioned after the first line, and the first line's
/// fields (the header). The separator is a comma if the first line holds one, else whitespace.
pub fn open(path: &Path) -> Result<(Rows, Vec<String>), DataError> {
    open_with(path, true)
}

/// Like [`open`], for a file without a header: the first line is the first row.
pub fn open_headerless(path: &Path) -> Result<(Rows, Vec<String>), DataError> {
    open_with(path, false)
}

fn open_with(path: &Path, skip_first: bool) -> Result<(Rows, Vec<String>), DataError> {
    let mut probe = BufReader::new(File::open(path).map_err(|e| DataError::io(path, e))?);
    let mut first = Vec::new();
    probe
        .read_until(b'\n', &mut first)
        .map_err(|e| DataError::io(path, e))?;
    let first_line = String::from_utf8_lossy(&first);
    if first_line.trim().is_empty() {
        return Err(DataError::Empty {
            path: path.to_path_buf(),
            what: "no header".into(),
        });
    }
    let file = File::open(path).map_err(|e| DataError::io(path, e))?;
    let separator = if first_line.contains(',') {
        Separator::Comma
    } else {
        Separator::Whitespace
    };
    let header: Vec<String> = match separator {
        Separator::Comma => first_line
            .trim_end_matches(['\r', '\n'])
            .split(',')
            .map(|s| s.trim().to_string())
            .collect(),
        Separator::Whitespace => first_line
            .split_ascii_whitespace()
            .map(String::from)
            .collect(),
    };
    let source = match separator {
        Separator::Comma => {
            let mut reader = csv::ReaderBuilder::new()
                .has_headers(false)
                .from_reader(BufReader::with_capacity(1 << 16, file));
            let mut record = csv::ByteRecord::new();
            if skip_first {
                reader
                    .read_byte_record(&mut record)
                    .map_err(|e| csv_error(path, e))?;
            }
            Source::Csv { reader, record }
        }
        Separator::Whitespace => {
            let mut reader = BufReader::with_capacity(1 << 16, file);
            let mut line = Vec::new();
            if skip_first {
                reader
                    .read_until(b'\n', &mut line)
                    .map_err(|e| DataError::io(path, e))?;
            }
            Source::Whitespace {
                reader,
                line,
                fields: Vec::new(),
                line_no: u64::from(skip_first),
            }
        }
    };
    let width = header.len();
    Ok((
        Rows {
            path: path.to_path_buf(),
            source,
            width,
        },
        header,
    ))
}

fn csv_error(path: &Path, e: csv::Error) -> DataError {
    let line = e.position().map_or(0, |p| p.line());
    match e.into_kind() {
        csv::ErrorKind::Io(source) => DataError::io(path, source),
        kind => DataError::Record {
            path: path.to_path_buf(),
            line,
            message: format!("{kind:?}"),
        },
    }
}

impl Rows {
    /// Reads the next non-empty row; `false` at the end of the file. A row with a different
    /// number of fields than the first line is an error.
    pub fn next_row(&mut self) -> Result<bool, DataError> {
        match &mut self.source {
            Source::Csv { reader, record } => loop {
                match reader.read_byte_record(record) {
                    Ok(false) => return Ok(false),
                    Ok(true) => {}
                    Err(e) => {
                        let line = e.position().map_or(0, |p| p.line());
                        return Err(match e.into_kind() {
                            csv::ErrorKind::UnequalLengths {
                                expected_len, len, ..
                            } => DataError::Record {
                                path: self.path.clone(),
                                line,
                                message: format!("expected {expected_len} fields, found {len}"),
                            },
                            csv::ErrorKind::Io(source) => DataError::io(&self.path, source),
                            kind => DataError::Record {
                                path: self.path.clone(),
                                line,
                                message: format!("{kind:?}"),
                            },
                        });
                    }
                }
                if record.len() == 1 && record[0].is_empty() {
                    continue;
                }
                return Ok(true);
            },
            Source::Whitespace {
                reader,
                line,
                fields,
                line_no,
            } => loop {
                line.clear();
                let n = reader
                    .read_until(b'\n', line)
                    .map_err(|e| DataError::io(&self.path, e))?;
                if n == 0 {
                    return Ok(false);
                }
                *line_no += 1;
                fields.clear();
                let mut start = None;
                for (i, b) in line.iter().enumerate() {
                    let space = b.is_ascii_whitespace();
                    match (start, space) {
                        (None, false) => start = Some(i),
                        (Some(s), true) => {
                            fields.push((s, i));
                            start = None;
                        }
                        _ => {}
                    }
                }
                if let Some(s) = start {
                    fields.push((s, line.len()));
                }
                if fields.is_empty() {
                    continue;
                }
                if fields.len() != self.width {
                    return Err(DataError::Record {
                        path: self.path.clone(),
                        line: *line_no,
                        message: format!("expected {} fields, found {}", self.width, fields.len()),
                    });
                }
                return Ok(true);
            },
        }
    }

    /// The 1-based line number of the current row.
    pub fn line(&self) -> u64 {
        match &self.source {
            Source::Csv { record, .. } => record.position().map_or(0, |p| p.line()),
            Source::Whitespace { line_no, .. } => *line_no,
        }
    }

    /// Field `i` of the current row, without surrounding whitespace.
    pub fn field(&self, i: usize) -> &[u8] {
        match &self.source {
            Source::Csv { record, .. } => record.get(i).unwrap_or(b"").trim_ascii(),
            Source::Whitespace { line, fields, .. } => {
                fields.get(i).map_or(&b""[..], |&(s, e)| &line[s..e])
            }
        }
    }

    /// The file being read.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn parse_error(&self, i: usize, column: &str, reason: &str) -> DataError {
        DataError::Parse {
            path: self.path.clone(),
            line: self.line(),
            column: column.to_string(),
            value: String::from_utf8_lossy(self.field(i)).into_owned(),
            reason: reason.to_string(),
        }
    }

    /// Field `i` as a number (`NaN` and `inf` parse; the caller decides about them).
    pub fn f64(&self, i: usize, column: &str) -> Result<f64, DataError> {
        parse_f64(self.field(i)).ok_or_else(|| self.parse_error(i, column, "expected a number"))
    }

    /// Field `i` as an integer (a number with no fractional part, e.g. `12` or `12.0`).
    pub fn i64(&self, i: usize, column: &str) -> Result<i64, DataError> {
        parse_i64(self.field(i)).ok_or_else(|| self.parse_error(i, column, "expected an integer"))
    }
}

/// Parses a decimal number (as `str::parse::<f64>`).
pub fn parse_f64(b: &[u8]) -> Option<f64> {
    std::str::from_utf8(b).ok()?.parse().ok()
}

/// Parses an integer, also written as a float with no fractional part.
pub fn parse_i64(b: &[u8]) -> Option<i64> {
    let s = std::str::from_utf8(b).ok()?;
    s.parse::<i64>().ok().or_else(|| {
        let v: f64 = s.parse().ok()?;
        (v.is_finite() && v.fract() == 0.0 && v.abs() < 9.0e15).then_some(v as i64)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    type Numbered = Vec<(u64, Vec<String>)>;

    fn read_all(text: &str) -> Result<(Vec<String>, Numbered), DataError> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.txt");
        std::fs::write(&path, text).unwrap();
        let (mut rows, header) = open(&path)?;
        let mut out = Vec::new();
        while rows.next_row()? {
            let fields = (0..header.len())
                .map(|i| String::from_utf8_lossy(rows.field(i)).into_owned())
                .collect();
            out.push((rows.line(), fields));
        }
        Ok((header, out))
    }

    #[test]
    fn comma_and_whitespace_give_the_same_rows() {
        let (h1, r1) = read_all("a,b\n1,2\n3, 4\n").unwrap();
        let (h2, r2) = read_all("a   b\n 1\t2\n3    4").unwrap();
        assert_eq!(h1, vec!["a", "b"]);
        assert_eq!(h1, h2);
        assert_eq!(r1, r2);
        assert_eq!(r1[1].0, 3);
    }

    #[test]
    fn wrong_field_count_names_the_line() {
        let err = read_all("a b\n1 2\n1 2 3\n").unwrap_err().to_string();
        assert!(
            err.contains(":3:") && err.contains("expected 2 fields, found 3"),
            "{err}"
        );
        let err = read_all("a,b\n1,2\n1\n").unwrap_err().to_string();
        assert!(err.contains(":3:"), "{err}");
    }

    #[test]
    fn empty_file_is_reported() {
        let err = read_all("").unwrap_err();
        assert!(matches!(err, DataError::Empty { .. }), "{err}");
    }

    #[test]
    fn integers_and_numbers() {
        assert_eq!(parse_i64(b"12"), Some(12));
        assert_eq!(parse_i64(b"12.0"), Some(12));
        assert_eq!(parse_i64(b"12.5"), None);
        assert!(parse_f64(b"NaN").unwrap().is_nan());
        assert_eq!(parse_f64(b"x"), None);
    }
}
