//! Logs go to stderr through `tracing`; the level comes from `RUST_LOG` (default `info`).
//! Colours only on a terminal, and never with `NO_COLOR` set. An error is printed once, as
//! one line ([`error_line`]).

use std::io::IsTerminal;
use tracing_subscriber::EnvFilter;

pub use spikelane_datasets::text::{MAX_FIELD_CHARS, MAX_MESSAGE_CHARS, cut_message as cut};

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
