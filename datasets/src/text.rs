//! Streaming reader of delimited text (comma-separated or whitespace-separated), one reused
//! buffer for the whole file: no allocation per row. Every error names the file, the line
//! (1-based: the true line of the file, blank lines included) and, for values, the column.
//!
//! What is accepted, and what is done with it:
//! - a UTF-8 byte-order mark before the first line is skipped; a UTF-16 or UTF-32 one is an error
//!   (the file must be re-saved as UTF-8 or ASCII);
//! - blank lines (empty or only spaces and tabs) anywhere, including before the header, are
//!   skipped: the header is the first non-blank line;
//! - line ends `\n` or `\r\n`;
//! - the separator is a comma if the header line holds one, else runs of spaces and tabs
//!   (NGSIM's own text files);
//! - in comma-separated files a field may be double-quoted (`"a,b"`, `""` for a quote inside);
//!   unquoted fields are trimmed of surrounding spaces and tabs. A quoted field must end on its
//!   line.
//!
//! Values quoted back in error messages are cut to [`EXCERPT_CHARS`] characters ([`excerpt`]).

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

/// Rows of a delimited file, read one at a time into a reused buffer.
pub struct Rows {
    path: PathBuf,
    reader: BufReader<File>,
    separator: Separator,
    /// The raw bytes of the current line.
    line: Vec<u8>,
    /// The fields of the current row, unescaped, end to end.
    data: Vec<u8>,
    /// `(start, end)` of each field in `data`.
    bounds: Vec<(usize, usize)>,
    line_no: u64,
    width: usize,
    /// The header line is to be returned as the first row (a file without a header).
    replay: bool,
}

/// Most characters of a value quoted in an error message.
pub const EXCERPT_CHARS: usize = 80;

/// `bytes` as text for an error message: invalid UTF-8 replaced, cut to [`EXCERPT_CHARS`]
/// characters with `…` and the full length in bytes when longer.
pub fn excerpt(bytes: &[u8]) -> String {
    let cut = bytes.len().min(EXCERPT_CHARS * 4);
    let text = String::from_utf8_lossy(&bytes[..cut]);
    match text.char_indices().nth(EXCERPT_CHARS) {
        None if cut == bytes.len() => text.into_owned(),
        None => format!("{text}… ({} bytes)", bytes.len()),
        Some((i, _)) => format!("{}… ({} bytes)", &text[..i], bytes.len()),
    }
}

/// [`excerpt`] of a string.
pub fn excerpt_str(s: &str) -> String {
    excerpt(s.as_bytes())
}

/// `s` unchanged if it is no longer than an [`excerpt`] can be (its [`EXCERPT_CHARS`]
/// characters and the `… (N bytes)` note), else its excerpt: for messages showing a value that
/// may or may not have been cut already.
pub fn bounded(s: &str) -> std::borrow::Cow<'_, str> {
    if s.len() <= EXCERPT_CHARS + 32 || s.chars().count() <= EXCERPT_CHARS + 32 {
        std::borrow::Cow::Borrowed(s)
    } else {
        std::borrow::Cow::Owned(excerpt_str(s))
    }
}

/// At most this many characters of one field (a run of non-blank characters) in a message.
pub const MAX_FIELD_CHARS: usize = 80;
/// At most this many characters of a whole message.
pub const MAX_MESSAGE_CHARS: usize = 2000;

/// `text` with every field longer than [`MAX_FIELD_CHARS`] cut to that many characters and
/// `…`, and the whole cut to [`MAX_MESSAGE_CHARS`].
pub fn cut_message(text: &str) -> String {
    let mut out = String::with_capacity(text.len().min(MAX_MESSAGE_CHARS + 8));
    let mut run = 0;
    let mut total = 0;
    for c in text.chars() {
        if total == MAX_MESSAGE_CHARS {
            out.push('…');
            break;
        }
        run = if c.is_whitespace() { 0 } else { run + 1 };
        if run == MAX_FIELD_CHARS + 1 {
            out.push('…');
            total += 1;
        }
        if run <= MAX_FIELD_CHARS {
            out.push(c);
            total += 1;
        }
    }
    out
}

/// Opens `path` and returns the reader, positioned after the header (the first non-blank
/// line), and the header's fields.
pub fn open(path: &Path) -> Result<(Rows, Vec<String>), DataError> {
    open_with(path, true)
}

/// Like [`open`], for a file without a header: the first non-blank line is also the first row.
pub fn open_headerless(path: &Path) -> Result<(Rows, Vec<String>), DataError> {
    open_with(path, false)
}

/// Skips a UTF-8 byte-order mark; refuses UTF-16 and UTF-32 text.
fn skip_bom(path: &Path, reader: &mut BufReader<File>) -> Result<(), DataError> {
    let head = reader.fill_buf().map_err(|e| DataError::io(path, e))?;
    let encoding = if head.starts_with(&[0xEF, 0xBB, 0xBF]) {
        reader.consume(3);
        return Ok(());
    } else if head.starts_with(&[0xFF, 0xFE, 0, 0]) || head.starts_with(&[0, 0, 0xFE, 0xFF]) {
        "UTF-32"
    } else if head.starts_with(&[0xFF, 0xFE]) || head.starts_with(&[0xFE, 0xFF]) {
        "UTF-16"
    } else {
        return Ok(());
    };
    Err(DataError::Record {
        path: path.to_path_buf(),
        line: 1,
        message: format!(
            "the file is {encoding} text (byte-order mark); expected UTF-8 or ASCII: save it as \
             UTF-8"
        ),
    })
}

fn open_with(path: &Path, header: bool) -> Result<(Rows, Vec<String>), DataError> {
    let file = File::open(path).map_err(|e| DataError::io(path, e))?;
    let mut reader = BufReader::with_capacity(1 << 16, file);
    skip_bom(path, &mut reader)?;
    let mut rows = Rows {
        path: path.to_path_buf(),
        reader,
        separator: Separator::Comma,
        line: Vec::new(),
        data: Vec::new(),
        bounds: Vec::new(),
        line_no: 0,
        width: 0,
        replay: false,
    };
    let mut blank = 0u64;
    loop {
        if !rows.read_line()? {
            let what = if rows.line_no == 0 {
                "no header: the file is empty".to_string()
            } else {
                format!("no header: the file holds only {blank} blank line(s)")
            };
            return Err(DataError::Empty {
                path: path.to_path_buf(),
                what,
            });
        }
        if !is_blank(&rows.line) {
            break;
        }
        blank += 1;
    }
    rows.separator = if rows.line.contains(&b',') {
        Separator::Comma
    } else {
        Separator::Whitespace
    };
    rows.split()?;
    rows.width = rows.bounds.len();
    let names = (0..rows.width)
        .map(|i| String::from_utf8_lossy(rows.field(i)).into_owned())
        .collect();
    rows.replay = !header;
    Ok((rows, names))
}

fn is_blank(line: &[u8]) -> bool {
    line.iter().all(|b| b.is_ascii_whitespace())
}

impl Rows {
    /// Reads the next line into `self.line` (without its line end); `false` at the end.
    fn read_line(&mut self) -> Result<bool, DataError> {
        self.line.clear();
        let n = self
            .reader
            .read_until(b'\n', &mut self.line)
            .map_err(|e| DataError::io(&self.path, e))?;
        if n == 0 {
            return Ok(false);
        }
        self.line_no += 1;
        if self.line.last() == Some(&b'\n') {
            self.line.pop();
            if self.line.last() == Some(&b'\r') {
                self.line.pop();
            }
        }
        Ok(true)
    }

    /// Splits `self.line` into `data` and `bounds`.
    fn split(&mut self) -> Result<(), DataError> {
        self.data.clear();
        self.bounds.clear();
        match self.separator {
            Separator::Whitespace => {
                for field in self
                    .line
                    .split(|b| b.is_ascii_whitespace())
                    .filter(|f| !f.is_empty())
                {
                    let start = self.data.len();
                    self.data.extend_from_slice(field);
                    self.bounds.push((start, self.data.len()));
                }
                Ok(())
            }
            Separator::Comma => self.split_comma(),
        }
    }

    fn split_comma(&mut self) -> Result<(), DataError> {
        let line = &self.line;
        let mut i = 0;
        loop {
            // One field from `i`.
            while i < line.len() && (line[i] == b' ' || line[i] == b'\t') {
                i += 1;
            }
            let start = self.data.len();
            if line.get(i) == Some(&b'"') {
                i += 1;
                loop {
                    match line.get(i) {
                        None => {
                            return Err(DataError::Record {
                                path: self.path.clone(),
                                line: self.line_no,
                                message: format!(
                                    "field {}: a quoted field must end on its line (no closing \
                                     `\"`)",
                                    self.bounds.len() + 1
                                ),
                            });
                        }
                        Some(b'"') if line.get(i + 1) == Some(&b'"') => {
                            self.data.push(b'"');
                            i += 2;
                        }
                        Some(b'"') => {
                            i += 1;
                            break;
                        }
                        Some(&b) => {
                            self.data.push(b);
                            i += 1;
                        }
                    }
                }
                let end = self.data.len();
                // Anything between the closing quote and the comma is kept, trimmed.
                let rest_start = i;
                while i < line.len() && line[i] != b',' {
                    i += 1;
                }
                let rest = line[rest_start..i].trim_ascii();
                self.data.extend_from_slice(rest);
                let end = if rest.is_empty() {
                    end
                } else {
                    self.data.len()
                };
                self.bounds.push((start, end));
            } else {
                let field_start = i;
                while i < line.len() && line[i] != b',' {
                    i += 1;
                }
                self.data
                    .extend_from_slice(line[field_start..i].trim_ascii());
                self.bounds.push((start, self.data.len()));
            }
            if i >= line.len() {
                return Ok(());
            }
            i += 1; // the comma
        }
    }

    /// Reads the next non-blank row; `false` at the end of the file. A row with a different
    /// number of fields than the header is an error.
    pub fn next_row(&mut self) -> Result<bool, DataError> {
        if self.replay {
            self.replay = false;
            return Ok(true);
        }
        loop {
            if !self.read_line()? {
                return Ok(false);
            }
            if is_blank(&self.line) {
                continue;
            }
            self.split()?;
            if self.bounds.len() != self.width {
                return Err(DataError::Record {
                    path: self.path.clone(),
                    line: self.line_no,
                    message: format!(
                        "expected {} fields (as many as the header's), found {}",
                        self.width,
                        self.bounds.len()
                    ),
                });
            }
            return Ok(true);
        }
    }

    /// The 1-based line number of the current row (of the header right after opening).
    pub fn line(&self) -> u64 {
        self.line_no
    }

    /// How the fields are separated.
    pub fn separator(&self) -> Separator {
        self.separator
    }

    /// Field `i` of the current row (unquoted fields without surrounding whitespace).
    pub fn field(&self, i: usize) -> &[u8] {
        self.bounds
            .get(i)
            .map_or(&b""[..], |&(s, e)| &self.data[s..e])
    }

    /// The file being read.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// An error about field `i` (named `column`) of the current row: file, line, column, the
    /// value (cut, see [`excerpt`]) and what was expected.
    pub fn parse_error(&self, i: usize, column: &str, reason: &str) -> DataError {
        DataError::Parse {
            path: self.path.clone(),
            line: self.line(),
            column: column.to_string(),
            value: excerpt(self.field(i)),
            reason: reason.to_string(),
        }
    }

    /// Field `i` as a number (`NaN` and `inf` parse; the caller decides about them).
    pub fn f64(&self, i: usize, column: &str) -> Result<f64, DataError> {
        parse_f64(self.field(i)).ok_or_else(|| self.parse_error(i, column, "expected a number"))
    }

    /// Field `i` as an integer (a number with no fractional part, e.g. `12` or `12.0`).
    pub fn i64(&self, i: usize, column: &str) -> Result<i64, DataError> {
        parse_i64(self.field(i)).ok_or_else(|| {
            self.parse_error(
                i,
                column,
                "expected an integer of magnitude at most 2^53 (9007199254740992)",
            )
        })
    }

    /// Field `i` as a frame number: an integer in `±`[`crate::limits::MAX_FRAME`].
    pub fn frame(&self, i: usize, column: &str) -> Result<i64, DataError> {
        parse_i64(self.field(i))
            .filter(|f| crate::limits::frame_in_range(*f))
            .ok_or_else(|| self.parse_error(i, column, crate::limits::FRAME_RANGE_TEXT))
    }

    /// Field `i` as UTF-8 text.
    pub fn str(&self, i: usize, column: &str) -> Result<&str, DataError> {
        std::str::from_utf8(self.field(i))
            .map_err(|_| self.parse_error(i, column, "expected UTF-8 text"))
    }
}

/// Parses a decimal number (as `str::parse::<f64>`).
pub fn parse_f64(b: &[u8]) -> Option<f64> {
    std::str::from_utf8(b).ok()?.parse().ok()
}

/// Largest magnitude accepted for an integer (2^53: every id, frame or lane number of real data
/// is far below, and arithmetic on it cannot overflow).
pub const MAX_INTEGER: i64 = 1 << 53;

/// Parses an integer of magnitude at most [`MAX_INTEGER`], also written as a float with no
/// fractional part.
pub fn parse_i64(b: &[u8]) -> Option<i64> {
    let s = std::str::from_utf8(b).ok()?;
    let v = s.parse::<i64>().ok().or_else(|| {
        let v: f64 = s.parse().ok()?;
        (v.is_finite() && v.fract() == 0.0 && v.abs() <= MAX_INTEGER as f64).then_some(v as i64)
    })?;
    (v.abs() <= MAX_INTEGER).then_some(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    type Numbered = Vec<(u64, Vec<String>)>;

    fn read_bytes(bytes: &[u8]) -> Result<(Vec<String>, Numbered), DataError> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.txt");
        std::fs::write(&path, bytes).unwrap();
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

    fn read_all(text: &str) -> Result<(Vec<String>, Numbered), DataError> {
        read_bytes(text.as_bytes())
    }

    fn row(line: u64, fields: &[&str]) -> (u64, Vec<String>) {
        (line, fields.iter().map(|s| s.to_string()).collect())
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
            err.contains(":3:") && err.contains("expected 2 fields") && err.contains("found 3"),
            "{err}"
        );
        let err = read_all("a,b\n1,2\n1\n").unwrap_err().to_string();
        assert!(err.contains(":3:"), "{err}");
    }

    #[test]
    fn empty_file_is_reported() {
        let err = read_all("").unwrap_err();
        assert!(matches!(err, DataError::Empty { .. }), "{err}");
        assert!(err.to_string().contains("the file is empty"), "{err}");
        let err = read_all("\n \r\n\t\n").unwrap_err();
        assert!(err.to_string().contains("only 3 blank line(s)"), "{err}");
    }

    #[test]
    fn line_numbers_count_blank_lines_and_crlf_is_a_line_end() {
        // Lines: 1 blank, 2 header, 3 row, 4-5 blank, 6 row (CRLF), 7 blank, 8 row.
        let text = "\na,b\r\n1,2\n\n  \n3,4\r\n\n5,6";
        let (h, r) = read_all(text).unwrap();
        assert_eq!(h, vec!["a", "b"]);
        assert_eq!(
            r,
            vec![
                row(3, &["1", "2"]),
                row(6, &["3", "4"]),
                row(8, &["5", "6"])
            ]
        );
        let err = read_all("\n\na,b\n1,2\n\n1\n").unwrap_err().to_string();
        assert!(err.contains("t.txt:6:"), "{err}");
    }

    #[test]
    fn utf8_bom_is_skipped_and_utf16_is_refused() {
        let (h, r) = read_bytes(b"\xEF\xBB\xBFVehicle_ID,Frame_ID\n1,2\n").unwrap();
        assert_eq!(h, vec!["Vehicle_ID", "Frame_ID"]);
        assert_eq!(r, vec![row(2, &["1", "2"])]);
        let (h, _) = read_bytes(b"\xEF\xBB\xBFa b\n1 2\n").unwrap();
        assert_eq!(h, vec!["a", "b"]);
        let err = read_bytes(b"\xFF\xFEa\0,\0b\0").unwrap_err().to_string();
        assert!(err.contains("UTF-16") && err.contains(":1:"), "{err}");
    }

    #[test]
    fn quoted_fields() {
        let (_, r) = read_all("a,b,c\n\"x,y\", \"say \"\"hi\"\"\" ,\"\"\n").unwrap();
        assert_eq!(r, vec![row(2, &["x,y", "say \"hi\"", ""])]);
        let err = read_all("a,b\n1,\"2\n").unwrap_err().to_string();
        assert!(err.contains(":2:") && err.contains("field 2"), "{err}");
    }

    #[test]
    fn headerless_replays_the_first_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.txt");
        std::fs::write(&path, "\n1 2\n3 4\n").unwrap();
        let (mut rows, first) = open_headerless(&path).unwrap();
        assert_eq!(first, vec!["1", "2"]);
        let mut lines = Vec::new();
        while rows.next_row().unwrap() {
            lines.push((rows.line(), rows.f64(0, "a").unwrap()));
        }
        assert_eq!(lines, vec![(2, 1.0), (3, 3.0)]);
    }

    #[test]
    fn long_values_are_cut_in_messages() {
        let long = "9".repeat(3 << 20);
        let text = format!("a,b\n1,{long}x\n");
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.txt");
        std::fs::write(&path, text).unwrap();
        let (mut rows, _) = open(&path).unwrap();
        assert!(rows.next_row().unwrap());
        let err = rows.f64(1, "b").unwrap_err().to_string();
        assert!(err.len() < 300, "{} bytes", err.len());
        assert!(
            err.contains(&format!("{}… ({} bytes)", "9".repeat(80), long.len() + 1)),
            "{err}"
        );
        assert_eq!(excerpt(b"short"), "short");
        // Cut at a character boundary.
        let e = excerpt("é".repeat(100).as_bytes());
        assert!(
            e.starts_with(&"é".repeat(80)) && e.ends_with("… (200 bytes)"),
            "{e}"
        );
    }

    #[test]
    fn integers_and_numbers() {
        assert_eq!(parse_i64(b"12"), Some(12));
        assert_eq!(parse_i64(b"12.0"), Some(12));
        assert_eq!(parse_i64(b"12.5"), None);
        assert_eq!(parse_i64(b"9223372036854775807"), None);
        assert_eq!(parse_i64(b"-9007199254740992"), Some(-MAX_INTEGER));
        assert!(parse_f64(b"NaN").unwrap().is_nan());
        assert_eq!(parse_f64(b"x"), None);
    }
}
