//! `spikelane profile`: runs a trained SNN under an encoder on the engine's event-driven and
//! dense executors, window by window, and reports per layer and in total what they did and
//! what it costs under each energy preset, against the ANN-equivalent of the same topology and
//! the ESN / LSTM baselines (see [`crate::profile`] for the counting and the JSON keys).
//!
//! Output: Markdown on stdout, or with `--json` one JSON object ([`ProfileReport`]'s keys, plus
//! `sweep` with `--sweep`). `--out DIR` also writes `profile.json`, `profile.md`,
//! `energy-<preset>.svg`, `layers-<preset>.svg` and, with `--sweep`, `sweep.json`,
//! `sweep-events.svg`, `sweep-energy.svg`, each atomically; `--per-window FILE` one CSV row per
//! window (`window,label,predicted_event,predicted_dense,input_events,events,effective_macs,
//! effective_acs,membrane_updates,spikes,queue_ops`; `window` indexes the profiled split).
//!
//! The ESN and LSTM figures are analytic MAC counts of the default baselines
//! (`EsnConfig::default()`: 500 units, its seeded reservoir's actual non-zero weights;
//! `LstmConfig::default()`: 256 cells).

use crate::profile::baselines;
use crate::profile::report::{ReportInputs, ReportMeta};
use crate::profile::sweep::{self, DEFAULT_THRESHOLDS, SweepPoint};
use crate::profile::{ProfileReport, WindowSet, figures, markdown, run_encoder};
use anyhow::{Context, bail};
use serde::Serialize;
use spikelane_datasets::{N_CLASSES, N_FEATURES, WINDOW_STEPS, read_windows_csv};
use spikelane_encoders::{Direct, Encoder, Latency, Population, Rate, SendOnDelta};
use spikelane_engine::{EnergyPreset, Network};
use spikelane_models::{Esn, EsnConfig, LstmConfig, ModelFile};
use std::path::{Path, PathBuf};

/// Balanced-accuracy loss the sweep's verdict accepts for fewer events.
pub const SWEEP_TOLERANCE: f64 = 0.01;

/// Flags of `spikelane profile`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Model file (RON) of a trained SNN.
    #[arg(long)]
    pub model: PathBuf,
    /// Windows CSV.
    #[arg(long)]
    pub windows: PathBuf,
    /// Which windows to profile.
    #[arg(long, value_parser = ["train", "val", "test", "all"], default_value = "test")]
    pub split: String,
    /// Input encoding.
    #[arg(long, value_parser = ["direct", "delta", "rate", "latency", "population"], default_value = "direct")]
    pub encoder: String,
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
    /// Energy preset(s) by name (default: every built-in preset).
    #[arg(long)]
    pub energy: Vec<String>,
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

/// The JSON document of `spikelane profile`.
#[derive(Debug, Serialize)]
pub struct ProfileOutput {
    #[serde(flatten)]
    pub report: ProfileReport,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sweep: Option<Vec<SweepPoint>>,
}

/// The encoder chosen by the flags, with its configuration as text.
pub fn encoder_of(args: &Args) -> anyhow::Result<(Box<dyn Encoder>, String)> {
    Ok(match args.encoder.as_str() {
        "direct" => (Box::new(Direct), "every value every step".into()),
        "delta" => match &args.deltas {
            Some(d) => (
                Box::new(SendOnDelta::per_feature(d.clone())?),
                format!("thresholds {d:?}"),
            ),
            None => (
                Box::new(SendOnDelta::uniform(args.delta)?),
                format!("threshold {}", args.delta),
            ),
        },
        "rate" => (
            Box::new(Rate::new(args.max_abs, args.copies, args.seed)?),
            format!(
                "max_abs {}, copies {}, seed {}",
                args.max_abs, args.copies, args.seed
            ),
        ),
        "latency" => (
            Box::new(Latency::new(args.max_abs, args.min_abs, args.substeps)?),
            format!(
                "max_abs {}, min_abs {}, substeps {}",
                args.max_abs, args.min_abs, args.substeps
            ),
        ),
        "population" => (
            Box::new(Population::new(
                args.max_abs,
                args.fields,
                args.width,
                args.seed,
            )?),
            format!(
                "max_abs {}, fields {}, width {}, seed {}",
                args.max_abs, args.fields, args.width, args.seed
            ),
        ),
        other => bail!("unknown encoder {other}"),
    })
}

/// The presets chosen by the flags (every built-in one by default).
pub fn presets_of(args: &Args) -> anyhow::Result<Vec<EnergyPreset>> {
    let mut presets = Vec::new();
    for name in &args.energy {
        presets.push(EnergyPreset::builtin(name)?);
    }
    for path in &args.energy_file {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        presets.push(EnergyPreset::from_ron(&text).with_context(|| path.display().to_string())?);
    }
    if presets.is_empty() {
        presets = EnergyPreset::builtins();
    }
    Ok(presets)
}

/// The trained SNN of a model file, as an engine network.
pub fn load_network(path: &Path) -> anyhow::Result<(ModelFile, Network)> {
    let file = ModelFile::load(path)?;
    let snn = file.snn(path)?;
    let network = snn
        .to_network()
        .with_context(|| format!("{}: cannot run on the engine", path.display()))?;
    Ok((file, network))
}

/// The analytic baselines: ANN-equivalent of `trained`, default ESN and LSTM.
pub fn baselines_of(trained: &Network) -> anyhow::Result<Vec<baselines::BaselineMacs>> {
    let esn = Esn::new(&EsnConfig::default())?;
    let (t, f, c) = (WINDOW_STEPS as u64, N_FEATURES as u64, N_CLASSES as u64);
    Ok(vec![
        baselines::ann_equivalent(trained, t),
        baselines::esn(&esn, t, c),
        baselines::lstm(LstmConfig::default().hidden as u64, f, t, c),
    ])
}

/// Runs `spikelane profile`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let output = profile(&args)?;
    if let Some(dir) = &args.out {
        write_outputs(dir, &output)?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&output)?);
    } else {
        print!("{}", markdown::render(&output.report));
    }
    Ok(())
}

/// Computes the report (and sweep) that `run` prints and writes.
pub fn profile(args: &Args) -> anyhow::Result<ProfileOutput> {
    let (file, network) = load_network(&args.model)?;
    let (encoder, encoder_config) = encoder_of(args)?;
    let presets = presets_of(args)?;
    let windows = read_windows_csv(&args.windows)?;
    let ds = super::select_split(&args.windows, &windows, &file.normalisation, &args.split)?;
    let set = WindowSet {
        x: &ds.x,
        y: &ds.y,
        steps: WINDOW_STEPS,
        features: N_FEATURES,
    };
    tracing::info!(
        "profiling {} on {} windows with the {} encoder",
        args.model.display(),
        set.len(),
        encoder.name()
    );
    let run = run_encoder(&network, encoder.as_ref(), &set)?;
    if let Some(path) = &args.per_window {
        write_text(path, &run.per_window_csv(&ds.y))?;
    }
    let report = ProfileReport::new(
        &run,
        ReportInputs {
            meta: ReportMeta {
                model_file: args.model.display().to_string(),
                windows_file: args.windows.display().to_string(),
                split: args.split.clone(),
            },
            encoder: encoder.as_ref(),
            encoder_config,
            trained: &network,
            samples: WINDOW_STEPS as u64,
            labels: &ds.y,
            presets: &presets,
            baselines: baselines_of(&network)?,
        },
    );
    let mut report = report;
    let sweep = if args.sweep {
        let thresholds = args
            .thresholds
            .clone()
            .unwrap_or_else(|| DEFAULT_THRESHOLDS.to_vec());
        let points = sweep::sweep(&network, &thresholds, &set, &presets)?;
        report
            .verdict
            .extend(sweep::verdict(&points, SWEEP_TOLERANCE));
        Some(points)
    } else {
        None
    };
    Ok(ProfileOutput { report, sweep })
}

/// Writes a text file atomically ([`crate::output::write_text`]), creating its directory.
fn write_text(path: &Path, text: &str) -> anyhow::Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    crate::output::write_text(path, text)
}

/// Writes `profile.json`, `profile.md`, the figures and the sweep into `dir`.
pub fn write_outputs(dir: &Path, output: &ProfileOutput) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    write_text(
        &dir.join("profile.json"),
        &serde_json::to_string_pretty(output)?,
    )?;
    write_text(&dir.join("profile.md"), &markdown::render(&output.report))?;
    for (stem, svg) in figures::render(&output.report)? {
        crate::plot::write_svg(&dir.join(format!("{stem}.svg")), &svg)?;
    }
    if let Some(points) = &output.sweep {
        write_text(
            &dir.join("sweep.json"),
            &serde_json::to_string_pretty(points)?,
        )?;
        let title = format!("Send-on-delta sweep: {}", output.report.meta.windows_file);
        for (stem, svg) in sweep::figures(points, &title)? {
            crate::plot::write_svg(&dir.join(format!("{stem}.svg")), &svg)?;
        }
    }
    Ok(())
}
