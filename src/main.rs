//! The `spikelane` binary: parses the command line, sets up logging and runs one subcommand.

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = spikelane::cli::Cli::parse();
    spikelane::logging::init();
    match spikelane::commands::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {}", spikelane::logging::error_line(&err));
            ExitCode::FAILURE
        }
    }
}
