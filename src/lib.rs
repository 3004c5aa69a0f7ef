//! spikelane: lane-change intention prediction with spiking neural networks, on an event-driven
//! simulator that counts every operation. This thin library holds the command line, the
//! pipeline wiring and the reports; the work is done by the member crates:
//! [`spikelane_datasets`], [`spikelane_engine`], [`spikelane_encoders`], [`spikelane_models`].

pub mod cli;
pub mod commands;
pub mod logging;
pub mod output;
pub mod plot;
pub mod profile;
pub mod progress;
pub mod report;
pub mod stream;
pub mod study;
