//! `spikelane export`: writes a trained SNN as a NIR graph (`docs/nir.md`): Input(5) →
//! Affine `fc1` (the normalisation folded in) → LIF (β as snnTorch exports `Leaky`: dt = 1e-4,
//! τ = dt/(1 − β), r = τ/dt, v_leak = 0, v_threshold = θ, v_reset = 0) → Affine `fc2` → Output.
//! Another tool reproduces the prediction by feeding the raw window features (`dy, vx, ax, vy,
//! ay`) step by step, averaging the Output over the window's 12 steps and taking the softmax.
//!
//! NIR's LIF resets to `v_reset`, so only a model trained with `--reset zero` is written
//! exactly; any other reset is refused unless `--allow-reset-change`, which writes a reset to
//! zero and needs `--windows` to report how many predictions that changes. With `--windows` the
//! written file is read back and its predictions on `--split` (default `test`) are compared with
//! the model's. `--json` prints `model_file`, `out`, `reset_changed_from` (`null` or the trained
//! reset) and `predictions` (`split`, `windows`, `changed`; `null` without `--windows`).

use crate::cli::values::{InterchangeArg, SubsetArg};
use crate::interchange::{PredictionChanges, export_snn, prediction_changes};
use crate::pipeline::Subset;
use anyhow::Context;
use serde::Serialize;
use spikelane_datasets::read_windows_csv;
use spikelane_models::ModelFile;
use spikelane_nir::NirFile;
use std::path::PathBuf;

/// Flags of `spikelane export`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model file (RON) of a trained SNN.
    #[arg(long)]
    pub model: PathBuf,
    /// Target format.
    #[arg(long, value_enum, default_value_t = InterchangeArg::Nir)]
    pub to: InterchangeArg,
    /// Output file (`.nir`).
    #[arg(long)]
    pub out: PathBuf,
    /// Write a model whose reset is not to zero with a reset to zero (needs --windows).
    #[arg(long, requires = "windows")]
    pub allow_reset_change: bool,
    /// Windows CSV: compare the written graph's predictions with the model's.
    #[arg(long)]
    pub windows: Option<PathBuf>,
    /// Which windows to compare on.
    #[arg(long, value_enum, default_value_t = SubsetArg::Test)]
    pub split: SubsetArg,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Serialize)]
struct ExportSummary {
    model_file: String,
    out: String,
    reset_changed_from: Option<String>,
    predictions: Option<PredictionChanges>,
}

/// Runs `spikelane export`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let InterchangeArg::Nir = args.to;
    super::check_input("model file", &args.model)?;
    let mut inputs = vec![args.model.as_path()];
    inputs.extend(args.windows.as_deref());
    crate::output::check_out("--out", &args.out, &inputs)?;
    let file = ModelFile::load(&args.model)?;
    let export = export_snn(&file, &args.model, args.allow_reset_change)?;
    let bytes = NirFile::new(export.graph).to_bytes()?;
    crate::output::write_bytes(&args.out, &bytes)?;
    tracing::info!("wrote {}", args.out.display());
    let predictions = match &args.windows {
        Some(path) => {
            // What any NIR reader gets: the written file, read back.
            let back = NirFile::read(&args.out)
                .with_context(|| format!("reading back {}", args.out.display()))?;
            let network = spikelane_nir::to_network(&back.graph)?.network;
            let windows = read_windows_csv(path)?;
            let subset = Subset::from(args.split);
            Some(prediction_changes(
                &file,
                &args.model,
                &network,
                &windows,
                subset,
            )?)
        }
        None => None,
    };
    let summary = ExportSummary {
        model_file: args.model.display().to_string(),
        out: args.out.display().to_string(),
        reset_changed_from: export.reset_changed_from.map(|r| format!("{r:?}")),
        predictions,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
        return Ok(());
    }
    println!(
        "{} -> {} (NIR {})",
        summary.model_file,
        summary.out,
        spikelane_nir::NIR_VERSION
    );
    if let Some(from) = &summary.reset_changed_from {
        println!("reset: trained with {from}, written with a reset to zero (--allow-reset-change)");
    }
    if let Some(p) = &summary.predictions {
        println!(
            "{} of {} {} windows are predicted differently by the written graph than by the model",
            p.changed, p.windows, p.split
        );
    }
    Ok(())
}
