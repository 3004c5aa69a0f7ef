//! The quantise stage: a float SNN's model file → the same model on integer grids
//! ([`spikelane_models::quantise`]), and, given windows, its accuracy against the float model.

use crate::pipeline::evaluate::{Evaluation, evaluate};
use serde::Serialize;
use spikelane_datasets::N_CLASSES;
use spikelane_engine::argmax;
use spikelane_models::quantise::{QuantError, QuantisedSnn, quantise};
use spikelane_models::{Dataset, Metrics, ModelFile, Storable};
use std::path::Path;

/// What to quantise to.
#[derive(Debug, Clone, Copy)]
pub struct QuantiseJob {
    pub bits: u32,
    pub frac_bits: u32,
    pub input_range: f32,
}

/// The float and the quantised model on the same windows.
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    pub windows: usize,
    pub float: Metrics,
    /// On the engine's dense executor in fixed point.
    pub quantised: Metrics,
    /// Quantised minus float balanced accuracy, in points (×100).
    pub balanced_accuracy_change_points: f64,
    /// Fraction of windows on which both predict the same class.
    pub agreement: f64,
}

/// Quantises the SNN of `file` (read from `path`, named in the record with `hash`).
pub fn quantise_file(
    file: &ModelFile,
    path: &Path,
    hash: &str,
    job: QuantiseJob,
) -> anyhow::Result<ModelFile> {
    if file.quantisation.is_some() {
        anyhow::bail!("{}: the model is quantised already", path.display());
    }
    let snn = file.snn(path)?;
    let from = format!("{} (fnv1a64 {hash})", path.display());
    let (q, record) = quantise(&snn, job.bits, job.frac_bits, job.input_range, from)
        .map_err(|e: QuantError| anyhow::anyhow!("{}: {e}", path.display()))?;
    let mut out = file.clone();
    out.architecture = q.architecture();
    out.weights = q.weights();
    out.quantisation = Some(record);
    Ok(out)
}

/// Both models on `set` (normalised windows).
pub fn compare(
    float: &ModelFile,
    quantised: &ModelFile,
    path: &Path,
    set: &Dataset,
) -> anyhow::Result<Comparison> {
    let mut model = float.model(path)?;
    let before = evaluate(&mut *model, set);
    let mut q: QuantisedSnn = quantised
        .integer_model(path)?
        .ok_or_else(|| anyhow::anyhow!("not a quantised model"))?;
    let mut probs = vec![0f32; set.len() * N_CLASSES];
    q.predict_proba(&set.x, &mut probs);
    let after = Evaluation {
        metrics: Metrics::compute(&set.y, &probs),
        probs,
    };
    let agree = before
        .probs
        .chunks_exact(N_CLASSES)
        .zip(after.probs.chunks_exact(N_CLASSES))
        .filter(|(a, b)| argmax(a) == argmax(b))
        .count();
    let (Some(f), Some(q)) = (before.metrics, after.metrics) else {
        anyhow::bail!("no windows to compare on");
    };
    Ok(Comparison {
        windows: set.len(),
        balanced_accuracy_change_points: 100.0 * (q.balanced_accuracy - f.balanced_accuracy),
        agreement: agree as f64 / set.len() as f64,
        float: f,
        quantised: q,
    })
}
