//! The pipeline: one stage per job, each a function of a typed configuration and in-memory
//! inputs that returns typed results, and a `write` for what the stage's command saves.
//!
//! | stage | job | in | out |
//! |---|---|---|---|
//! | [`synth`] | the synthetic highway as highD recordings | `SynthConfig`, a directory | [`synth::Written`] |
//! | [`extract`] | recordings → labelled windows | [`extract::ExtractJob`] | [`extract::Extracted`] |
//! | [`train`] | windows → a trained model and its provenance | [`train::TrainJob`], [`train::Splits`] | [`train::Trained`] |
//! | [`evaluate`] | a model on a set of windows | a classifier, a `Dataset` | [`evaluate::Evaluation`] |
//! | [`profile`] | an SNN on the engine: counts and energy | [`profile::ProfileJob`], [`profile::ProfileInputs`] | [`profile::ProfileOutput`] |
//! | [`quantise`] | a float SNN → integer grids, compared with the float model | [`quantise::QuantiseJob`], a `ModelFile` | a `ModelFile`, [`quantise::Comparison`] |
//! | [`stream`] | an SNN on streamed states | [`stream::StreamJob`], [`stream::StreamSource`] | [`stream::Streamed`] |
//! | [`report`] | the study's `REPORT.md` | [`study::StudyResult`] | Markdown |
//!
//! The commands ([`crate::commands`]) turn their flags into these configurations, call one
//! stage and write its results; [`study`] (`spikelane run`) chains every stage in memory. No
//! stage parses a command line or reads back a file that the pipeline wrote.

pub mod alarms;
pub mod demo;
pub mod evaluate;
pub mod extract;
pub mod profile;
pub mod quantise;
pub mod report;
pub mod sample_case;
pub mod stream;
pub mod study;
pub mod synth;
pub mod train;

use serde::Serialize;
use spikelane_datasets::{Split, Window};
use spikelane_models::{Dataset, Normalisation};
use std::fmt;
use std::path::PathBuf;

/// A recording format the readers take.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    Highd,
    Ngsim,
}

impl Format {
    /// The name used on the command line and in the extraction sidecar.
    pub fn name(self) -> &'static str {
        match self {
            Format::Highd => "highd",
            Format::Ngsim => "ngsim",
        }
    }
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Recordings as the readers take them: a format and its paths (highD: directories, files of
/// a recording or prefixes `DIR/NN`; NGSIM: files).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Recordings {
    pub format: Format,
    pub inputs: Vec<PathBuf>,
}

/// Which windows a stage looks at: one split, or all of them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Subset {
    Split(Split),
    All,
}

impl Subset {
    /// `train`, `val`, `test` or `all`.
    pub fn name(self) -> &'static str {
        match self {
            Subset::Split(s) => s.name(),
            Subset::All => "all",
        }
    }

    /// The windows of this subset, normalised with `norm` (possibly none).
    pub fn select(self, windows: &[Window], norm: &Normalisation) -> Dataset {
        Dataset::select(windows, norm, |w| match self {
            Subset::Split(s) => w.split == s,
            Subset::All => true,
        })
    }
}
