//! Network description: input groups, LIF populations, projections and a readout, wired once by
//! [`NetworkBuilder`] and validated by [`NetworkBuilder::build`].
//!
//! Weights are row-major `[out][in]`, as PyTorch's `nn.Linear.weight`. A population's input
//! current is the sum over its incoming projections `p` of `b_p + W_p x_p` (DESIGN §3.1, §4).
//! A *recurrent* projection ([`NetworkBuilder::recurrent_projection`]) is one step late: it
//! delivers `b_p + W_p s_{t-1}` at steps `t ≥ 1` and nothing at step 0, and may come from any
//! population (itself, a later one). A population may have a current-based [`Synapse`]
//! between its current and its membrane, and the readout may sum terms over several
//! populations ([`NetworkBuilder::readout_term`]).

use crate::error::BuildError;
use crate::lif::LifParams;
use serde::{Deserialize, Serialize};
use std::collections::HashSet;

/// What an input group carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum InputKind {
    /// Real values that hold until changed by the next event on the same input (`x_{-1} = 0`).
    Real,
    /// Binary spikes: a spike event at step `t` is `x_t = 1`, every other step `x_t = 0`.
    Spike,
}

/// Index of an input group, returned by [`NetworkBuilder::input`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct InputId(pub usize);

/// Index of a population, returned by [`NetworkBuilder::population`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct PopulationId(pub usize);

/// Where a projection takes its input from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Source {
    /// An input group (real values or spikes, by its kind).
    Input(InputId),
    /// The spikes of an earlier population, delivered in the same step.
    Population(PopulationId),
}

/// What the readout reads from its source population.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum ReadoutKind {
    /// `r_j = (1/T) Σ_t s_{t,j}`, the paper's readout.
    #[default]
    SpikeRate,
    /// `r_j = u_{T-1,j}`, the membrane potential after the last step.
    MembraneFinal,
    /// `r_j = (1/T) Σ_t u_{t,j}`, the mean membrane potential over the steps (a leaky
    /// integrator read every step, as NIR's `LI` feeding an `Output`).
    MembraneMean,
}

/// A group of inputs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InputSpec {
    pub name: String,
    pub size: usize,
    pub kind: InputKind,
}

/// A current-based synapse (NIR's `CubaLIF`, snnTorch's `Synaptic`): the population's current
/// `I_t` first charges a synaptic current `syn_t = α syn_{t-1} + I_t` (`syn_{-1} = 0`, never
/// reset), which is what the membrane receives. Valid when `0 ≤ α ≤ 1`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Synapse {
    /// Synaptic decay per step, `α`.
    pub alpha: f32,
}

/// A LIF population.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PopulationSpec {
    pub name: String,
    pub size: usize,
    pub lif: LifParams,
    /// A current-based synapse in front of the membrane, if any.
    #[serde(default)]
    pub synapse: Option<Synapse>,
}

/// A dense projection `I += b + W x` onto a population.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProjectionSpec {
    pub name: String,
    pub source: Source,
    pub target: PopulationId,
    /// Row-major `[target size][source size]`.
    pub weights: Vec<f32>,
    /// One per target neuron.
    pub bias: Vec<f32>,
    /// One step late: `b + W x_{t-1}` at `t ≥ 1`, nothing at step 0 (a recurrent projection).
    #[serde(default)]
    pub delayed: bool,
}

/// One term `W r` of the readout, read from a population (see [`ReadoutKind`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReadoutTerm {
    pub source: PopulationId,
    pub kind: ReadoutKind,
    /// Row-major `[outputs][source size]`.
    pub weights: Vec<f32>,
}

/// The readout `z = W r + b (+ Σ_k W_k r_k)`, computed once per run in f32 (see
/// [`ReadoutKind`]); the further terms `extra` are summed after the first, in order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReadoutSpec {
    pub name: String,
    pub source: PopulationId,
    pub kind: ReadoutKind,
    /// Number of outputs (logits).
    pub outputs: usize,
    /// Row-major `[outputs][source size]`.
    pub weights: Vec<f32>,
    pub bias: Vec<f32>,
    /// Further terms over other populations (or the same one read another way).
    #[serde(default)]
    pub extra: Vec<ReadoutTerm>,
}

impl ReadoutSpec {
    /// Every term, the first (`source`, `kind`, `weights`) included, in summation order.
    pub fn terms(&self) -> impl Iterator<Item = (PopulationId, ReadoutKind, &[f32])> {
        std::iter::once((self.source, self.kind, &self.weights[..])).chain(
            self.extra
                .iter()
                .map(|t| (t.source, t.kind, &t.weights[..])),
        )
    }

    /// Number of weights over all terms (the readout's dense synaptic operations per run).
    pub fn synapses(&self) -> usize {
        self.terms().map(|(_, _, w)| w.len()).sum()
    }
}

/// Collects the parts of a network; [`build`](Self::build) validates them all at once.
#[derive(Clone, Debug, Default)]
pub struct NetworkBuilder {
    inputs: Vec<InputSpec>,
    populations: Vec<PopulationSpec>,
    projections: Vec<ProjectionSpec>,
    readout: Option<ReadoutSpec>,
    extra_terms: Vec<ReadoutTerm>,
}

impl NetworkBuilder {
    /// An empty builder.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds an input group of `size` inputs.
    pub fn input(&mut self, name: &str, size: usize, kind: InputKind) -> InputId {
        self.inputs.push(InputSpec {
            name: name.to_owned(),
            size,
            kind,
        });
        InputId(self.inputs.len() - 1)
    }

    /// Adds a LIF population of `size` neurons. Populations are executed in the order added.
    pub fn population(&mut self, name: &str, size: usize, lif: LifParams) -> PopulationId {
        self.populations.push(PopulationSpec {
            name: name.to_owned(),
            size,
            lif,
            synapse: None,
        });
        PopulationId(self.populations.len() - 1)
    }

    /// Adds a population of `size` neurons behind a current-based [`Synapse`] of decay `alpha`.
    pub fn synaptic_population(
        &mut self,
        name: &str,
        size: usize,
        lif: LifParams,
        alpha: f32,
    ) -> PopulationId {
        let id = self.population(name, size, lif);
        self.populations[id.0].synapse = Some(Synapse { alpha });
        id
    }

    /// Adds a projection `I_target += bias + weights · x_source` (weights row-major `[out][in]`).
    pub fn projection(
        &mut self,
        name: &str,
        source: Source,
        target: PopulationId,
        weights: Vec<f32>,
        bias: Vec<f32>,
    ) -> &mut Self {
        self.projections.push(ProjectionSpec {
            name: name.to_owned(),
            source,
            target,
            weights,
            bias,
            delayed: false,
        });
        self
    }

    /// Adds a recurrent projection from population `source` (any population, `target` itself
    /// included), one step late: `I_target,t += bias + weights · s_source,t-1` for `t ≥ 1`,
    /// nothing at step 0.
    pub fn recurrent_projection(
        &mut self,
        name: &str,
        source: PopulationId,
        target: PopulationId,
        weights: Vec<f32>,
        bias: Vec<f32>,
    ) -> &mut Self {
        self.projection(name, Source::Population(source), target, weights, bias);
        self.projections.last_mut().expect("just added").delayed = true;
        self
    }

    /// Sets the readout `z = weights · r + bias` over `source` (weights row-major `[outputs][n]`).
    pub fn readout(
        &mut self,
        name: &str,
        source: PopulationId,
        kind: ReadoutKind,
        weights: Vec<f32>,
        bias: Vec<f32>,
    ) -> &mut Self {
        let outputs = bias.len();
        self.readout = Some(ReadoutSpec {
            name: name.to_owned(),
            source,
            kind,
            outputs,
            weights,
            bias,
            extra: Vec::new(),
        });
        self
    }

    /// Adds a term `weights · r` over `source` to the readout (weights row-major
    /// `[outputs][n]`), summed after the earlier ones.
    pub fn readout_term(
        &mut self,
        source: PopulationId,
        kind: ReadoutKind,
        weights: Vec<f32>,
    ) -> &mut Self {
        self.extra_terms.push(ReadoutTerm {
            source,
            kind,
            weights,
        });
        self
    }

    /// Validates shapes, ids, finiteness and parameter ranges and returns the network.
    pub fn build(self) -> Result<Network, BuildError> {
        let mut readout = self.readout.ok_or(BuildError::NoReadout)?;
        readout.extra.extend(self.extra_terms);
        let network = Network {
            inputs: self.inputs,
            populations: self.populations,
            projections: self.projections,
            readout,
        };
        network.validate()?;
        Ok(network)
    }
}

impl Network {
    /// Checks what [`NetworkBuilder::build`] checks (for a network that was deserialised).
    pub fn validate(&self) -> Result<(), BuildError> {
        let readout = &self.readout;
        let mut names = HashSet::new();
        let all_names = self
            .inputs
            .iter()
            .map(|i| &i.name)
            .chain(self.populations.iter().map(|p| &p.name))
            .chain(self.projections.iter().map(|p| &p.name))
            .chain(std::iter::once(&readout.name));
        for name in all_names {
            if !names.insert(name.clone()) {
                return Err(BuildError::DuplicateName(name.clone()));
            }
        }
        for input in &self.inputs {
            if input.size == 0 {
                return Err(BuildError::EmptyLayer {
                    what: "input group",
                    name: input.name.clone(),
                });
            }
        }
        for pop in &self.populations {
            validate_population(pop)?;
        }
        for proj in &self.projections {
            self.validate_projection(proj)?;
        }
        self.validate_readout(readout)
    }

    fn population_size(&self, owner: &str, id: PopulationId) -> Result<usize, BuildError> {
        self.populations
            .get(id.0)
            .map(|p| p.size)
            .ok_or_else(|| BuildError::UnknownId {
                projection: owner.to_owned(),
                what: "population",
                index: id.0,
            })
    }

    fn validate_projection(&self, proj: &ProjectionSpec) -> Result<(), BuildError> {
        let out = self.population_size(&proj.name, proj.target)?;
        let n_in = match proj.source {
            Source::Input(id) => {
                self.inputs
                    .get(id.0)
                    .map(|i| i.size)
                    .ok_or_else(|| BuildError::UnknownId {
                        projection: proj.name.clone(),
                        what: "input group",
                        index: id.0,
                    })?
            }
            Source::Population(id) => {
                let size = self.population_size(&proj.name, id)?;
                if id.0 >= proj.target.0 && !proj.delayed {
                    return Err(BuildError::NotFeedForward {
                        projection: proj.name.clone(),
                        source_index: id.0,
                        target_index: proj.target.0,
                    });
                }
                size
            }
        };
        if proj.delayed && !matches!(proj.source, Source::Population(_)) {
            return Err(BuildError::DelayedInput {
                projection: proj.name.clone(),
            });
        }
        check_matrix(&proj.name, &proj.weights, &proj.bias, out, n_in)
    }

    fn validate_readout(&self, readout: &ReadoutSpec) -> Result<(), BuildError> {
        if readout.outputs == 0 {
            return Err(BuildError::EmptyLayer {
                what: "readout",
                name: readout.name.clone(),
            });
        }
        for (source, _, weights) in readout.terms() {
            let n_in = self.population_size(&readout.name, source)?;
            check_matrix(&readout.name, weights, &readout.bias, readout.outputs, n_in)?;
        }
        Ok(())
    }
}

fn validate_population(pop: &PopulationSpec) -> Result<(), BuildError> {
    if pop.size == 0 {
        return Err(BuildError::EmptyLayer {
            what: "population",
            name: pop.name.clone(),
        });
    }
    let beta = pop.lif.beta;
    if !(beta.is_finite() && (0.0..=1.0).contains(&beta)) {
        return Err(BuildError::Parameter {
            population: pop.name.clone(),
            parameter: "beta",
            value: beta,
            range: "0 <= beta <= 1",
        });
    }
    let theta = pop.lif.threshold;
    if !(theta.is_finite() && theta > 0.0) {
        return Err(BuildError::Parameter {
            population: pop.name.clone(),
            parameter: "threshold",
            value: theta,
            range: "finite, > 0",
        });
    }
    if let Some(Synapse { alpha }) = pop.synapse
        && !(alpha.is_finite() && (0.0..=1.0).contains(&alpha))
    {
        return Err(BuildError::Parameter {
            population: pop.name.clone(),
            parameter: "alpha",
            value: alpha,
            range: "0 <= alpha <= 1",
        });
    }
    Ok(())
}

fn check_matrix(
    name: &str,
    weights: &[f32],
    bias: &[f32],
    out: usize,
    n_in: usize,
) -> Result<(), BuildError> {
    if weights.len() != out * n_in {
        return Err(BuildError::Shape {
            what: "weights",
            name: name.to_owned(),
            got: weights.len(),
            expected: out * n_in,
            shape: format!("{out} x {n_in}, row-major [out][in]"),
        });
    }
    if bias.len() != out {
        return Err(BuildError::Shape {
            what: "bias",
            name: name.to_owned(),
            got: bias.len(),
            expected: out,
            shape: format!("{out}"),
        });
    }
    if let Some((k, &value)) = weights.iter().enumerate().find(|(_, w)| !w.is_finite()) {
        return Err(BuildError::NonFinite {
            what: "weight",
            name: name.to_owned(),
            position: format!("[{}][{}]", k / n_in, k % n_in),
            value,
        });
    }
    if let Some((k, &value)) = bias.iter().enumerate().find(|(_, b)| !b.is_finite()) {
        return Err(BuildError::NonFinite {
            what: "bias",
            name: name.to_owned(),
            position: format!("[{k}]"),
            value,
        });
    }
    Ok(())
}

/// A validated network (f32 parameters). Compile it into an executor with
/// [`DenseExecutor::new`](crate::DenseExecutor::new) or [`EventExecutor::new`](crate::EventExecutor::new).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Network {
    inputs: Vec<InputSpec>,
    populations: Vec<PopulationSpec>,
    projections: Vec<ProjectionSpec>,
    readout: ReadoutSpec,
}

impl Network {
    /// Input groups, in the order added.
    pub fn inputs(&self) -> &[InputSpec] {
        &self.inputs
    }

    /// Populations, in execution order.
    pub fn populations(&self) -> &[PopulationSpec] {
        &self.populations
    }

    /// Projections, in the order added.
    pub fn projections(&self) -> &[ProjectionSpec] {
        &self.projections
    }

    /// The readout.
    pub fn readout(&self) -> &ReadoutSpec {
        &self.readout
    }

    /// Total number of inputs over all groups (the width of a dense frame).
    pub fn input_width(&self) -> usize {
        self.inputs.iter().map(|i| i.size).sum()
    }

    /// Number of inputs of a projection's source.
    pub fn source_size(&self, source: Source) -> usize {
        match source {
            Source::Input(id) => self.inputs[id.0].size,
            Source::Population(id) => self.populations[id.0].size,
        }
    }

    /// The same network with other input groups (replacing them by index) and, for every
    /// projection from an input group, the weights `weights(projection)`; validated.
    pub fn with_inputs(
        &self,
        inputs: Vec<InputSpec>,
        mut weights: impl FnMut(&ProjectionSpec) -> Vec<f32>,
    ) -> Result<Network, BuildError> {
        let mut parts = self.to_parts();
        parts.inputs = inputs;
        for p in &mut parts.projections {
            if let Source::Input(_) = p.source {
                p.weights = weights(p);
            }
        }
        Network::from_parts(parts)
    }

    /// The network's parts, to edit and rebuild with [`Network::from_parts`].
    pub fn to_parts(&self) -> NetworkParts {
        NetworkParts {
            inputs: self.inputs.clone(),
            populations: self.populations.clone(),
            projections: self.projections.clone(),
            readout: self.readout.clone(),
        }
    }

    /// The network of `parts`, validated as [`NetworkBuilder::build`] does.
    pub fn from_parts(parts: NetworkParts) -> Result<Network, BuildError> {
        let network = Network {
            inputs: parts.inputs,
            populations: parts.populations,
            projections: parts.projections,
            readout: parts.readout,
        };
        network.validate()?;
        Ok(network)
    }
}

/// A network's parts, in execution order, as [`Network::to_parts`] gives them.
#[derive(Clone, Debug, PartialEq)]
pub struct NetworkParts {
    pub inputs: Vec<InputSpec>,
    pub populations: Vec<PopulationSpec>,
    pub projections: Vec<ProjectionSpec>,
    pub readout: ReadoutSpec,
}
