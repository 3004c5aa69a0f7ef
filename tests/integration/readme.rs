//! README's commands are real: every `spikelane …` command in its code blocks and inline code
//! (and `cargo run --release -- …`) parses with the binary's own command line (`Cli`): the
//! subcommand exists, every flag exists, every value is of the right kind and nothing required
//! is missing. The synopsis notation is expanded first: `[…]` optional parts are kept, `a|b`
//! takes its first alternative, an all-capitals placeholder (`N`, `VEHICLE`, `PATH...`) becomes
//! `1`, a `# comment` and the shell's part (`> file`, `&`, `&& next`) are dropped, a line
//! ending in `\` continues. Every `cargo bench --bench
//! NAME`, `--example NAME` and `scripts/NAME` it names exists. What the commands then do is run
//! by the other tests of this binary.

use clap::Parser;
use spikelane::cli::Cli;
use std::path::Path;

/// Where a command stands.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Place {
    Fenced,
    Inline,
}

/// `(README line, place, command text)` of every command: fenced code lines (with
/// continuations) and inline code spans.
fn commands(readme: &str) -> Vec<(usize, Place, String)> {
    let mut out = Vec::new();
    let mut fenced = false;
    let mut pending: Option<(usize, String)> = None;
    for (i, line) in readme.lines().enumerate() {
        let n = i + 1;
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced {
            let (start, mut text) = pending.take().unwrap_or((n, String::new()));
            let part = line.trim();
            if let Some(head) = part.strip_suffix('\\') {
                text.push_str(head);
                text.push(' ');
                pending = Some((start, text));
            } else {
                text.push_str(part);
                out.push((start, Place::Fenced, text));
            }
        } else {
            for (k, span) in line.split('`').enumerate() {
                if k % 2 == 1 {
                    out.push((n, Place::Inline, span.to_string()));
                }
            }
        }
    }
    out
}

/// The words of a spikelane invocation in `text`, if it is one (after a `producer |`).
fn invocation(text: &str) -> Option<Vec<String>> {
    let text = text.split(" # ").next()?.trim();
    let text = text.rsplit(" | ").next()?.trim();
    // The shell's part: redirections, a following command, running in the background.
    let text = [" > ", " >> ", " 2> ", " < ", " && ", " ; "]
        .iter()
        .fold(text, |t, op| t.split(op).next().unwrap_or(t))
        .trim_end_matches('&')
        .trim();
    let rest = text
        .strip_prefix("spikelane ")
        .or_else(|| text.strip_prefix("cargo run --release -- "))?;
    let words: Vec<String> = std::iter::once("spikelane")
        .chain(rest.split_whitespace())
        .map(|w| {
            let w = w.replace(['[', ']'], "");
            let w = w
                .split('|')
                .next()
                .unwrap_or_default()
                .trim_end_matches("...");
            let placeholder =
                !w.is_empty() && w.chars().all(|c| c.is_ascii_uppercase() || c == '_');
            if placeholder {
                "1".into()
            } else {
                w.to_string()
            }
        })
        .filter(|w| !w.is_empty())
        .collect();
    Some(words)
}

/// An inline span of a subcommand and at most three more words (`spikelane extract`,
/// `spikelane run --format ngsim --input`) names the subcommand or a flag in prose: it must not
/// name a missing one, but may leave out what a whole command needs.
fn is_mention(words: &[String], e: &clap::Error) -> bool {
    use clap::error::ErrorKind;
    let short = words.len() <= 5;
    let incomplete = matches!(
        e.kind(),
        ErrorKind::MissingRequiredArgument | ErrorKind::InvalidValue | ErrorKind::MissingSubcommand
    ) && e.to_string().contains("required");
    short && incomplete
}

#[test]
fn every_readme_command_parses() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let mut checked = 0;
    let mut stale = Vec::new();
    for (line, place, text) in commands(&readme) {
        if let Some(words) = invocation(&text) {
            checked += 1;
            if let Err(e) = Cli::try_parse_from(&words)
                && !(place == Place::Inline && is_mention(&words, &e))
            {
                let why = e.to_string();
                stale.push(format!(
                    "README.md:{line}: `{text}`: {}",
                    why.lines().next().unwrap_or_default()
                ));
            }
        }
        let words: Vec<&str> = text.split_whitespace().collect();
        for pair in words.windows(2) {
            let (what, name) = (pair[0], pair[1]);
            let file = match what {
                "--bench" => [
                    "benches",
                    "datasets/benches",
                    "engine/benches",
                    "models/benches",
                ]
                .iter()
                .map(|d| root.join(d).join(format!("{name}.rs")))
                .find(|p| p.exists()),
                "--example" => ["examples", "engine/examples", "nir/examples"]
                    .iter()
                    .map(|d| root.join(d).join(format!("{name}.rs")))
                    .find(|p| p.exists()),
                _ => Some(root.join("README.md")),
            };
            if file.is_none() {
                stale.push(format!("README.md:{line}: `{what} {name}`: no such target"));
            }
        }
        for word in words.iter().filter(|w| w.starts_with("scripts/")) {
            if !root.join(word).exists() {
                stale.push(format!("README.md:{line}: `{word}` does not exist"));
            }
        }
    }
    assert!(
        checked >= 20,
        "only {checked} commands found: is the README read right?"
    );
    assert!(
        stale.is_empty(),
        "stale README commands:\n{}",
        stale.join("\n")
    );
}

/// The checker finds what it is there to find.
#[test]
fn a_stale_command_is_caught() {
    let readme = "```sh\nspikelane synth --minutes 10 \\\n  --seed 1\n```\nand `spikelane eval --modle m.ron --windows w.csv`\n";
    let found: Vec<(usize, Vec<String>)> = commands(readme)
        .into_iter()
        .filter_map(|(n, _, t)| invocation(&t).map(|w| (n, w)))
        .collect();
    assert_eq!(found.len(), 2);
    assert_eq!(found[0].0, 2);
    assert_eq!(
        found[0].1,
        ["spikelane", "synth", "--minutes", "10", "--seed", "1"]
    );
    for (_, words) in &found {
        let e = Cli::try_parse_from(words).unwrap_err();
        assert!(!is_mention(words, &e), "{words:?}: {e}");
    }
    // A mention may be incomplete, but not name what does not exist.
    let mention = invocation("spikelane extract").unwrap();
    assert!(is_mention(
        &mention,
        &Cli::try_parse_from(&mention).unwrap_err()
    ));
    let wrong = invocation("spikelane extrct").unwrap();
    assert!(!is_mention(
        &wrong,
        &Cli::try_parse_from(&wrong).unwrap_err()
    ));
    let ok = invocation("producer | spikelane stream --model m.ron --stdin [--threads N] # note")
        .unwrap();
    assert_eq!(
        ok,
        [
            "spikelane",
            "stream",
            "--model",
            "m.ron",
            "--stdin",
            "--threads",
            "1"
        ]
    );
    Cli::try_parse_from(&ok).unwrap();
}
