//! `spikelane train`: trains a model on the `train` split of a windows CSV, early-stopping on
//! its `val` split, and writes a model file (RON).
//!
//! The model kind only chooses the [`ModelSpec`]; normalisation, the trainer, the model file
//! and its provenance ([`crate::pipeline::train`]) and the summary are shared by every kind
//! and with `spikelane run`. The model file records the step of the windows from their
//! sidecar `<windows>.meta.ron`, whose text it also keeps; `--step` is for a CSV without one.
//! `--spike-penalty` and `--train-delta` make the SNN sparse by training (recorded in the
//! provenance's `sparsity`); the `val` metrics are always on direct inputs (a `--train-delta`
//! model runs as trained under `profile --encoder delta --delta δ`).
//! Progress goes to stderr (a bar on a terminal, a log line every 10 s); the
//! summary goes to stdout, as text or, with `--json`, as one JSON object with the keys:
//! `model_file`, `kind`, `windows_file`, `train_windows`, `val_windows`, `stop`, `best_val_loss`,
//! `summary` ([`spikelane_models::ModelSummary`]) and `val` ([`spikelane_models::Metrics`] of
//! the stored weights on the validation split), and with `--target-fa` / `--target-recall`
//! `policy` (the alarm policy calibrated on the validation split and stored in the model file,
//! [`crate::pipeline::alarms`]).

use crate::cli::values::{BalanceArg, ModelKindArg, ResetArg, SurrogateArg};
use crate::pipeline::alarms::{self, AlarmJob, LaneChanges};
use crate::pipeline::evaluate::evaluate;
use crate::pipeline::extract::WindowsFile;
use crate::pipeline::train::{self, ModelSpec, Splits, TrainJob};
use anyhow::{Context, bail};
use serde::Serialize;
use spikelane_datasets::extract::meta_path;
use spikelane_datasets::read_windows_csv;
use spikelane_models::alarm::{Calibrated, Target};
use spikelane_models::model_file::Sparsity;
use spikelane_models::trainer::StopReason;
use spikelane_models::{
    EsnConfig, LstmConfig, Metrics, ModelSummary, SnnConfig, SpikeFn, TrainConfig,
};
use std::path::PathBuf;

/// Flags of `spikelane train`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model kind.
    #[arg(long, value_enum)]
    pub model: ModelKindArg,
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
    #[arg(long, value_enum, default_value_t = BalanceArg::None)]
    pub balance: BalanceArg,
    /// Window step in seconds, for a windows CSV without its sidecar (default 0.1; the
    /// sidecar's step otherwise, which this must not contradict).
    #[arg(long)]
    pub step: Option<f64>,
    /// SNN: membrane decay β.
    #[arg(long, default_value_t = 0.9)]
    pub beta: f32,
    /// SNN: learn β (220 parameters).
    #[arg(long)]
    pub learn_beta: bool,
    /// SNN: weight λ of the spike-count regulariser, loss = NLL + λ · mean firing rate.
    #[arg(long, default_value_t = 0.0)]
    pub spike_penalty: f32,
    /// SNN: train on the held signal of send-on-delta inputs with this threshold (normalised
    /// units), the encoder in the training loop; profile it with `--encoder delta --delta δ`.
    #[arg(long)]
    pub train_delta: Option<f32>,
    /// SNN: firing threshold θ.
    #[arg(long, default_value_t = 1.0)]
    pub threshold: f32,
    /// SNN: reset mechanism.
    #[arg(long, value_enum, default_value_t = ResetArg::Subtract)]
    pub reset: ResetArg,
    /// SNN: surrogate gradient (atan uses --alpha, fast-sigmoid uses --slope).
    #[arg(long, value_enum, default_value_t = SurrogateArg::Atan)]
    pub surrogate: SurrogateArg,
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
    /// Calibrate the alarm policy on the validation split to at most this many false alarms
    /// per vehicle-hour and store it in the model file (needs the windows' sidecar).
    #[arg(long, conflicts_with = "target_recall")]
    pub target_fa: Option<f64>,
    /// Calibrate the alarm policy to at least this share of lane changes anticipated ≥ 1 s.
    #[arg(long)]
    pub target_recall: Option<f64>,
    /// Alarm policy: off level = on level − this (probability).
    #[arg(long, default_value_t = AlarmJob::default().hysteresis)]
    pub hysteresis: f32,
    /// Alarm policy: consecutive updates at or above the on level that raise an alarm.
    #[arg(long, default_value_t = AlarmJob::default().min_updates)]
    pub min_updates: u32,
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
    /// The calibrated alarm policy (with `--target-fa` / `--target-recall`).
    #[serde(skip_serializing_if = "Option::is_none")]
    policy: Option<Calibrated>,
}

impl Args {
    /// The training these flags describe.
    pub fn job(&self) -> anyhow::Result<TrainJob> {
        let model = match self.model {
            ModelKindArg::Snn => {
                let config = SnnConfig {
                    beta: self.beta,
                    threshold: self.threshold,
                    reset: self.reset.into(),
                    spike: match self.surrogate {
                        SurrogateArg::Atan => SpikeFn::Atan { alpha: self.alpha },
                        SurrogateArg::FastSigmoid => SpikeFn::FastSigmoid { slope: self.slope },
                    },
                    learn_beta: self.learn_beta,
                    ..SnnConfig::default()
                };
                // The fields are the flags (`spike.alpha` is `--alpha`).
                config.validate().map_err(|e| {
                    let flag = e.field.trim_start_matches("spike.");
                    anyhow::anyhow!("--{flag} is {}, expected {}", e.value, e.expected)
                })?;
                ModelSpec::Snn(config)
            }
            ModelKindArg::Esn => ModelSpec::Esn {
                config: EsnConfig {
                    seed: self.seed,
                    ..EsnConfig::default()
                },
                ridge: self.ridge,
            },
            ModelKindArg::Lstm => ModelSpec::Lstm(LstmConfig {
                seed: self.seed,
                ..LstmConfig::default()
            }),
        };
        Ok(TrainJob {
            model,
            train: TrainConfig {
                epochs: self.epochs,
                patience: self.patience,
                batch: self.batch,
                lr: self.lr,
                seed: self.seed,
                balance: self.balance.into(),
            },
            sparsity: Sparsity {
                spike_penalty: self.spike_penalty,
                train_delta: self.train_delta,
            },
        })
    }
}

/// Runs `spikelane train`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let steps = spikelane_models::model_file::STEP_SECONDS;
    if let Some(step) = args
        .step
        .filter(|s| !(f64::from(*steps.start())..=f64::from(*steps.end())).contains(s))
    {
        bail!(
            "--step is {step}, expected seconds in [{}, {}]",
            steps.start(),
            steps.end()
        );
    }
    let job = args.job()?;
    super::check_input("windows file", &args.windows)?;
    let sidecar = meta_path(&args.windows);
    crate::output::check_out("--out", &args.out, &[&args.windows, &sidecar])?;
    let windows_file = WindowsFile::open(&args.windows)?;
    let step_s = windows_file.step_s(args.step)?;
    let windows = read_windows_csv(&args.windows)?;
    let splits = Splits::new(&windows).with_context(|| args.windows.display().to_string())?;
    let target = alarm_target(&args)?;
    let alarm_job = AlarmJob {
        hysteresis: args.hysteresis,
        min_updates: args.min_updates,
        ..AlarmJob::default()
    };
    let changes = match (&target, &windows_file.record) {
        (None, _) => None,
        (Some(_), None) => bail!(
            "--target-fa / --target-recall need the lane changes of the windows' sidecar {},              which does not exist",
            sidecar.display()
        ),
        (Some(_), Some(r)) => Some(LaneChanges::from_meta(
            &r.meta,
            &sidecar.display().to_string(),
        )?),
    };
    let mut trained = train::train(&job, &splits)?;
    let mut file = trained.model_file(&job, &splits.norm, step_s, &windows, &windows_file, "train");
    let val = evaluate(trained.model.storable_mut(), &splits.val);
    if let (Some(target), Some(changes)) = (target, &changes) {
        let c = alarms::calibrate(
            &alarm_job,
            changes,
            &windows,
            &splits.val,
            &val.probs,
            target,
        )?;
        c.policy
            .validate()
            .map_err(|e| anyhow::anyhow!("calibrated policy: {e}"))?;
        file.policy = Some(c);
    }
    file.save(&args.out)?;
    let file_bytes = std::fs::metadata(&args.out).ok().map(|m| m.len());

    let summary = TrainSummary {
        model_file: args.out.display().to_string(),
        kind: file.kind.clone(),
        windows_file: args.windows.display().to_string(),
        train_windows: splits.train.len(),
        val_windows: splits.val.len(),
        stop: trained.report.stop.clone(),
        best_val_loss: trained.report.best_val_loss,
        summary: file.summary(file_bytes),
        val: val.metrics,
        policy: file.policy.clone(),
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        print_summary(&summary);
    }
    Ok(())
}

/// The calibration target of the flags, checked: a rate ≥ 0 or a share in (0, 1].
fn alarm_target(args: &Args) -> anyhow::Result<Option<Target>> {
    if !(0.0..=1.0).contains(&args.hysteresis) {
        bail!(
            "--hysteresis is {}, expected a probability in [0, 1]",
            args.hysteresis
        );
    }
    if args.min_updates == 0 {
        bail!("--min-updates must be at least 1");
    }
    Ok(match (args.target_fa, args.target_recall) {
        (Some(n), _) if !(n.is_finite() && n >= 0.0) => {
            bail!("--target-fa is {n}, expected false alarms per vehicle-hour ≥ 0")
        }
        (Some(n), _) => Some(Target::FaPerHour(n)),
        (None, Some(r)) if !(r > 0.0 && r <= 1.0) => {
            bail!("--target-recall is {r}, expected a share in (0, 1]")
        }
        (None, Some(r)) => Some(Target::Recall(r)),
        (None, None) => None,
    })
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
    if let Some(c) = &s.policy {
        println!(
            "alarm policy (calibrated on val to {:?}{}): on {:?}, off {:?}, {} updates; val {} \
             false alarms per vehicle-hour, {} of lane changes anticipated ≥ 1 s",
            c.target,
            if c.reached { "" } else { ", not reached" },
            c.policy.on,
            c.policy.off,
            c.policy.min_updates,
            c.fa_per_hour.map_or("-".into(), |v| format!("{v:.1}")),
            c.anticipated_share
                .map_or("-".into(), |v| format!("{v:.3}"))
        );
    }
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
