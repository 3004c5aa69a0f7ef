//! The train stage: a model built from its [`ModelSpec`] and trained on the `train` split,
//! early-stopping on `val` ([`train`]); then the one [`Provenance`] of a model file
//! ([`Trained::model_file`]), whoever trains it (`spikelane train` or `spikelane run`).
//!
//! Peak memory is the process's peak resident set during this training: `VmHWM` is reset
//! through `/proc/self/clear_refs` first (Linux), so it includes the windows held in memory but
//! not earlier models' peaks.

use super::extract::WindowsFile;
use anyhow::Context;
use spikelane_datasets::{N_FEATURES, WINDOW_STEPS};
use spikelane_datasets::{Split, Window};
use spikelane_encoders::{Samples, SendOnDelta};
use spikelane_models::model_file::{Provenance, Sparsity, SplitCounts};
use spikelane_models::trainer::peak_rss_bytes;
use spikelane_models::{
    Dataset, Esn, EsnConfig, Lstm, LstmConfig, ModelFile, Normalisation, Snn, SnnConfig, Storable,
    TrainConfig, TrainReport,
};

/// Which model to build, with its configuration.
#[derive(Debug, Clone, PartialEq)]
pub enum ModelSpec {
    /// The paper's SNN; its weights are seeded by the trainer's seed.
    Snn(SnnConfig),
    /// The ESN; with `ridge`, its readout is first fitted in closed form on the training split.
    Esn {
        config: EsnConfig,
        ridge: bool,
    },
    Lstm(LstmConfig),
}

impl ModelSpec {
    /// `snn`, `esn` or `lstm`.
    pub fn kind(&self) -> &'static str {
        match self {
            ModelSpec::Snn(_) => "snn",
            ModelSpec::Esn { .. } => "esn",
            ModelSpec::Lstm(_) => "lstm",
        }
    }
}

/// What to train and how.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainJob {
    pub model: ModelSpec,
    pub train: TrainConfig,
    /// Sparsity by training (SNN only): spike penalty and send-on-delta training inputs.
    pub sparsity: Sparsity,
}

/// Windows normalised with statistics fitted on their `train` split, per split.
#[derive(Debug, Clone)]
pub struct Splits {
    pub norm: Normalisation,
    pub train: Dataset,
    pub val: Dataset,
    pub test: Dataset,
}

impl Splits {
    /// The splits of `windows`; an error without a training or a validation window.
    pub fn new(windows: &[Window]) -> anyhow::Result<Splits> {
        let norm = Normalisation::fit(windows.iter().filter(|w| w.split == Split::Train))
            .context("no window in split train")?;
        let val = Dataset::from_windows(windows, Split::Val, &norm);
        anyhow::ensure!(
            !val.is_empty(),
            "no window in split val (early stopping needs one)"
        );
        Ok(Splits {
            train: Dataset::from_windows(windows, Split::Train, &norm),
            test: Dataset::from_windows(windows, Split::Test, &norm),
            val,
            norm,
        })
    }
}

impl Splits {
    /// The splits with the training and validation windows replaced by the held signal of a
    /// send-on-delta encoder of threshold `delta` ([`held_dataset`]); the test split is left as
    /// it is.
    fn held(&self, delta: f32) -> anyhow::Result<Splits> {
        Ok(Splits {
            norm: self.norm.clone(),
            train: held_dataset(&self.train, delta)?,
            val: held_dataset(&self.val, delta)?,
            test: self.test.clone(),
        })
    }
}

/// `ds` with every window replaced by the held signal of a send-on-delta encoder of threshold
/// `delta` (normalised units): what the first layer sees on the engine under `--encoder delta`.
pub fn held_dataset(ds: &Dataset, delta: f32) -> anyhow::Result<Dataset> {
    let encoder = SendOnDelta::uniform(delta).map_err(|e| anyhow::anyhow!("--train-delta: {e}"))?;
    let mut x = Vec::with_capacity(ds.x.len());
    for window in ds.x.chunks_exact(WINDOW_STEPS * N_FEATURES) {
        x.extend(encoder.held(&Samples::new(window, N_FEATURES)?)?);
    }
    Ok(Dataset {
        x,
        y: ds.y.clone(),
        index: ds.index.clone(),
    })
}

/// A trained model of any kind.
#[derive(Debug)]
pub enum TrainedModel {
    Snn(Snn),
    Esn(Esn),
    Lstm(Lstm),
}

impl TrainedModel {
    /// The untrained model of `spec`. The ESN's reservoir is fixed, so its final states are
    /// computed once for the training and validation windows and reused by every epoch.
    fn build(job: &TrainJob, splits: &Splits) -> anyhow::Result<TrainedModel> {
        let seed = job.train.seed;
        Ok(match &job.model {
            ModelSpec::Snn(config) => TrainedModel::Snn(
                Snn::new(*config, seed).with_spike_penalty(job.sparsity.spike_penalty),
            ),
            ModelSpec::Esn { config, ridge } => {
                let mut esn = Esn::new(config).context("building the ESN")?;
                esn.cache_states(&splits.train.x);
                esn.cache_states(&splits.val.x);
                if *ridge {
                    let t = &splits.train;
                    esn.fit_ridge(&t.x, &t.y, None, config.ridge_lambda)?;
                }
                TrainedModel::Esn(esn)
            }
            ModelSpec::Lstm(config) => {
                TrainedModel::Lstm(Lstm::new(config).context("building the LSTM")?)
            }
        })
    }

    /// The model as a model file stores it.
    pub fn storable(&self) -> &dyn Storable {
        match self {
            TrainedModel::Snn(m) => m,
            TrainedModel::Esn(m) => m,
            TrainedModel::Lstm(m) => m,
        }
    }

    /// The model as the trainer and the evaluation run it.
    pub fn storable_mut(&mut self) -> &mut dyn Storable {
        match self {
            TrainedModel::Snn(m) => m,
            TrainedModel::Esn(m) => m,
            TrainedModel::Lstm(m) => m,
        }
    }

    /// The SNN, if it is one.
    pub fn snn(&self) -> Option<&Snn> {
        match self {
            TrainedModel::Snn(m) => Some(m),
            _ => None,
        }
    }
}

/// A trained model and what its training did.
#[derive(Debug)]
pub struct Trained {
    pub kind: &'static str,
    pub model: TrainedModel,
    pub report: TrainReport,
    /// Peak resident memory during the training (bytes; Linux).
    pub peak_rss_bytes: Option<u64>,
}

/// Trains the model of `job` on `splits.train`, early-stopping on `splits.val` (a progress bar
/// on a terminal, whose length is the last epoch early stopping allows so far; a log line
/// every 10 s).
pub fn train(job: &TrainJob, splits: &Splits) -> anyhow::Result<Trained> {
    let kind = job.model.kind();
    let s = &job.sparsity;
    anyhow::ensure!(
        s.is_off() || matches!(job.model, ModelSpec::Snn(_)),
        "--spike-penalty and --train-delta train an SNN, not the {kind}"
    );
    anyhow::ensure!(
        s.spike_penalty.is_finite() && s.spike_penalty >= 0.0,
        "--spike-penalty is {}, expected a finite number >= 0",
        s.spike_penalty
    );
    let held;
    let splits = match s.train_delta {
        Some(delta) => {
            held = splits.held(delta)?;
            &held
        }
        None => splits,
    };
    let mut model = TrainedModel::build(job, splits)?;
    let config = &job.train;
    tracing::info!(
        "training {kind} ({} parameters) on {} windows, validating on {}, at most {} epochs",
        model.storable().n_params(),
        splits.train.len(),
        splits.val.len(),
        config.epochs
    );
    reset_peak_rss();
    let bar = crate::progress::epochs(config.epochs as u64, kind);
    let mut bound = crate::progress::EpochBound::new(config.epochs, config.patience);
    let mut logged = std::time::Instant::now();
    let report = spikelane_models::train(
        model.storable_mut(),
        &splits.train,
        &splits.val,
        config,
        |e| {
            bar.set_length(bound.after(e.epoch, e.val_loss) as u64);
            bar.set_position(e.epoch as u64);
            bar.set_message(format!("{kind} val {:.4}", e.val_loss));
            let line = format!(
                "{kind} epoch {} (of at most {}): train loss {:.5}, val loss {:.5}, val \
                 accuracy {:.4}, {:.3} s",
                e.epoch,
                bound.last(),
                e.train_loss,
                e.val_loss,
                e.val_accuracy,
                e.seconds
            );
            if logged.elapsed() >= crate::progress::LOG_EVERY {
                logged = std::time::Instant::now();
                bar.suspend(|| tracing::info!("{line}"));
            } else {
                tracing::debug!("{line}");
            }
        },
    )
    .with_context(|| format!("training {kind}"))?;
    bar.finish_and_clear();
    let peak_rss_bytes = peak_rss_bytes();
    tracing::info!(
        "{kind}: {} epochs ({:.1} s), best {}",
        report.epochs.len(),
        report.seconds,
        report.best_epoch
    );
    Ok(Trained {
        kind,
        model,
        report,
        peak_rss_bytes,
    })
}

/// Resets the process's peak resident set (`VmHWM`) so that the next reading is the peak
/// from now on; a no-op where `/proc/self/clear_refs` is not writable.
fn reset_peak_rss() {
    if std::fs::write("/proc/self/clear_refs", "5").is_err() {
        tracing::debug!("cannot reset VmHWM: peak memory includes earlier stages");
    }
}

/// Windows per class (keep, left, right) in each split.
pub fn split_counts(windows: &[Window]) -> SplitCounts {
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

impl Trained {
    /// The model file of this model: its weights, the normalisation `norm`, the windows' step
    /// `step_s` and the provenance of `job` trained on `windows` from `file` by
    /// `spikelane <command>`.
    pub fn model_file(
        &self,
        job: &TrainJob,
        norm: &Normalisation,
        step_s: f64,
        windows: &[Window],
        file: &WindowsFile,
        command: &str,
    ) -> ModelFile {
        let provenance = Provenance {
            created_by: format!("spikelane {} {command}", env!("CARGO_PKG_VERSION")),
            windows_file: file.path.display().to_string(),
            windows_rows: windows.len(),
            windows_fnv1a64: file.fnv1a64.clone(),
            extract_meta: file.record.as_ref().map(|r| r.text.clone()),
            split_counts: split_counts(windows),
            init_seed: job.train.seed,
            train: job.train,
            epochs: self.report.epochs.clone(),
            best_epoch: self.report.best_epoch,
            stop: self.report.stop.clone(),
            training_seconds: self.report.seconds,
            peak_rss_bytes: self.peak_rss_bytes,
            sparsity: job.sparsity,
        };
        ModelFile::new(
            self.model.storable(),
            norm.clone(),
            step_s as f32,
            provenance,
        )
    }
}
