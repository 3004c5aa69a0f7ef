//! Errors of network construction and of runs. Each names the element and says what is wrong.

use thiserror::Error;

/// A network description that cannot be built (or compiled for a precision).
#[derive(Debug, Error, Clone, PartialEq)]
pub enum BuildError {
    /// Two elements share a name.
    #[error(
        "duplicate name '{0}': inputs, populations, projections and the readout need distinct names"
    )]
    DuplicateName(String),
    /// An input group or population has no units.
    #[error("{what} '{name}' has size 0")]
    EmptyLayer { what: &'static str, name: String },
    /// An id does not refer to an element of this builder.
    #[error("projection '{projection}' refers to unknown {what} #{index}")]
    UnknownId {
        projection: String,
        what: &'static str,
        index: usize,
    },
    /// A projection without delay from a population to itself or to an earlier one.
    #[error(
        "projection '{projection}' goes from population #{source_index} to #{target_index}: a projection without delay must go from an earlier population to a later one (a recurrent one is one step late: `recurrent_projection`)"
    )]
    NotFeedForward {
        projection: String,
        source_index: usize,
        target_index: usize,
    },
    /// A delayed (recurrent) projection from an input group.
    #[error(
        "projection '{projection}' is delayed but comes from an input group: only population spikes can be delayed"
    )]
    DelayedInput { projection: String },
    /// A weight matrix or bias vector has the wrong length.
    #[error("{what} of '{name}' has {got} values, expected {expected} ({shape})")]
    Shape {
        what: &'static str,
        name: String,
        got: usize,
        expected: usize,
        shape: String,
    },
    /// A weight or bias is NaN or infinite.
    #[error("{what} of '{name}' at {position} is not finite ({value})")]
    NonFinite {
        what: &'static str,
        name: String,
        position: String,
        value: f32,
    },
    /// A LIF parameter is outside its range.
    #[error("population '{population}': {parameter} = {value} is outside its range ({range})")]
    Parameter {
        population: String,
        parameter: &'static str,
        value: f32,
        range: &'static str,
    },
    /// The network has no readout.
    #[error("the network has no readout: call `readout(...)` before `build()`")]
    NoReadout,
    /// A network or window that the streaming executor ([`StreamNet`](crate::StreamNet)) cannot run.
    #[error("streaming: {0}")]
    Stream(String),
    /// Fixed-point configuration that cannot represent the network.
    #[error("fixed point: {0}")]
    FixedPoint(String),
}

/// A stimulus that does not fit the network it is run on.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum RunError {
    /// An event refers to an input group that does not exist.
    #[error("event {event}: input group #{group} does not exist (the network has {groups})")]
    UnknownGroup {
        event: usize,
        group: usize,
        groups: usize,
    },
    /// An event's index is outside its input group.
    #[error("event {event}: index {index} is outside input group '{group}' of size {size}")]
    IndexOutOfRange {
        event: usize,
        group: String,
        index: usize,
        size: usize,
    },
    /// A value event on a spike input, or a spike event on a real-valued input.
    #[error("event {event}: input group '{group}' takes {expected} events")]
    KindMismatch {
        event: usize,
        group: String,
        expected: &'static str,
    },
    /// An event at or after the end of the run.
    #[error("event {event}: step {step} is outside the run of {steps} steps")]
    StepOutOfRange { event: usize, step: u32, steps: u32 },
    /// A dense frame buffer of the wrong length.
    #[error("frames have {got} values, expected steps x inputs = {steps} x {inputs}")]
    FrameShape {
        got: usize,
        steps: usize,
        inputs: usize,
    },
    /// A spike-input value in a dense frame that is neither 0 nor 1.
    #[error("frame value at step {step}, input {input} is {value}: spike inputs take 0 or 1")]
    NotASpike {
        step: usize,
        input: usize,
        value: f32,
    },
    /// A run of zero steps.
    #[error("a run needs at least one step")]
    NoSteps,
}

/// A stimulus event that cannot be appended.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum StimulusError {
    /// Events must come in strictly increasing (step, group, index) order.
    #[error(
        "event (step {step}, group {group}, index {index}) is not after the previous event (step {prev_step}, group {prev_group}, index {prev_index}): events must be in strictly increasing (step, group, index) order"
    )]
    OutOfOrder {
        step: u32,
        group: usize,
        index: usize,
        prev_step: u32,
        prev_group: usize,
        prev_index: usize,
    },
    /// A real-valued input event carrying NaN or infinity.
    #[error("event (step {step}, group {group}, index {index}): value {value} is not finite")]
    NonFinite {
        step: u32,
        group: usize,
        index: usize,
        value: f32,
    },
    /// A step at or after the stimulus length.
    #[error("event at step {step} is outside the stimulus of {steps} steps")]
    StepOutOfRange { step: u32, steps: u32 },
    /// Frame data whose length is not steps x inputs.
    #[error("frames have {got} values, expected steps x inputs = {steps} x {inputs}")]
    FrameShape {
        got: usize,
        steps: usize,
        inputs: usize,
    },
}

/// A preset that cannot be loaded.
#[derive(Debug, Error)]
pub enum PresetError {
    /// No embedded preset has this name.
    #[error("unknown energy preset '{name}' (known: {known})")]
    Unknown { name: String, known: String },
    /// The RON text does not parse.
    #[error("energy preset RON: {0}")]
    Ron(#[from] ron::error::SpannedError),
    /// A cost is negative or not finite.
    #[error("energy preset '{name}': {field} = {value} must be finite and >= 0")]
    Cost {
        name: String,
        field: &'static str,
        value: f64,
    },
    /// A data-movement cost or memory level is invalid.
    #[error(
        "energy preset '{name}': {field} = {value} is invalid (costs finite and >= 0, bit widths > 0, capacities growing)"
    )]
    MemoryCost {
        name: String,
        field: String,
        value: f64,
    },
}
