//! Rebuilds a network trained on real-valued inputs for an encoder's input: the one input
//! group becomes `F · channels` inputs of the encoder's kind, every projection from it gets
//! [`Encoder::adapt_weights`] of its trained weights (biases kept), everything else is copied.

use crate::{AdaptError, Encoder};
use spikelane_engine::{InputKind, Network, NetworkBuilder, Source};

/// `network` with its single real-valued input group re-encoded for `encoder`.
pub fn adapt_network(network: &Network, encoder: &dyn Encoder) -> Result<Network, AdaptError> {
    let [input] = network.inputs() else {
        return Err(AdaptError::InputGroups(network.inputs().len()));
    };
    if input.kind != InputKind::Real {
        return Err(AdaptError::NoRealInput);
    }
    let features = input.size;
    let mut b = NetworkBuilder::new();
    let group = b.input(
        &input.name,
        features * encoder.channels(),
        encoder.input_kind(),
    );
    for pop in network.populations() {
        b.population(&pop.name, pop.size, pop.lif);
    }
    for proj in network.projections() {
        let (source, weights) = match proj.source {
            Source::Input(_) => (
                Source::Input(group),
                encoder.adapt_weights(&proj.weights, proj.bias.len(), features),
            ),
            other => (other, proj.weights.clone()),
        };
        b.projection(&proj.name, source, proj.target, weights, proj.bias.clone());
    }
    let ro = network.readout();
    b.readout(
        &ro.name,
        ro.source,
        ro.kind,
        ro.weights.clone(),
        ro.bias.clone(),
    );
    Ok(b.build()?)
}
