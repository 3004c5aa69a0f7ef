//! `spikelane serve`: the live demo in the browser (README "Live demo"). An HTTP server on
//! `--bind`:`--port` (127.0.0.1:8080; port 0 takes a free one) serves one page and the
//! Server-Sent Events feed `GET /events` ([`spikelane_serve`], events in [`crate::live`]),
//! and prints its URL on stdout.
//!
//! The stream is `spikelane stream`'s ([`crate::pipeline::stream`]), paced at `--speed` times
//! real time: by default over the embedded synthetic highway as `spikelane run` generates it,
//! or over `--format`/`--input` recordings, or over JSON lines on `--stdin`. The SNN is
//! `--model`, else `spikelane-out/snn.ron` when `spikelane run` made one, else one trained on
//! the fly on the replayed recordings as `spikelane run` trains it; the log says which;
//! `--baseline` adds the curves of ESN or LSTM model files (replays). The
//! stream starts when the first client connects to the feed (so that it misses nothing); when
//! it ends the page stays up with its last state. SIGINT / SIGTERM stop the stream and
//! the server (every feed is closed, so open clients do not hold the shutdown), print the
//! stream's summary and exit with 130 / 143.

use crate::cli::values::FormatArg;
use crate::live::Feed;
use crate::live::baselines::Baseline;
use crate::live::panel::{self, Panel};
use crate::pipeline::stream::{self, StreamJob, StreamModel, StreamSource};
use crate::pipeline::{Format, Recordings, demo};
use crate::stream::lines::Input;
use crate::stream::signal::Stop;
use crate::stream::sink::LiveOut;
use anyhow::Context;
use spikelane_engine::EnergyPreset;
use spikelane_serve::Hub;
use std::io::Write;
use std::net::IpAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// The energy preset of the panel.
const PANEL_PRESET: &str = "cmos45-fp32";

/// Flags of `spikelane serve`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Address to listen on.
    #[arg(long, default_value = "127.0.0.1")]
    pub bind: IpAddr,
    /// Port to listen on (0: a free port, printed with the URL).
    #[arg(long, default_value_t = 8080)]
    pub port: u16,
    /// Model file (RON, an SNN); default: spikelane-out/snn.ron when `spikelane run` made one,
    /// else an SNN trained on the fly on the replayed recordings.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Recording format (default: the embedded synthetic highway).
    #[arg(long, value_enum, requires = "input")]
    pub format: Option<FormatArg>,
    /// Recording files (highD: a recording prefix or any of its files; NGSIM: the CSV).
    #[arg(long, num_args = 1.., requires = "format")]
    pub input: Vec<PathBuf>,
    /// Read JSON lines from stdin (as `spikelane stream --stdin`) instead of a recording.
    #[arg(long, conflicts_with_all = ["format", "input"], requires = "model")]
    pub stdin: bool,
    /// Frames per second of stdin states.
    #[arg(long, default_value_t = 10.0)]
    pub frame_rate: f64,
    /// Replay at this many times real time.
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// ESN or LSTM model files whose probabilities are drawn next to the SNN's (replays).
    #[arg(long, num_args = 1.., conflicts_with = "stdin")]
    pub baseline: Vec<PathBuf>,
    /// Events a client may fall behind before it loses the oldest (counted as dropped).
    #[arg(long, default_value_t = 4096)]
    pub buffer: usize,
}

/// The model the stream runs, with the extraction its recordings are read with.
use super::stream::LoadedModel as Model;

/// Runs `spikelane serve`.
pub fn run(args: Args) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.speed.is_finite() && args.speed > 0.0,
        "--speed must be positive, got {}",
        args.speed
    );
    let defaults = demo::run_defaults();
    let highway_dir = tempfile::tempdir().context("creating a directory for the highway")?;
    let recordings = match (args.stdin, args.format) {
        (true, _) => None,
        (false, Some(format)) => {
            let recordings = Recordings {
                format: format.into(),
                inputs: args.input.clone(),
            };
            check_recordings(&recordings)?;
            Some(recordings)
        }
        (false, None) => {
            tracing::info!("replaying the embedded synthetic highway (spikelane run's default)");
            Some(demo::highway(&defaults, highway_dir.path())?)
        }
    };
    let model = model(&args, &defaults, recordings.as_ref())?;
    let job = StreamJob {
        pace: Some(args.speed),
        threads: 1,
        ..StreamJob::default()
    };
    let preset = EnergyPreset::builtin(PANEL_PRESET)?;
    let network = &model.network;
    let dense_pj = panel::dense_update_pj(network, job.mode, &preset)?;
    let baselines = args
        .baseline
        .iter()
        .map(|path| Baseline::load(path, model.step_s))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let hub = Arc::new(Hub::new(args.buffer));
    let panel = Panel::new(&preset.name, dense_pj);
    let feed = Feed::new(hub.clone(), panel, baselines, model.step_s);

    let stop = Stop::on_signals().context("installing the SIGINT/SIGTERM handlers")?;
    let listener = std::net::TcpListener::bind((args.bind, args.port))
        .with_context(|| format!("listening on {}:{}", args.bind, args.port))?;
    let url = format!("http://{}/", listener.local_addr()?);
    let mut stdout = std::io::stdout().lock();
    writeln!(stdout, "spikelane serve: {url}").and_then(|()| stdout.flush())?;
    drop(stdout);
    tracing::info!("serving the live demo on {url} (Ctrl-C stops it)");

    let failed = Arc::new(AtomicBool::new(false));
    let served_hub = hub.clone();
    let streamed = std::thread::scope(|scope| {
        let streaming = scope.spawn(|| {
            tracing::info!("the stream starts when the first client connects to {url}");
            while hub.stats().connections == 0 && stop.signal().is_none() {
                stop.sleep(Duration::from_millis(10));
            }
            if stop.signal().is_some() {
                return Ok(());
            }
            let result = run_stream(
                &job,
                &model,
                recordings.as_ref(),
                args.frame_rate,
                &feed,
                &stop,
            );
            match &result {
                Ok(()) if stop.signal().is_none() => {
                    tracing::info!("the stream ended; serving its last state until Ctrl-C");
                }
                Ok(()) => {}
                Err(_) => failed.store(true, Ordering::SeqCst),
            }
            result
        });
        let (until_stop, until_failed) = (stop.clone(), failed.clone());
        let served = spikelane_serve::serve_until(listener, served_hub, move || {
            until_stop.signal().is_some() || until_failed.load(Ordering::SeqCst)
        });
        let streamed = streaming.join().expect("the stream thread does not panic");
        served.context("serving")?;
        streamed
    });
    streamed?;
    // Removed before `exit`, which runs no destructor.
    drop(highway_dir);
    if let Some(signal) = stop.signal() {
        std::process::exit(Stop::exit_code(signal));
    }
    Ok(())
}

/// An error now, before the server starts, when a recording named cannot be found (the
/// stream reads them once a client connects).
fn check_recordings(recordings: &Recordings) -> anyhow::Result<()> {
    match recordings.format {
        Format::Highd => {
            spikelane_datasets::highd::recordings(&recordings.inputs)
                .map_err(|e| anyhow::anyhow!("{e}"))?;
        }
        Format::Ngsim => {
            for path in &recordings.inputs {
                super::check_input("recording", path)?;
            }
        }
    }
    Ok(())
}

/// `--model`, else `spikelane-out/snn.ron`, else an SNN trained on `recordings`.
fn model(
    args: &Args,
    defaults: &crate::pipeline::study::StudyConfig,
    recordings: Option<&Recordings>,
) -> anyhow::Result<Model> {
    let made_by_run = defaults.out.join("snn.ron");
    let path = args
        .model
        .clone()
        .or_else(|| made_by_run.is_file().then_some(made_by_run.clone()));
    if let Some(path) = path {
        super::check_input("model file", &path)?;
        tracing::info!("streaming through the SNN of {}", path.display());
        return super::stream::load_model(&path);
    }
    let recordings = recordings.context("--stdin needs --model")?;
    tracing::info!(
        "no {} (`spikelane run` writes one): training an SNN on the replayed recordings first, \
         as `spikelane run` does",
        made_by_run.display()
    );
    let (snn, norm) = demo::train_snn(defaults, recordings)?;
    Ok(Model {
        network: snn.to_network()?,
        norm,
        step_s: defaults.extract.window.step_s,
        extract: defaults.extract.clone(),
        integer: None,
        policy: None,
    })
}

/// Streams into `feed` until the source ends or `stop` (stdin at `frame_rate`); its summary
/// goes to the feed and stderr.
fn run_stream(
    job: &StreamJob,
    model: &Model,
    recordings: Option<&Recordings>,
    frame_rate: f64,
    feed: &Arc<Feed>,
    stop: &Stop,
) -> anyhow::Result<()> {
    let stream_model = StreamModel {
        network: &model.network,
        norm: &model.norm,
        step_s: model.step_s,
        integer: model.integer,
        policy: model.policy.as_ref(),
    };
    let mut out = LiveOut::new(feed.writer());
    let mut watch = feed.watch();
    let streamed = match recordings {
        Some(recordings) => {
            let source = StreamSource::Recordings {
                recordings,
                extract: &model.extract,
                scored: None,
                watch: Some(&mut watch),
            };
            stream::stream(job, stream_model, source, &mut out, stop)?
        }
        None => {
            let (mut stdin, fd) = super::stream::raw_stdin()?;
            let source = StreamSource::Lines {
                input: Input {
                    reader: &mut stdin,
                    #[cfg(unix)]
                    fd: Some(fd),
                },
                frame_rate,
                strict: false,
            };
            stream::stream(job, stream_model, source, &mut out, stop)?
        }
    };
    feed.finish(&streamed.summary)?;
    eprintln!("{}", streamed.summary.human());
    Ok(())
}
