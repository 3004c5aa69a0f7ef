//! spikelane-nir: read and write [NIR](https://neuroir.org) graph files (the Neuromorphic
//! Intermediate Representation) in pure Rust, into and from a typed [`NirGraph`].
//!
//! # File layout
//!
//! The layout is the one of the `nir` Python package 1.0.8 (`nir/serialization.py`, `read` and
//! `write`), which h5py writes:
//!
//! ```text
//! /version                 scalar variable-length UTF-8 string, "1.0.8"
//! /node/type               "NIRGraph"
//! /node/edges              [n, 2] variable-length UTF-8 strings (source, destination);
//!                          an empty float64 array when the graph has no edge
//! /node/nodes/<name>/type  the node's type: "Affine", "LIF", "NIRGraph" (nested), ...
//! /node/nodes/<name>/<p>   its parameters, numpy arrays in their dtype (float32 from torch
//!                          exports, float64, int64 shapes), gzip-compressed and chunked;
//!                          Python numbers (Flatten's start_dim/end_dim) as plain scalars
//! .../metadata/            optional group of free-form entries (strings, numbers, arrays, groups)
//! ```
//!
//! [`NirNode`] covers Input, Output, Affine, Linear, Scale, Flatten, Threshold, Delay, I, IF, LI,
//! LIF, CubaLI, CubaLIF and nested NIRGraph, each with its parameter [`Array`]s (shape, row-major
//! data, dtype kept so that a file written back reads in Python as the same numpy arrays).
//! Reading fills in what `nir` fills in for absent optional parameters (`v_reset` = 0,
//! `w_in` = 1, Flatten `start_dim` = 1, `end_dim` = -1), and refuses anything else it does not
//! know (the `nir` package's Conv1d/Conv2d/SumPool2d/AvgPool2d, a dataset a type does not
//! define, an unsupported dtype) with a [`NirError`] naming the node (by path, `outer/inner`
//! for nested graphs), its type and what is missing or wrong. Reading and writing both
//! [`validate`](NirGraph::validate) the graph. The meaning of the nodes in discrete time, as
//! snnTorch and Norse simulate them, is in `docs/nir.md`; [`to_network`] and [`from_network`]
//! ([`engine`]) map graphs onto `spikelane-engine` networks and back in those semantics.
//!
//! # HDF5 without C: the choice of `hdf5-pure`
//!
//! Two pure-Rust HDF5 crates read and write; both were tried on files h5py 3.16 (HDF5 2.0.0)
//! writes through `nir.write`, and on files they wrote, read back by h5py and `nir.read`:
//!
//! - [`hdf5-pure`](https://crates.io/crates/hdf5-pure) 0.47 (MIT/Apache-2.0; deps: `byteorder`,
//!   `flate2` with its Rust backend) read everything in nir's files: the version 0 superblock and
//!   symbol-table groups h5py writes, chunked gzip float32/float64/int64 datasets of 1 and 2
//!   dimensions, scalar int64 and float64, scalar and `[n, 2]` variable-length UTF-8 strings; and
//!   wrote all of these (shape `[]` scalars, `[n, 2]` vlen strings, chunked deflate arrays, nested
//!   groups) into files h5py reads with the same dtypes, shapes and values and `nir.read` loads.
//!   It builds a file in memory ([`NirFile::to_bytes`], [`NirFile::from_bytes`]) and exposes the
//!   stored element type, which is what keeps each array's dtype.
//! - [`rust-hdf5`](https://crates.io/crates/rust-hdf5) 0.7 did the same on the same probe, but
//!   pulls SIMD and `zlib-rs` crates by default, lists group members by path prefix, and
//!   describes types as raw datatype messages.
//!
//! `hdf5-pure` is used. Both need Rust 1.89, hence the workspace's `rust-version`.
//! (`nir-rs`, the NIR project's own Rust crate, links the C libhdf5; `hdf5-reader` only reads.)
//!
//! # Example
//!
//! ```
//! use spikelane_nir::*;
//! use std::collections::BTreeMap;
//!
//! let lif = Lif {
//!     tau: Array::f32(vec![2], vec![1e-3; 2]),
//!     r: Array::f32(vec![2], vec![10.0; 2]),
//!     v_leak: Array::f32(vec![2], vec![0.0; 2]),
//!     v_threshold: Array::f32(vec![2], vec![1.0; 2]),
//!     v_reset: Array::f32(vec![2], vec![0.0; 2]),
//!     metadata: Metadata::new(),
//! };
//! let shape = |n| Array::i64(vec![1], vec![n]);
//! let nodes = BTreeMap::from([
//!     ("input".to_owned(), NirNode::Input(Input { shape: shape(2), metadata: Metadata::new() })),
//!     ("lif".to_owned(), NirNode::Lif(lif)),
//!     ("output".to_owned(), NirNode::Output(Output { shape: shape(2), metadata: Metadata::new() })),
//! ]);
//! let edges = vec![("input".into(), "lif".into()), ("lif".into(), "output".into())];
//! let graph = NirGraph::new(nodes, edges);
//!
//! let bytes = NirFile::new(graph.clone()).to_bytes()?;
//! let back = NirFile::from_bytes(bytes)?;
//! assert_eq!(back.version, NIR_VERSION);
//! assert_eq!(back.graph, graph);
//! # Ok::<(), NirError>(())
//! ```
#![forbid(unsafe_code)]

mod array;
pub mod engine;
mod error;
mod node;
mod read;
mod write;

pub use array::{Array, DType, Data};
pub use engine::{DT, Imported, from_network, to_network};
pub use error::NirError;
pub use node::{
    Affine, CubaLi, CubaLif, Delay, Flatten, I, If, Input, Li, Lif, Linear, MetaValue, Metadata,
    NirGraph, NirNode, Output, SUPPORTED_TYPES, Scale, Threshold,
};

use std::path::Path;

/// The `nir` package version whose layout this crate writes, stored in `/version`.
pub const NIR_VERSION: &str = "1.0.8";

/// A NIR file: the `nir` package version that wrote it (`/version`) and its graph (`/node`).
#[derive(Clone, Debug, PartialEq)]
pub struct NirFile {
    pub version: String,
    pub graph: NirGraph,
}

impl NirFile {
    /// A file of `graph` with [`NIR_VERSION`].
    pub fn new(graph: NirGraph) -> Self {
        Self {
            version: NIR_VERSION.to_owned(),
            graph,
        }
    }

    /// Reads and validates a `.nir` file.
    pub fn read(path: impl AsRef<Path>) -> Result<Self, NirError> {
        let path = path.as_ref();
        let file = hdf5_pure::File::open(path).map_err(|source| NirError::Hdf5 {
            object: path.display().to_string(),
            source,
        })?;
        let (version, graph) = read::read_file(&file)?;
        Ok(Self { version, graph })
    }

    /// Reads and validates a `.nir` file held in memory.
    pub fn from_bytes(bytes: Vec<u8>) -> Result<Self, NirError> {
        let file = hdf5_pure::File::from_bytes(bytes).map_err(|source| NirError::Hdf5 {
            object: "(in memory)".to_owned(),
            source,
        })?;
        let (version, graph) = read::read_file(&file)?;
        Ok(Self { version, graph })
    }

    /// Validates the graph and writes the file.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<(), NirError> {
        write_file(&self.version, &self.graph, path.as_ref())
    }

    /// Validates the graph and returns the file's bytes.
    pub fn to_bytes(&self) -> Result<Vec<u8>, NirError> {
        self.graph.validate()?;
        write::build_file(&self.version, &self.graph)
            .finish()
            .map_err(|source| NirError::Hdf5 {
                object: "(in memory)".to_owned(),
                source,
            })
    }
}

fn write_file(version: &str, graph: &NirGraph, path: &Path) -> Result<(), NirError> {
    graph.validate()?;
    write::build_file(version, graph)
        .write(path)
        .map_err(|source| NirError::Hdf5 {
            object: path.display().to_string(),
            source,
        })
}

impl NirGraph {
    /// Reads the graph of a `.nir` file ([`NirFile::read`] without the version).
    pub fn read(path: impl AsRef<Path>) -> Result<Self, NirError> {
        NirFile::read(path).map(|f| f.graph)
    }

    /// Writes the graph as a `.nir` file of [`NIR_VERSION`].
    pub fn write(&self, path: impl AsRef<Path>) -> Result<(), NirError> {
        write_file(NIR_VERSION, self, path.as_ref())
    }
}
