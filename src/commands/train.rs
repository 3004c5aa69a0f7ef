//! `spikelane train`: not built yet (issue: Train and evaluate the paper SNN).

/// Flags of `spikelane train`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model kind.
    #[arg(long, value_parser = ["snn", "esn", "lstm"])]
    pub model: String,
    /// Windows CSV.
    #[arg(long)]
    pub windows: std::path::PathBuf,
    /// Output model file (RON).
    #[arg(long)]
    pub out: std::path::PathBuf,
}

/// Runs `spikelane train`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    Err(super::not_built(
        "train",
        "Train and evaluate the paper SNN",
    ))
}
