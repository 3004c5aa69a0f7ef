//! spikelane-datasets: highD / NGSIM readers, the synthetic highway generator, lane-change
//! extraction, per-step features, 12-step windows, splits and the windows CSV (DESIGN §2).
//!
//! The contract every other crate relies on lives in [`window`]: a [`Window`] is 12 steps of the
//! five features `dy, vx, ax, vy, ay` (SI units, driver's frame, raw: before normalisation) with a
//! [`Label`] and a [`Split`].

pub mod error;
pub mod io;
pub mod synth;
pub mod window;

pub use error::DataError;
pub use window::{
    FEATURE_NAMES, Label, N_CLASSES, N_FEATURES, Split, WINDOW_STEPS, Window, read_windows_csv,
    write_windows_csv,
};
