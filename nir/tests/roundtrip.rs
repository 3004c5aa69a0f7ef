//! Write → read gives the same graph; malformed files and graphs are refused by name.

use hdf5_pure::{FileBuilder, GroupBuilder};
use spikelane_nir::*;
use std::collections::BTreeMap;
use std::path::PathBuf;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../tests/fixtures/nir/{name}.nir"))
}

fn v32(data: &[f32]) -> Array {
    Array::f32(vec![data.len()], data.to_vec())
}

fn none() -> Metadata {
    Metadata::new()
}

/// A graph of every node type, a nested graph, dtypes f32/f64/i32/i64, scalar and nested metadata.
fn everything() -> NirGraph {
    let n = 3;
    let f = |x: f32| v32(&vec![x; n]);
    let d = |x: f64| Array::f64(vec![n], vec![x; n]);
    let shape = |s: &[i64]| Array::i64(vec![s.len()], s.to_vec());
    let lif = Lif {
        tau: f(1e-3),
        r: f(10.0),
        v_leak: f(0.0),
        v_threshold: f(1.0),
        v_reset: f(0.0),
        metadata: none(),
    };
    let rec = NirGraph::new(
        BTreeMap::from([
            (
                "input".into(),
                NirNode::Input(Input {
                    shape: shape(&[3]),
                    metadata: none(),
                }),
            ),
            ("lif".into(), NirNode::Lif(lif.clone())),
            (
                "w_rec".into(),
                NirNode::Linear(Linear {
                    weight: Array::f32(vec![n, n], vec![0.5; n * n]),
                    metadata: none(),
                }),
            ),
            (
                "output".into(),
                NirNode::Output(Output {
                    shape: shape(&[3]),
                    metadata: none(),
                }),
            ),
        ]),
        vec![
            ("input".into(), "lif".into()),
            ("lif".into(), "w_rec".into()),
            ("w_rec".into(), "lif".into()),
            ("lif".into(), "output".into()),
        ],
    );
    let mut inner = Metadata::new();
    inner.insert("unit".into(), MetaValue::Text("ms".into()));
    let mut meta = Metadata::new();
    meta.insert(
        "dt".into(),
        MetaValue::Array(Array::f64(vec![], vec![1e-4])),
    );
    meta.insert(
        "ids".into(),
        MetaValue::Array(Array {
            shape: vec![2, 2],
            data: Data::I32(vec![1, 2, 3, 4]),
        }),
    );
    meta.insert("nested".into(), MetaValue::Map(inner));
    let nodes: Vec<(&str, NirNode)> = vec![
        (
            "input",
            NirNode::Input(Input {
                shape: shape(&[1, 3]),
                metadata: none(),
            }),
        ),
        (
            "flatten",
            NirNode::Flatten(Flatten {
                start_dim: 0,
                end_dim: -1,
                input_type: Some(shape(&[1, 3])),
                metadata: none(),
            }),
        ),
        (
            "affine",
            NirNode::Affine(Affine {
                weight: Array::f64(vec![n, n], (0..9).map(f64::from).collect()),
                bias: d(0.25),
                metadata: meta,
            }),
        ),
        (
            "scale",
            NirNode::Scale(Scale {
                scale: f(2.0),
                metadata: none(),
            }),
        ),
        (
            "delay",
            NirNode::Delay(Delay {
                delay: d(1.0),
                metadata: none(),
            }),
        ),
        (
            "threshold",
            NirNode::Threshold(Threshold {
                threshold: f(0.5),
                metadata: none(),
            }),
        ),
        (
            "i",
            NirNode::I(I {
                r: f(1.0),
                metadata: none(),
            }),
        ),
        (
            "if",
            NirNode::If(If {
                r: f(1.0),
                v_threshold: f(1.0),
                v_reset: f(-0.5),
                metadata: none(),
            }),
        ),
        (
            "li",
            NirNode::Li(Li {
                tau: d(2e-3),
                r: d(1.0),
                v_leak: d(0.0),
                metadata: none(),
            }),
        ),
        ("lif", NirNode::Lif(lif)),
        (
            "cubali",
            NirNode::CubaLi(CubaLi {
                tau_syn: f(5e-4),
                tau_mem: f(1e-3),
                r: f(10.0),
                v_leak: f(0.0),
                w_in: f(5.0),
                metadata: none(),
            }),
        ),
        (
            "cubalif",
            NirNode::CubaLif(CubaLif {
                tau_syn: f(5e-4),
                tau_mem: f(1e-3),
                r: f(10.0),
                v_leak: f(0.0),
                v_threshold: f(1.0),
                v_reset: f(0.0),
                w_in: f(5.0),
                metadata: none(),
            }),
        ),
        ("rec", NirNode::Graph(rec)),
        (
            "output",
            NirNode::Output(Output {
                shape: shape(&[3]),
                metadata: none(),
            }),
        ),
    ];
    let names: Vec<String> = nodes.iter().map(|(k, _)| (*k).to_owned()).collect();
    let edges = names
        .windows(2)
        .map(|w| (w[0].clone(), w[1].clone()))
        .collect();
    let mut graph = NirGraph::new(
        nodes.into_iter().map(|(k, v)| (k.to_owned(), v)).collect(),
        edges,
    );
    graph
        .metadata
        .insert("source".into(), MetaValue::Text("spikelane".into()));
    graph
}

#[test]
fn fixtures_round_trip() {
    for name in ["paper", "two_hidden", "recurrent", "cubalif", "zoo"] {
        let file = NirFile::read(fixture(name)).unwrap();
        let bytes = file.to_bytes().unwrap();
        let back = NirFile::from_bytes(bytes.clone()).unwrap();
        assert_eq!(back, file, "{name}");
        // The writer is deterministic: writing what it wrote gives the same bytes.
        assert_eq!(back.to_bytes().unwrap(), bytes, "{name}");
    }
}

#[test]
fn every_node_type_round_trips_through_a_file() {
    let graph = everything();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("everything.nir");
    graph.write(&path).unwrap();
    let file = NirFile::read(&path).unwrap();
    assert_eq!(file.version, NIR_VERSION);
    assert_eq!(file.graph, graph);
}

#[test]
fn a_graph_without_edges_round_trips() {
    let input = NirNode::Input(Input {
        shape: Array::i64(vec![1], vec![2]),
        metadata: none(),
    });
    let graph = NirGraph::new(BTreeMap::from([("input".to_owned(), input)]), Vec::new());
    let back = NirFile::from_bytes(NirFile::new(graph.clone()).to_bytes().unwrap()).unwrap();
    assert_eq!(back.graph, graph);
}

/// A file with `/version` and a one-node graph whose node group `build` fills.
fn file_with_node(name: &str, build: impl FnOnce(&mut GroupBuilder)) -> Vec<u8> {
    let mut b = FileBuilder::new();
    b.create_dataset("version")
        .with_vlen_strings(&["1.0.8"])
        .with_shape(&[]);
    let mut node = b.create_group("node");
    node.create_dataset("type")
        .with_vlen_strings(&["NIRGraph"])
        .with_shape(&[]);
    node.create_dataset("edges")
        .with_f64_data(&[])
        .with_shape(&[0]);
    let mut nodes = node.create_group("nodes");
    let mut n = nodes.create_group(name);
    build(&mut n);
    nodes.add_group(n.finish());
    node.add_group(nodes.finish());
    b.add_group(node.finish());
    b.finish().unwrap()
}

fn text(g: &mut GroupBuilder, name: &str, value: &str) {
    g.create_dataset(name)
        .with_vlen_strings(&[value])
        .with_shape(&[]);
}

fn lif_group(g: &mut GroupBuilder, skip: &str) {
    text(g, "type", "LIF");
    for p in ["tau", "r", "v_leak", "v_threshold"] {
        if p != skip {
            g.create_dataset(p).with_f32_data(&[1.0, 1.0]);
        }
    }
}

fn error_of(bytes: Vec<u8>) -> String {
    NirFile::from_bytes(bytes).unwrap_err().to_string()
}

#[test]
fn an_unknown_type_is_refused_by_name() {
    let err = error_of(file_with_node("conv", |g| {
        text(g, "type", "Conv2d");
        g.create_dataset("weight").with_f32_data(&[1.0]);
    }));
    assert!(
        err.contains("node `conv` has type `Conv2d`, which is not supported"),
        "{err}"
    );
    assert!(err.contains("CubaLIF"), "{err}");
}

#[test]
fn a_missing_parameter_is_named() {
    let err = error_of(file_with_node("lif1", |g| lif_group(g, "tau")));
    assert_eq!(err, "node `lif1` (LIF) lacks the parameter `tau`");
}

#[test]
fn an_unknown_parameter_is_named() {
    let err = error_of(file_with_node("lif1", |g| {
        lif_group(g, "");
        g.create_dataset("beta").with_f32_data(&[0.9, 0.9]);
    }));
    assert_eq!(
        err,
        "node `lif1` (LIF) has `beta`, which NIR's LIF does not define \
         (it has: tau, r, v_leak, v_threshold, v_reset)"
    );
}

#[test]
fn an_absent_v_reset_is_zero_as_in_nir() {
    let file = NirFile::from_bytes(file_with_node("lif1", |g| lif_group(g, ""))).unwrap();
    let NirNode::Lif(lif) = &file.graph.nodes["lif1"] else {
        panic!("not a LIF")
    };
    assert_eq!(lif.v_reset, v32(&[0.0, 0.0]));
}

#[test]
fn mismatched_neuron_shapes_are_refused() {
    let err = error_of(file_with_node("lif1", |g| {
        lif_group(g, "r");
        g.create_dataset("r").with_f32_data(&[1.0, 1.0, 1.0]);
    }));
    assert!(
        err.starts_with("node `lif1` (LIF): parameters must have one shape"),
        "{err}"
    );
}

#[test]
fn a_string_parameter_is_refused() {
    let err = error_of(file_with_node("s", |g| {
        text(g, "type", "Scale");
        text(g, "scale", "two");
    }));
    assert_eq!(
        err,
        "node `s`: `scale` is a string, expected a numeric array"
    );
}

#[test]
fn an_unsupported_dtype_is_named() {
    let err = error_of(file_with_node("s", |g| {
        text(g, "type", "Scale");
        g.create_dataset("scale").with_u8_data(&[1, 2]);
    }));
    assert_eq!(
        err,
        "node `s`: `scale` is of HDF5 type u8, expected float32, float64, int32 or int64"
    );
}

#[test]
fn edges_to_missing_nodes_are_refused_on_write() {
    let mut graph = everything();
    graph.edges.push(("lif".into(), "nowhere".into()));
    let err = NirFile::new(graph).to_bytes().unwrap_err().to_string();
    assert_eq!(
        err,
        "graph `/`: edge (lif, nowhere): there is no node `nowhere`"
    );
}

#[test]
fn nested_errors_name_the_path() {
    let mut graph = everything();
    let Some(NirNode::Graph(rec)) = graph.nodes.get_mut("rec") else {
        panic!("rec")
    };
    let Some(NirNode::Lif(lif)) = rec.nodes.get_mut("lif") else {
        panic!("lif")
    };
    lif.tau = v32(&[1e-3]);
    let err = graph.validate().unwrap_err().to_string();
    assert!(
        err.starts_with("node `rec/lif` (LIF): parameters must have one shape"),
        "{err}"
    );
}

#[test]
fn a_file_without_a_graph_is_not_nir() {
    let mut b = FileBuilder::new();
    b.create_dataset("version")
        .with_vlen_strings(&["1.0.8"])
        .with_shape(&[]);
    assert_eq!(
        error_of(b.finish().unwrap()),
        "not a NIR graph file: no `/node` group"
    );
    let err = NirFile::read(fixture("does_not_exist"))
        .unwrap_err()
        .to_string();
    assert!(err.starts_with("HDF5 error at `"), "{err}");
}
