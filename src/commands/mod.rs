//! One module per subcommand: its flags (`Args`) and its implementation (`run`), thin:
//! flags → the typed job of a [`crate::pipeline`] stage → the stage → files and stdout.

pub mod eval;
pub mod export;
pub mod extract;
pub mod fleet_replay;
pub mod import;
pub mod profile;
pub mod quantise;
pub mod run;
pub mod serve;
pub mod stream;
pub mod synth;
pub mod train;

use crate::cli::{Cli, Command};

/// Runs the subcommand chosen on the command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Run(a) => run::run(a),
        Command::Synth(a) => synth::run(a),
        Command::Extract(a) => extract::run(a),
        Command::Train(a) => train::run(a),
        Command::Eval(a) => eval::run(a),
        Command::Profile(a) => profile::run(a),
        Command::Stream(a) => stream::run(a),
        Command::Serve(a) => serve::run(a),
        Command::Export(a) => export::run(a),
        Command::Import(a) => import::run(a),
        Command::FleetReplay(a) => fleet_replay::run(a),
        Command::Quantise(a) => quantise::run(a),
    }
}

/// Checks that the input file `path`, a `what` (e.g. "windows file"), can be opened: an error
/// "cannot open {what} {path}: {reason}" otherwise.
pub(crate) fn check_input(what: &str, path: &std::path::Path) -> anyhow::Result<()> {
    let shown = path.display();
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => anyhow::bail!("cannot open {what} {shown}: it is a directory"),
        Ok(_) => std::fs::File::open(path)
            .map(drop)
            .map_err(|e| anyhow::anyhow!("cannot open {what} {shown}: {e}")),
        Err(e) => anyhow::bail!("cannot open {what} {shown}: {e}"),
    }
}

/// The windows of `subset` of `windows`, normalised with `norm`; an error naming the file
/// `path` when there is none.
pub(crate) fn select_split(
    path: &std::path::Path,
    windows: &[spikelane_datasets::Window],
    norm: &spikelane_models::Normalisation,
    subset: crate::pipeline::Subset,
) -> anyhow::Result<spikelane_models::Dataset> {
    let ds = subset.select(windows, norm);
    if ds.is_empty() {
        anyhow::bail!(
            "{}: no window in split {} (windows extracted with --split none are all in test)",
            path.display(),
            subset.name()
        );
    }
    Ok(ds)
}
