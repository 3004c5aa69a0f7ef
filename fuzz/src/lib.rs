//! Seeded mutation fuzzing of spikelane's readers, on stable Rust (issue 18).
//!
//! A [`Target`] is a reader with its seed inputs (real files where they exist). Each case draws
//! a seed, mutates one or more of its files ([`mutate`]), writes them into a scratch directory
//! and runs the reader on a worker thread. A case fails when the reader
//! - panics (caught, with its message and location),
//! - takes longer than the time bound (a hang: the run stops there),
//! - holds more memory at its peak than 64 MiB + 64 times its input (measured by the counting
//!   allocator of [`alloc`]; past a hard limit the process aborts naming the case), or
//! - refuses the input with a message that does not name one of the case's files, is longer
//!   than 4,096 bytes (long values must be cut), says a clause twice, or misses what the
//!   target requires (for the datasets readers: the line and column of a value, see
//!   [`data_error`]), or accepts it with a result that breaks the target's invariants.
//!
//! Case `N` of a run with seed `S` is the same input on every machine: `--first-case N --cases 1
//! --save DIR` writes it out.
//!
//! # Adding a target
//!
//! A target is a [`Target`] value: a name, seed files and a function that runs the reader on a
//! [`Case`] and returns an [`Outcome`]. For the model file, say (in a crate that depends on
//! spikelane-models, or here with that dependency added):
//!
//! ```text
//! fn model_seeds() -> Vec<Seed> {
//!     vec![Seed::one("snn", "m.ron", include_bytes!("../seeds/snn.ron").to_vec())]
//! }
//! fn run_model(case: &Case) -> Outcome {
//!     match spikelane_models::load(&case.files[0]) {
//!         Ok(_) => Outcome::accepted(),
//!         Err(e) => Outcome::refused(format!("{e:#}"), kind_of_message(&format!("{e}"), case)),
//!     }
//! }
//! pub const MODEL: Target = Target { name: "model", about: "model file (RON)",
//!     seeds: model_seeds, run: run_model, file_named: true };
//! ```
//!
//! and add it to [`targets::all`] (or to the list of the binary that runs it). A stdin target
//! (JSON lines) writes its input as one file and feeds it to the parser; it sets `file_named`
//! to false and checks for `line N` in its own `run` instead.

pub mod alloc;
pub mod model_file;
pub mod mutate;
pub mod stdin;
pub mod targets;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spikelane_datasets::DataError;
use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// One seed input: named files (one for a CSV reader, three for a highD recording).
#[derive(Debug, Clone)]
pub struct Seed {
    pub name: String,
    pub files: Files,
}

impl Seed {
    /// A seed of one file.
    pub fn one(name: &str, file: &str, bytes: Vec<u8>) -> Self {
        Seed {
            name: name.into(),
            files: vec![(file.into(), bytes)],
        }
    }

    /// Total bytes.
    pub fn len(&self) -> usize {
        self.files.iter().map(|f| f.1.len()).sum()
    }

    /// True when every file is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// One case as the reader sees it: the scratch directory and the written files (in the seed's
/// order).
#[derive(Debug, Clone)]
pub struct Case {
    pub index: u64,
    pub dir: PathBuf,
    pub files: Vec<PathBuf>,
}

/// What a reader did with a case.
#[derive(Debug, Clone, Default)]
pub struct Outcome {
    /// The refusal, if the input was refused: the full message and a kind (the message with
    /// paths, numbers and values taken out) for counting distinct errors.
    pub error: Option<(String, String)>,
    /// What is wrong with the message or the result (empty when all is well).
    pub problems: Vec<String>,
}

impl Outcome {
    /// Accepted, nothing wrong.
    pub fn accepted() -> Self {
        Outcome::default()
    }

    /// Refused with `message`, of kind `kind`.
    pub fn refused(message: String, kind: String) -> Self {
        Outcome {
            error: Some((message, kind)),
            problems: Vec::new(),
        }
    }
}

/// A reader under test.
#[derive(Clone, Copy)]
pub struct Target {
    pub name: &'static str,
    pub about: &'static str,
    pub seeds: fn() -> Vec<Seed>,
    pub run: fn(&Case) -> Outcome,
    /// Whether a refusal must name one of the case's files (false for stdin).
    pub file_named: bool,
}

/// How to run a target.
#[derive(Debug, Clone)]
pub struct Options {
    pub cases: u64,
    pub first_case: u64,
    pub seed: u64,
    /// Time bound of one case.
    pub timeout: Duration,
    /// Where to write the inputs of failing cases (and of every case with `save_all`).
    pub save: Option<PathBuf>,
    pub save_all: bool,
    /// Print a line every this many cases (0: never).
    pub progress_every: u64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            cases: 1000,
            first_case: 0,
            seed: 18,
            timeout: Duration::from_secs(10),
            save: None,
            save_all: false,
            progress_every: 0,
        }
    }
}

/// Longest acceptable error message (bytes).
pub const MAX_MESSAGE: usize = 4096;

/// What a run found.
#[derive(Debug, Clone, Default)]
pub struct Figures {
    pub target: String,
    pub cases: u64,
    pub seconds: f64,
    pub accepted: u64,
    pub refused: u64,
    pub panics: u64,
    pub hangs: u64,
    pub over_memory: u64,
    /// Cases whose message or result had a problem.
    pub bad: u64,
    /// Distinct error kinds, with their counts.
    pub kinds: BTreeMap<String, u64>,
    /// Mutations applied, with their counts.
    pub mutations: BTreeMap<&'static str, u64>,
    pub longest_message: usize,
    pub slowest_case_ms: f64,
    /// Largest peak of live bytes of one case above what was live before it.
    pub peak_case_bytes: usize,
    /// Whether memory was measured (the counting allocator is installed).
    pub memory_measured: bool,
    /// The first failures, described.
    pub failures: Vec<String>,
}

impl Figures {
    /// Cases that failed.
    pub fn failed(&self) -> u64 {
        self.panics + self.hangs + self.over_memory + self.bad
    }

    /// One paragraph for people.
    pub fn summary(&self) -> String {
        let memory = if self.memory_measured {
            format!(
                "largest peak of a case {:.1} MiB",
                self.peak_case_bytes as f64 / (1 << 20) as f64
            )
        } else {
            "memory not measured".into()
        };
        format!(
            "{}: {} cases in {:.1} s: {} panics, {} hangs, {} over memory, {} bad messages or \
             results; {} refused ({} distinct error kinds), {} accepted; slowest case {:.0} ms, \
             longest message {} bytes, {memory}",
            self.target,
            self.cases,
            self.seconds,
            self.panics,
            self.hangs,
            self.over_memory,
            self.bad,
            self.refused,
            self.kinds.len(),
            self.accepted,
            self.slowest_case_ms,
            self.longest_message
        )
    }
}

thread_local! {
    static IN_WORKER: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

static LAST_PANIC: Mutex<Option<String>> = Mutex::new(None);

/// Panics on the worker thread are recorded, not printed; others are printed as usual.
fn install_panic_hook() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let default = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if IN_WORKER.with(|w| w.get()) {
                let msg = info
                    .payload()
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| info.payload().downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "(non-string payload)".into());
                let at = info
                    .location()
                    .map_or(String::new(), |l| format!(" at {}:{}", l.file(), l.line()));
                if let Ok(mut p) = LAST_PANIC.lock() {
                    *p = Some(format!("{msg}{at}"));
                }
            } else {
                default(info);
            }
        }));
    });
}

/// The random generator of case `case` of target `name` in a run seeded `seed`.
pub fn case_rng(seed: u64, name: &str, case: u64) -> ChaCha8Rng {
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    key[8..16].copy_from_slice(&case.to_le_bytes());
    for (i, b) in name.bytes().take(16).enumerate() {
        key[16 + i] = b;
    }
    ChaCha8Rng::from_seed(key)
}

/// Named files: (file name, bytes).
pub type Files = Vec<(String, Vec<u8>)>;

/// The mutated files of case `case`: the seed drawn and, per file, its bytes; and the mutations.
pub fn make_case(seeds: &[Seed], rng: &mut ChaCha8Rng) -> (String, Files, Vec<&'static str>) {
    let seed = &seeds[rng.random_range(0..seeds.len())];
    let mut files = seed.files.clone();
    let mut names = Vec::new();
    // Mutate one file, or (one time in five, with several files) each with probability 1/2.
    let n = files.len();
    let chosen: Vec<usize> = if n > 1 && rng.random_bool(0.2) {
        let c: Vec<usize> = (0..n).filter(|_| rng.random_bool(0.5)).collect();
        if c.is_empty() {
            vec![rng.random_range(0..n)]
        } else {
            c
        }
    } else {
        vec![rng.random_range(0..n)]
    };
    for i in chosen {
        names.extend(mutate::mutate(rng, &mut files[i].1));
    }
    (seed.name.clone(), files, names)
}

struct Job {
    case: Case,
}

struct Done {
    result: Result<Outcome, String>,
    peak: usize,
    elapsed: Duration,
}

/// Runs `opts.cases` cases of `target` (see the crate docs) and returns the figures.
pub fn run(target: &Target, opts: &Options) -> Figures {
    install_panic_hook();
    let seeds = (target.seeds)();
    assert!(!seeds.is_empty(), "target {} has no seeds", target.name);
    let scratch = scratch_dir();
    let (job_tx, job_rx) = mpsc::channel::<Job>();
    let (done_tx, done_rx) = mpsc::channel::<Done>();
    let run_fn = target.run;
    let worker = std::thread::Builder::new()
        .name(format!("fuzz-{}", target.name))
        .stack_size(64 << 20)
        .spawn(move || {
            IN_WORKER.with(|w| w.set(true));
            for job in job_rx {
                alloc::set_case(job.case.index);
                alloc::reset_peak();
                let before = alloc::current();
                let start = Instant::now();
                let result = catch_unwind(AssertUnwindSafe(|| run_fn(&job.case))).map_err(|_| {
                    LAST_PANIC
                        .lock()
                        .ok()
                        .and_then(|mut p| p.take())
                        .unwrap_or_else(|| "panic".into())
                });
                let elapsed = start.elapsed();
                let peak = alloc::peak().saturating_sub(before);
                if done_tx
                    .send(Done {
                        result,
                        peak,
                        elapsed,
                    })
                    .is_err()
                {
                    break;
                }
            }
        })
        .expect("a worker thread");

    let mut fig = Figures {
        target: target.name.into(),
        ..Figures::default()
    };
    let started = Instant::now();
    for index in opts.first_case..opts.first_case.saturating_add(opts.cases) {
        alloc::set_case(index);
        let mut rng = case_rng(opts.seed, target.name, index);
        let (seed_name, files, mutations) = make_case(&seeds, &mut rng);
        for m in &mutations {
            *fig.mutations.entry(m).or_default() += 1;
        }
        let dir = scratch.path().join(format!("{}", index % 2));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("a case directory");
        let mut paths = Vec::with_capacity(files.len());
        let mut input_bytes = 0;
        for (name, bytes) in &files {
            let p = dir.join(name);
            std::fs::write(&p, bytes).expect("writing a case file");
            input_bytes += bytes.len();
            paths.push(p);
        }
        let case = Case {
            index,
            dir: dir.clone(),
            files: paths,
        };
        let describe = |what: &str| {
            format!(
                "case {index} (seed {seed_name}, mutations {}): {what}",
                mutations.join("+")
            )
        };
        if opts.save_all {
            save(opts, target, &case);
        }
        job_tx
            .send(Job { case: case.clone() })
            .expect("the worker is alive");
        fig.cases += 1;
        let done = match done_rx.recv_timeout(opts.timeout) {
            Ok(d) => d,
            Err(_) => {
                fig.hangs += 1;
                fig.failures.push(describe(&format!(
                    "no answer within {:?} (hang)",
                    opts.timeout
                )));
                save(opts, target, &case);
                // The worker is stuck: stop here (the process exits with the figures).
                fig.seconds = started.elapsed().as_secs_f64();
                fig.memory_measured = alloc::installed();
                return fig;
            }
        };
        let ms = done.elapsed.as_secs_f64() * 1e3;
        fig.slowest_case_ms = fig.slowest_case_ms.max(ms);
        fig.peak_case_bytes = fig.peak_case_bytes.max(done.peak);
        let mut failed = false;
        if alloc::installed() && done.peak > (64 << 20) + 64 * input_bytes {
            fig.over_memory += 1;
            failed = true;
            fig.failures.push(describe(&format!(
                "peak {} MiB for {} bytes of input",
                done.peak >> 20,
                input_bytes
            )));
        }
        match done.result {
            Err(panic) => {
                fig.panics += 1;
                failed = true;
                fig.failures.push(describe(&format!("panic: {panic}")));
            }
            Ok(outcome) => {
                let mut problems = outcome.problems;
                match outcome.error {
                    None => fig.accepted += 1,
                    Some((message, kind)) => {
                        fig.refused += 1;
                        *fig.kinds.entry(kind).or_default() += 1;
                        fig.longest_message = fig.longest_message.max(message.len());
                        problems.extend(check_message(&message, &case, target.file_named));
                    }
                }
                if !problems.is_empty() {
                    fig.bad += 1;
                    failed = true;
                    fig.failures.push(describe(&problems.join("; ")));
                }
            }
        }
        if failed {
            save(opts, target, &case);
        }
        if opts.progress_every > 0 && fig.cases.is_multiple_of(opts.progress_every) {
            eprintln!(
                "{}: {} cases, {:.0} s, {} failed, {} MiB live",
                target.name,
                fig.cases,
                started.elapsed().as_secs_f64(),
                fig.failed(),
                alloc::current() >> 20
            );
        }
    }
    drop(job_tx);
    let _ = worker.join();
    fig.seconds = started.elapsed().as_secs_f64();
    fig.memory_measured = alloc::installed();
    fig
}

/// The scratch directory of a run: under `$SPIKELANE_FUZZ_TMP` if set, else in `/dev/shm` where
/// it is a directory (memory: a case writes its files and the reader reads them back, thousands
/// of times a second), else in the system's temporary directory.
fn scratch_dir() -> tempfile::TempDir {
    let base = std::env::var_os("SPIKELANE_FUZZ_TMP")
        .map(PathBuf::from)
        .or_else(|| Some(PathBuf::from("/dev/shm")).filter(|p| p.is_dir()));
    base.and_then(|b| {
        tempfile::Builder::new()
            .prefix("spikelane-fuzz")
            .tempdir_in(b)
            .ok()
    })
    .unwrap_or_else(|| tempfile::tempdir().expect("a scratch directory"))
}

fn save(opts: &Options, target: &Target, case: &Case) {
    let Some(root) = &opts.save else { return };
    let dir = root.join(format!("{}-case{}", target.name, case.index));
    if std::fs::create_dir_all(&dir).is_ok() {
        for p in &case.files {
            if let Some(name) = p.file_name() {
                let _ = std::fs::copy(p, dir.join(name));
            }
        }
    }
}

/// The problems of a refusal's message: empty, too long, naming none of the case's files (when
/// `file_named`), or saying a clause twice (`X: X`).
pub fn check_message(message: &str, case: &Case, file_named: bool) -> Vec<String> {
    let mut p = Vec::new();
    if message.trim().is_empty() {
        p.push("empty message".into());
    }
    if message.len() > MAX_MESSAGE {
        p.push(format!(
            "message of {} bytes (more than {MAX_MESSAGE})",
            message.len()
        ));
    }
    if file_named {
        let names = case
            .files
            .iter()
            .filter_map(|f| f.file_name())
            .map(|n| n.to_string_lossy().into_owned());
        let named = names.into_iter().any(|n| message.contains(&n))
            || message.contains(&case.dir.display().to_string());
        if !named {
            p.push(format!(
                "the message names none of the case's files: {}",
                head(message)
            ));
        }
    }
    let parts: Vec<&str> = message.split(": ").collect();
    if parts.windows(2).any(|w| w[0].len() >= 8 && w[0] == w[1]) {
        p.push(format!("a clause said twice: {}", head(message)));
    }
    p
}

fn head(s: &str) -> String {
    spikelane_datasets::text::excerpt_str(s)
}

/// The kind of a message: paths of the case taken out, quoted values and numbers replaced, so
/// that "line 12: cannot parse \"x\"" and "line 40: cannot parse \"y\"" are one kind.
pub fn kind_of_message(message: &str, case: &Case) -> String {
    let mut m = message.replace(&case.dir.display().to_string(), "");
    for f in &case.files {
        if let Some(n) = f.file_name() {
            m = m.replace(&*n.to_string_lossy(), "FILE");
        }
    }
    let mut out = String::with_capacity(m.len());
    let mut chars = m.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '`' => {
                // A name (column, file): kinds do not tell names apart.
                for d in chars.by_ref() {
                    if d == '`' {
                        break;
                    }
                }
                out.push_str("`…`");
            }
            '"' => {
                // A quoted value (Debug-escaped): skip to its closing quote.
                let mut escaped = false;
                for d in chars.by_ref() {
                    if escaped {
                        escaped = false;
                    } else if d == '\\' {
                        escaped = true;
                    } else if d == '"' {
                        break;
                    }
                }
                out.push_str("\"…\"");
            }
            c if c.is_ascii_digit() => {
                while chars
                    .peek()
                    .is_some_and(|d| d.is_ascii_digit() || *d == '.')
                {
                    chars.next();
                }
                out.push('#');
            }
            c => out.push(c),
        }
    }
    while out.contains("\"…\", \"…\"") {
        out = out.replace("\"…\", \"…\"", "\"…\"");
    }
    let mut kind: String = out.chars().take(160).collect();
    if out.chars().count() > 160 {
        kind.push('…');
    }
    kind
}

/// The outcome of a datasets reader's error, with the checks every [`DataError`] must pass: it
/// names a file; a value's error names the line (at least 1, and as `:LINE:` in the message)
/// and the column; a malformed row's names the line; parameters are not fuzzed, so an
/// `InvalidParameter` is a problem.
pub fn data_error(e: &DataError, case: &Case) -> Outcome {
    let message = e.to_string();
    let variant = match e {
        DataError::Io { .. } => "Io",
        DataError::MissingColumn { .. } => "MissingColumn",
        DataError::Parse { .. } => "Parse",
        DataError::Empty { .. } => "Empty",
        DataError::Inconsistent { .. } => "Inconsistent",
        DataError::InvalidParameter { .. } => "InvalidParameter",
        DataError::Record { .. } => "Record",
    };
    let mut problems = Vec::new();
    if e.path().is_none() {
        problems.push(format!("no file in {variant} error: {}", head(&message)));
    }
    match e {
        DataError::Parse { column, .. } if column.is_empty() => {
            problems.push(format!("no column: {}", head(&message)));
        }
        DataError::InvalidParameter { .. } => {
            problems.push(format!(
                "parameter error on a data file: {}",
                head(&message)
            ));
        }
        _ => {}
    }
    if let Some(line) = e.line()
        && (line == 0 || !message.contains(&format!(":{line}:")))
    {
        problems.push(format!("no line number: {}", head(&message)));
    }
    if std::error::Error::source(e).is_some() {
        problems.push("has a source (printed twice under {:#})".into());
    }
    Outcome {
        error: Some((
            message.clone(),
            format!("{variant}: {}", kind_of_message(&message, case)),
        )),
        problems,
    }
}

/// The first file of a case.
pub fn first(case: &Case) -> &Path {
    &case.files[0]
}
