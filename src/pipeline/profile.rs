//! The profile stage: a trained SNN run under an encoder on the engine's event-driven and dense
//! executors, window by window, with per-layer and total counts, energies under each preset,
//! the ANN-equivalent and ESN / LSTM baselines, and optionally the send-on-delta sweep (see
//! [`crate::profile`] for the counting and the JSON keys). [`write()`] saves `profile.json`,
//! `profile.md`, the figures and the sweep.
//!
//! The ESN and LSTM figures are analytic MAC counts of the default baselines
//! (`EsnConfig::default()`: 500 units, its seeded reservoir's actual non-zero weights;
//! `LstmConfig::default()`: 256 cells).

use crate::interchange::Loaded;
use crate::profile::report::{ReportInputs, ReportMeta};
use crate::profile::run::{Arithmetic, run_encoder_in};
use crate::profile::sweep::{self, SweepPoint};
use crate::profile::{ProfileReport, WindowSet, baselines, figures, markdown};
use anyhow::Context;
use serde::Serialize;
use spikelane_datasets::{N_CLASSES, N_FEATURES, WINDOW_STEPS};
use spikelane_encoders::{Direct, Encoder, Latency, Population, Rate, SendOnDelta};
use spikelane_engine::{EnergyPreset, Network};
use spikelane_models::quantise::IntegerMode;
use spikelane_models::{Dataset, Esn, EsnConfig, LstmConfig, Normalisation};
use std::path::Path;

/// Balanced-accuracy loss the sweep's verdict accepts for fewer events.
pub const SWEEP_TOLERANCE: f64 = 0.01;

/// An input encoding and its parameters (normalised units).
#[derive(Debug, Clone, PartialEq)]
pub enum EncoderSpec {
    /// Every value every step (the paper's).
    Direct,
    /// Send-on-delta with one threshold for every feature.
    Delta(f32),
    /// Send-on-delta with one threshold per feature (`dy, vx, ax, vy, ay`).
    DeltaPerFeature(Vec<f32>),
    /// ON/OFF Bernoulli spikes, `copies` inputs per feature and sign.
    Rate {
        max_abs: f32,
        copies: usize,
        seed: u64,
    },
    /// One ON/OFF spike per sample over `substeps` engine steps.
    Latency {
        max_abs: f32,
        min_abs: f32,
        substeps: u32,
    },
    /// Gaussian receptive fields, Bernoulli spikes.
    Population {
        max_abs: f32,
        fields: usize,
        width: f32,
        seed: u64,
    },
}

impl EncoderSpec {
    /// The encoder, with its configuration as the report states it.
    pub fn build(&self) -> anyhow::Result<(Box<dyn Encoder>, String)> {
        Ok(match self {
            EncoderSpec::Direct => (Box::new(Direct), "every value every step".into()),
            EncoderSpec::Delta(d) => (
                Box::new(SendOnDelta::uniform(*d)?),
                format!("threshold {d}"),
            ),
            EncoderSpec::DeltaPerFeature(d) => (
                Box::new(SendOnDelta::per_feature(d.clone())?),
                format!("thresholds {d:?}"),
            ),
            &EncoderSpec::Rate {
                max_abs,
                copies,
                seed,
            } => (
                Box::new(Rate::new(max_abs, copies, seed)?),
                format!("max_abs {max_abs}, copies {copies}, seed {seed}"),
            ),
            &EncoderSpec::Latency {
                max_abs,
                min_abs,
                substeps,
            } => (
                Box::new(Latency::new(max_abs, min_abs, substeps)?),
                format!("max_abs {max_abs}, min_abs {min_abs}, substeps {substeps}"),
            ),
            &EncoderSpec::Population {
                max_abs,
                fields,
                width,
                seed,
            } => (
                Box::new(Population::new(max_abs, fields, width, seed)?),
                format!("max_abs {max_abs}, fields {fields}, width {width}, seed {seed}"),
            ),
        })
    }
}

/// How to profile.
#[derive(Debug, Clone)]
pub struct ProfileJob {
    pub encoder: EncoderSpec,
    /// Energy presets, in report order.
    pub presets: Vec<EnergyPreset>,
    /// Thresholds of the send-on-delta sweep; `None`: no sweep.
    pub sweep: Option<Vec<f32>>,
    /// Also give one CSV row of counts and predictions per window.
    pub per_window: bool,
}

/// What to profile: the trained SNN as an engine network and the normalised windows.
#[derive(Debug, Clone, Copy)]
pub struct ProfileInputs<'a> {
    pub network: &'a Network,
    pub windows: &'a Dataset,
    /// The model file, windows file and split the report names.
    pub meta: &'a ReportMeta,
    /// A quantised model's integer mode: its windows go onto its input grid and both
    /// executors run in its fixed point. `None`: f32.
    pub integer: Option<IntegerMode>,
}

/// The profile: the report (and sweep) that `spikelane profile` prints and writes.
#[derive(Debug, Serialize)]
pub struct ProfileOutput {
    #[serde(flatten)]
    pub report: ProfileReport,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sweep: Option<Vec<SweepPoint>>,
    /// With [`ProfileJob::per_window`]: one CSV row of counts and predictions per window
    /// ([`crate::profile::run::PER_WINDOW_HEADER`]).
    #[serde(skip)]
    pub per_window_csv: Option<String>,
}

/// Profiles `input` as `job` says.
pub fn profile(job: &ProfileJob, input: ProfileInputs<'_>) -> anyhow::Result<ProfileOutput> {
    let (encoder, encoder_config) = job.encoder.build()?;
    let ds = input.windows;
    let (x, arithmetic) = match input.integer {
        Some(mode) => (
            ds.x.iter().map(|&v| mode.input(v)).collect(),
            Arithmetic::Fixed(mode.fixed()),
        ),
        None => (ds.x.clone(), Arithmetic::Float),
    };
    let set = WindowSet {
        x: &x,
        y: &ds.y,
        steps: WINDOW_STEPS,
        features: N_FEATURES,
    };
    tracing::info!(
        "profiling {} on {} windows with the {} encoder (event-driven and dense)",
        input.meta.model_file,
        set.len(),
        encoder.name()
    );
    let run = run_encoder_in(input.network, encoder.as_ref(), &set, arithmetic)?;
    let mut report = ProfileReport::new(
        &run,
        ReportInputs {
            meta: input.meta.clone(),
            arithmetic: match input.integer {
                Some(m) => format!(
                    "fixed point, {} fractional bits (quantised model: {}-bit weights and inputs, inputs · 2^-{})",
                    m.frac_bits, m.bits, m.input_shift
                ),
                None => "f32".into(),
            },
            encoder: encoder.as_ref(),
            encoder_config,
            trained: input.network,
            samples: WINDOW_STEPS as u64,
            labels: &ds.y,
            presets: &job.presets,
            baselines: baselines_of(input.network)?,
        },
    );
    let sweep = match &job.sweep {
        Some(thresholds) => {
            let points = sweep::sweep(input.network, thresholds, &set, &job.presets, arithmetic)?;
            report
                .verdict
                .extend(sweep::verdict(&points, SWEEP_TOLERANCE));
            Some(points)
        }
        None => None,
    };
    Ok(ProfileOutput {
        report,
        sweep,
        per_window_csv: job.per_window.then(|| run.per_window_csv(&ds.y)),
    })
}

/// The engine network of a model file's trained SNN, of a network file or of a `.nir` graph,
/// with the normalisation its windows need (identity for imported networks, which take the raw
/// features) and, for a quantised model, its integer mode.
pub fn load_network(path: &Path) -> anyhow::Result<(Normalisation, Network, Option<IntegerMode>)> {
    let file = match crate::interchange::load(path)? {
        Loaded::Model(file) => file,
        Loaded::Network(file) => {
            file.check_fits_windows(path)?;
            return Ok((Normalisation::identity(), file.network, None));
        }
    };
    let snn = file.snn(path)?;
    let network = snn
        .to_network()
        .with_context(|| format!("{}: cannot run on the engine", path.display()))?;
    let integer = file.quantisation.as_ref().map(|q| q.mode());
    Ok((file.normalisation, network, integer))
}

/// The analytic baselines: ANN-equivalent of `trained`, default ESN and LSTM.
fn baselines_of(trained: &Network) -> anyhow::Result<Vec<baselines::BaselineMacs>> {
    let esn = Esn::new(&EsnConfig::default())?;
    let (t, f, c) = (WINDOW_STEPS as u64, N_FEATURES as u64, N_CLASSES as u64);
    Ok(vec![
        baselines::ann_equivalent(trained, t),
        baselines::esn(&esn, t, c),
        baselines::lstm(LstmConfig::default().hidden as u64, f, t, c),
    ])
}

/// Writes `profile.json`, `profile.md`, the figures and the sweep into `dir` (created if
/// needed); returns the names of the figures written, relative to `dir`.
pub fn write(dir: &Path, output: &ProfileOutput) -> anyhow::Result<Vec<String>> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    crate::output::write_text(
        &dir.join("profile.json"),
        &serde_json::to_string_pretty(output)?,
    )?;
    crate::output::write_text(&dir.join("profile.md"), &markdown::render(&output.report))?;
    let mut svgs = figures::render(&output.report)?;
    if let Some(points) = &output.sweep {
        crate::output::write_text(
            &dir.join("sweep.json"),
            &serde_json::to_string_pretty(points)?,
        )?;
        let title = format!("Send-on-delta sweep: {}", output.report.meta.windows_file);
        svgs.extend(sweep::figures(points, &title)?);
    }
    let mut names = Vec::with_capacity(svgs.len());
    for (stem, svg) in svgs {
        let name = format!("{stem}.svg");
        crate::plot::write_svg(&dir.join(&name), &svg)?;
        names.push(name);
    }
    Ok(names)
}
