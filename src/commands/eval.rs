//! `spikelane eval`: evaluates a model file on one split of a windows CSV (default `test`),
//! normalising with the statistics stored in the model file.
//!
//! The metrics are those of [`spikelane_models::metrics`], on the natural distribution of the
//! split; balanced accuracy and macro F1 / AUC are the class-balanced figures. With `--json`
//! stdout gets one JSON object with the keys `model_file`, `kind`, `windows_file`, `split`,
//! `metrics` ([`spikelane_models::Metrics`]), `model` ([`spikelane_models::ModelSummary`]) and,
//! with `--engine-check`, `engine` ([`spikelane_models::engine_check::EngineAgreement`]);
//! a split without windows is an error. `--predictions` writes one
//! row per window: `split,source,vehicle,end_frame,label,p_keep,p_left,p_right`.

use crate::cli::values::SubsetArg;
use crate::pipeline::Subset;
use crate::pipeline::evaluate::evaluate;
use anyhow::Context;
use serde::Serialize;
use spikelane_datasets::read_windows_csv;
use spikelane_models::dataset::write_predictions_csv;
use spikelane_models::engine_check::{EngineAgreement, compare_with_engine};
use spikelane_models::{Metrics, ModelFile, ModelSummary};
use std::path::PathBuf;

/// Flags of `spikelane eval`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model file (RON).
    #[arg(long)]
    pub model: PathBuf,
    /// Windows CSV.
    #[arg(long)]
    pub windows: PathBuf,
    /// Which windows to evaluate.
    #[arg(long, value_enum, default_value_t = SubsetArg::Test)]
    pub split: SubsetArg,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Write per-window probabilities to this CSV.
    #[arg(long)]
    pub predictions: Option<PathBuf>,
    /// SNN only: also run every window on the engine's dense and event executors and report
    /// how they agree with the trainer's forward pass (key `engine`).
    #[arg(long)]
    pub engine_check: bool,
}

/// The JSON summary of `spikelane eval`.
#[derive(Debug, Serialize)]
struct EvalSummary {
    model_file: String,
    kind: String,
    windows_file: String,
    split: String,
    metrics: Metrics,
    model: ModelSummary,
    #[serde(skip_serializing_if = "Option::is_none")]
    engine: Option<EngineAgreement>,
}

/// Runs `spikelane eval`.
pub fn run(args: Args) -> anyhow::Result<()> {
    super::check_input("model file", &args.model)?;
    super::check_input("windows file", &args.windows)?;
    if let Some(path) = &args.predictions {
        crate::output::check_out("--predictions", path, &[&args.model, &args.windows])?;
    }
    let file = ModelFile::load(&args.model)?;
    let mut model = file.model(&args.model)?;
    let windows = read_windows_csv(&args.windows)?;
    let subset = Subset::from(args.split);
    let ds = super::select_split(&args.windows, &windows, &file.normalisation, subset)?;
    tracing::info!(
        "evaluating {} on {} windows",
        args.model.display(),
        ds.len()
    );
    let evaluation = evaluate(&mut *model, &ds);
    if let Some(path) = &args.predictions {
        write_predictions_csv(path, &windows, &ds, &evaluation.probs)
            .with_context(|| format!("writing predictions to {}", path.display()))?;
        tracing::info!("wrote {} predictions to {}", ds.len(), path.display());
    }
    let engine = if args.engine_check {
        let snn = file.snn(&args.model)?;
        Some(compare_with_engine(&snn, &ds)?)
    } else {
        None
    };
    let file_bytes = std::fs::metadata(&args.model).ok().map(|m| m.len());
    let summary = EvalSummary {
        model_file: args.model.display().to_string(),
        kind: file.kind.clone(),
        windows_file: args.windows.display().to_string(),
        split: subset.name().to_string(),
        metrics: evaluation.metrics.context("no windows")?,
        model: file.summary(file_bytes),
        engine,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        print_summary(&summary);
    }
    Ok(())
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or("-".into(), |v| format!("{v:.4}"))
}

fn print_summary(s: &EvalSummary) {
    let m = &s.metrics;
    println!(
        "{} ({}) on {} [{}]: {} windows",
        s.model_file, s.kind, s.windows_file, s.split, m.n
    );
    println!(
        "accuracy {:.4}  balanced accuracy {:.4}  macro F1 {:.4}  macro AUC {}",
        m.accuracy,
        m.balanced_accuracy,
        m.macro_f1,
        fmt_opt(m.macro_auc)
    );
    println!("class   support  precision  recall  F1      AUC");
    for c in &m.per_class {
        println!(
            "{:<7} {:>7}  {:<9}  {:<6}  {:<6}  {}",
            c.label,
            c.support,
            fmt_opt(c.precision),
            fmt_opt(c.recall),
            fmt_opt(c.f1),
            fmt_opt(c.auc)
        );
    }
    println!("confusion (rows true keep/left/right, columns predicted):");
    for row in &m.confusion {
        println!("  {row:?}");
    }
    let x = &s.model;
    println!(
        "model: {} parameters, {} bytes of weights, {} bytes on disk; trained {:.1} s, {} epochs, best {}",
        x.n_params,
        x.weight_bytes,
        x.file_bytes.map_or("?".into(), |b| b.to_string()),
        x.training_seconds,
        x.epochs_run,
        x.epochs_to_converge
    );
    if let Some(e) = &s.engine {
        println!(
            "engine: dense identical {}/{}, event identical spikes {}/{} ({} threshold ties, \
             {} unexplained), prediction mismatches dense {} event {}",
            e.dense_identical,
            e.windows,
            e.event_identical_spikes,
            e.windows,
            e.event_ties,
            e.event_unexplained,
            e.dense_prediction_mismatches,
            e.event_prediction_mismatches
        );
    }
}
