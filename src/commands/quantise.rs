//! `spikelane quantise`: post-training quantisation of a trained SNN for the engine's exact
//! integer mode (`spikelane_models::quantise`: `--bits` weights and inputs with per-layer
//! power-of-two scales, biases, β, θ and the membrane in fixed point with `--frac-bits`
//! fractional bits, saturating). `eval`, `profile` and `stream` run the written model in fixed
//! point. With `--windows`, compares it with the float model on `--split` (default `test`).
//! `--json` prints `model_file`, `out`, `bits`, `frac_bits`, `input_shift`, `shifts` (per
//! array) and `comparison` (`null` without `--windows`: `windows`, `float`, `quantised`
//! metrics, `balanced_accuracy_change_points`, `agreement`).

use crate::cli::values::SubsetArg;
use crate::pipeline::Subset;
use crate::pipeline::quantise::{Comparison, QuantiseJob, compare, quantise_file};
use serde::Serialize;
use spikelane_datasets::read_windows_csv;
use spikelane_models::ModelFile;
use spikelane_models::model_file::fnv1a64_file;
use spikelane_models::quantise::{DEFAULT_FRAC_BITS, DEFAULT_INPUT_RANGE};
use std::path::PathBuf;

/// Flags of `spikelane quantise`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model file (RON) of a trained float SNN.
    #[arg(long)]
    pub model: PathBuf,
    /// Bits of the weights and inputs (2 to 16).
    #[arg(long, default_value_t = 8)]
    pub bits: u32,
    /// Fractional bits of the membrane, currents, biases, β and θ (1 to 24).
    #[arg(long, default_value_t = DEFAULT_FRAC_BITS)]
    pub frac_bits: u32,
    /// Inputs saturate beyond this many standard deviations.
    #[arg(long, default_value_t = DEFAULT_INPUT_RANGE)]
    pub input_range: f32,
    /// Output model file (RON).
    #[arg(long)]
    pub out: PathBuf,
    /// Windows CSV: compare the quantised model's accuracy with the float model's.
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
struct Summary {
    model_file: String,
    out: String,
    bits: u32,
    frac_bits: u32,
    input_shift: i32,
    shifts: Vec<(String, i32)>,
    comparison: Option<Comparison>,
}

/// Runs `spikelane quantise`.
pub fn run(args: Args) -> anyhow::Result<()> {
    super::check_input("model file", &args.model)?;
    let mut inputs = vec![args.model.as_path()];
    if let Some(w) = &args.windows {
        super::check_input("windows file", w)?;
        inputs.push(w);
    }
    crate::output::check_out("--out", &args.out, &inputs)?;
    let file = ModelFile::load(&args.model)?;
    let hash = fnv1a64_file(&args.model)?;
    let job = QuantiseJob {
        bits: args.bits,
        frac_bits: args.frac_bits,
        input_range: args.input_range,
    };
    let quantised = quantise_file(&file, &args.model, &hash, job)?;
    let comparison = match &args.windows {
        Some(path) => {
            let windows = read_windows_csv(path)?;
            let ds = super::select_split(
                path,
                &windows,
                &file.normalisation,
                Subset::from(args.split),
            )?;
            Some(compare(&file, &quantised, &args.model, &ds)?)
        }
        None => None,
    };
    quantised.save(&args.out)?;
    let record = quantised.quantisation.as_ref().expect("just quantised");
    let summary = Summary {
        model_file: args.model.display().to_string(),
        out: args.out.display().to_string(),
        bits: record.bits,
        frac_bits: record.frac_bits,
        input_shift: record.input_shift,
        shifts: record
            .arrays
            .iter()
            .map(|a| (a.name.clone(), a.shift))
            .collect(),
        comparison,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
        return Ok(());
    }
    println!(
        "{} -> {}: {}-bit weights and inputs, membrane Q.{} (inputs · 2^-{}; {})",
        summary.model_file,
        summary.out,
        summary.bits,
        summary.frac_bits,
        summary.input_shift,
        summary
            .shifts
            .iter()
            .map(|(n, s)| format!("{n} · 2^-{s}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if let Some(c) = &summary.comparison {
        println!(
            "on {} windows: float balanced accuracy {:.4}, quantised {:.4} ({:+.2} points); accuracy {:.4} -> {:.4}; same class on {:.2} %",
            c.windows,
            c.float.balanced_accuracy,
            c.quantised.balanced_accuracy,
            c.balanced_accuracy_change_points,
            c.float.accuracy,
            c.quantised.accuracy,
            100.0 * c.agreement
        );
    }
    Ok(())
}
