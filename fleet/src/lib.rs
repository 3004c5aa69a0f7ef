//! spikelane-fleet: the NATS transport of a fleet of streaming workers (DESIGN §6).
//!
//! The one crate of the workspace with an async runtime: [`Bus`] is a blocking facade over the
//! pure-Rust `async-nats` client, running the connection on a private one-thread tokio runtime,
//! so that the streamer that calls it stays plain synchronous code. It moves bytes on subjects
//! and knows nothing of vehicles; the partitioning of subjects by vehicle id is the root
//! crate's (`spikelane::fleet`). [`server`] starts a real `nats-server` on a free loopback port
//! for tests and benchmarks.

pub mod bus;
pub mod server;

pub use bus::{Bus, BusError, Inbox, Message};
pub use server::{NatsServer, ServerError};
