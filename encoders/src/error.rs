//! Errors of encoders and of network adaptation; each names what is wrong.

use spikelane_engine::{BuildError, StimulusError};
use thiserror::Error;

/// Bad encoder parameters or samples.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum EncodeError {
    /// An encoder parameter outside its range.
    #[error("encoder {encoder}: {parameter} = {value} is outside its range ({range})")]
    Parameter {
        encoder: &'static str,
        parameter: &'static str,
        value: f32,
        range: &'static str,
    },
    /// Sample data whose length is not a whole number of steps.
    #[error("samples: {len} values is not a multiple of {features} features (or is empty)")]
    Shape { len: usize, features: usize },
    /// A NaN or infinite sample.
    #[error("sample at step {step}, feature {feature} is not finite ({value})")]
    NonFinite {
        step: usize,
        feature: usize,
        value: f32,
    },
    /// Per-feature parameters of another length than the samples' features.
    #[error("encoder {encoder}: {given} per-feature values given for {features} features")]
    FeatureCount {
        encoder: &'static str,
        given: usize,
        features: usize,
    },
    #[error(transparent)]
    Stimulus(#[from] StimulusError),
}

/// A network that cannot be adapted to an encoder.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum AdaptError {
    /// The network has no real-valued input group to replace.
    #[error("the network has no real-valued input group to re-encode")]
    NoRealInput,
    /// The network has more than one input group (adaptation replaces the only one).
    #[error("the network has {0} input groups; adaptation needs exactly one")]
    InputGroups(usize),
    #[error(transparent)]
    Build(#[from] BuildError),
}
