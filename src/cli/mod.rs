//! The command line (DESIGN §9). Each subcommand's flags are defined next to its
//! implementation in [`crate::commands`]; the closed sets of values are in [`values`].

pub mod values;

use crate::commands;
use clap::{Parser, Subcommand};

/// Lane-change intention prediction with spiking neural networks, and what it costs.
#[derive(Debug, Parser)]
#[command(name = "spikelane", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// The main job: data (synthetic by default), extract, train SNN/ESN/LSTM, evaluate,
    /// profile, stream sample cases, write a report.
    Run(commands::run::Args),
    /// Generate synthetic highway recordings in highD format.
    Synth(commands::synth::Args),
    /// Extract labelled 12-step windows from highD or NGSIM recordings into a CSV.
    Extract(commands::extract::Args),
    /// Train a model on a windows CSV.
    Train(commands::train::Args),
    /// Evaluate a model on a windows CSV.
    Eval(commands::eval::Args),
    /// Run a trained SNN on the event-driven engine and report operations and energy.
    Profile(commands::profile::Args),
    /// Real-time intention prediction on streamed vehicle states.
    Stream(commands::stream::Args),
    /// A live demo in the browser: a stream's vehicles, intentions and costs, served over HTTP.
    Serve(commands::serve::Args),
    /// Export a model to another format (NIR).
    Export(commands::export::Args),
    /// Import a model from another format (NIR).
    Import(commands::import::Args),
    /// Publish a recording's vehicle states to the partitioned NATS subjects of a fleet of
    /// `stream --nats` workers.
    FleetReplay(commands::fleet_replay::Args),
    /// Quantise a trained SNN to integers for the engine's fixed-point mode.
    Quantise(commands::quantise::Args),
}
