//! Streaming past one machine (DESIGN §6): vehicle states and update records over NATS, the
//! fleet's vehicles partitioned across worker processes by a hash of their id.
//!
//! - [`partition`]: the partitioned subjects, `<prefix>.<p>` with `p = FNV-1a-64(id) mod P`,
//!   and a worker's share of them;
//! - [`worker`]: `spikelane stream --nats`: one streamer on a share of the partitions, its
//!   update records published to the output subject;
//! - [`replay`]: `spikelane fleet-replay`: a recording's vehicle states published to the
//!   partitioned subjects.
//!
//! The transport is [`spikelane_fleet`] (async-nats on a private tokio runtime, behind a
//! blocking API); nothing here is async.

pub mod partition;
pub mod replay;
pub mod worker;
