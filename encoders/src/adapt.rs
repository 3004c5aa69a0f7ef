//! Rebuilds a network trained on real-valued inputs for an encoder's input: the one input
//! group becomes `F · channels` inputs of the encoder's kind, every projection from it gets
//! [`Encoder::adapt_weights`] of its trained weights (biases kept), everything else is copied.

use crate::{AdaptError, Encoder};
use spikelane_engine::{InputKind, InputSpec, Network};

/// `network` with its single real-valued input group re-encoded for `encoder`.
pub fn adapt_network(network: &Network, encoder: &dyn Encoder) -> Result<Network, AdaptError> {
    let [input] = network.inputs() else {
        return Err(AdaptError::InputGroups(network.inputs().len()));
    };
    if input.kind != InputKind::Real {
        return Err(AdaptError::NoRealInput);
    }
    let features = input.size;
    let group = InputSpec {
        name: input.name.clone(),
        size: features * encoder.channels(),
        kind: encoder.input_kind(),
    };
    let adapted = network.with_inputs(vec![group], |proj| {
        encoder.adapt_weights(&proj.weights, proj.bias.len(), features)
    })?;
    Ok(adapted)
}
