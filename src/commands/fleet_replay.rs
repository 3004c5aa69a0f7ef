//! `spikelane fleet-replay`: publishes a recording's vehicle states to the partitioned NATS
//! subjects that `spikelane stream --nats URL --worker K/N` reads ([`crate::fleet::replay`]),
//! frame by frame at `--speed` × real time (`0`: as fast as possible). The partitioning is the
//! workers' by default, so the two agree without further flags. A short summary goes to stderr,
//! `--json` prints it on stdout. SIGINT / SIGTERM stop it after the current frame (exit status
//! 130 / 143).

use crate::cli::values::FormatArg;
use crate::fleet::partition;
use crate::fleet::replay::{self, ReplayConfig};
use crate::pipeline::Format;
use crate::stream::signal::Stop;
use anyhow::{Context, bail};
use spikelane_datasets::ExtractConfig;
use spikelane_datasets::replay as recording;
use std::path::PathBuf;

/// Flags of `spikelane fleet-replay`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The NATS server (`nats://host:port`).
    #[arg(long, value_name = "URL")]
    pub nats: String,
    /// Recording format.
    #[arg(long, value_enum)]
    pub format: FormatArg,
    /// The recording (highD: a recording prefix or any of its files; NGSIM: the CSV).
    #[arg(long)]
    pub input: PathBuf,
    /// Multiple of real time (1: at the recording's frame rate); 0: as fast as possible.
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Most states per message (of one partition and one frame); 1: a message per state.
    /// Batches are the faster (README, "Streaming over NATS", *Speed*).
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..))]
    pub batch: u32,
    /// Partitions of the vehicles (the workers must use the same).
    #[arg(long, default_value_t = partition::DEFAULT_PARTITIONS, value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub partition_count: u32,
    /// Prefix of the subjects (`<prefix>.<partition>`).
    #[arg(long, default_value = partition::DEFAULT_SUBJECT_IN)]
    pub subject_in: String,
    /// Print the summary on stdout (JSON).
    #[arg(long)]
    pub json: bool,
}

/// Runs `spikelane fleet-replay`.
pub fn run(args: Args) -> anyhow::Result<()> {
    super::check_input("recording", &args.input)?;
    let trajectories = match Format::from(args.format) {
        Format::Ngsim => recording::ngsim_trajectories(&args.input, &ExtractConfig::default())?,
        Format::Highd => {
            let mut recordings = recording::highd_trajectories(std::slice::from_ref(&args.input))?;
            if recordings.len() != 1 {
                bail!(
                    "--input {}: {} highD recordings, give one",
                    args.input.display(),
                    recordings.len()
                );
            }
            recordings.pop().expect("one recording")
        }
    };
    let cfg = ReplayConfig {
        url: args.nats.clone(),
        subject_in: args.subject_in.clone(),
        partition_count: args.partition_count,
        batch: args.batch as usize,
        speed: args.speed,
    };
    let stop = Stop::on_signals().context("installing the SIGINT/SIGTERM handlers")?;
    let rate = trajectories.first().map_or(0.0, |t| t.frame_rate);
    let s = replay::publish(&cfg, &trajectories, &stop)?;
    eprintln!(
        "fleet-replay: {} states ({} Hz) of {} vehicles in {} messages to {}.<p> ({} \
         partitions) in {:.2} s ({:.0} states/s); {} states before warm-up not sent{}",
        s.states,
        rate,
        s.vehicles,
        s.messages,
        cfg.subject_in,
        cfg.partition_count,
        s.seconds,
        s.states_per_second,
        s.cold_states,
        s.interrupted_by
            .as_ref()
            .map_or(String::new(), |sig| format!(", stopped by {sig}"))
    );
    if args.json {
        println!("{}", serde_json::json!({ "summary": s }));
    }
    if let Some(signal) = stop.signal() {
        std::process::exit(Stop::exit_code(signal));
    }
    Ok(())
}
