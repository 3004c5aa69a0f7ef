//! `spikelane profile`: not built yet (issue: Encoders, SOP and energy profiling, sparsity validation).

/// Flags of `spikelane profile`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model file (RON).
    #[arg(long)]
    pub model: std::path::PathBuf,
    /// Windows CSV.
    #[arg(long)]
    pub windows: std::path::PathBuf,
}

/// Runs `spikelane profile`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    Err(super::not_built(
        "profile",
        "Encoders, SOP and energy profiling, sparsity validation",
    ))
}
