//! The synthetic source: the embedded highway generated and written as highD recordings
//! (`NN_tracks.csv`, `NN_tracksMeta.csv`, `NN_recordingMeta.csv`), the files every reader and
//! the stream replay take.

use anyhow::Context;
use spikelane_datasets::synth::{self, Recording, SynthConfig};
use std::path::{Path, PathBuf};

/// One generated recording and its three files.
#[derive(Debug)]
pub struct Written {
    pub recording: Recording,
    pub files: [PathBuf; 3],
}

/// Generates every recording of `cfg` and writes it into `dir` (created if needed).
pub fn synthesize(cfg: &SynthConfig, dir: &Path) -> anyhow::Result<Vec<Written>> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    tracing::info!(
        "generating the synthetic highway ({} recording(s) of {} min, seed {})",
        cfg.recordings,
        cfg.minutes,
        cfg.seed
    );
    synth::generate(cfg)?
        .into_iter()
        .map(|recording| {
            let files = synth::write_highd(dir, &recording)
                .with_context(|| format!("writing recording {:02}", recording.meta.id))?;
            Ok(Written { recording, files })
        })
        .collect()
}
