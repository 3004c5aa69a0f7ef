//! `spikelane train`: trains a model on the `train` split of a windows CSV, early-stopping on
//! its `val` split, and writes a model file (RON).
//!
//! The model kind only chooses the constructor ([`build_model`]); normalisation, the trainer,
//! the model file and the summary are shared by every kind. Progress goes to stderr (a bar on a
//! terminal, a log line every 10 epochs otherwise); the summary goes to stdout, as text or, with
//! `--json`, as one JSON object with the keys:
//! `model_file`, `kind`, `windows_file`, `train_windows`, `val_windows`, `stop`, `best_val_loss`,
//! `summary` ([`spikelane_models::ModelSummary`]) and `val` ([`spikelane_models::Metrics`] of
//! the stored weights on the validation split).

use anyhow::{Context, bail};
use serde::Serialize;
use spikelane_datasets::{Split, Window, read_windows_csv};
use spikelane_models::dataset::Dataset;
use spikelane_models::model_file::{Provenance, SplitCounts, Storable, fnv1a64_file};
use spikelane_models::trainer::{StopReason, peak_rss_bytes};
use spikelane_models::{
    Balance, Esn, EsnConfig, Lstm, LstmConfig, Metrics, ModelFile, ModelSummary, Normalisation,
    ResetMode, Snn, SnnConfig, SpikeFn, TrainConfig, train,
};
use std::path::{Path, PathBuf};

/// Flags of `spikelane train`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model kind.
    #[arg(long, value_parser = ["snn", "esn", "lstm"])]
    pub model: String,
    /// Windows CSV (with train and val splits).
    #[arg(long)]
    pub windows: PathBuf,
    /// Output model file (RON).
    #[arg(long)]
    pub out: PathBuf,
    /// Maximum number of epochs.
    #[arg(long, default_value_t = 1000)]
    pub epochs: usize,
    /// Stop after this many epochs without a lower validation loss.
    #[arg(long, default_value_t = 50)]
    pub patience: usize,
    /// Windows per batch.
    #[arg(long, default_value_t = 128)]
    pub batch: usize,
    /// Adam learning rate.
    #[arg(long, default_value_t = TrainConfig::default().lr)]
    pub lr: f32,
    /// Seed of the weight initialisation, shuffling and undersampling.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Class balancing of the training loss.
    #[arg(long, value_parser = ["none", "undersample", "weights"], default_value = "none")]
    pub balance: String,
    /// Window step in seconds (recorded in the model file; the CSV does not carry it).
    #[arg(long, default_value_t = 0.1)]
    pub step: f32,
    /// SNN: membrane decay β.
    #[arg(long, default_value_t = 0.9)]
    pub beta: f32,
    /// SNN: learn β (220 parameters).
    #[arg(long)]
    pub learn_beta: bool,
    /// SNN: firing threshold θ.
    #[arg(long, default_value_t = 1.0)]
    pub threshold: f32,
    /// SNN: reset mechanism.
    #[arg(long, value_parser = ["subtract", "zero", "none"], default_value = "subtract")]
    pub reset: String,
    /// SNN: surrogate gradient (atan uses --alpha, fast-sigmoid uses --slope).
    #[arg(long, value_parser = ["atan", "fast-sigmoid"], default_value = "atan")]
    pub surrogate: String,
    /// SNN: α of the atan surrogate.
    #[arg(long, default_value_t = 2.0)]
    pub alpha: f32,
    /// SNN: slope of the fast-sigmoid surrogate.
    #[arg(long, default_value_t = 25.0)]
    pub slope: f32,
    /// ESN: fit the readout in closed form by ridge regression before the gradient epochs
    /// (`--epochs 0` keeps the ridge solution as it is).
    #[arg(long)]
    pub ridge: bool,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

/// The JSON summary of `spikelane train`.
#[derive(Debug, Serialize)]
struct TrainSummary {
    model_file: String,
    kind: String,
    windows_file: String,
    train_windows: usize,
    val_windows: usize,
    stop: StopReason,
    best_val_loss: Option<f64>,
    summary: ModelSummary,
    val: Option<Metrics>,
}

/// The untrained model of kind `args.model`. The ESN's reservoir is fixed, so its final states
/// are computed once for every set in `seen` (the training and validation windows) and reused
/// by every epoch; with `--ridge` its readout is fitted in closed form on `seen[0]` instead.
pub fn build_model(args: &Args, seen: &[&Dataset]) -> anyhow::Result<Box<dyn Storable>> {
    match args.model.as_str() {
        "snn" => {
            let reset = match args.reset.as_str() {
                "zero" => ResetMode::Zero,
                "none" => ResetMode::None,
                _ => ResetMode::Subtract,
            };
            let spike = match args.surrogate.as_str() {
                "fast-sigmoid" => SpikeFn::FastSigmoid { slope: args.slope },
                _ => SpikeFn::Atan { alpha: args.alpha },
            };
            if !(args.beta.is_finite() && (0.0..=1.0).contains(&args.beta)) {
                bail!("--beta must lie in [0, 1], got {}", args.beta);
            }
            if !(args.threshold.is_finite() && args.threshold > 0.0) {
                bail!("--threshold must be positive, got {}", args.threshold);
            }
            let config = SnnConfig {
                beta: args.beta,
                threshold: args.threshold,
                reset,
                spike,
                learn_beta: args.learn_beta,
                ..SnnConfig::default()
            };
            Ok(Box::new(Snn::new(config, args.seed)))
        }
        "esn" => {
            let config = EsnConfig {
                seed: args.seed,
                ..EsnConfig::default()
            };
            let mut esn = Esn::new(&config)?;
            for set in seen {
                esn.cache_states(&set.x);
            }
            if args.ridge {
                let train = seen
                    .first()
                    .context("no training windows for the ridge fit")?;
                esn.fit_ridge(&train.x, &train.y, None, config.ridge_lambda)?;
            }
            Ok(Box::new(esn))
        }
        "lstm" => {
            let config = LstmConfig {
                seed: args.seed,
                ..LstmConfig::default()
            };
            Ok(Box::new(Lstm::new(&config)?))
        }
        other => bail!("unknown model kind `{other}` (snn, esn, lstm)"),
    }
}

fn balance(name: &str) -> Balance {
    match name {
        "undersample" => Balance::Undersample,
        "weights" => Balance::Weights,
        _ => Balance::None,
    }
}

fn split_counts(windows: &[Window]) -> SplitCounts {
    let mut counts = SplitCounts::default();
    for w in windows {
        let row = match w.split {
            Split::Train => &mut counts.train,
            Split::Val => &mut counts.val,
            Split::Test => &mut counts.test,
        };
        row[w.label.index()] += 1;
    }
    counts
}

/// The text of `<windows>.meta.ron`, the sidecar `spikelane extract` writes, if it exists.
fn read_extract_meta(windows: &Path) -> anyhow::Result<Option<String>> {
    let mut name = windows.as_os_str().to_os_string();
    name.push(".meta.ron");
    let path = PathBuf::from(name);
    if !path.exists() {
        return Ok(None);
    }
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    Ok(Some(text))
}

/// Runs `spikelane train`.
pub fn run(args: Args) -> anyhow::Result<()> {
    if !(args.step.is_finite() && args.step > 0.0) {
        bail!(
            "--step must be a positive number of seconds, got {}",
            args.step
        );
    }
    let windows_hash = fnv1a64_file(&args.windows)?;
    let windows = read_windows_csv(&args.windows)?;
    let norm = Normalisation::fit(windows.iter().filter(|w| w.split == Split::Train))
        .with_context(|| format!("{}: no window in split train", args.windows.display()))?;
    let train_set = Dataset::from_windows(&windows, Split::Train, &norm);
    let val_set = Dataset::from_windows(&windows, Split::Val, &norm);
    if val_set.is_empty() {
        bail!(
            "{}: no window in split val (early stopping needs one)",
            args.windows.display()
        );
    }
    let mut model = build_model(&args, &[&train_set, &val_set])?;
    let config = TrainConfig {
        epochs: args.epochs,
        patience: args.patience,
        batch: args.batch,
        lr: args.lr,
        seed: args.seed,
        balance: balance(&args.balance),
    };
    tracing::info!(
        "training {} ({} parameters) on {} windows, validating on {}",
        args.model,
        model.n_params(),
        train_set.len(),
        val_set.len()
    );
    let bar = crate::progress::bar(config.epochs as u64, "epochs");
    let report = train(&mut *model, &train_set, &val_set, &config, |e| {
        bar.inc(1);
        bar.set_message(format!("val {:.4}", e.val_loss));
        let line = format!(
            "epoch {}: train loss {:.5}, val loss {:.5}, val accuracy {:.4}, {:.3} s",
            e.epoch, e.train_loss, e.val_loss, e.val_accuracy, e.seconds
        );
        if e.epoch % 10 == 0 {
            tracing::info!("{line}");
        } else {
            tracing::debug!("{line}");
        }
    })?;
    bar.finish_and_clear();

    let provenance = Provenance {
        created_by: format!("spikelane {}", env!("CARGO_PKG_VERSION")),
        windows_file: args.windows.display().to_string(),
        windows_rows: windows.len(),
        windows_fnv1a64: windows_hash,
        extract_meta: read_extract_meta(&args.windows)?,
        split_counts: split_counts(&windows),
        init_seed: args.seed,
        train: config,
        epochs: report.epochs.clone(),
        best_epoch: report.best_epoch,
        stop: report.stop.clone(),
        training_seconds: report.seconds,
        peak_rss_bytes: peak_rss_bytes(),
    };
    let file = ModelFile::new(&*model, norm, args.step, provenance);
    file.save(&args.out)?;
    let file_bytes = std::fs::metadata(&args.out).ok().map(|m| m.len());

    let mut probs = vec![0f32; val_set.len() * 3];
    model.predict_proba(&val_set.x, &mut probs);
    let summary = TrainSummary {
        model_file: args.out.display().to_string(),
        kind: file.kind.clone(),
        windows_file: args.windows.display().to_string(),
        train_windows: train_set.len(),
        val_windows: val_set.len(),
        stop: report.stop.clone(),
        best_val_loss: report.best_val_loss,
        summary: file.summary(file_bytes),
        val: Metrics::compute(&val_set.y, &probs),
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        print_summary(&summary);
    }
    Ok(())
}

fn print_summary(s: &TrainSummary) {
    let m = &s.summary;
    println!(
        "wrote {} ({}, {} parameters, {} bytes of weights, {} bytes on disk)",
        s.model_file,
        s.kind,
        m.n_params,
        m.weight_bytes,
        m.file_bytes.map_or("?".into(), |b| b.to_string())
    );
    println!(
        "epochs: {} run, best {} (val loss {}), stop: {:?}",
        m.epochs_run,
        m.epochs_to_converge,
        s.best_val_loss.map_or("-".into(), |l| format!("{l:.5}")),
        s.stop
    );
    println!(
        "time: {:.2} s ({} s per epoch); peak memory {}",
        m.training_seconds,
        m.seconds_per_epoch
            .map_or("-".into(), |v| format!("{v:.4}")),
        m.peak_training_rss_bytes
            .map_or("unknown".into(), |b| format!(
                "{:.1} MiB",
                b as f64 / 1048576.0
            ))
    );
    if let Some(v) = &s.val {
        println!(
            "validation ({} windows): accuracy {:.4}, balanced accuracy {:.4}, macro F1 {:.4}, macro AUC {}",
            v.n,
            v.accuracy,
            v.balanced_accuracy,
            v.macro_f1,
            v.macro_auc.map_or("-".into(), |a| format!("{a:.4}"))
        );
    }
}
