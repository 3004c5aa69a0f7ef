//! `spikelane export`: not built yet (issue: NIR export).

/// Flags of `spikelane export`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model file (RON).
    #[arg(long)]
    pub model: std::path::PathBuf,
    /// Target format.
    #[arg(long, value_enum)]
    pub to: crate::cli::values::InterchangeArg,
    /// Output file.
    #[arg(long)]
    pub out: std::path::PathBuf,
}

/// Runs `spikelane export`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    Err(super::not_built("export", "NIR export"))
}
