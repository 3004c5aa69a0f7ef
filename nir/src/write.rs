//! [`NirGraph`] → HDF5, in the layout of `nir.write` of the `nir` package 1.0.8.
//!
//! Strings (`version`, `type`, string metadata) are scalar variable-length UTF-8 datasets and
//! `edges` an `[n, 2]` one, as h5py's `string_dtype()` makes them; arrays keep their dtype and
//! shape, non-scalar ones chunked and gzip-compressed (level 4, h5py's default) like `nir.write`
//! does, scalars (Python numbers: `Flatten`'s dimensions, numeric metadata) plain. A graph
//! without edges stores `edges` as an empty float64 array, which is what `nir.write` makes of `[]`.

use crate::array::{Array, Data};
use crate::node::{MetaValue, Metadata, NirGraph, NirNode};
use hdf5_pure::{FileBuilder, GroupBuilder};

/// The whole file: `/version` and the graph in `/node`.
pub(crate) fn build_file(version: &str, graph: &NirGraph) -> FileBuilder {
    let mut b = FileBuilder::new();
    b.create_dataset("version")
        .with_vlen_strings(&[version])
        .with_shape(&[]);
    let mut node = b.create_group("node");
    write_graph(&mut node, graph);
    b.add_group(node.finish());
    b
}

fn write_text(g: &mut GroupBuilder, name: &str, text: &str) {
    g.create_dataset(name)
        .with_vlen_strings(&[text])
        .with_shape(&[]);
}

fn write_array(g: &mut GroupBuilder, name: &str, a: &Array) {
    let shape: Vec<u64> = a.shape.iter().map(|&d| d as u64).collect();
    let ds = g.create_dataset(name);
    match &a.data {
        Data::F32(v) => ds.with_f32_data(v),
        Data::F64(v) => ds.with_f64_data(v),
        Data::I32(v) => ds.with_i32_data(v),
        Data::I64(v) => ds.with_i64_data(v),
    };
    ds.with_shape(&shape);
    if !shape.is_empty() && !a.is_empty() {
        ds.with_chunks(&shape).with_deflate(4);
    }
}

fn write_graph(g: &mut GroupBuilder, graph: &NirGraph) {
    write_text(g, "type", "NIRGraph");
    if graph.edges.is_empty() {
        g.create_dataset("edges")
            .with_f64_data(&[])
            .with_shape(&[0]);
    } else {
        let names: Vec<&str> = graph
            .edges
            .iter()
            .flat_map(|(s, d)| [s.as_str(), d.as_str()])
            .collect();
        g.create_dataset("edges")
            .with_vlen_strings(&names)
            .with_shape(&[graph.edges.len() as u64, 2]);
    }
    let mut nodes = g.create_group("nodes");
    for (name, node) in &graph.nodes {
        let mut n = nodes.create_group(name);
        write_node(&mut n, node);
        nodes.add_group(n.finish());
    }
    g.add_group(nodes.finish());
    write_metadata(g, &graph.metadata);
}

fn write_node(g: &mut GroupBuilder, node: &NirNode) {
    if let NirNode::Graph(graph) = node {
        write_graph(g, graph);
        return;
    }
    write_text(g, "type", node.type_name());
    if let NirNode::Flatten(f) = node {
        write_array(g, "start_dim", &Array::i64(Vec::new(), vec![f.start_dim]));
        write_array(g, "end_dim", &Array::i64(Vec::new(), vec![f.end_dim]));
    }
    for (name, a) in node.arrays() {
        write_array(g, name, a);
    }
    write_metadata(g, node.metadata());
}

/// A `metadata` group, omitted when empty (as `nir.write` does).
fn write_metadata(g: &mut GroupBuilder, metadata: &Metadata) {
    if metadata.is_empty() {
        return;
    }
    let mut m = g.create_group("metadata");
    write_map(&mut m, metadata);
    g.add_group(m.finish());
}

fn write_map(g: &mut GroupBuilder, map: &Metadata) {
    for (name, value) in map {
        match value {
            MetaValue::Text(t) => write_text(g, name, t),
            MetaValue::Array(a) => write_array(g, name, a),
            MetaValue::Map(sub) => {
                let mut s = g.create_group(name);
                write_map(&mut s, sub);
                g.add_group(s.finish());
            }
        }
    }
}
