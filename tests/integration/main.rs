//! The root crate's integration tests, one module per subject, in one test binary (one link
//! instead of one per file: the test build is most of `cargo test`'s time). Only
//! `tests/stream_live.rs`, which measures latency, has a binary of its own.

mod alarms;
mod extract_cli;
mod fleet_nats;
mod nir_cli;
mod profile_cli;
mod profile_counts;
mod quantise;
mod readme;
mod run_e2e;
mod serve_cli;
mod sparse_train;
mod stream;
mod stream_cli;
mod train_eval_cli;
