//! NIR interchange (`docs/nir.md`): spikelane's SNN written as a NIR graph
//! ([`export_snn`]), NIR graphs read as engine networks and stored as network files
//! ([`NetworkFile`], what `spikelane import` writes), and [`load`], which `eval` and `profile`
//! use to take a model file, a network file or a `.nir` graph alike.
//!
//! An exported graph takes the raw window features (`dy, vx, ax, vy, ay`, SI units): the model's
//! normalisation `x' = (x − mean) / std` is folded into `fc1` (`W' = W / std` per column,
//! `b' = b − W' mean`, in f64, rounded once to f32). Its class scores over a window are the mean
//! over the window's steps of its Output, the probabilities their softmax, and the label the
//! argmax in `keep, left, right` order (the graph's metadata says so). An imported network is
//! run the same way: 12 steps of raw features, the mean of its Output.

use crate::pipeline::Subset;
use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};
use spikelane_datasets::{FEATURE_NAMES, Label, N_CLASSES, N_FEATURES, WINDOW_STEPS, Window};
use spikelane_engine::{
    DenseExecutor, Float, InputKind, Network, ResetMode, Source, argmax, softmax,
};
use spikelane_models::dataset::WINDOW_LEN;
use spikelane_models::{Dataset, ModelFile, Normalisation};
use spikelane_nir::{Array, MetaValue, NirFile, NirGraph};
use std::path::Path;

/// The version of the network file format this build writes and reads.
pub const NETWORK_FILE_VERSION: u32 = 1;

/// The `kind` of a network file (model files have `snn`, `esn`, `lstm`).
pub const NETWORK_KIND: &str = "network";

/// A network imported from NIR, as `spikelane import` writes it (pretty RON):
/// `(version: 1, kind: "network", source: "net.nir", nir_version: "1.0.8", labels: [...],
/// notes: [...], network: (inputs, populations, projections, readout))`. The network takes the
/// raw window features and its readout gives the class scores (mean over the steps of the
/// graph's Output).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NetworkFile {
    pub version: u32,
    pub kind: String,
    /// The `.nir` file it was imported from.
    pub source: String,
    /// The `nir` version that file declares.
    pub nir_version: String,
    /// Class index order of the readout.
    pub labels: Vec<String>,
    /// How each population was mapped (β, θ, scales).
    pub notes: Vec<String>,
    pub network: Network,
}

impl NetworkFile {
    /// Reads `path` (a `.nir` file) and maps its graph onto the engine.
    pub fn from_nir(path: &Path) -> anyhow::Result<Self> {
        let file = NirFile::read(path).with_context(|| format!("reading {}", path.display()))?;
        let imported = spikelane_nir::to_network(&file.graph)
            .with_context(|| format!("{}: cannot run on spikelane's engine", path.display()))?;
        Ok(Self {
            version: NETWORK_FILE_VERSION,
            kind: NETWORK_KIND.into(),
            source: path.display().to_string(),
            nir_version: file.version,
            labels: Label::NAMES.iter().map(|s| s.to_string()).collect(),
            notes: imported.notes,
            network: imported.network,
        })
    }

    /// The file's text (pretty RON).
    pub fn to_ron(&self) -> String {
        let pretty = ron::ser::PrettyConfig::new()
            .compact_arrays(true)
            .struct_names(false);
        ron::ser::to_string_pretty(self, pretty).expect("a network file always serialises")
    }

    /// Parses and checks a network file (version, kind, the network's own checks).
    pub fn parse(path: &Path, text: &str) -> anyhow::Result<Self> {
        let file: Self = ron::from_str(text)
            .with_context(|| format!("{}: not a spikelane network file", path.display()))?;
        if file.version != NETWORK_FILE_VERSION {
            bail!(
                "{}: network file version {}, this build reads version {NETWORK_FILE_VERSION} only",
                path.display(),
                file.version
            );
        }
        if file.kind != NETWORK_KIND {
            bail!(
                "{}: kind is {:?}, expected {NETWORK_KIND:?}",
                path.display(),
                file.kind
            );
        }
        file.network
            .validate()
            .with_context(|| format!("{}: invalid network", path.display()))?;
        Ok(file)
    }

    /// Checks that the network classifies windows of the paper's features: one real-valued
    /// input of 5 values, 3 class scores.
    pub fn check_fits_windows(&self, path: &Path) -> anyhow::Result<()> {
        let net = &self.network;
        let fits_input =
            matches!(net.inputs(), [g] if g.kind == InputKind::Real && g.size == N_FEATURES);
        if !fits_input {
            bail!(
                "{}: the graph's input has {} values; windows give {N_FEATURES} per step ({})",
                path.display(),
                net.input_width(),
                FEATURE_NAMES.join(", ")
            );
        }
        if net.readout().outputs != N_CLASSES {
            bail!(
                "{}: the graph's Output has {} values; windows have {N_CLASSES} classes ({})",
                path.display(),
                net.readout().outputs,
                Label::NAMES.join(", ")
            );
        }
        Ok(())
    }

    /// Weights and biases over all projections and the readout.
    pub fn n_params(&self) -> usize {
        let net = &self.network;
        let projections: usize = net
            .projections()
            .iter()
            .map(|p| p.weights.len() + p.bias.len())
            .sum();
        projections + net.readout().synapses() + net.readout().bias.len()
    }
}

/// What [`load`] found.
#[derive(Debug)]
pub enum Loaded {
    /// A model file spikelane trained.
    Model(Box<ModelFile>),
    /// An imported network (a network file, or a `.nir` graph mapped on the fly).
    Network(Box<NetworkFile>),
}

/// The first bytes of an HDF5 file (superblock at offset 0, as h5py and spikelane write NIR).
const HDF5_SIGNATURE: &[u8; 8] = b"\x89HDF\r\n\x1a\n";

/// Reads a model file, a network file or a `.nir` graph (told apart by their content).
pub fn load(path: &Path) -> anyhow::Result<Loaded> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    if bytes.starts_with(HDF5_SIGNATURE) {
        return Ok(Loaded::Network(Box::new(NetworkFile::from_nir(path)?)));
    }
    #[derive(Deserialize)]
    struct KindProbe {
        kind: String,
    }
    let text = String::from_utf8_lossy(&bytes);
    if ron::from_str::<KindProbe>(&text).is_ok_and(|p| p.kind == NETWORK_KIND) {
        return Ok(Loaded::Network(Box::new(NetworkFile::parse(path, &text)?)));
    }
    Ok(Loaded::Model(Box::new(ModelFile::parse(path, &text)?)))
}

/// Class probabilities (`probs[i * 3 + c]`) of `network` on the windows of `ds` (raw features,
/// 12 steps each), on the dense f32 executor.
pub fn predict(network: &Network, ds: &Dataset) -> anyhow::Result<Vec<f32>> {
    let mut dense = DenseExecutor::new(network, Float)?;
    let mut probs = Vec::with_capacity(ds.len() * N_CLASSES);
    for x in ds.x.chunks_exact(WINDOW_LEN) {
        let record = dense.run_frames(WINDOW_STEPS as u32, x)?;
        probs.extend(softmax(&record.logits));
    }
    Ok(probs)
}

/// A model written as a NIR graph.
#[derive(Debug, Clone)]
pub struct Export {
    pub graph: NirGraph,
    /// The network the graph holds (raw features in, normalisation folded in).
    pub network: Network,
    /// The model's reset when it was changed to zero (`--allow-reset-change`).
    pub reset_changed_from: Option<ResetMode>,
}

/// The SNN of `file` as a NIR graph taking raw features: normalisation folded into `fc1`, LIF
/// as snnTorch exports `Leaky` (see `docs/nir.md`). A model whose reset is not to zero is
/// refused unless `allow_reset_change`, which writes it with a reset to zero instead.
pub fn export_snn(
    file: &ModelFile,
    path: &Path,
    allow_reset_change: bool,
) -> anyhow::Result<Export> {
    let snn = file.snn(path)?;
    let trained = snn
        .to_network()
        .with_context(|| format!("{}: cannot run on the engine", path.display()))?;
    let reset = snn.config().reset;
    let reset_changed_from = (reset != ResetMode::Zero).then_some(reset);
    if reset_changed_from.is_some() && !allow_reset_change {
        bail!(
            "{}: the model resets by {} ({reset:?}), but NIR's LIF resets to v_reset (snnTorch's importer resets to zero), so it cannot be written exactly; train with `--reset zero`, or pass --allow-reset-change to write it with a reset to zero (and --windows to count the predictions that changes)",
            path.display(),
            if reset == ResetMode::Subtract {
                "subtracting θ"
            } else {
                "not resetting"
            },
        );
    }
    let folded = fold_normalisation(&trained, &file.normalisation)?;
    let network = match reset_changed_from {
        Some(_) => with_zero_reset(&folded)?,
        None => folded,
    };
    let mut graph = spikelane_nir::from_network(&network)
        .with_context(|| format!("{}: cannot be written as NIR", path.display()))?;
    let text = |s: String| MetaValue::Text(s);
    let meta = &mut graph.metadata;
    meta.insert(
        "source".into(),
        text(format!(
            "{} export of {}",
            env!("CARGO_PKG_NAME"),
            path.display()
        )),
    );
    meta.insert("input".into(), text(format!(
        "raw window features per step, in order {} (SI units); the model's normalisation is folded into fc1",
        FEATURE_NAMES.join(", ")
    )));
    meta.insert("class_scores".into(), text(
        "the mean over the window's steps of the Output; probabilities = softmax; label = argmax".into(),
    ));
    meta.insert("labels".into(), text(Label::NAMES.join(", ")));
    meta.insert(
        "steps".into(),
        MetaValue::Array(Array::i64(vec![], vec![WINDOW_STEPS as i64])),
    );
    meta.insert(
        "step_seconds".into(),
        MetaValue::Array(Array::f64(vec![], vec![f64::from(file.step_seconds)])),
    );
    meta.insert(
        "dt".into(),
        MetaValue::Array(Array::f64(vec![], vec![spikelane_nir::DT])),
    );
    if let Some(from) = reset_changed_from {
        meta.insert(
            "reset_changed".into(),
            text(format!(
                "trained with reset {from:?}, written with reset to zero (--allow-reset-change)"
            )),
        );
    }
    Ok(Export {
        graph,
        network,
        reset_changed_from,
    })
}

/// `network` (fed normalised inputs) fed raw inputs: every projection from the input group
/// gets `W'[i][j] = W[i][j] / std_j` and `b'_i = b_i − Σ_j W'[i][j] mean_j` (f64, rounded once).
fn fold_normalisation(network: &Network, norm: &Normalisation) -> anyhow::Result<Network> {
    if network.input_width() != N_FEATURES {
        bail!(
            "the model takes {} inputs, not {N_FEATURES}",
            network.input_width()
        );
    }
    let mut parts = network.to_parts();
    for p in parts
        .projections
        .iter_mut()
        .filter(|p| matches!(p.source, Source::Input(_)))
    {
        let mut weights = Vec::with_capacity(p.weights.len());
        for (row, b) in p.weights.chunks_exact(N_FEATURES).zip(&mut p.bias) {
            let mut shift = 0.0f64;
            for (j, &w) in row.iter().enumerate() {
                let w = f64::from(w) / f64::from(norm.std[j]);
                shift += w * f64::from(norm.mean[j]);
                weights.push(w as f32);
            }
            *b = (f64::from(*b) - shift) as f32;
        }
        p.weights = weights;
    }
    Ok(Network::from_parts(parts)?)
}

/// `network` with every population reset to zero.
fn with_zero_reset(network: &Network) -> anyhow::Result<Network> {
    let mut parts = network.to_parts();
    for p in &mut parts.populations {
        p.lif.reset = ResetMode::Zero;
    }
    Ok(Network::from_parts(parts)?)
}

/// How many windows of `subset` a second network classifies differently.
#[derive(Debug, Clone, Serialize)]
pub struct PredictionChanges {
    pub split: String,
    pub windows: usize,
    pub changed: usize,
}

/// Compares the model's own predictions (normalised windows) with those of `exported`
/// (raw windows) on the windows of `subset`.
pub fn prediction_changes(
    file: &ModelFile,
    path: &Path,
    exported: &Network,
    windows: &[Window],
    subset: Subset,
) -> anyhow::Result<PredictionChanges> {
    let normalised = subset.select(windows, &file.normalisation);
    if normalised.is_empty() {
        bail!("no window in split {}", subset.name());
    }
    let raw = subset.select(windows, &Normalisation::identity());
    let mut model = file.model(path)?;
    let mut own = vec![0f32; normalised.len() * N_CLASSES];
    model.predict_proba(&normalised.x, &mut own);
    let theirs = predict(exported, &raw)?;
    let changed = own
        .chunks_exact(N_CLASSES)
        .zip(theirs.chunks_exact(N_CLASSES))
        .filter(|(a, b)| argmax(a) != argmax(b))
        .count();
    Ok(PredictionChanges {
        split: subset.name().into(),
        windows: normalised.len(),
        changed,
    })
}
