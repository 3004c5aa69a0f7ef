//! The extract stage: recordings → labelled 12-step windows and the record of how they were
//! made ([`ExtractMeta`]); [`write()`] saves the windows CSV and its sidecar `<csv>.meta.ron`.
//!
//! A windows CSV as a model's provenance sees it is a [`WindowsFile`]: its name, its hash and
//! the record of the extraction that wrote it ([`ExtractRecord`], which [`write()`] returns and
//! [`WindowsFile::open`] reads from the sidecar of a CSV given on the command line).

use super::{Format, Recordings};
use anyhow::Context;
use spikelane_datasets::extract::{self, ExtractConfig, ExtractMeta, Extraction};
use spikelane_datasets::split::SplitKind;
use spikelane_datasets::write_windows_csv;
use spikelane_models::model_file::fnv1a64_file;
use std::path::{Path, PathBuf};

/// What to extract: the recordings and every parameter.
#[derive(Debug, Clone)]
pub struct ExtractJob {
    pub recordings: Recordings,
    pub config: ExtractConfig,
}

/// The windows and lane changes, with the record of the extraction.
#[derive(Debug, Clone)]
pub struct Extracted {
    pub extraction: Extraction,
    pub meta: ExtractMeta,
}

/// The margin (s) around lane crossings that keep windows must keep when none is given: the
/// horizon plus 3 s.
pub fn default_margin_s(horizon_s: f64) -> f64 {
    horizon_s + 3.0
}

/// Extracts the windows of `job` (a progress bar over the inputs on a terminal).
pub fn extract(job: &ExtractJob) -> anyhow::Result<Extracted> {
    let Recordings { format, inputs } = &job.recordings;
    if job.config.split.kind == SplitKind::RandomWindowsPaperProtocol {
        tracing::warn!(
            "random window split (the paper's protocol): windows of one vehicle land in \
             different splits, so scores are optimistic"
        );
    }
    let bar = crate::progress::bar(inputs.len() as u64, "extract");
    let mut tick = |_: &Path| bar.inc(1);
    let x = match format {
        Format::Highd => extract::extract_highd_with(inputs, &job.config, &mut tick),
        Format::Ngsim => extract::extract_ngsim_with(inputs, &job.config, &mut tick),
    }
    // The message already holds the cause (file, line, column, reason): one line, not a chain.
    .map_err(|e| anyhow::anyhow!("{e}"))?;
    bar.finish_and_clear();
    let meta = ExtractMeta::new(format.name(), inputs, &job.config, &x);
    Ok(Extracted {
        extraction: x,
        meta,
    })
}

/// Writes the windows CSV at `csv` and its sidecar [`extract::meta_path`], both atomically,
/// and returns the record the sidecar holds.
pub fn write(csv: &Path, x: &Extracted) -> anyhow::Result<ExtractRecord> {
    write_windows_csv(csv, &x.extraction.windows).map_err(|e| anyhow::anyhow!("{e}"))?;
    let text = ron::ser::to_string_pretty(&x.meta, ron::ser::PrettyConfig::default())
        .context("serialising the extraction record")?;
    crate::output::write_text(&extract::meta_path(csv), &text)?;
    Ok(ExtractRecord {
        meta: x.meta.clone(),
        text,
    })
}

/// The record of an extraction: parsed, and as the text of its sidecar (which a model's
/// provenance stores verbatim).
#[derive(Debug, Clone)]
pub struct ExtractRecord {
    pub meta: ExtractMeta,
    pub text: String,
}

impl ExtractRecord {
    /// Parses a sidecar's text; `origin` names it in the error.
    pub fn parse(text: String, origin: &str) -> anyhow::Result<ExtractRecord> {
        let meta = ron::from_str(&text)
            .with_context(|| format!("{origin}: not an extraction record (.meta.ron)"))?;
        Ok(ExtractRecord { meta, text })
    }
}

/// A windows CSV as a model's provenance records it.
#[derive(Debug, Clone)]
pub struct WindowsFile {
    /// As named on the command line (or written by `spikelane run`).
    pub path: PathBuf,
    /// FNV-1a 64 of its bytes (16 hex digits), read from disk.
    pub fnv1a64: String,
    /// The extraction that wrote it; `None` for a CSV without a sidecar.
    pub record: Option<ExtractRecord>,
}

impl WindowsFile {
    /// The windows CSV at `path`, written by the extraction of `record` (if known).
    pub fn new(path: &Path, record: Option<ExtractRecord>) -> anyhow::Result<WindowsFile> {
        Ok(WindowsFile {
            path: path.to_path_buf(),
            fnv1a64: fnv1a64_file(path)?,
            record,
        })
    }

    /// The windows CSV at `path`, with the record of its sidecar when there is one.
    pub fn open(path: &Path) -> anyhow::Result<WindowsFile> {
        let sidecar = extract::meta_path(path);
        let record = if sidecar.exists() {
            let text = std::fs::read_to_string(&sidecar)
                .with_context(|| format!("reading {}", sidecar.display()))?;
            Some(ExtractRecord::parse(text, &sidecar.display().to_string())?)
        } else {
            None
        };
        WindowsFile::new(path, record)
    }

    /// The step of its windows (s): the extraction's, or `given` for a CSV without a sidecar,
    /// or the default extraction's; an error when `given` contradicts the sidecar.
    pub fn step_s(&self, given: Option<f64>) -> anyhow::Result<f64> {
        match (
            self.record.as_ref().map(|r| r.meta.config.window.step_s),
            given,
        ) {
            (Some(recorded), Some(given)) if recorded != given => anyhow::bail!(
                "--step {given} contradicts the step {recorded} s recorded in {}",
                extract::meta_path(&self.path).display()
            ),
            (Some(step), _) | (None, Some(step)) => Ok(step),
            (None, None) => Ok(ExtractConfig::default().window.step_s),
        }
    }
}
