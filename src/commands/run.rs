//! `spikelane run`: the whole study in one command (see [`crate::pipeline::study`]): data (the embedded
//! synthetic highway unless `--format/--input` name recordings), windows, the SNN, ESN and LSTM,
//! their test metrics, the SNN's operation and energy profile on the engine (`OUT/profile/`),
//! figures, `OUT/REPORT.md` and `OUT/summary.json`.
//!
//! Default caps, chosen so that the default run takes a few minutes on 2 cores: training is
//! class-balanced by undersampling the training split (`--balance undersample`; evaluation is
//! always on the test split's natural distribution), at most 300 epochs with patience 50 for the
//! SNN and ESN, and at most 8 epochs for the LSTM (`--lstm-epochs`), whose epoch costs about
//! three orders of magnitude more than the SNN's.
//!
//! The output directory is built in `OUT.partial-PID` and renamed to `OUT` when the run
//! completes ([`RunDir`]): `OUT` holds exactly one run, and a previous run's `OUT` (marked by
//! its `.spikelane-run` file) is replaced whole; any other non-empty directory is refused
//! unless `--force`.
//!
//! `summary.json` holds `config` (everything needed to repeat the run), `data` (windows and
//! lane changes per split), `models` (per model: `kind`, `n_params`, `weight_bytes`,
//! `peak_training_rss_bytes`, `training_seconds`, `epoch_seconds` {`median`, `min`, `max`},
//! `epochs_run`, `epochs_to_converge`, `stop`, `test` (metrics, see `spikelane eval --json`),
//! `alarms` (`alarm_curve`, `at_fa`, `auc_by_ttc`, `policy` as `spikelane eval --json` gives
//! them, the policy calibrated on val to `--target-fa`)),
//! `figures`, `snn_model` (the trained SNN's model file), `profile` (the SNN on the engine over
//! the test split, as `spikelane profile --json` prints it), `front` (per energy preset:
//! `preset`, `points` {`model`, `balanced_accuracy`, `macro_auc`, `pj_per_window`, `pareto`},
//! `cheapest_within_one_point`; the paper's SNN, the sparse-trained SNN (`--spike-penalty`,
//! `--train-delta`; `OUT/snn-sparse.ron`), the 8-bit SNN (`OUT/snn-q8.ron`), the
//! ANN-equivalent at 45 nm fp32 and int8, the ESN and the LSTM), `stream` (`vehicle`, `figure`,
//! `summary`: the stream's summary as `spikelane stream --json` prints it) and `seconds`.

use crate::cli::values::{BalanceArg, FormatArg};
use crate::output::RunDir;
use crate::pipeline::Recordings;
use crate::pipeline::alarms::AlarmJob;
use crate::pipeline::study::{self, DataSource, StudyConfig};
use spikelane_datasets::extract::ExtractConfig;
use spikelane_datasets::synth::SynthConfig;
use spikelane_models::model_file::Sparsity;
use spikelane_models::{EsnConfig, LstmConfig, SnnConfig, TrainConfig};
use std::path::PathBuf;

/// Flags of `spikelane run`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Input format (default: the embedded synthetic highway).
    #[arg(long, value_enum, requires = "input")]
    pub format: Option<FormatArg>,
    /// Input recordings (highD: directories or *_tracks.csv files; NGSIM: files).
    #[arg(long, num_args = 1.., requires = "format")]
    pub input: Vec<PathBuf>,
    /// Output directory: built aside and put in place whole when the run completes; a
    /// previous run's output is replaced, any other non-empty directory refused.
    #[arg(long, default_value = "spikelane-out")]
    pub out: PathBuf,
    /// Replace a non-empty `--out` that is not a previous run's output (whole).
    #[arg(long)]
    pub force: bool,
    /// Seed of the synthetic highway, the split, the weights and the shuffling.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// Minutes of synthetic traffic (default: the generator's default).
    #[arg(long)]
    pub minutes: Option<f64>,
    /// Intention horizon H in seconds (windows ending in `[t_s − H, t_c)` get the direction).
    #[arg(long, default_value_t = ExtractConfig::default().window.horizon_s)]
    pub horizon: f64,
    /// Maximum epochs of the SNN and the ESN.
    #[arg(long, default_value_t = 300)]
    pub epochs: usize,
    /// Maximum epochs of the LSTM.
    #[arg(long, default_value_t = 8)]
    pub lstm_epochs: usize,
    /// Early-stopping patience (epochs without a lower validation loss).
    #[arg(long, default_value_t = 50)]
    pub patience: usize,
    /// Class balancing of the training loss.
    #[arg(long, value_enum, default_value_t = BalanceArg::Undersample)]
    pub balance: BalanceArg,
    /// The accuracy–energy front's sparse-trained SNN: its spike penalty λ (`train --spike-penalty`).
    #[arg(long, default_value_t = 2.0)]
    pub spike_penalty: f32,
    /// ... and its send-on-delta threshold, in training and on the engine (`train --train-delta`).
    #[arg(long, default_value_t = 1.0)]
    pub train_delta: f32,
    /// Calibrate each model's alarm policy on the validation split to at most this many false
    /// alarms per vehicle-hour (the SNN's is stored in `snn.ron` and streamed).
    #[arg(long, default_value_t = 10.0)]
    pub target_fa: f64,
    /// Print `summary.json` on stdout as well.
    #[arg(long)]
    pub json: bool,
}

impl Args {
    /// The study these flags describe.
    pub fn config(&self) -> StudyConfig {
        let data = match self.format {
            Some(format) => DataSource::Recordings(Recordings {
                format: format.into(),
                inputs: self.input.clone(),
            }),
            None => {
                let d = SynthConfig::default();
                DataSource::Synthetic(SynthConfig {
                    seed: self.seed,
                    minutes: self.minutes.unwrap_or(d.minutes),
                    ..d
                })
            }
        };
        let mut extract = ExtractConfig::default();
        extract.split.seed = self.seed;
        extract.window.horizon_s = self.horizon;
        extract.window.margin_s = crate::pipeline::extract::default_margin_s(self.horizon);
        StudyConfig {
            data,
            extract,
            train: TrainConfig {
                epochs: self.epochs,
                patience: self.patience,
                seed: self.seed,
                balance: self.balance.into(),
                ..TrainConfig::default()
            },
            lstm_epochs: self.lstm_epochs,
            snn: SnnConfig::default(),
            sparse: Sparsity {
                spike_penalty: self.spike_penalty,
                train_delta: Some(self.train_delta),
            },
            esn: EsnConfig {
                seed: self.seed,
                ..EsnConfig::default()
            },
            lstm: LstmConfig {
                seed: self.seed,
                ..LstmConfig::default()
            },
            out: self.out.clone(),
            alarms: AlarmJob::default(),
            target_fa: self.target_fa,
        }
    }
}

/// Runs `spikelane run`.
pub fn run(args: Args) -> anyhow::Result<()> {
    if !(args.target_fa.is_finite() && args.target_fa >= 0.0) {
        anyhow::bail!(
            "--target-fa is {}, expected false alarms per vehicle-hour ≥ 0",
            args.target_fa
        );
    }
    let cfg = args.config();
    let dir = RunDir::prepare(&cfg.out, args.force, &args.input)?;
    let result = study::run_study(&cfg, dir.work())?;
    let json = serde_json::to_string_pretty(&result)?;
    crate::output::write_text(&dir.work().join("summary.json"), &json)?;
    let report_md = crate::pipeline::report::render(&result);
    crate::output::write_text(&dir.work().join("REPORT.md"), &report_md)?;
    dir.commit()?;
    let summary = cfg.out.join("summary.json");
    let report = cfg.out.join("REPORT.md");
    tracing::info!(
        "wrote {} and {} in {:.1} s",
        report.display(),
        summary.display(),
        result.seconds
    );
    if args.json {
        println!("{json}");
    } else {
        for m in &result.models {
            println!(
                "{:<5} {:>7} params  {:>8.1} s  test accuracy {}  balanced {}  macro AUC {}",
                m.kind,
                m.n_params,
                m.training_seconds,
                m.test
                    .as_ref()
                    .map_or("-".into(), |t| format!("{:.4}", t.accuracy)),
                m.test
                    .as_ref()
                    .map_or("-".into(), |t| format!("{:.4}", t.balanced_accuracy)),
                m.test
                    .as_ref()
                    .and_then(|t| t.macro_auc)
                    .map_or("-".into(), |a| format!("{a:.4}")),
            );
        }
        println!("report: {}", report.display());
    }
    Ok(())
}
