//! Errors of reading, writing and validating NIR graphs; each names the node (by its path,
//! `outer/inner` for nested graphs), its type and what is wrong.

use crate::node::SUPPORTED_TYPES;

/// Everything that can go wrong with a NIR file or graph.
#[derive(Debug, thiserror::Error)]
pub enum NirError {
    /// The HDF5 layer failed (file missing, not HDF5, corrupt, ...) at `object`.
    #[error("HDF5 error at `{object}`: {source}")]
    Hdf5 {
        object: String,
        #[source]
        source: hdf5_pure::Error,
    },
    /// The file is HDF5 but not laid out as the `nir` package writes graphs.
    #[error("not a NIR graph file: {0}")]
    Layout(String),
    /// A node whose `type` this crate does not read.
    #[error("node `{node}` has type `{type_name}`, which is not supported (supported: {})", SUPPORTED_TYPES.join(", "))]
    UnsupportedType { node: String, type_name: String },
    /// A parameter the node's type requires is absent.
    #[error("node `{node}` ({type_name}) lacks the parameter `{parameter}`")]
    MissingParameter {
        node: String,
        type_name: &'static str,
        parameter: &'static str,
    },
    /// A dataset or group the node's type does not define.
    #[error(
        "node `{node}` ({type_name}) has `{parameter}`, which NIR's {type_name} does not define (it has: {expected})"
    )]
    UnknownParameter {
        node: String,
        type_name: &'static str,
        parameter: String,
        expected: String,
    },
    /// A dataset of an element type or kind that cannot hold this parameter.
    #[error("node `{node}`: `{parameter}` is {found}, expected {expected}")]
    Dtype {
        node: String,
        parameter: String,
        found: String,
        expected: &'static str,
    },
    /// Parameters that contradict each other or the `nir` package's checks.
    #[error("node `{node}` ({type_name}): {problem}")]
    Invalid {
        node: String,
        type_name: &'static str,
        problem: String,
    },
    /// A node (or, exporting, an element of the network) that spikelane's engine cannot run
    /// (or NIR cannot hold), and why.
    #[error("node `{node}` ({type_name}) is not supported: {problem}")]
    Unsupported {
        node: String,
        type_name: &'static str,
        problem: String,
    },
    /// An edge of graph `graph` (`/` for the top level) that cannot be.
    #[error("graph `{graph}`: edge ({src}, {dst}): {problem}")]
    Edge {
        graph: String,
        src: String,
        dst: String,
        problem: String,
    },
}
