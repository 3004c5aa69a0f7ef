//! The root crate's integration tests, one module per subject, in one test binary (one link
//! instead of one per file: the test build is most of `cargo test`'s time). Only
//! `tests/stream_live.rs`, which measures latency, has a binary of its own.

mod alarms;
mod extract_cli;
mod nir_cli;
mod profile_cli;
mod profile_counts;
mod run_e2e;
mod stream;
mod stream_cli;
mod train_eval_cli;
