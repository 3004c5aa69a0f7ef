//! `spikelane stream`: not built yet (issue: Streaming real-time intention prediction).

/// Flags of `spikelane stream`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model file (RON).
    #[arg(long)]
    pub model: std::path::PathBuf,
}

/// Runs `spikelane stream`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    Err(super::not_built(
        "stream",
        "Streaming real-time intention prediction",
    ))
}
