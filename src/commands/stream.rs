//! `spikelane stream`: real-time intention prediction (DESIGN §6) on a replayed highD / NGSIM
//! recording (at maximum speed, or paced with `--realtime`) or on JSON lines from stdin (schema
//! in [`crate::stream::source`]).
//!
//! Output: one JSON line per update ([`crate::stream::record`]), written as it is computed, on
//! stdout or appended to `--out PATH` (a FIFO or device is written through,
//! [`crate::stream::sink`]). A short human summary goes to stderr; `--json` prints the full
//! summary ([`crate::stream::StreamSummary`]) as the last stdout line (`{"summary": {...}}`),
//! `--summary FILE` writes it (pretty, atomically). SIGINT / SIGTERM stop the stream with
//! everything computed written and the summary printed; the exit status is then 130 / 143.
//! A malformed JSON line is reported with its number and skipped (counted), or stops the stream
//! with `--strict`. `--threads N` shards stdin's vehicles over `N` workers
//! ([`crate::stream::lines`]). `--nats URL --worker K/N` (or `--partitions LIST`) runs as one
//! worker of a fleet instead: the same JSON states from its partitions' NATS subjects, the same
//! update records published to `--subject-out` ([`crate::fleet::worker`]), until stopped.
//! `--plot VEHICLE --plot-out FILE.svg` draws the vehicle's three probabilities over time with
//! its lane changes marked.
//!
//! Recordings are read, and their lane changes found and scored (horizon `H` included), with
//! the extraction parameters the model's provenance records (those of its windows), or with the
//! defaults for a model that records none. The work is the stream stage
//! ([`crate::pipeline::stream`]).

use crate::cli::values::{FormatArg, StreamEncoderArg, WorkerSlot};
use crate::fleet::partition::{self, Share};
use crate::fleet::worker::WorkerConfig;
use crate::interchange::{self, Loaded};
use crate::pipeline::Recordings;
use crate::pipeline::extract::ExtractRecord;
use crate::pipeline::stream::{self, StreamJob, StreamModel, StreamSource};
use crate::stream::lines::Input;
use crate::stream::signal::Stop;
use crate::stream::sink::{self, LiveOut};
use crate::stream::{Encoding, Mode};
use anyhow::Context;
use spikelane_datasets::ExtractConfig;
use spikelane_engine::Network;
use spikelane_models::Normalisation;
use spikelane_models::alarm::Calibrated;
use spikelane_models::quantise::IntegerMode;
use std::collections::HashSet;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The sources a NATS-only flag conflicts with (clap drops `requires = "nats"` when a flag
/// that conflicts with `--nats` is given, so they are named as conflicts too).
const NOT_NATS: [&str; 2] = ["stdin", "format"];

/// Flags of `spikelane stream`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model file (RON, an SNN), a network file (`spikelane import`) or a NIR graph (`.nir`).
    #[arg(long)]
    pub model: PathBuf,
    /// Recording format.
    #[arg(long, value_enum, requires = "input")]
    pub format: Option<FormatArg>,
    /// Recording files (highD: a recording prefix or any of its files; NGSIM: the CSV).
    #[arg(long, num_args = 1..)]
    pub input: Vec<PathBuf>,
    /// Read JSON lines from stdin instead of a recording.
    #[arg(long, conflicts_with_all = ["format", "input"])]
    pub stdin: bool,
    /// Run as a NATS worker: read states from the partitioned subjects of the server at URL
    /// (`nats://host:port`) and publish the updates (see README, "Streaming over NATS").
    #[arg(long, value_name = "URL", conflicts_with_all = ["format", "input", "stdin", "out", "threads", "plot"])]
    pub nats: Option<String>,
    /// With `--nats`: this worker's share, worker K of N (the partitions p with p mod N = K).
    #[arg(
        long,
        value_name = "K/N",
        requires = "nats",
        conflicts_with = "partitions",
        conflicts_with_all = NOT_NATS
    )]
    pub worker: Option<WorkerSlot>,
    /// With `--nats`: the partitions this worker owns, e.g. `0-3,9` (instead of `--worker`).
    #[arg(long, value_name = "LIST", requires = "nats", conflicts_with_all = NOT_NATS)]
    pub partitions: Option<String>,
    /// With `--nats`: partitions of the vehicles (producers must use the same) [default: 256,
    /// fleet-replay's].
    #[arg(long, requires = "nats", conflicts_with_all = NOT_NATS, value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub partition_count: Option<u32>,
    /// With `--nats`: prefix of the input subjects (`<prefix>.<partition>`) [default:
    /// spikelane.states].
    #[arg(long, requires = "nats", conflicts_with_all = NOT_NATS)]
    pub subject_in: Option<String>,
    /// With `--nats`: the subject the updates are published to [default: spikelane.updates].
    #[arg(long, requires = "nats", conflicts_with_all = NOT_NATS)]
    pub subject_out: Option<String>,
    /// Pace a replayed recording in real time (frame by frame at its frame rate).
    #[arg(long)]
    pub realtime: bool,
    /// Run the network without resets (different from the offline windows).
    #[arg(long)]
    pub continuous: bool,
    /// How each model step enters the engine: every feature every step (direct, the paper's),
    /// or send-on-delta (a feature only when it moved by more than `--delta`).
    #[arg(long, value_enum, default_value_t = StreamEncoderArg::Direct)]
    pub encoder: StreamEncoderArg,
    /// Send-on-delta threshold for every feature (normalised units).
    #[arg(long, default_value_t = 0.1)]
    pub delta: f32,
    /// Frames per second of stdin states (recordings know their own).
    #[arg(long, default_value_t = 10.0)]
    pub frame_rate: f64,
    /// Evict vehicles unseen for this many seconds.
    #[arg(long, default_value_t = StreamJob::default().evict_after_s)]
    pub evict_after: f64,
    /// Consecutive agreeing updates that make a prediction stable (anticipation, false alarms).
    #[arg(long, default_value_t = StreamJob::default().stable_updates)]
    pub stable: u32,
    /// Grace after a crossing during which a stable prediction of it is not a false alarm (s).
    #[arg(long, default_value_t = StreamJob::default().grace_s)]
    pub grace: f64,
    /// Score (anticipation, false alarms) only these vehicles: a CSV with a `source,vehicle`
    /// header, as in the windows CSV (e.g. the test split's); every vehicle is still streamed.
    #[arg(long, conflicts_with = "stdin")]
    pub score_vehicles: Option<PathBuf>,
    /// Stop at the first malformed input line.
    #[arg(long)]
    pub strict: bool,
    /// Append the updates to this file instead of stdout (a FIFO or device is written through).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the full summary as the last stdout line (JSON), whatever `--out` is.
    #[arg(long)]
    pub json: bool,
    /// Write the full summary (pretty JSON) to this file.
    #[arg(long)]
    pub summary: Option<PathBuf>,
    /// Worker threads for `--stdin` (vehicles sharded by a hash of their id); default: the
    /// available cores.
    #[arg(long, value_parser = clap::value_parser!(u16).range(1..=1024))]
    pub threads: Option<u16>,
    /// Plot this vehicle's probabilities over time.
    #[arg(long, requires = "plot_out")]
    pub plot: Option<String>,
    /// The SVG file of `--plot`.
    #[arg(long)]
    pub plot_out: Option<PathBuf>,
}

/// The `(source, vehicle)` pairs of a CSV with `source` and `vehicle` columns (a header row;
/// other columns are ignored, so the windows CSV itself works too).
fn read_vehicle_list(path: &Path) -> anyhow::Result<HashSet<(String, String)>> {
    let mut reader = csv::Reader::from_path(path)
        .with_context(|| format!("opening the vehicle list {}", path.display()))?;
    let headers = reader
        .headers()
        .with_context(|| format!("{}: reading the header", path.display()))?
        .clone();
    let column = |name: &str| {
        headers
            .iter()
            .position(|h| h.trim() == name)
            .with_context(|| {
                format!(
                    "{}: line 1: no `{name}` column (need `source` and `vehicle`)",
                    path.display()
                )
            })
    };
    let (source, vehicle) = (column("source")?, column("vehicle")?);
    let mut vehicles = HashSet::new();
    for record in reader.records() {
        let record = record.with_context(|| format!("{}: malformed CSV", path.display()))?;
        let line = record.position().map_or(0, csv::Position::line);
        let field = |i: usize, name: &str| {
            record
                .get(i)
                .map(|v| v.trim().to_string())
                .filter(|v| !v.is_empty())
                .with_context(|| format!("{}: line {line}: empty `{name}`", path.display()))
        };
        vehicles.insert((field(source, "source")?, field(vehicle, "vehicle")?));
    }
    Ok(vehicles)
}

impl Args {
    /// The stream these flags describe (the source aside).
    pub fn job(&self) -> StreamJob {
        StreamJob {
            mode: if self.continuous {
                Mode::Continuous
            } else {
                Mode::Windowed
            },
            encoding: match self.encoder {
                StreamEncoderArg::Direct => Encoding::Direct,
                StreamEncoderArg::Delta => Encoding::Delta(self.delta),
            },
            evict_after_s: self.evict_after,
            stable_updates: self.stable,
            grace_s: self.grace,
            pace: self.realtime.then_some(1.0),
            plot: self.plot.clone(),
            threads: self.threads.map_or_else(
                || std::thread::available_parallelism().map_or(1, usize::from),
                usize::from,
            ),
        }
    }
}

/// The extraction parameters of the model's windows, as its provenance records them.
fn recorded_extraction(
    file: &spikelane_models::ModelFile,
    path: &Path,
) -> anyhow::Result<Option<ExtractConfig>> {
    let Some(text) = &file.provenance.extract_meta else {
        return Ok(None);
    };
    let origin = format!("{}: provenance.extract_meta", path.display());
    Ok(Some(
        ExtractRecord::parse(text.clone(), &origin)?.meta.config,
    ))
}

/// What `stream` runs: the network, the normalisation before it, the model step and the
/// extraction parameters recordings are read and scored with.
pub(crate) struct LoadedModel {
    pub network: Network,
    pub norm: Normalisation,
    pub step_s: f64,
    pub extract: ExtractConfig,
    /// A quantised SNN's fixed point (`None`: f32).
    pub integer: Option<IntegerMode>,
    /// The model's calibrated alarm policy (`None`: the most probable class).
    pub policy: Option<Calibrated>,
}

/// Reads an SNN model file, a network file or a `.nir` graph ([`interchange::load`]). An SNN
/// brings its normalisation and the extraction its provenance records (else the defaults); an
/// imported network takes raw features (identity normalisation) on the default extraction's
/// step and parameters.
pub(crate) fn load_model(path: &Path) -> anyhow::Result<LoadedModel> {
    match interchange::load(path)? {
        Loaded::Model(file) => {
            let network = file
                .snn(path)?
                .to_network()
                .with_context(|| format!("{}: cannot run on the engine", path.display()))?;
            let (extract, step_s) = match recorded_extraction(&file, path)? {
                Some(cfg) => {
                    let step = cfg.window.step_s;
                    (cfg, step)
                }
                None => {
                    tracing::info!(
                        "{} records no extraction: recordings are read and scored with the \
                         default extraction parameters",
                        path.display()
                    );
                    // The step as written (the f32's shortest decimal, e.g. 0.1, not
                    // 0.10000000149), so that the step grid is the one the windows were
                    // extracted on.
                    (
                        ExtractConfig::default(),
                        file.step_seconds.to_string().parse()?,
                    )
                }
            };
            Ok(LoadedModel {
                network,
                norm: file.normalisation.clone(),
                step_s,
                extract,
                integer: file.quantisation.as_ref().map(|q| q.mode()),
                policy: file.policy.clone(),
            })
        }
        Loaded::Network(file) => {
            file.check_fits_windows(path)?;
            let extract = ExtractConfig::default();
            tracing::info!(
                "{}: an imported network, run on raw features with the default extraction (step {} s, horizon {} s)",
                path.display(),
                extract.window.step_s,
                extract.window.horizon_s
            );
            Ok(LoadedModel {
                network: file.network,
                norm: Normalisation::identity(),
                step_s: extract.window.step_s,
                extract,
                integer: None,
                policy: None,
            })
        }
    }
}

/// Runs `spikelane stream`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let job = args.job();
    super::check_input("model file", &args.model)?;
    let mut inputs = vec![args.model.as_path()];
    inputs.extend(args.input.iter().map(PathBuf::as_path));
    inputs.extend(args.score_vehicles.as_deref());
    for (flag, path) in [("--out", &args.out), ("--plot-out", &args.plot_out)] {
        if let Some(path) = path {
            crate::output::check_out(flag, path, &inputs)?;
        }
    }
    let loaded = load_model(&args.model)?;
    let model = StreamModel {
        network: &loaded.network,
        norm: &loaded.norm,
        step_s: loaded.step_s,
        integer: loaded.integer,
        policy: loaded.policy.as_ref(),
    };
    let extract = loaded.extract;
    let stop = Stop::on_signals().context("installing the SIGINT/SIGTERM handlers")?;
    let dest = match &args.out {
        Some(path) => sink::open_out(path)?,
        None => sink::stdout()?,
    };
    let mut out = LiveOut::new(dest);
    let streamed = if let Some(url) = &args.nats {
        let count = args
            .partition_count
            .unwrap_or(partition::DEFAULT_PARTITIONS);
        let share = match (&args.worker, &args.partitions) {
            (Some(w), _) => Share::worker(w.k, w.n, count)?,
            (None, Some(list)) => Share::list(list, count)?,
            (None, None) => anyhow::bail!("--nats needs --worker K/N or --partitions LIST"),
        };
        let cfg = WorkerConfig {
            url: url.clone(),
            subject_in: (args.subject_in.as_deref())
                .unwrap_or(partition::DEFAULT_SUBJECT_IN)
                .to_string(),
            subject_out: (args.subject_out.as_deref())
                .unwrap_or(partition::DEFAULT_SUBJECT_OUT)
                .to_string(),
            share,
            frame_rate: args.frame_rate,
            strict: args.strict,
        };
        let mut ready = |subjects: &[String]| {
            eprintln!(
                "stream: listening on {} subjects {}.<p> ({} of {} partitions: {}), publishing \
                 updates to {}",
                subjects.len(),
                cfg.subject_in,
                cfg.share.owned.len(),
                cfg.share.count,
                short_list(&cfg.share.owned),
                cfg.subject_out
            );
        };
        let source = StreamSource::Nats {
            cfg: &cfg,
            ready: &mut ready,
        };
        stream::stream(&job, model, source, &mut out, &stop)?
    } else if args.stdin {
        let (mut stdin, fd) = raw_stdin()?;
        let source = StreamSource::Lines {
            input: Input {
                reader: &mut stdin,
                #[cfg(unix)]
                fd: Some(fd),
            },
            frame_rate: args.frame_rate,
            strict: args.strict,
        };
        stream::stream(&job, model, source, &mut out, &stop)?
    } else {
        let format = args
            .format
            .context("give --format and --input, or --stdin")?;
        let recordings = Recordings {
            format: format.into(),
            inputs: args.input.clone(),
        };
        let scored = args
            .score_vehicles
            .as_deref()
            .map(read_vehicle_list)
            .transpose()?;
        let source = StreamSource::Recordings {
            recordings: &recordings,
            extract: &extract,
            scored: scored.as_ref(),
            watch: None,
        };
        stream::stream(&job, model, source, &mut out, &stop)?
    };
    let summary = &streamed.summary;
    eprintln!("{}", summary.human());
    if let Some(path) = &args.summary {
        crate::output::write_text(path, &serde_json::to_string_pretty(summary)?)?;
    }
    if args.json {
        let mut line = serde_json::to_vec(&serde_json::json!({ "summary": summary }))?;
        line.push(b'\n');
        if args.out.is_some() {
            let mut stdout = std::io::stdout().lock();
            stdout.write_all(&line).context("writing stdout")?;
            stdout.flush().context("writing stdout")?;
        } else {
            out.write_now(&line)?;
        }
    }
    if let (Some(plot), Some(path)) = (&streamed.plot, &args.plot_out) {
        plot.write(path)?;
    }
    if let Some(signal) = stop.signal() {
        std::process::exit(Stop::exit_code(signal));
    }
    Ok(())
}

/// `0, 2, 4, ...` for a person: the first few partitions of a share.
fn short_list(owned: &[u32]) -> String {
    let mut s: Vec<String> = owned.iter().take(6).map(u32::to_string).collect();
    if owned.len() > 6 {
        s.push(format!("... {}", owned[owned.len() - 1]));
    }
    s.join(", ")
}

/// Standard input as a file read directly (no buffer in between, so that polling it is exact),
/// and its descriptor.
#[cfg(unix)]
pub(crate) fn raw_stdin() -> anyhow::Result<(std::fs::File, std::os::fd::RawFd)> {
    use std::os::fd::{AsFd, AsRawFd};
    let fd = std::io::stdin()
        .as_fd()
        .try_clone_to_owned()
        .context("duplicating stdin")?;
    let raw = fd.as_raw_fd();
    Ok((std::fs::File::from(fd), raw))
}

#[cfg(not(unix))]
pub(crate) fn raw_stdin() -> anyhow::Result<(std::io::Stdin, ())> {
    Ok((std::io::stdin(), ()))
}
