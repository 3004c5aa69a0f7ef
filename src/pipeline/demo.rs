//! The live demo's defaults (`spikelane serve` with no source or model): the embedded
//! synthetic highway as `spikelane run` generates it by default, and, when no trained SNN is
//! given, one trained on its windows as `spikelane run` trains it (the same defaults: run's
//! flags parsed from an empty command line), in memory.

use super::extract::{self, ExtractJob};
use super::study::{DataSource, StudyConfig};
use super::train::{self, ModelSpec, Splits, TrainJob};
use super::{Format, Recordings, synth};
use anyhow::Context;
use clap::Parser;
use spikelane_models::{Normalisation, Snn};
use std::path::Path;

/// `spikelane run`'s configuration with every flag at its default.
pub fn run_defaults() -> StudyConfig {
    #[derive(Parser)]
    struct Run {
        #[command(flatten)]
        args: crate::commands::run::Args,
    }
    Run::parse_from(["run"]).args.config()
}

/// Generates `cfg`'s synthetic highway into `dir`: the recordings to replay.
pub fn highway(cfg: &StudyConfig, dir: &Path) -> anyhow::Result<Recordings> {
    let DataSource::Synthetic(synth_cfg) = &cfg.data else {
        anyhow::bail!("the default study reads no recordings of its own");
    };
    synth::synthesize(synth_cfg, dir)?;
    Ok(Recordings {
        format: Format::Highd,
        inputs: vec![dir.to_path_buf()],
    })
}

/// An SNN trained on the windows of `recordings` with `cfg`'s extraction, trainer and SNN
/// settings, and its normalisation.
pub fn train_snn(
    cfg: &StudyConfig,
    recordings: &Recordings,
) -> anyhow::Result<(Snn, Normalisation)> {
    let extracted = extract::extract(&ExtractJob {
        recordings: recordings.clone(),
        config: cfg.extract.clone(),
    })?;
    let splits = Splits::new(&extracted.extraction.windows)?;
    let job = TrainJob {
        model: ModelSpec::Snn(cfg.snn),
        train: cfg.train,
        sparsity: Default::default(),
    };
    let trained = train::train(&job, &splits)?;
    let snn = trained
        .model
        .snn()
        .context("the SNN job trains an SNN")?
        .clone();
    Ok((snn, splits.norm))
}
