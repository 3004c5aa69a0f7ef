//! spikelane: lane-change intention prediction with spiking neural networks, on an event-driven
//! simulator that counts every operation. This thin library holds the command line
//! ([`cli`], [`commands`]), the pipeline of typed stages that the commands call
//! ([`pipeline`]), the profile and streaming machinery ([`profile`], [`stream`]) and the
//! reports; the work is done by the member crates: [`spikelane_datasets`],
//! [`spikelane_engine`], [`spikelane_encoders`], [`spikelane_models`].

pub mod cli;
pub mod commands;
pub mod fleet;
pub mod format;
pub mod interchange;
pub mod live;
pub mod logging;
pub mod output;
pub mod pipeline;
pub mod plot;
pub mod profile;
pub mod progress;
pub mod stream;
