//! `spikelane run`: not built yet (issue: The main job: spikelane run).

/// Flags of `spikelane run`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Input format (default: the embedded synthetic highway).
    #[arg(long, value_parser = ["highd", "ngsim"], requires = "input")]
    pub format: Option<String>,
    /// Input recordings (highD: directories or *_tracks.csv files; NGSIM: files).
    #[arg(long, num_args = 1..)]
    pub input: Vec<std::path::PathBuf>,
    /// Output directory.
    #[arg(long, default_value = "spikelane-out")]
    pub out: std::path::PathBuf,
}

/// Runs `spikelane run`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    Err(super::not_built("run", "The main job: spikelane run"))
}
