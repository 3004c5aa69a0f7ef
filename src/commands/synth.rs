//! `spikelane synth`: generates the embedded synthetic highway as highD recordings
//! (`NN_tracks.csv`, `NN_tracksMeta.csv`, `NN_recordingMeta.csv`) and reports how many vehicles
//! and lane changes each holds.
//!
//! With `--json`, stdout carries one JSON object: `seed`, `seconds` (wall time), `recordings`
//! (per recording: `id`, `files`, `frames`, `vehicles`, `cars`, `trucks`, `lane_changes`) and
//! `lane_changes` (the total); `lane_changes` objects have the keys `upper_left`, `upper_right`,
//! `lower_left`, `lower_right` (direction 1 = upper, 2 = lower; left/right as the driver sees it).

use anyhow::Context;
use serde::Serialize;
use spikelane_datasets::synth::{self, LaneChangeCounts, SynthConfig};
use std::path::PathBuf;
use std::time::Instant;

/// Flags of `spikelane synth`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output directory for the highD-format recordings.
    #[arg(long)]
    pub out: PathBuf,
    /// Number of recordings [default: 1].
    #[arg(long)]
    pub recordings: Option<u32>,
    /// Minutes of traffic per recording [default: 20].
    #[arg(long)]
    pub minutes: Option<f64>,
    /// Seed of every random choice [default: 42].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Demand per driving direction, vehicles per hour [default: 3000].
    #[arg(long)]
    pub flow: Option<f64>,
    /// Share of trucks, 0 to 1 [default: 0.2].
    #[arg(long)]
    pub truck_share: Option<f64>,
    /// Print a machine-readable summary on stdout.
    #[arg(long)]
    pub json: bool,
}

impl Args {
    /// The configuration: the defaults of [`SynthConfig`] with the given flags applied.
    pub fn config(&self) -> SynthConfig {
        let d = SynthConfig::default();
        SynthConfig {
            recordings: self.recordings.unwrap_or(d.recordings),
            minutes: self.minutes.unwrap_or(d.minutes),
            seed: self.seed.unwrap_or(d.seed),
            flow_per_direction: self.flow.unwrap_or(d.flow_per_direction),
            truck_share: self.truck_share.unwrap_or(d.truck_share),
            ..d
        }
    }
}

/// What one recording holds.
#[derive(Debug, Serialize)]
struct RecordingSummary {
    id: u32,
    files: Vec<PathBuf>,
    frames: u32,
    vehicles: u32,
    cars: u32,
    trucks: u32,
    lane_changes: LaneChangeCounts,
}

/// The summary of a run.
#[derive(Debug, Serialize)]
struct Summary {
    seed: u64,
    seconds: f64,
    recordings: Vec<RecordingSummary>,
    lane_changes: LaneChangeCounts,
}

/// Runs `spikelane synth`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let cfg = args.config();
    let started = Instant::now();
    let recordings = synth::generate(&cfg)?;
    let mut summary = Summary {
        seed: cfg.seed,
        seconds: 0.0,
        recordings: Vec::new(),
        lane_changes: LaneChangeCounts::default(),
    };
    for rec in &recordings {
        let files = synth::write_highd(&args.out, rec)
            .with_context(|| format!("writing recording {:02}", rec.meta.id))?;
        let counts = LaneChangeCounts::of(&rec.lane_changes);
        summary.lane_changes.add(&counts);
        summary.recordings.push(RecordingSummary {
            id: rec.meta.id,
            files: files.to_vec(),
            frames: cfg.frames(),
            vehicles: rec.meta.num_vehicles,
            cars: rec.meta.num_cars,
            trucks: rec.meta.num_trucks,
            lane_changes: counts,
        });
    }
    summary.seconds = started.elapsed().as_secs_f64();
    let c = summary.lane_changes;
    tracing::info!(
        "wrote {} recording(s) to {} in {:.1} s: {} lane changes",
        recordings.len(),
        args.out.display(),
        summary.seconds,
        c.total()
    );
    if args.json {
        println!("{}", serde_json::to_string(&summary)?);
    } else {
        println!(
            "{} recording(s), {} vehicles, {} lane changes in {:.1} s",
            recordings.len(),
            summary.recordings.iter().map(|r| r.vehicles).sum::<u32>(),
            c.total(),
            summary.seconds
        );
        println!(
            "  direction 1 (upper, towards -x): {} left, {} right",
            c.upper_left, c.upper_right
        );
        println!(
            "  direction 2 (lower, towards +x): {} left, {} right",
            c.lower_left, c.lower_right
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: Args,
    }

    #[test]
    fn flags_default_to_the_library_defaults() {
        let cli = Cli::parse_from(["synth", "--out", "x"]);
        assert_eq!(cli.args.config(), SynthConfig::default());
        let cli = Cli::parse_from(["synth", "--out", "x", "--minutes", "2", "--seed", "9"]);
        let cfg = cli.args.config();
        assert_eq!((cfg.minutes, cfg.seed), (2.0, 9));
    }

    #[test]
    fn writes_every_recording_and_refuses_bad_flags() {
        let dir = tempfile::tempdir().unwrap();
        let args = |truck_share: f64| Args {
            out: dir.path().to_path_buf(),
            recordings: Some(2),
            minutes: Some(0.1),
            seed: None,
            flow: None,
            truck_share: Some(truck_share),
            json: true,
        };
        run(args(0.2)).unwrap();
        for id in [1, 2] {
            for p in synth::highd_paths(dir.path(), id) {
                assert!(p.is_file(), "{}", p.display());
            }
        }
        let err = run(args(2.0)).unwrap_err().to_string();
        assert!(err.contains("truck_share"), "{err}");
    }
}
