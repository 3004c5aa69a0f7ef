//! `spikelane eval`: not built yet (issue: Train and evaluate the paper SNN).

/// Flags of `spikelane eval`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model file (RON).
    #[arg(long)]
    pub model: std::path::PathBuf,
    /// Windows CSV.
    #[arg(long)]
    pub windows: std::path::PathBuf,
}

/// Runs `spikelane eval`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    Err(super::not_built("eval", "Train and evaluate the paper SNN"))
}
