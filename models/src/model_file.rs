//! Model files (DESIGN §3.4): pretty RON, versioned, self-describing, written atomically.
//!
//! A file holds everything needed to reproduce the model's predictions in another tool:
//!
//! ```text
//! (
//!     version: 1,                       // FORMAT_VERSION; other versions are refused
//!     kind: "snn",                      // "snn", "esn" or "lstm"
//!     architecture: Snn((               // one variant per kind
//!         inputs: 5, hidden: 24, outputs: 3, steps: 12,
//!         neuron: (beta: 0.9, threshold: 1.0, reset: Subtract, spike: Atan(alpha: 2.0),
//!                  learn_beta: false, detach_reset: true),
//!     )),
//!     weights: [                        // named arrays, row-major, `data.len() = Π shape`
//!         (name: "w1", shape: [24, 5], data: [...]),   // PyTorch fc1.weight
//!         (name: "b1", shape: [24], data: [...]),      // fc1.bias
//!         (name: "w2", shape: [3, 24], data: [...]),   // fc2.weight
//!         (name: "b2", shape: [3], data: [...]),       // fc2.bias
//!         // (name: "beta", shape: [1], data: [β]) only with learn_beta: the learned β
//!         // (the forward pass uses clamp(β, 0, 1)); without it β is neuron.beta.
//!     ],
//!     normalisation: (mean: (5 values), std: (5 values)),   // x' = (x − mean) / std
//!     step_seconds: 0.1,                // the windows' step, 0.001 to 10 s
//!     labels: ["keep", "left", "right"],// class index order of the outputs
//!     provenance: (...),                // see Provenance
//!     // quantisation: (...),           // only in a quantised SNN: see crate::quantise
//!     policy: Some((...)),              // optional: the calibrated alarm policy (crate::alarm)
//! )
//! ```
//!
//! To reproduce the SNN's prediction for a window `x[t][f]` (raw CSV features, t = 0..11, f in
//! `dy, vx, ax, vy, ay` order): normalise, then for t in 0..12:
//! `I = w1 · x'_t + b1`, `u = β u + I − s θ` (subtract; `β (1 − s) u + I` for Zero,
//! `β u + I` for None), `s = (u > θ)`, `count += s`; finally `p = softmax(w2 · count/12 + b2)`
//! (`u` and `s` start at 0). This is snnTorch `Leaky(beta, threshold, reset_mechanism)` fed with
//! `fc1(x'_t)`, with `fc2` applied to the mean spike count.
//!
//! The ESN (`kind: "esn"`, `architecture: Esn((units, spectral_radius, ...))`) stores its fixed
//! reservoir explicitly besides the trained readout, and the LSTM (`kind: "lstm"`) its four gate
//! matrices, biases and readout; the array names and layouts are documented in
//! [`crate::esn`] and [`crate::lstm`] (`named_arrays`).
//!
//! This module is the file and its checks; it knows the models only by their [`Architecture`].
//! Each model implements [`Storable`] and its loader (`from_named_arrays`) next to its own code
//! ([`crate::esn`], [`crate::lstm`], [`crate::snn::store`]), on the arrays of [`crate::named`].

use crate::alarm::Calibrated;
use crate::classifier::Classifier;
use crate::esn::{Esn, EsnConfig};
use crate::lstm::{Lstm, LstmConfig};
use crate::named::NamedArray;
use crate::normalise::Normalisation;
use crate::quantise::{Quantisation, QuantisedSnn};
use crate::snn::{Snn, SnnConfig};
use crate::trainer::{EpochRecord, StopReason, TrainConfig};
use serde::{Deserialize, Serialize};
use spikelane_datasets::{DataError, Label, N_CLASSES};
use std::path::{Path, PathBuf};

/// The format version this build writes and reads.
pub const FORMAT_VERSION: u32 = 1;

/// The SNN's architecture and neuron hyper-parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SnnArchitecture {
    pub inputs: usize,
    pub hidden: usize,
    pub outputs: usize,
    pub steps: usize,
    pub neuron: SnnConfig,
}

/// Architecture and hyper-parameters, one variant per model kind.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Architecture {
    Snn(SnnArchitecture),
    /// The echo state network: reservoir hyper-parameters (the reservoir itself is stored in
    /// the weights, see [`crate::esn`]).
    Esn(EsnConfig),
    /// The LSTM baseline (layout of its weights in [`crate::lstm`]).
    Lstm(LstmConfig),
}

impl Architecture {
    /// The `kind` string that goes with this architecture.
    pub fn kind(&self) -> &'static str {
        match self {
            Architecture::Snn(_) => "snn",
            Architecture::Esn(_) => "esn",
            Architecture::Lstm(_) => "lstm",
        }
    }
}

/// Windows per class (keep, left, right) in each split of the training data.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SplitCounts {
    pub train: [usize; N_CLASSES],
    pub val: [usize; N_CLASSES],
    pub test: [usize; N_CLASSES],
}

/// Where a model comes from and what its training cost.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// The program that wrote the file, e.g. `spikelane 0.1.0`.
    pub created_by: String,
    /// The windows CSV as given on the command line.
    pub windows_file: String,
    /// Its data rows.
    pub windows_rows: usize,
    /// FNV-1a 64-bit hash of its bytes, 16 hex digits (a fingerprint, not a security hash).
    pub windows_fnv1a64: String,
    /// The extraction parameters: the text of the windows file's `<windows>.meta.ron` sidecar
    /// (written by `spikelane extract`), when there is one.
    pub extract_meta: Option<String>,
    pub split_counts: SplitCounts,
    /// Seed of the weight initialisation.
    pub init_seed: u64,
    /// Trainer settings (its `seed` drives shuffling and undersampling).
    pub train: TrainConfig,
    /// Every completed epoch: losses, validation accuracy, seconds.
    pub epochs: Vec<EpochRecord>,
    /// The epoch whose weights are stored (0 = initial weights).
    pub best_epoch: usize,
    pub stop: StopReason,
    /// Wall-clock seconds of training.
    pub training_seconds: f64,
    /// Peak resident memory of the training process (`VmHWM`, Linux), bytes.
    pub peak_rss_bytes: Option<u64>,
    /// Sparsity by training (absent: none).
    #[serde(default, skip_serializing_if = "Sparsity::is_off")]
    pub sparsity: Sparsity,
}

/// How an SNN was made sparse by training (issue 17): a spike-count regulariser
/// ([`Snn::with_spike_penalty`]) and send-on-delta inputs in the training loop (the first layer
/// trained on the held signal of a send-on-delta encoder with this threshold, normalised units).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Sparsity {
    pub spike_penalty: f32,
    pub train_delta: Option<f32>,
}

impl Sparsity {
    /// No regulariser and direct inputs.
    pub fn is_off(&self) -> bool {
        *self == Sparsity::default()
    }
}

impl Provenance {
    /// The provenance of weights that were initialised with `init_seed` and never trained
    /// (tests, demos, benchmarks): no windows file, no epoch.
    pub fn untrained(created_by: &str, init_seed: u64) -> Provenance {
        Provenance {
            created_by: created_by.into(),
            windows_file: String::new(),
            windows_rows: 0,
            windows_fnv1a64: "0".repeat(16),
            extract_meta: None,
            split_counts: SplitCounts::default(),
            init_seed,
            train: TrainConfig::default(),
            epochs: Vec::new(),
            best_epoch: 0,
            stop: StopReason::MaxEpochs,
            training_seconds: 0.0,
            peak_rss_bytes: None,
            sparsity: Sparsity::default(),
        }
    }
}

/// A whole model file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelFile {
    pub version: u32,
    pub kind: String,
    pub architecture: Architecture,
    pub weights: Vec<NamedArray>,
    pub normalisation: Normalisation,
    pub step_seconds: f32,
    pub labels: Vec<String>,
    pub provenance: Provenance,
    /// The integers of a quantised SNN ([`crate::quantise`]); absent for float models.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub quantisation: Option<Quantisation>,
    /// The decision policy calibrated for it ([`crate::alarm`]); absent in files written
    /// without a target (the stream's decision is then the argmax).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy: Option<Calibrated>,
}

/// Everything that can go wrong reading or writing a model file; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error(transparent)]
    Data(#[from] DataError),
    /// Not RON, or not a model file.
    #[error("{path}: not a spikelane model file: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("{path}: model file version {found}, this build reads version {FORMAT_VERSION} only")]
    Version { path: PathBuf, found: u32 },
    /// Well-formed but inconsistent: wrong shapes, missing arrays, bad normalisation, ...
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },
}

/// A classifier that can be stored in a model file.
pub trait Storable: Classifier {
    /// Its architecture and hyper-parameters.
    fn architecture(&self) -> Architecture;
    /// Its weights as named arrays.
    fn weights(&self) -> Vec<NamedArray>;
}

#[derive(Deserialize)]
struct VersionProbe {
    version: u32,
}

impl ModelFile {
    /// A file for `model` with the given normalisation, step and provenance.
    pub fn new(
        model: &dyn Storable,
        normalisation: Normalisation,
        step_seconds: f32,
        provenance: Provenance,
    ) -> ModelFile {
        let architecture = model.architecture();
        ModelFile {
            version: FORMAT_VERSION,
            kind: architecture.kind().into(),
            architecture,
            weights: model.weights(),
            normalisation,
            step_seconds,
            labels: Label::NAMES.iter().map(|s| s.to_string()).collect(),
            provenance,
            quantisation: None,
            policy: None,
        }
    }

    /// The file's text (pretty RON).
    pub fn to_ron(&self) -> String {
        let pretty = ron::ser::PrettyConfig::new()
            .compact_arrays(true)
            .struct_names(false);
        ron::ser::to_string_pretty(self, pretty).expect("a model file always serialises to RON")
    }

    /// Writes the file atomically.
    pub fn save(&self, path: &Path) -> Result<(), ModelError> {
        let text = self.to_ron();
        spikelane_datasets::io::write_atomic(path, |out| {
            out.write_all(text.as_bytes())
                .map_err(|e| ModelError::Data(DataError::io(path, e)))
        })
    }

    /// Reads and checks a model file (version, labels, normalisation, step, kind).
    pub fn load(path: &Path) -> Result<ModelFile, ModelError> {
        let text = std::fs::read_to_string(path).map_err(|e| DataError::io(path, e))?;
        ModelFile::parse(path, &text)
    }

    /// Parses and checks the text of a model file; `path` is only used in messages.
    pub fn parse(path: &Path, text: &str) -> Result<ModelFile, ModelError> {
        // RON quotes what it could not parse: a long field is cut.
        let parse_err = |e: ron::error::SpannedError| ModelError::Parse {
            path: path.to_path_buf(),
            message: spikelane_datasets::text::cut_message(&e.to_string()),
        };
        let probe: VersionProbe = ron::from_str(text).map_err(|e| match looks_like_csv(text) {
            Some(first) => ModelError::Parse {
                path: path.to_path_buf(),
                message: format!(
                    "it looks like a CSV file (first line `{first}`), not RON written by \
                     `spikelane train` or `spikelane run`"
                ),
            },
            None => parse_err(e),
        })?;
        if probe.version != FORMAT_VERSION {
            return Err(ModelError::Version {
                path: path.to_path_buf(),
                found: probe.version,
            });
        }
        let file: ModelFile = ron::from_str(text).map_err(parse_err)?;
        let invalid = |message| invalid(path, message);
        if file.kind != file.architecture.kind() {
            return Err(invalid(format!(
                "kind is {:?} but the architecture is {:?}",
                file.kind,
                file.architecture.kind()
            )));
        }
        if file.labels != Label::NAMES {
            return Err(invalid(format!(
                "labels are {:?}, expected {:?}",
                file.labels,
                Label::NAMES
            )));
        }
        if !STEP_SECONDS.contains(&file.step_seconds) {
            return Err(invalid(format!(
                "step_seconds is {}, expected seconds in [{}, {}]",
                file.step_seconds,
                STEP_SECONDS.start(),
                STEP_SECONDS.end()
            )));
        }
        file.normalisation.check().map_err(invalid)?;
        if let Some(c) = &file.policy {
            c.policy
                .validate()
                .map_err(|e| invalid(format!("policy.policy.{e}")))?;
        }
        match &file.architecture {
            Architecture::Snn(a) => a
                .neuron
                .validate()
                .map_err(|e| format!("architecture.neuron.{e}")),
            Architecture::Esn(c) => c.validate().map_err(|e| format!("architecture: {e}")),
            Architecture::Lstm(c) => c.validate().map_err(|e| format!("architecture.{e}")),
        }
        .map_err(invalid)?;
        if let Some(q) = &file.quantisation {
            let snn = file.snn(path)?;
            q.check(&snn).map_err(|e| invalid(e.to_string()))?;
        }
        Ok(file)
    }

    /// The model the file describes, built by its kind's loader; `path` is only used in
    /// messages.
    pub fn model(&self, path: &Path) -> Result<Box<dyn Storable>, ModelError> {
        fn boxed<M: Storable + 'static>(
            loaded: Result<M, impl ToString>,
        ) -> Result<Box<dyn Storable>, String> {
            loaded.map(|m| Box::new(m) as _).map_err(|e| e.to_string())
        }
        let w = &self.weights;
        match &self.architecture {
            Architecture::Snn(arch) => boxed(Snn::from_named_arrays(arch, w)),
            Architecture::Esn(cfg) => boxed(Esn::from_named_arrays(cfg.clone(), w)),
            Architecture::Lstm(cfg) => boxed(Lstm::from_named_arrays(cfg.clone(), w)),
        }
        .map_err(|message| invalid(path, message))
    }

    /// A quantised SNN on the engine's integer mode, when the file holds one (`None` for float
    /// models).
    pub fn integer_model(&self, path: &Path) -> Result<Option<QuantisedSnn>, ModelError> {
        let Some(q) = &self.quantisation else {
            return Ok(None);
        };
        let snn = self.snn(path)?;
        QuantisedSnn::new(&snn, q.mode())
            .map(Some)
            .map_err(|e| invalid(path, format!("cannot run in fixed point: {e}")))
    }

    /// The SNN the file describes (an error when it holds another kind).
    pub fn snn(&self, path: &Path) -> Result<Snn, ModelError> {
        let Architecture::Snn(arch) = &self.architecture else {
            return Err(invalid(
                path,
                format!("holds a {} model, not an SNN", self.architecture.kind()),
            ));
        };
        Snn::from_named_arrays(arch, &self.weights).map_err(|e| invalid(path, e.to_string()))
    }
}

/// A well-formed file whose content is inconsistent.
fn invalid(path: &Path, message: String) -> ModelError {
    ModelError::Invalid {
        path: path.to_path_buf(),
        message,
    }
}

/// The size and training cost of a stored model (DESIGN §3.3), with stable JSON keys.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelSummary {
    pub kind: String,
    /// Trainable parameters.
    pub n_params: usize,
    /// Bytes of every stored array as f32: the parameters, and for the ESN also its fixed
    /// reservoir (input weights, sparse recurrent weights with their indices, biases).
    pub weight_bytes: usize,
    /// Bytes of the RON model file, when known.
    pub file_bytes: Option<u64>,
    pub training_seconds: f64,
    /// Mean wall-clock seconds per epoch (`null` when no epoch completed).
    pub seconds_per_epoch: Option<f64>,
    pub epochs_run: usize,
    /// The best epoch, whose weights are stored.
    pub epochs_to_converge: usize,
    pub peak_training_rss_bytes: Option<u64>,
}

impl ModelFile {
    /// The summary of this file; `file_bytes` is its size on disk when known.
    pub fn summary(&self, file_bytes: Option<u64>) -> ModelSummary {
        let stored: usize = self.weights.iter().map(|a| a.data.len()).sum();
        let n_params = match &self.architecture {
            Architecture::Esn(cfg) => cfg.n_params(),
            Architecture::Snn(_) | Architecture::Lstm(_) => stored,
        };
        let p = &self.provenance;
        let epoch_seconds: f64 = p.epochs.iter().map(|e| e.seconds).sum();
        ModelSummary {
            kind: self.kind.clone(),
            n_params,
            weight_bytes: stored * std::mem::size_of::<f32>(),
            file_bytes,
            training_seconds: p.training_seconds,
            seconds_per_epoch: (!p.epochs.is_empty())
                .then(|| epoch_seconds / p.epochs.len() as f64),
            epochs_run: p.epochs.len(),
            epochs_to_converge: p.best_epoch,
            peak_training_rss_bytes: p.peak_rss_bytes,
        }
    }
}

/// The steps a model file may have (s): from 1 ms to 10 s.
pub const STEP_SECONDS: std::ops::RangeInclusive<f32> = 0.001..=10.0;

/// The first line of `text` (cut to 60 characters) when it looks like a CSV header: commas
/// and no parenthesis.
fn looks_like_csv(text: &str) -> Option<String> {
    let first = text.lines().find(|l| !l.trim().is_empty())?.trim();
    let csv = first.contains(',') && !first.contains('(') && !first.starts_with("//");
    csv.then(|| match first.char_indices().nth(60) {
        Some((i, _)) => format!("{}…", &first[..i]),
        None => first.to_string(),
    })
}

/// FNV-1a 64-bit hash of `bytes` as 16 hex digits.
pub fn fnv1a64_hex(bytes: &[u8]) -> String {
    use std::hash::Hasher;
    let mut h = fnv::FnvHasher::default();
    h.write(bytes);
    format!("{:016x}", h.finish())
}

/// FNV-1a 64-bit hash of the file at `path` (streamed, not loaded whole) as 16 hex digits.
pub fn fnv1a64_file(path: &Path) -> Result<String, DataError> {
    use std::hash::Hasher;
    use std::io::Read;
    let mut file = std::fs::File::open(path).map_err(|e| DataError::io(path, e))?;
    let mut h = fnv::FnvHasher::default();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = file.read(&mut buf).map_err(|e| DataError::io(path, e))?;
        if n == 0 {
            break;
        }
        h.write(&buf[..n]);
    }
    Ok(format!("{:016x}", h.finish()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::snn::SpikeFn;
    use crate::trainer::Balance;

    fn provenance() -> Provenance {
        Provenance {
            created_by: "test".into(),
            windows_file: "w.csv".into(),
            windows_rows: 10,
            windows_fnv1a64: fnv1a64_hex(b"abc"),
            extract_meta: Some("(step_s: 0.1)".into()),
            split_counts: SplitCounts::default(),
            init_seed: 1,
            train: TrainConfig {
                balance: Balance::Weights,
                ..TrainConfig::default()
            },
            epochs: vec![EpochRecord {
                epoch: 1,
                train_loss: 1.0,
                val_loss: 0.9,
                val_accuracy: 0.5,
                seconds: 0.01,
            }],
            best_epoch: 1,
            stop: StopReason::NonFinite {
                epoch: 2,
                what: "training loss is NaN".into(),
            },
            training_seconds: 0.02,
            peak_rss_bytes: Some(1 << 20),
            sparsity: Sparsity::default(),
        }
    }

    fn file(learn_beta: bool) -> (Snn, ModelFile) {
        let cfg = SnnConfig {
            learn_beta,
            ..SnnConfig::default()
        };
        let snn = Snn::new(cfg, 4);
        let norm = Normalisation {
            mean: [0.1, 20.0, 0.0, 0.0, 0.0],
            std: [0.5, 5.0, 1.0, 0.3, 0.7],
        };
        let f = ModelFile::new(&snn, norm, 0.1, provenance());
        (snn, f)
    }

    fn reload(text: &str) -> Result<Box<dyn Storable>, ModelError> {
        let path = Path::new("snn.ron");
        ModelFile::parse(path, text)?.model(path)
    }

    #[test]
    fn round_trip_is_exact() {
        for learn_beta in [false, true] {
            let (snn, f) = file(learn_beta);
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join("snn.ron");
            f.save(&path).unwrap();
            let back = ModelFile::load(&path).unwrap();
            assert_eq!(back, f);
            let model = back.model(&path).unwrap();
            assert_eq!(model.params(), snn.params());
            let size = std::fs::metadata(&path).unwrap().len();
            let summary = back.summary(Some(size));
            assert_eq!(summary.n_params, 219 + usize::from(learn_beta));
            assert_eq!(summary.weight_bytes, 4 * summary.n_params);
            assert_eq!(summary.epochs_to_converge, 1);
            assert_eq!(summary.seconds_per_epoch, Some(0.01));
        }
        assert_eq!(fnv1a64_hex(b""), "cbf29ce484222325");
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.bin");
        let bytes: Vec<u8> = (0..200_000u32).map(|i| (i * 7) as u8).collect();
        std::fs::write(&path, &bytes).unwrap();
        assert_eq!(fnv1a64_file(&path).unwrap(), fnv1a64_hex(&bytes));
    }

    #[test]
    fn wrong_version_is_named() {
        let (_, f) = file(false);
        let text = f.to_ron().replacen("version: 1", "version: 7", 1);
        let err = reload(&text).err().unwrap().to_string();
        assert!(err.contains("snn.ron: model file version 7"), "{err}");
    }

    #[test]
    fn wrong_shapes_are_named() {
        let (_, mut f) = file(false);
        f.weights[0].shape = vec![23, 5];
        f.weights[0].data.truncate(115);
        let err = reload(&f.to_ron()).err().unwrap().to_string();
        assert_eq!(err, "snn.ron: weights.w1 has 23 rows, expected 24");
        let (_, mut f) = file(false);
        f.weights[2].data.pop();
        let err = reload(&f.to_ron()).err().unwrap().to_string();
        assert!(err.contains("weights.w2 holds 71 values"), "{err}");
        let (_, mut f) = file(false);
        f.weights.remove(3);
        let err = reload(&f.to_ron()).err().unwrap().to_string();
        assert!(err.contains("weights.b2 is missing"), "{err}");
        let (_, mut f) = file(false);
        f.weights[1].name = "bias".into();
        let err = reload(&f.to_ron()).err().unwrap().to_string();
        assert!(err.contains("weights.b1 is missing"), "{err}");
    }

    #[test]
    fn garbage_and_inconsistencies_are_named() {
        let err = reload("hello, world").err().unwrap().to_string();
        assert!(
            err.starts_with("snn.ron: not a spikelane model file"),
            "{err}"
        );
        let (_, f) = file(false);
        let text = f.to_ron();
        let cut = &text[..text.len() / 2];
        assert!(
            reload(cut)
                .err()
                .unwrap()
                .to_string()
                .contains("not a spikelane model file")
        );
        let (_, mut f) = file(false);
        f.normalisation.std[2] = 0.0;
        let err = reload(&f.to_ron()).err().unwrap().to_string();
        assert!(err.contains("normalisation.std[2]"), "{err}");
        let (_, mut f) = file(false);
        f.labels.swap(1, 2);
        let err = reload(&f.to_ron()).err().unwrap().to_string();
        assert!(err.contains("labels are"), "{err}");
        let (_, mut f) = file(false);
        f.kind = "lstm".into();
        let err = reload(&f.to_ron()).err().unwrap().to_string();
        assert!(err.contains("kind is \"lstm\""), "{err}");
        let (_, mut f) = file(false);
        f.weights[3].data[1] = f32::NAN;
        let err = reload(&f.to_ron()).err().unwrap().to_string();
        assert!(err.contains("weights.b2[1]"), "{err}");
    }

    #[test]
    fn hyper_parameters_out_of_range_are_refused_naming_the_field() {
        let (_, f) = file(false);
        let text = f.to_ron();
        let cases = [
            ("beta: 0.9", "beta: NaN", "architecture.neuron.beta is NaN"),
            ("beta: 0.9", "beta: inf", "architecture.neuron.beta is inf"),
            (
                "beta: 0.9",
                "beta: 1.5",
                "neuron.beta is 1.5, expected a number in [0, 1]",
            ),
            (
                "threshold: 1.0",
                "threshold: 0.0",
                "neuron.threshold is 0, expected a finite",
            ),
            (
                "threshold: 1.0",
                "threshold: -1.0",
                "neuron.threshold is -1",
            ),
            (
                "threshold: 1.0",
                "threshold: NaN",
                "neuron.threshold is NaN",
            ),
            (
                "threshold: 1.0",
                "threshold: inf",
                "neuron.threshold is inf",
            ),
            ("alpha: 2.0", "alpha: NaN", "neuron.spike.alpha is NaN"),
            ("alpha: 2.0", "alpha: -2.0", "neuron.spike.alpha is -2"),
            (
                "step_seconds: 0.1",
                "step_seconds: 1e30",
                "step_seconds is 1000000000000000000000000000000, expected seconds in [0.001, 10]",
            ),
            (
                "step_seconds: 0.1",
                "step_seconds: 0.0",
                "step_seconds is 0",
            ),
        ];
        for (from, to, want) in cases {
            assert!(text.contains(from), "{from}");
            let err = reload(&text.replacen(from, to, 1))
                .err()
                .unwrap()
                .to_string();
            assert!(err.contains(want), "{to}: {err}");
        }
        let slope = SnnConfig {
            spike: SpikeFn::FastSigmoid {
                slope: f32::INFINITY,
            },
            ..SnnConfig::default()
        };
        assert_eq!(
            slope.validate().unwrap_err().to_string(),
            "spike.slope is inf, expected a finite number > 0"
        );
        assert_eq!(
            LstmConfig {
                hidden: 1 << 20,
                seed: 0
            }
            .validate()
            .unwrap_err()
            .to_string(),
            "hidden is 1048576, expected 1 to 4096"
        );
    }

    #[test]
    fn a_csv_is_named_as_such() {
        let err = reload("split,source,vehicle,end_frame,label,dy_0\ntest,01,1,30,0,0.06\n")
            .err()
            .unwrap()
            .to_string();
        assert_eq!(
            err,
            "snn.ron: not a spikelane model file: it looks like a CSV file (first line \
             `split,source,vehicle,end_frame,label,dy_0`), not RON written by `spikelane train` \
             or `spikelane run`"
        );
    }

    #[test]
    fn file_is_human_readable() {
        let (_, f) = file(false);
        let text = f.to_ron();
        assert!(text.contains("kind: \"snn\""), "{text}");
        assert!(text.contains("name: \"w1\""));
        assert!(text.contains("reset: Subtract"));
        assert!(text.contains("spike: Atan("));
    }
}
