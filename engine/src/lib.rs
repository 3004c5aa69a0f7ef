//! spikelane-engine: event-driven and dense LIF executors with operation counting and energy.
#![forbid(unsafe_code)]

mod compiled;
pub mod counts;
pub mod dense;
pub mod energy;
pub mod error;
pub mod event;
pub mod lif;
pub mod network;
pub mod precision;
pub mod record;
pub mod scheduler;
pub mod stimulus;

pub use counts::{LayerCounts, OpCounts, PopulationCounts, ProjectionCounts};
pub use dense::DenseExecutor;
pub use energy::{EnergyPreset, EnergyReport, LayerEnergy};
pub use error::{BuildError, PresetError, RunError, StimulusError};
pub use event::EventExecutor;
pub use lif::{LifParams, ResetMode, ResetTiming};
pub use network::{
    InputId, InputKind, InputSpec, Network, NetworkBuilder, PopulationId, PopulationSpec,
    ProjectionSpec, ReadoutKind, ReadoutSpec, Source,
};
pub use precision::{Fixed, Float, Precision};
pub use record::{RunRecord, Spike, argmax, softmax};
pub use scheduler::SchedulerKind;
pub use stimulus::{EventKind, FrameEvents, InputEvent, Stimulus};
