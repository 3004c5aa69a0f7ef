//! `spikelane synth`: generates the embedded synthetic highway as highD recordings
//! (`NN_tracks.csv`, `NN_tracksMeta.csv`, `NN_recordingMeta.csv`) and reports how many vehicles
//! and lane changes each holds.
//!
//! `--config FILE` reads every [`SynthConfig`] field from a JSON object (missing fields keep
//! their defaults, unknown ones are refused); the flags override it. A warning names recordings
//! already in the output directory that this run did not write (a highD reader given the
//! directory would read them too).
//!
//! With `--json`, stdout carries one JSON object: `seed`, `seconds` (wall time), `recordings`
//! (per recording: `id`, `files`, `frames`, `vehicles`, `cars`, `trucks`, `lane_changes`) and
//! `lane_changes` (the total); `lane_changes` objects have the keys `upper_left`, `upper_right`,
//! `lower_left`, `lower_right` (direction 1 = upper, 2 = lower; left/right as the driver sees it).

use crate::pipeline::synth::{Written, synthesize};
use anyhow::Context;
use serde::Serialize;
use spikelane_datasets::synth::{LaneChangeCounts, SynthConfig};
use std::path::{Path, PathBuf};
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
    /// A JSON file of synthetic-highway settings (any `SynthConfig` field); flags override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Print a machine-readable summary on stdout.
    #[arg(long)]
    pub json: bool,
}

impl Args {
    /// The configuration: `--config` (or the defaults of [`SynthConfig`]) with the flags applied.
    pub fn config(&self) -> anyhow::Result<SynthConfig> {
        let base: SynthConfig = match &self.config {
            None => SynthConfig::default(),
            Some(path) => {
                let text = std::fs::read_to_string(path)
                    .with_context(|| format!("reading {}", path.display()))?;
                serde_json::from_str(&text).with_context(|| {
                    format!("{}: not a synthetic-highway config", path.display())
                })?
            }
        };
        Ok(SynthConfig {
            recordings: self.recordings.unwrap_or(base.recordings),
            minutes: self.minutes.unwrap_or(base.minutes),
            seed: self.seed.unwrap_or(base.seed),
            flow_per_direction: self.flow.unwrap_or(base.flow_per_direction),
            truck_share: self.truck_share.unwrap_or(base.truck_share),
            ..base
        })
    }
}

/// Numbers of the highD recordings (`NN_tracks.csv`) in `dir`.
fn recordings_in(dir: &Path) -> anyhow::Result<Vec<u32>> {
    let mut found = Vec::new();
    for entry in std::fs::read_dir(dir).with_context(|| format!("listing {}", dir.display()))? {
        let name = entry?.file_name();
        if let Some(n) = name
            .to_str()
            .and_then(|n| n.strip_suffix("_tracks.csv"))
            .and_then(|n| n.parse().ok())
        {
            found.push(n);
        }
    }
    found.sort_unstable();
    Ok(found)
}

/// What one recording holds.
#[derive(Debug, Serialize)]
struct RecordingSummary {
    id: u32,
    files: Vec<PathBuf>,
    frames: u32,
    vehicles: u64,
    cars: u64,
    trucks: u64,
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
    let cfg = args.config()?;
    let started = Instant::now();
    let written = synthesize(&cfg, &args.out)?;
    let mut summary = Summary {
        seed: cfg.seed,
        seconds: 0.0,
        recordings: Vec::new(),
        lane_changes: LaneChangeCounts::default(),
    };
    for Written { recording, files } in &written {
        let counts = LaneChangeCounts::of(&recording.lane_changes);
        summary.lane_changes.add(&counts);
        summary.recordings.push(RecordingSummary {
            id: recording.meta.id,
            files: files.to_vec(),
            frames: cfg.frames(),
            vehicles: recording.meta.num_vehicles,
            cars: recording.meta.num_cars,
            trucks: recording.meta.num_trucks,
            lane_changes: counts,
        });
    }
    summary.seconds = started.elapsed().as_secs_f64();
    let stale: Vec<String> = recordings_in(&args.out)?
        .into_iter()
        .filter(|n| !written.iter().any(|w| w.recording.meta.id == *n))
        .map(|n| format!("{n:02}"))
        .collect();
    if !stale.is_empty() {
        tracing::warn!(
            "{} also holds recording(s) {} not written by this run",
            args.out.display(),
            stale.join(", ")
        );
    }
    let c = summary.lane_changes;
    tracing::info!(
        "wrote {} recording(s) to {} in {:.1} s: {} lane changes",
        written.len(),
        args.out.display(),
        summary.seconds,
        c.total()
    );
    if args.json {
        println!("{}", serde_json::to_string(&summary)?);
    } else {
        println!(
            "{} recording(s), {} vehicles, {} lane changes in {:.1} s",
            written.len(),
            summary.recordings.iter().map(|r| r.vehicles).sum::<u64>(),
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
        assert_eq!(cli.args.config().unwrap(), SynthConfig::default());
        let cli = Cli::parse_from(["synth", "--out", "x", "--minutes", "2", "--seed", "9"]);
        let cfg = cli.args.config().unwrap();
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
            config: None,
            json: true,
        };
        run(args(0.2)).unwrap();
        for id in [1, 2] {
            for p in spikelane_datasets::synth::highd_paths(dir.path(), id) {
                assert!(p.is_file(), "{}", p.display());
            }
        }
        let err = run(args(2.0)).unwrap_err().to_string();
        assert!(err.contains("truck_share"), "{err}");
        assert_eq!(recordings_in(dir.path()).unwrap(), [1, 2]);
    }

    #[test]
    fn config_file_sets_any_field_and_flags_override_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("synth.json");
        std::fs::write(
            &path,
            r#"{"lanes_per_direction": 4, "seed": 5, "position_noise": 0.05}"#,
        )
        .unwrap();
        let p = path.to_str().unwrap();
        let cli = Cli::parse_from(["synth", "--out", "x", "--config", p, "--seed", "6"]);
        let cfg = cli.args.config().unwrap();
        assert_eq!((cfg.lanes_per_direction, cfg.seed), (4, 6));
        assert_eq!(cfg.position_noise, 0.05);
        assert_eq!(cfg.minutes, SynthConfig::default().minutes);
        std::fs::write(&path, r#"{"lanes": 4}"#).unwrap();
        let err = format!("{:#}", cli.args.config().unwrap_err());
        assert!(err.contains("unknown field `lanes`"), "{err}");
    }
}
