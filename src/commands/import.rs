//! `spikelane import`: not built yet (issue: NIR import).

/// Flags of `spikelane import`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Source format.
    #[arg(long, value_enum)]
    pub from: crate::cli::values::InterchangeArg,
    /// Input file.
    #[arg(long)]
    pub input: std::path::PathBuf,
    /// Output model file (RON).
    #[arg(long)]
    pub out: std::path::PathBuf,
}

/// Runs `spikelane import`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    Err(super::not_built("import", "NIR import"))
}
