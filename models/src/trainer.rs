//! The trainer shared by every [`Classifier`]: mini-batch Adam on the NLL loss, validation after
//! every epoch, early stopping that keeps the best weights, optional class balancing.
//!
//! - **Adam** exactly as PyTorch's `torch.optim.Adam` (β1 = 0.9, β2 = 0.999, ε = 1e-8, no weight
//!   decay): `m ← β1 m + (1 − β1) g`, `v ← β2 v + (1 − β2) g²`,
//!   `p ← p − lr · (m / (1 − β1^k)) / (√(v / (1 − β2^k)) + ε)` at update k.
//! - **Epoch**: the training windows are shuffled (seeded ChaCha8) and cut into batches of
//!   `batch` windows (the last one may be smaller); one Adam update per batch.
//! - **Balancing** ([`Balance`]): `Undersample` draws, every epoch afresh, `min_c n_c` windows of
//!   each present class (so over the epochs all the data is seen); `Weights` weights the loss of
//!   each window of class c by `n / (K n_c)` (K = classes present). With either, the validation
//!   loss used for early stopping is the class-balanced one (each present class weighted by
//!   `n / (K n_c)` on the validation split's own counts), so that stopping follows the objective
//!   trained; `val_accuracy` is always on the natural distribution.
//! - **Early stopping**: after `patience` epochs without a strictly lower validation loss, or after
//!   `epochs` epochs, training stops and the weights of the best epoch are restored.
//! - **Non-finite loss or gradient**: training stops at once with [`StopReason::NonFinite`], a
//!   warning is logged and the best weights so far (the initial ones before the first epoch
//!   ends) are restored.
//! - **Determinism**: one thread, all randomness from `seed`: the same seed, data and model give
//!   the same weights bit for bit (only the recorded seconds differ).

use crate::classifier::{Batch, Classifier};
use crate::dataset::{Dataset, WINDOW_LEN};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use spikelane_datasets::N_CLASSES;
use std::time::Instant;

/// Class balancing of the training loss.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Balance {
    /// The natural distribution.
    None,
    /// Every epoch, a fresh random subset of each class the size of the rarest class.
    Undersample,
    /// Loss weights `n / (K n_c)`.
    Weights,
}

/// Trainer settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// Maximum number of epochs.
    pub epochs: usize,
    /// Epochs without improvement of the validation loss before stopping.
    pub patience: usize,
    /// Windows per batch.
    pub batch: usize,
    /// Adam learning rate.
    pub lr: f32,
    /// Seed of the shuffling and undersampling.
    pub seed: u64,
    pub balance: Balance,
}

impl Default for TrainConfig {
    /// 1000 epochs at most, patience 50, batch 128, lr 1e-3 (PyTorch's default; see README
    /// "Models"), seed 0,
    /// no balancing.
    fn default() -> Self {
        TrainConfig {
            epochs: 1000,
            patience: 50,
            batch: 128,
            lr: 1e-3,
            seed: 0,
            balance: Balance::None,
        }
    }
}

/// What happened in one epoch.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EpochRecord {
    /// 1-based epoch number.
    pub epoch: usize,
    /// Mean training loss over the epoch's batches (weighted by batch size).
    pub train_loss: f64,
    /// Validation loss (class-balanced when training is balanced).
    pub val_loss: f64,
    /// Validation accuracy on the natural distribution.
    pub val_accuracy: f64,
    /// Wall-clock seconds of the epoch (training and validation).
    pub seconds: f64,
}

/// Why training stopped.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum StopReason {
    /// `epochs` epochs were run.
    MaxEpochs,
    /// `patience` epochs without improvement.
    EarlyStopping,
    /// A non-finite loss or gradient at `epoch` (1-based); `what` says where.
    NonFinite { epoch: usize, what: String },
}

/// The outcome of [`train`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainReport {
    /// Completed epochs.
    pub epochs: Vec<EpochRecord>,
    /// The epoch whose weights were kept (0 = the initial weights).
    pub best_epoch: usize,
    /// Its validation loss (`None` when no epoch completed).
    pub best_val_loss: Option<f64>,
    pub stop: StopReason,
    /// Wall-clock seconds of the whole run.
    pub seconds: f64,
}

/// What prevents training from starting.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrainError {
    #[error("no training windows")]
    NoTrainingData,
    #[error("no validation windows (early stopping needs a validation split)")]
    NoValidationData,
    #[error("{0} must be at least 1")]
    Zero(&'static str),
    #[error("learning rate must be a positive number, got {0}")]
    LearningRate(f32),
}

/// Adam's state for a flat parameter vector.
#[derive(Debug, Clone)]
pub struct Adam {
    lr: f32,
    m: Vec<f32>,
    v: Vec<f32>,
    step: i32,
}

impl Adam {
    pub const BETA1: f32 = 0.9;
    pub const BETA2: f32 = 0.999;
    pub const EPS: f32 = 1e-8;

    /// Fresh state for `n` parameters.
    pub fn new(n: usize, lr: f32) -> Adam {
        Adam {
            lr,
            m: vec![0.0; n],
            v: vec![0.0; n],
            step: 0,
        }
    }

    /// One update of `params` with gradient `grad`.
    pub fn update(&mut self, params: &mut [f32], grad: &[f32]) {
        self.step += 1;
        let bc1 = 1.0 - Self::BETA1.powi(self.step);
        let bc2 = 1.0 - Self::BETA2.powi(self.step);
        let step_size = self.lr / bc1;
        let inv_sqrt_bc2 = 1.0 / bc2.sqrt();
        for ((p, &g), (m, v)) in params
            .iter_mut()
            .zip(grad)
            .zip(self.m.iter_mut().zip(self.v.iter_mut()))
        {
            *m = Self::BETA1 * *m + (1.0 - Self::BETA1) * g;
            *v = Self::BETA2 * *v + (1.0 - Self::BETA2) * g * g;
            *p -= step_size * *m / (v.sqrt() * inv_sqrt_bc2 + Self::EPS);
        }
    }
}

/// Per-class loss weights `n / (K n_c)` for the classes present (0 for absent ones).
pub fn class_weights(counts: &[usize; N_CLASSES]) -> [f32; N_CLASSES] {
    let n: usize = counts.iter().sum();
    let present = counts.iter().filter(|&&c| c > 0).count();
    counts.map(|c| {
        if c == 0 {
            0.0
        } else {
            (n as f64 / (present as f64 * c as f64)) as f32
        }
    })
}

/// Trains `model` on `train`, early-stopping on `val`; `on_epoch` sees every completed epoch.
/// On return the model holds the best epoch's weights.
pub fn train<C: Classifier + ?Sized>(
    model: &mut C,
    train: &Dataset,
    val: &Dataset,
    config: &TrainConfig,
    mut on_epoch: impl FnMut(&EpochRecord),
) -> Result<TrainReport, TrainError> {
    if train.is_empty() {
        return Err(TrainError::NoTrainingData);
    }
    if val.is_empty() {
        return Err(TrainError::NoValidationData);
    }
    if config.batch == 0 {
        return Err(TrainError::Zero("batch"));
    }
    if config.epochs == 0 {
        return Err(TrainError::Zero("epochs"));
    }
    if !(config.lr.is_finite() && config.lr > 0.0) {
        return Err(TrainError::LearningRate(config.lr));
    }
    let started = Instant::now();
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let n_params = model.n_params();
    let mut adam = Adam::new(n_params, config.lr);
    let mut grad = vec![0f32; n_params];
    let mut best_params = model.params().to_vec();
    let mut best: Option<(usize, f64)> = None;

    let train_weights = class_weights(&train.class_counts());
    let val_weights = match config.balance {
        Balance::None => None,
        Balance::Undersample | Balance::Weights => Some(class_weights(&val.class_counts())),
    };
    let mut by_class: [Vec<usize>; N_CLASSES] = Default::default();
    for (i, &y) in train.y.iter().enumerate() {
        by_class[usize::from(y)].push(i);
    }
    let mut order: Vec<usize> = (0..train.len()).collect();
    let mut bx = vec![0f32; config.batch * WINDOW_LEN];
    let mut by = vec![0u8; config.batch];
    let mut bw = vec![0f32; config.batch];
    let mut val_probs = vec![0f32; val.len() * N_CLASSES];

    let mut report = TrainReport {
        epochs: Vec::new(),
        best_epoch: 0,
        best_val_loss: None,
        stop: StopReason::MaxEpochs,
        seconds: 0.0,
    };
    for epoch in 1..=config.epochs {
        let epoch_start = Instant::now();
        epoch_order(&mut order, &mut by_class, config.balance, &mut rng);
        let mut loss_sum = 0f64;
        let mut non_finite = None;
        for chunk in order.chunks(config.batch) {
            let n = chunk.len();
            for (k, &i) in chunk.iter().enumerate() {
                bx[k * WINDOW_LEN..(k + 1) * WINDOW_LEN].copy_from_slice(train.window(i));
                by[k] = train.y[i];
                bw[k] = train_weights[usize::from(train.y[i])];
            }
            let batch = Batch {
                x: &bx[..n * WINDOW_LEN],
                y: &by[..n],
                weight: (config.balance == Balance::Weights).then_some(&bw[..n]),
            };
            let loss = model.loss_grad(&batch, &mut grad);
            if !loss.is_finite() {
                non_finite = Some(format!("training loss is {loss}"));
                break;
            }
            if let Some(i) = grad.iter().position(|g| !g.is_finite()) {
                non_finite = Some(format!("gradient of parameter {i} is {}", grad[i]));
                break;
            }
            adam.update(model.params_mut(), &grad);
            loss_sum += f64::from(loss) * n as f64;
        }
        let (val_loss, val_accuracy) = if non_finite.is_none() {
            model.predict_proba(&val.x, &mut val_probs);
            let (l, a) = evaluate(&val.y, &val_probs, val_weights.as_ref());
            if !l.is_finite() {
                non_finite = Some(format!("validation loss is {l}"));
            }
            (l, a)
        } else {
            (f64::NAN, f64::NAN)
        };
        if let Some(what) = non_finite {
            tracing::warn!(
                "epoch {epoch}: {what}; stopping and keeping the weights of epoch {}",
                report.best_epoch
            );
            report.stop = StopReason::NonFinite { epoch, what };
            break;
        }
        let record = EpochRecord {
            epoch,
            train_loss: loss_sum / order.len() as f64,
            val_loss,
            val_accuracy,
            seconds: epoch_start.elapsed().as_secs_f64(),
        };
        report.epochs.push(record);
        on_epoch(&record);
        if best.is_none_or(|(_, b)| val_loss < b) {
            best = Some((epoch, val_loss));
            best_params.copy_from_slice(model.params());
        } else if best.is_some_and(|(e, _)| epoch - e >= config.patience) {
            report.stop = StopReason::EarlyStopping;
            break;
        }
    }
    model.params_mut().copy_from_slice(&best_params);
    if let Some((epoch, loss)) = best {
        report.best_epoch = epoch;
        report.best_val_loss = Some(loss);
    }
    report.seconds = started.elapsed().as_secs_f64();
    Ok(report)
}

/// The order of training windows for one epoch: a shuffle of all of them, or of a fresh
/// class-balanced subset when undersampling.
fn epoch_order(
    order: &mut Vec<usize>,
    by_class: &mut [Vec<usize>; N_CLASSES],
    balance: Balance,
    rng: &mut ChaCha8Rng,
) {
    if balance == Balance::Undersample {
        let smallest = by_class
            .iter()
            .map(Vec::len)
            .filter(|&n| n > 0)
            .min()
            .unwrap_or(0);
        order.clear();
        for members in by_class.iter_mut().filter(|m| !m.is_empty()) {
            members.shuffle(rng);
            order.extend_from_slice(&members[..smallest]);
        }
    }
    order.shuffle(rng);
}

/// Mean NLL (weighted by class when `weights` is given) and natural accuracy of `probs`.
pub fn evaluate(y: &[u8], probs: &[f32], weights: Option<&[f32; N_CLASSES]>) -> (f64, f64) {
    let mut loss = 0f64;
    let mut total = 0f64;
    let mut correct = 0usize;
    for (&label, row) in y.iter().zip(probs.chunks_exact(N_CLASSES)) {
        let c = usize::from(label);
        let w = weights.map_or(1.0, |w| f64::from(w[c]));
        loss -= w * f64::from(row[c]).ln();
        total += w;
        if crate::metrics::argmax(row) == c {
            correct += 1;
        }
    }
    (loss / total, correct as f64 / y.len() as f64)
}

/// Peak resident memory of this process (`VmHWM` of `/proc/self/status`) in bytes; `None` where
/// that file does not exist (non-Linux) or cannot be read.
pub fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::synthetic_windows;
    use crate::normalise::Normalisation;
    use crate::snn::{Snn, SnnConfig};
    use spikelane_datasets::Split;

    fn data(n: usize) -> (Dataset, Dataset) {
        let windows = synthetic_windows(n, 7);
        let norm = Normalisation::fit(windows.iter().filter(|w| w.split == Split::Train)).unwrap();
        (
            Dataset::from_windows(&windows, Split::Train, &norm),
            Dataset::from_windows(&windows, Split::Val, &norm),
        )
    }

    fn quick(epochs: usize) -> TrainConfig {
        TrainConfig {
            epochs,
            patience: 5,
            batch: 32,
            ..TrainConfig::default()
        }
    }

    #[test]
    fn adam_first_step_is_lr_times_sign() {
        // After one update m̂ = g and v̂ = g², so every parameter moves by lr·g/(|g| + ε).
        let mut adam = Adam::new(3, 0.1);
        let mut p = [1.0f32, 2.0, 3.0];
        adam.update(&mut p, &[0.5, -2.0, 0.0]);
        assert!((p[0] - 0.9).abs() < 1e-6);
        assert!((p[1] - 2.1).abs() < 1e-6);
        assert_eq!(p[2], 3.0);
    }

    #[test]
    fn adam_minimises_a_quadratic() {
        let mut adam = Adam::new(2, 0.05);
        let mut p = [3.0f32, -2.0];
        for _ in 0..2000 {
            let g = [2.0 * (p[0] - 1.0), 2.0 * (p[1] + 0.5)];
            adam.update(&mut p, &g);
        }
        assert!(
            (p[0] - 1.0).abs() < 1e-2 && (p[1] + 0.5).abs() < 1e-2,
            "{p:?}"
        );
    }

    #[test]
    fn training_learns_and_is_bit_for_bit_seeded() {
        let (train_set, val_set) = data(1500);
        let run = |seed| {
            let mut snn = Snn::new(SnnConfig::default(), 1);
            let cfg = TrainConfig { seed, ..quick(15) };
            let report = train(&mut snn, &train_set, &val_set, &cfg, |_| {}).unwrap();
            (snn, report)
        };
        let (a, ra) = run(3);
        let (b, rb) = run(3);
        assert_eq!(a.params(), b.params());
        let losses = |r: &TrainReport| r.epochs.iter().map(|e| e.val_loss).collect::<Vec<_>>();
        assert_eq!(losses(&ra), losses(&rb));
        let (c, _) = run(4);
        assert_ne!(a.params(), c.params());
        let first = ra.epochs[0];
        let best = ra.epochs[ra.best_epoch - 1];
        assert!(best.val_loss < first.val_loss, "{ra:?}");
        assert!(best.val_accuracy > 0.8, "{best:?}");
    }

    #[test]
    fn early_stopping_restores_the_best_weights() {
        let (train_set, val_set) = data(600);
        // A huge learning rate makes validation loss erratic, so the best epoch is not the last.
        let cfg = TrainConfig {
            lr: 0.3,
            patience: 3,
            ..quick(60)
        };
        let mut snn = Snn::new(SnnConfig::default(), 2);
        let report = train(&mut snn, &train_set, &val_set, &cfg, |_| {}).unwrap();
        assert_eq!(report.stop, StopReason::EarlyStopping);
        assert_eq!(report.epochs.len(), report.best_epoch + 3);
        let mut probs = vec![0f32; val_set.len() * 3];
        snn.predict_proba(&val_set.x, &mut probs);
        let (loss, _) = evaluate(&val_set.y, &probs, None);
        assert_eq!(Some(loss), report.best_val_loss);
        let min = report
            .epochs
            .iter()
            .map(|e| e.val_loss)
            .fold(f64::INFINITY, f64::min);
        assert_eq!(Some(min), report.best_val_loss);
    }

    #[test]
    fn non_finite_loss_stops_and_keeps_best() {
        let (mut train_set, val_set) = data(300);
        let mut snn = Snn::new(SnnConfig::default(), 2);
        let initial = snn.params().to_vec();
        train_set.x[5] = f32::NAN;
        let report = train(&mut snn, &train_set, &val_set, &quick(5), |_| {}).unwrap();
        assert!(matches!(
            report.stop,
            StopReason::NonFinite { epoch: 1, .. }
        ));
        assert_eq!(report.best_epoch, 0);
        assert_eq!(snn.params(), &initial[..]);
    }

    #[test]
    fn balancing_modes() {
        assert_eq!(class_weights(&[6, 2, 0]), [8.0 / 12.0, 2.0, 0.0]);
        let mut by_class = [vec![0, 1, 2, 3, 4], vec![5, 6], vec![7, 8, 9]];
        let mut order = Vec::new();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        epoch_order(&mut order, &mut by_class, Balance::Undersample, &mut rng);
        assert_eq!(order.len(), 6);
        let mut counts = [0; 3];
        for &i in &order {
            counts[[0, 0, 0, 0, 0, 1, 1, 2, 2, 2][i]] += 1;
        }
        assert_eq!(counts, [2, 2, 2]);
        let (train_set, val_set) = data(800);
        for balance in [Balance::Undersample, Balance::Weights] {
            let mut snn = Snn::new(SnnConfig::default(), 5);
            let cfg = TrainConfig {
                balance,
                ..quick(3)
            };
            let r = train(&mut snn, &train_set, &val_set, &cfg, |_| {}).unwrap();
            assert_eq!(r.epochs.len(), 3);
        }
    }

    #[test]
    fn bad_settings_are_refused() {
        let (train_set, val_set) = data(100);
        let mut snn = Snn::new(SnnConfig::default(), 0);
        let empty = Dataset::default();
        let cfg = quick(1);
        assert_eq!(
            train(&mut snn, &empty, &val_set, &cfg, |_| {}),
            Err(TrainError::NoTrainingData)
        );
        assert_eq!(
            train(&mut snn, &train_set, &empty, &cfg, |_| {}),
            Err(TrainError::NoValidationData)
        );
        let cfg = TrainConfig { batch: 0, ..cfg };
        assert_eq!(
            train(&mut snn, &train_set, &val_set, &cfg, |_| {}),
            Err(TrainError::Zero("batch"))
        );
        let cfg = TrainConfig {
            lr: f32::NAN,
            batch: 4,
            ..cfg
        };
        assert!(train(&mut snn, &train_set, &val_set, &cfg, |_| {}).is_err());
    }

    #[test]
    fn peak_rss_is_read_on_linux() {
        if std::path::Path::new("/proc/self/status").exists() {
            assert!(peak_rss_bytes().unwrap() > 1024 * 1024);
        }
    }
}
