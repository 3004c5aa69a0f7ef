//! `spikelane profile`: runs a trained SNN under an encoder on the engine's event-driven and
//! dense executors, window by window, and reports per layer and in total what they did and
//! what it costs under each energy preset, against the ANN-equivalent of the same topology and
//! the ESN / LSTM baselines (see [`crate::profile`] for the counting and the JSON keys).
//!
//! Output: Markdown on stdout, or with `--json` one JSON object
//! ([`crate::profile::ProfileReport`]'s keys, plus `sweep` with `--sweep`). `--out DIR` also
//! writes `profile.json`, `profile.md`,
//! `energy-<preset>.svg`, `layers-<preset>.svg` and, with `--sweep`, `sweep.json`,
//! `sweep-events.svg`, `sweep-energy.svg`, each atomically; `--per-window FILE` one CSV row per
//! window (`window,label,predicted_event,predicted_dense,input_events,events,effective_macs,
//! effective_acs,membrane_updates,spikes,queue_ops`; `window` indexes the profiled split).
//!
//! The work is the profile stage ([`crate::pipeline::profile`]).

use crate::cli::values::{EncoderArg, SubsetArg};
use crate::pipeline::Subset;
use crate::pipeline::profile::{self, EncoderSpec, ProfileInputs, ProfileJob, load_network};
use crate::profile::markdown;
use crate::profile::report::ReportMeta;
use crate::profile::sweep::DEFAULT_THRESHOLDS;
use anyhow::Context;
use spikelane_datasets::read_windows_csv;
use spikelane_engine::EnergyPreset;
use std::path::PathBuf;

/// Flags of `spikelane profile`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Model file (RON) of a trained SNN, network file (`spikelane import`) or NIR graph.
    #[arg(long)]
    pub model: PathBuf,
    /// Windows CSV.
    #[arg(long)]
    pub windows: PathBuf,
    /// Which windows to profile.
    #[arg(long, value_enum, default_value_t = SubsetArg::Test)]
    pub split: SubsetArg,
    /// Input encoding.
    #[arg(long, value_enum, default_value_t = EncoderArg::Direct)]
    pub encoder: EncoderArg,
    /// Send-on-delta: one threshold for every feature (normalised units).
    #[arg(long, default_value_t = 0.1)]
    pub delta: f32,
    /// Send-on-delta: one threshold per feature, `dy,vx,ax,vy,ay` (overrides --delta).
    #[arg(long, value_delimiter = ',')]
    pub deltas: Option<Vec<f32>>,
    /// Rate / latency / population: largest |x| coded (normalised units).
    #[arg(long, default_value_t = 3.0)]
    pub max_abs: f32,
    /// Rate: spike inputs per feature and sign.
    #[arg(long, default_value_t = 4)]
    pub copies: usize,
    /// Latency: engine sub-steps per sample.
    #[arg(long, default_value_t = 8)]
    pub substeps: u32,
    /// Latency: |x| at or below which no spike is sent.
    #[arg(long, default_value_t = 0.1)]
    pub min_abs: f32,
    /// Population: receptive fields per feature.
    #[arg(long, default_value_t = 9)]
    pub fields: usize,
    /// Population: field width σ in units of the centre spacing.
    #[arg(long, default_value_t = 1.0)]
    pub width: f32,
    /// Seed of the random encoders (rate, population).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Energy preset(s) by name: cmos45-fp32, cmos45-int8, loihi (default: every built-in
    /// preset).
    #[arg(long, value_parser = |name: &str| EnergyPreset::builtin(name))]
    pub energy: Vec<EnergyPreset>,
    /// Energy preset(s) from RON files (same structure as the built-ins).
    #[arg(long)]
    pub energy_file: Vec<PathBuf>,
    /// Also sweep the send-on-delta threshold (accuracy against events and energy).
    #[arg(long)]
    pub sweep: bool,
    /// Thresholds of the sweep (normalised units).
    #[arg(long, value_delimiter = ',')]
    pub thresholds: Option<Vec<f32>>,
    /// Write one CSV row of counts and predictions per window to this file.
    #[arg(long)]
    pub per_window: Option<PathBuf>,
    /// Directory for profile.json, profile.md and the SVG figures.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

impl Args {
    /// The profile these flags describe.
    pub fn job(&self) -> anyhow::Result<ProfileJob> {
        let encoder = match self.encoder {
            EncoderArg::Direct => EncoderSpec::Direct,
            EncoderArg::Delta => match &self.deltas {
                Some(d) => EncoderSpec::DeltaPerFeature(d.clone()),
                None => EncoderSpec::Delta(self.delta),
            },
            EncoderArg::Rate => EncoderSpec::Rate {
                max_abs: self.max_abs,
                copies: self.copies,
                seed: self.seed,
            },
            EncoderArg::Latency => EncoderSpec::Latency {
                max_abs: self.max_abs,
                min_abs: self.min_abs,
                substeps: self.substeps,
            },
            EncoderArg::Population => EncoderSpec::Population {
                max_abs: self.max_abs,
                fields: self.fields,
                width: self.width,
                seed: self.seed,
            },
        };
        let mut presets = self.energy.clone();
        for path in &self.energy_file {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            presets
                .push(EnergyPreset::from_ron(&text).with_context(|| path.display().to_string())?);
        }
        if presets.is_empty() {
            presets = EnergyPreset::builtins();
        }
        Ok(ProfileJob {
            encoder,
            presets,
            sweep: self.sweep.then(|| {
                self.thresholds
                    .clone()
                    .unwrap_or_else(|| DEFAULT_THRESHOLDS.to_vec())
            }),
            per_window: self.per_window.is_some(),
        })
    }
}

/// Runs `spikelane profile`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let job = args.job()?;
    super::check_input("model file", &args.model)?;
    super::check_input("windows file", &args.windows)?;
    if let Some(path) = &args.per_window {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        let mut inputs = vec![args.model.as_path(), args.windows.as_path()];
        inputs.extend(args.energy_file.iter().map(PathBuf::as_path));
        crate::output::check_out("--per-window", path, &inputs)?;
    }
    let (normalisation, network, integer) = load_network(&args.model)?;
    let windows = read_windows_csv(&args.windows)?;
    let subset = Subset::from(args.split);
    let ds = super::select_split(&args.windows, &windows, &normalisation, subset)?;
    let output = profile::profile(
        &job,
        ProfileInputs {
            network: &network,
            windows: &ds,
            meta: &ReportMeta {
                model_file: args.model.display().to_string(),
                windows_file: args.windows.display().to_string(),
                split: subset.name().to_string(),
            },
            integer,
        },
    )?;
    if let (Some(path), Some(csv)) = (&args.per_window, &output.per_window_csv) {
        crate::output::write_text(path, csv)?;
    }
    if let Some(dir) = &args.out {
        profile::write(dir, &output)?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&output)?);
    } else {
        print!("{}", markdown::render(&output.report));
    }
    Ok(())
}
