//! spikelane-datasets: highD / NGSIM readers, the synthetic highway generator, lane-change
//! extraction, per-step features, 12-step windows, splits and the windows CSV (DESIGN §2).
//!
//! The contract every other crate relies on lives in [`window`]: a [`Window`] is 12 steps of the
//! five features `dy, vx, ax, vy, ay` (SI units, driver's frame, raw: before normalisation) with a
//! [`Label`] and a [`Split`].
//!
//! The pipeline, module by module: a reader ([`highd`], [`ngsim`], both streaming rows through
//! [`text`]) turns rows into [`features::Observation`]s in the driver's frame, located in a lane
//! of a [`lanes::LaneLayout`]; a [`track::TrajectoryAssembler`] groups them into contiguous
//! [`track::Trajectory`]s, computing each frame's [`features::FrameState`] with the causal
//! per-trajectory [`features::FeatureTracker`] (the same one a streaming predictor uses);
//! [`lanechange`] finds lane changes, [`windowing`] samples and labels windows, [`split`]
//! assigns splits, and [`extract`] wires it all and writes the outputs. [`replay`] gives the
//! same per-frame states in frame order, for streaming.
//!
//! [`limits`] holds the ranges every reader accepts (frames, frame rates, times), [`text`] the
//! rules of the delimited text (byte-order mark, blank lines, quoting) and [`io`] how outputs
//! are written (atomically; links, read-only files and directories at the path).

#![forbid(unsafe_code)]

pub mod error;
pub mod extract;
pub mod features;
pub mod highd;
pub mod io;
pub mod lanechange;
pub mod lanes;
pub mod limits;
pub mod ngsim;
pub mod replay;
pub mod split;
pub mod synth;
pub mod text;
pub mod track;
pub mod window;
pub mod windowing;

pub use error::DataError;
pub use extract::{ExtractConfig, Extraction, extract_highd, extract_ngsim};
pub use window::{
    FEATURE_NAMES, Label, N_CLASSES, N_FEATURES, Split, WINDOW_STEPS, Window, read_windows_csv,
    write_windows_csv,
};
