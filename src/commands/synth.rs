//! `spikelane synth`: not built yet (issue: Workspace, data pipeline and the embedded synthetic highway).

/// Flags of `spikelane synth`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output directory for the highD-format recordings.
    #[arg(long)]
    pub out: std::path::PathBuf,
    /// Number of recordings.
    #[arg(long, default_value_t = 1)]
    pub recordings: u32,
    /// Minutes of traffic per recording.
    #[arg(long, default_value_t = 15.0)]
    pub minutes: f64,
    /// Seed of every random choice.
    #[arg(long, default_value_t = 42)]
    pub seed: u64,
}

/// Runs `spikelane synth`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    Err(super::not_built(
        "synth",
        "Workspace, data pipeline and the embedded synthetic highway",
    ))
}
