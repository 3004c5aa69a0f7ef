//! Logs go to stderr through `tracing`; the level comes from `RUST_LOG` (default `info`).
//! Colours only on a terminal, and never with `NO_COLOR` set. An error is printed once, as
//! one line ([`error_line`]).

use std::io::IsTerminal;
use tracing_subscriber::EnvFilter;

/// At most this many characters of one field (a run of non-blank characters) in a message.
pub const MAX_FIELD_CHARS: usize = 80;
/// At most this many characters of a whole message.
pub const MAX_MESSAGE_CHARS: usize = 2000;

/// Installs the stderr subscriber. Calling it twice is harmless.
pub fn init() {
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info"));
    let colour = use_colour(
        std::io::stderr().is_terminal(),
        std::env::var_os("NO_COLOR").as_deref(),
    );
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(colour)
        .with_target(false)
        .try_init();
}

/// Colours when stderr is a terminal and `NO_COLOR` is unset or empty (<https://no-color.org>).
fn use_colour(terminal: bool, no_color: Option<&std::ffi::OsStr>) -> bool {
    terminal && no_color.is_none_or(|v| v.is_empty())
}

/// The error as one line: its causes joined by `: `, a cause left out when the message
/// already ends with it (a wrapped I/O error often repeats its source), long fields cut.
pub fn error_line(err: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in err.chain() {
        let text = cause.to_string();
        if line.ends_with(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    cut(&line)
}

/// `text` with every field longer than [`MAX_FIELD_CHARS`] cut to that many characters and
/// `…`, and the whole cut to [`MAX_MESSAGE_CHARS`].
pub fn cut(text: &str) -> String {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_only_on_a_terminal_without_no_color() {
        let set = Some(std::ffi::OsStr::new("1"));
        let empty = Some(std::ffi::OsStr::new(""));
        assert!(use_colour(true, None));
        assert!(use_colour(true, empty));
        assert!(!use_colour(true, set));
        assert!(!use_colour(false, None));
    }

    #[test]
    fn long_fields_are_cut_and_the_rest_kept() {
        let field = "x".repeat(3_000_000);
        let text = format!("w.csv:7: column `dy_0`: cannot parse \"{field}\": expected a number");
        let want = format!(
            "w.csv:7: column `dy_0`: cannot parse \"{}… expected a number",
            "x".repeat(79)
        );
        assert_eq!(cut(&text), want);
        assert_eq!(cut("short words stay"), "short words stay");
        let words = "ab ".repeat(1000);
        let cut_words = cut(&words);
        assert_eq!(cut_words.chars().count(), MAX_MESSAGE_CHARS + 1);
        assert!(cut_words.ends_with('…'));
    }

    #[test]
    fn a_repeated_cause_is_printed_once() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "No such file or directory");
        let err = anyhow::Error::new(io).context("w.csv: No such file or directory");
        assert_eq!(error_line(&err), "w.csv: No such file or directory");
        let err = anyhow::anyhow!("inner").context("outer");
        assert_eq!(error_line(&err), "outer: inner");
    }
}
