//! The root crate's integration tests, one module per subject, in one test binary (one link
//! instead of seven: the test build is most of `cargo test`'s time).

mod extract_cli;
mod profile_cli;
mod profile_counts;
mod run_e2e;
mod stream;
mod stream_cli;
mod train_eval_cli;
