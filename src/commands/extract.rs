//! `spikelane extract`: not built yet (issue: Workspace, data pipeline and the embedded synthetic highway).

/// Flags of `spikelane extract`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Input format.
    #[arg(long, value_parser = ["highd", "ngsim"])]
    pub format: String,
    /// Input recordings.
    #[arg(long, num_args = 1.., required = true)]
    pub input: Vec<std::path::PathBuf>,
    /// Output windows CSV.
    #[arg(long)]
    pub out: std::path::PathBuf,
}

/// Runs `spikelane extract`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    Err(super::not_built(
        "extract",
        "Workspace, data pipeline and the embedded synthetic highway",
    ))
}
