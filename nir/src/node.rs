//! The typed graph: [`NirGraph`], its [`NirNode`]s and their parameters, and [`NirGraph::validate`].

use crate::array::Array;
use crate::error::NirError;
use std::collections::{BTreeMap, BTreeSet};

/// A node's (or graph's) free-form metadata, as the `metadata` group of its HDF5 group.
pub type Metadata = BTreeMap<String, MetaValue>;

/// One metadata entry: a string, an array (a Python scalar is a 0-d array) or a nested group.
#[derive(Clone, Debug, PartialEq)]
pub enum MetaValue {
    Text(String),
    Array(Array),
    Map(Metadata),
}

/// A NIR graph: named nodes and the edges `(source, destination)` between them.
#[derive(Clone, Debug, PartialEq)]
pub struct NirGraph {
    pub nodes: BTreeMap<String, NirNode>,
    pub edges: Vec<(String, String)>,
    pub metadata: Metadata,
}

/// `Input`: the graph's input of the given shape (int64, e.g. `[5]`).
#[derive(Clone, Debug, PartialEq)]
pub struct Input {
    pub shape: Array,
    pub metadata: Metadata,
}

/// `Output`: the graph's output of the given shape.
#[derive(Clone, Debug, PartialEq)]
pub struct Output {
    pub shape: Array,
    pub metadata: Metadata,
}

/// `Affine`: `y = W x + b`, `weight` `[out, in]`, `bias` `[out]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Affine {
    pub weight: Array,
    pub bias: Array,
    pub metadata: Metadata,
}

/// `Linear`: `y = W x`, `weight` `[out, in]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Linear {
    pub weight: Array,
    pub metadata: Metadata,
}

/// `Scale`: `y = x ⊙ s`.
#[derive(Clone, Debug, PartialEq)]
pub struct Scale {
    pub scale: Array,
    pub metadata: Metadata,
}

/// `Flatten` of dimensions `start_dim..=end_dim` of an input of shape `input_type`.
#[derive(Clone, Debug, PartialEq)]
pub struct Flatten {
    pub start_dim: i64,
    pub end_dim: i64,
    pub input_type: Option<Array>,
    pub metadata: Metadata,
}

/// `Threshold`: `z = H(x - threshold)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Threshold {
    pub threshold: Array,
    pub metadata: Metadata,
}

/// `Delay`: `y(t) = x(t - delay)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Delay {
    pub delay: Array,
    pub metadata: Metadata,
}

/// `I`, integrator: `dv/dt = r I`.
#[derive(Clone, Debug, PartialEq)]
pub struct I {
    pub r: Array,
    pub metadata: Metadata,
}

/// `IF`: `dv/dt = r I`; spike when `v > v_threshold`, then `v = v_reset`.
#[derive(Clone, Debug, PartialEq)]
pub struct If {
    pub r: Array,
    pub v_threshold: Array,
    pub v_reset: Array,
    pub metadata: Metadata,
}

/// `LI`, leaky integrator: `tau dv/dt = (v_leak - v) + r I`.
#[derive(Clone, Debug, PartialEq)]
pub struct Li {
    pub tau: Array,
    pub r: Array,
    pub v_leak: Array,
    pub metadata: Metadata,
}

/// `LIF`: `tau dv/dt = (v_leak - v) + r I`; spike when `v > v_threshold`, then `v = v_reset`.
#[derive(Clone, Debug, PartialEq)]
pub struct Lif {
    pub tau: Array,
    pub r: Array,
    pub v_leak: Array,
    pub v_threshold: Array,
    pub v_reset: Array,
    pub metadata: Metadata,
}

/// `CubaLI`: `tau_syn dI/dt = -I + w_in S`, `tau_mem dv/dt = (v_leak - v) + r I`.
#[derive(Clone, Debug, PartialEq)]
pub struct CubaLi {
    pub tau_syn: Array,
    pub tau_mem: Array,
    pub r: Array,
    pub v_leak: Array,
    pub w_in: Array,
    pub metadata: Metadata,
}

/// `CubaLIF`: [`CubaLi`]'s equations; spike when `v > v_threshold`, then `v = v_reset`.
#[derive(Clone, Debug, PartialEq)]
pub struct CubaLif {
    pub tau_syn: Array,
    pub tau_mem: Array,
    pub r: Array,
    pub v_leak: Array,
    pub v_threshold: Array,
    pub v_reset: Array,
    pub w_in: Array,
    pub metadata: Metadata,
}

/// A node of a graph; `Graph` is a nested `NIRGraph`.
#[derive(Clone, Debug, PartialEq)]
pub enum NirNode {
    Input(Input),
    Output(Output),
    Affine(Affine),
    Linear(Linear),
    Scale(Scale),
    Flatten(Flatten),
    Threshold(Threshold),
    Delay(Delay),
    I(I),
    If(If),
    Li(Li),
    Lif(Lif),
    CubaLi(CubaLi),
    CubaLif(CubaLif),
    Graph(NirGraph),
}

/// The `type` strings of the supported nodes, as the `nir` package writes them.
pub const SUPPORTED_TYPES: [&str; 15] = [
    "Input",
    "Output",
    "Affine",
    "Linear",
    "Scale",
    "Flatten",
    "Threshold",
    "Delay",
    "I",
    "IF",
    "LI",
    "LIF",
    "CubaLI",
    "CubaLIF",
    "NIRGraph",
];

impl NirNode {
    /// The node's `type` string in the file (`"LIF"`, `"NIRGraph"`, ...).
    pub fn type_name(&self) -> &'static str {
        match self {
            NirNode::Input(_) => "Input",
            NirNode::Output(_) => "Output",
            NirNode::Affine(_) => "Affine",
            NirNode::Linear(_) => "Linear",
            NirNode::Scale(_) => "Scale",
            NirNode::Flatten(_) => "Flatten",
            NirNode::Threshold(_) => "Threshold",
            NirNode::Delay(_) => "Delay",
            NirNode::I(_) => "I",
            NirNode::If(_) => "IF",
            NirNode::Li(_) => "LI",
            NirNode::Lif(_) => "LIF",
            NirNode::CubaLi(_) => "CubaLI",
            NirNode::CubaLif(_) => "CubaLIF",
            NirNode::Graph(_) => "NIRGraph",
        }
    }

    /// The node's metadata.
    pub fn metadata(&self) -> &Metadata {
        match self {
            NirNode::Input(n) => &n.metadata,
            NirNode::Output(n) => &n.metadata,
            NirNode::Affine(n) => &n.metadata,
            NirNode::Linear(n) => &n.metadata,
            NirNode::Scale(n) => &n.metadata,
            NirNode::Flatten(n) => &n.metadata,
            NirNode::Threshold(n) => &n.metadata,
            NirNode::Delay(n) => &n.metadata,
            NirNode::I(n) => &n.metadata,
            NirNode::If(n) => &n.metadata,
            NirNode::Li(n) => &n.metadata,
            NirNode::Lif(n) => &n.metadata,
            NirNode::CubaLi(n) => &n.metadata,
            NirNode::CubaLif(n) => &n.metadata,
            NirNode::Graph(g) => &g.metadata,
        }
    }

    /// The node's array parameters by their names in the file, in the `nir` package's field order
    /// (`Flatten`'s `start_dim`/`end_dim` are not arrays and not listed; a `Graph` has none).
    pub fn arrays(&self) -> Vec<(&'static str, &Array)> {
        match self {
            NirNode::Input(n) => vec![("shape", &n.shape)],
            NirNode::Output(n) => vec![("shape", &n.shape)],
            NirNode::Affine(n) => vec![("weight", &n.weight), ("bias", &n.bias)],
            NirNode::Linear(n) => vec![("weight", &n.weight)],
            NirNode::Scale(n) => vec![("scale", &n.scale)],
            NirNode::Flatten(n) => n.input_type.iter().map(|a| ("input_type", a)).collect(),
            NirNode::Threshold(n) => vec![("threshold", &n.threshold)],
            NirNode::Delay(n) => vec![("delay", &n.delay)],
            NirNode::I(n) => vec![("r", &n.r)],
            NirNode::If(n) => vec![
                ("r", &n.r),
                ("v_threshold", &n.v_threshold),
                ("v_reset", &n.v_reset),
            ],
            NirNode::Li(n) => vec![("tau", &n.tau), ("r", &n.r), ("v_leak", &n.v_leak)],
            NirNode::Lif(n) => vec![
                ("tau", &n.tau),
                ("r", &n.r),
                ("v_leak", &n.v_leak),
                ("v_threshold", &n.v_threshold),
                ("v_reset", &n.v_reset),
            ],
            NirNode::CubaLi(n) => vec![
                ("tau_syn", &n.tau_syn),
                ("tau_mem", &n.tau_mem),
                ("r", &n.r),
                ("v_leak", &n.v_leak),
                ("w_in", &n.w_in),
            ],
            NirNode::CubaLif(n) => vec![
                ("tau_syn", &n.tau_syn),
                ("tau_mem", &n.tau_mem),
                ("r", &n.r),
                ("v_leak", &n.v_leak),
                ("v_threshold", &n.v_threshold),
                ("v_reset", &n.v_reset),
                ("w_in", &n.w_in),
            ],
            NirNode::Graph(_) => Vec::new(),
        }
    }
}

impl NirGraph {
    /// A graph without metadata.
    pub fn new(nodes: BTreeMap<String, NirNode>, edges: Vec<(String, String)>) -> Self {
        Self {
            nodes,
            edges,
            metadata: Metadata::new(),
        }
    }

    /// Checks what the `nir` package asserts when it builds the nodes and the graph: edges between
    /// existing nodes without duplicates, arrays whose data fit their shape, integer 1-d shapes
    /// for `Input`/`Output`/`Flatten`, at least 2-d weights with a matching bias, and neuron
    /// parameters of one shape. Nested graphs are checked too; errors name the node by its path
    /// (`outer/inner`).
    pub fn validate(&self) -> Result<(), NirError> {
        self.validate_at("")
    }

    pub(crate) fn validate_at(&self, prefix: &str) -> Result<(), NirError> {
        let graph = if prefix.is_empty() { "/" } else { prefix };
        let mut seen = BTreeSet::new();
        for (src, dst) in &self.edges {
            for end in [src, dst] {
                if !self.nodes.contains_key(end) {
                    return Err(NirError::Edge {
                        graph: graph.to_owned(),
                        src: src.clone(),
                        dst: dst.clone(),
                        problem: format!("there is no node `{end}`"),
                    });
                }
            }
            if !seen.insert((src, dst)) {
                return Err(NirError::Edge {
                    graph: graph.to_owned(),
                    src: src.clone(),
                    dst: dst.clone(),
                    problem: "duplicate edge".to_owned(),
                });
            }
        }
        for (name, node) in &self.nodes {
            let path = format!("{prefix}{name}");
            if name.is_empty() || name.contains('/') || name == "." {
                return Err(NirError::Invalid {
                    node: path,
                    type_name: node.type_name(),
                    problem: "a node name must be non-empty, not `.`, and hold no `/`".to_owned(),
                });
            }
            match node {
                NirNode::Graph(g) => g.validate_at(&format!("{path}/"))?,
                _ => validate_node(&path, node)?,
            }
        }
        Ok(())
    }
}

fn validate_node(path: &str, node: &NirNode) -> Result<(), NirError> {
    let invalid = |problem: String| NirError::Invalid {
        node: path.to_owned(),
        type_name: node.type_name(),
        problem,
    };
    let arrays = node.arrays();
    for (name, a) in &arrays {
        if a.len() != a.shape_len() {
            return Err(invalid(format!(
                "`{name}` has shape {:?} but {} elements",
                a.shape,
                a.len()
            )));
        }
    }
    let integer_shape = |name: &str, a: &Array| {
        if a.to_i64().is_none() || a.shape.len() != 1 {
            return Err(invalid(format!(
                "`{name}` must be a 1-d integer array (a shape), found {} of shape {:?}",
                a.dtype(),
                a.shape
            )));
        }
        Ok(())
    };
    match node {
        NirNode::Input(n) => integer_shape("shape", &n.shape),
        NirNode::Output(n) => integer_shape("shape", &n.shape),
        NirNode::Flatten(n) => n
            .input_type
            .as_ref()
            .map_or(Ok(()), |a| integer_shape("input_type", a)),
        NirNode::Affine(Affine { weight, .. }) | NirNode::Linear(Linear { weight, .. }) => {
            if weight.shape.len() < 2 {
                return Err(invalid(format!(
                    "`weight` must be at least 2-d, found shape {:?}",
                    weight.shape
                )));
            }
            if let NirNode::Affine(a) = node {
                let expected = &weight.shape[..weight.shape.len() - 1];
                if a.bias.shape != expected {
                    return Err(invalid(format!(
                        "`bias` has shape {:?}, expected {expected:?} for weight {:?}",
                        a.bias.shape, weight.shape
                    )));
                }
            }
            Ok(())
        }
        // Neuron parameters (and the single array of Scale, Threshold, Delay, I) share a shape.
        _ => match arrays.split_first() {
            Some(((first, a), rest)) => match rest.iter().find(|(_, b)| b.shape != a.shape) {
                Some((name, b)) => Err(invalid(format!(
                    "parameters must have one shape: `{first}` is {:?}, `{name}` is {:?}",
                    a.shape, b.shape
                ))),
                None => Ok(()),
            },
            None => Ok(()),
        },
    }
}
