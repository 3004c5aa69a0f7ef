//! `spikelane import`: reads a NIR graph, maps it onto the engine (`docs/nir.md`; unsupported
//! nodes and parameters are refused naming the node, its type and what is missing) and writes a
//! network file (RON, [`crate::interchange::NetworkFile`]) that `eval` and `profile` take like
//! a model file; they also take the `.nir` file directly. Prints how each population was mapped
//! and whether the graph fits windows of the paper's features (5 inputs, 3 classes).

use crate::cli::values::InterchangeArg;
use crate::interchange::NetworkFile;
use std::path::PathBuf;

/// Flags of `spikelane import`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Source format.
    #[arg(long, value_enum, default_value_t = InterchangeArg::Nir)]
    pub from: InterchangeArg,
    /// NIR graph file (`.nir`).
    #[arg(long, visible_alias = "input")]
    pub model: PathBuf,
    /// Output network file (RON).
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `spikelane import`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let InterchangeArg::Nir = args.from;
    super::check_input("NIR graph file", &args.model)?;
    crate::output::check_out("--out", &args.out, &[&args.model])?;
    let file = NetworkFile::from_nir(&args.model)?;
    crate::output::write_text(&args.out, &file.to_ron())?;
    let net = &file.network;
    println!(
        "{} -> {}: {} populations, {} projections, readout '{}' ({} parameters)",
        args.model.display(),
        args.out.display(),
        net.populations().len(),
        net.projections().len(),
        net.readout().name,
        file.n_params()
    );
    for note in &file.notes {
        println!("  {note}");
    }
    match file.check_fits_windows(&args.model) {
        Ok(()) => println!("fits windows of the paper's features: eval and profile take it"),
        Err(e) => println!("does not fit windows of the paper's features: {e}"),
    }
    Ok(())
}
