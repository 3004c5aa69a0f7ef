//! Every committed fixture (tests/fixtures/nir, written by scripts/make_nir_fixtures.py with the
//! `nir` package) reads into the node types, dtypes, shapes, values, edges and metadata that
//! Python's `nir.read` gave for the same file (NAME.json `graph`).

use serde_json::Value;
use spikelane_nir::*;
use std::path::PathBuf;

const FIXTURES: [&str; 5] = ["paper", "two_hidden", "recurrent", "cubalif", "zoo"];

fn fixture_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/nir")
}

fn load(name: &str) -> (NirFile, Value) {
    let dir = fixture_dir();
    let file = NirFile::read(dir.join(format!("{name}.nir")))
        .unwrap_or_else(|e| panic!("{name}.nir: {e}"));
    let json = std::fs::read_to_string(dir.join(format!("{name}.json"))).unwrap();
    (file, serde_json::from_str(&json).unwrap())
}

/// `array` equals Python's `{dtype, shape, data}` exactly (float32 values widen to f64 exactly).
fn assert_array(at: &str, array: &Array, expected: &Value) {
    assert_eq!(
        array.dtype().to_string(),
        expected["dtype"].as_str().unwrap(),
        "{at}: dtype"
    );
    let shape: Vec<usize> = expected["shape"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d.as_u64().unwrap() as usize)
        .collect();
    assert_eq!(array.shape, shape, "{at}: shape");
    let data = expected["data"].as_array().unwrap();
    match array.to_i64() {
        Some(ints) => {
            let want: Vec<i64> = data.iter().map(|v| v.as_i64().unwrap()).collect();
            assert_eq!(ints, want, "{at}: values");
        }
        None => {
            let want: Vec<f64> = data.iter().map(|v| v.as_f64().unwrap()).collect();
            assert_eq!(array.to_f64(), want, "{at}: values");
        }
    }
}

fn assert_metadata(at: &str, metadata: &Metadata, expected: &Value) {
    let expected = expected.as_object().unwrap();
    let keys: Vec<&String> = metadata.keys().collect();
    let want: Vec<&String> = expected.keys().collect();
    assert_eq!(keys, want, "{at}: metadata keys");
    for (key, value) in metadata {
        let at = format!("{at} metadata `{key}`");
        match value {
            MetaValue::Text(t) => assert_eq!(t, expected[key]["string"].as_str().unwrap(), "{at}"),
            MetaValue::Array(a) => assert_array(&at, a, &expected[key]),
            MetaValue::Map(_) => panic!("{at}: no fixture has nested metadata"),
        }
    }
}

fn assert_node(at: &str, node: &NirNode, expected: &Value) {
    assert_eq!(
        node.type_name(),
        expected["type"].as_str().unwrap(),
        "{at}: type"
    );
    assert_metadata(at, node.metadata(), &expected["metadata"]);
    if let NirNode::Graph(g) = node {
        return assert_graph(&format!("{at}/"), g, expected);
    }
    let params = expected["params"].as_object().unwrap();
    let mut names: Vec<&str> = node.arrays().iter().map(|(n, _)| *n).collect();
    if let NirNode::Flatten(f) = node {
        for (name, v) in [("start_dim", f.start_dim), ("end_dim", f.end_dim)] {
            assert_array(
                &format!("{at}.{name}"),
                &Array::i64(vec![], vec![v]),
                &params[name],
            );
            names.push(name);
        }
    }
    names.sort_unstable();
    let mut want: Vec<&str> = params.keys().map(String::as_str).collect();
    want.sort_unstable();
    assert_eq!(names, want, "{at}: parameter names");
    for (name, array) in node.arrays() {
        assert_array(&format!("{at}.{name}"), array, &params[name]);
    }
}

fn assert_graph(prefix: &str, graph: &NirGraph, expected: &Value) {
    let nodes = expected["nodes"].as_object().unwrap();
    let names: Vec<&String> = graph.nodes.keys().collect();
    let want: Vec<&String> = nodes.keys().collect();
    assert_eq!(names, want, "{prefix}: node names");
    for (name, node) in &graph.nodes {
        assert_node(&format!("{prefix}{name}"), node, &nodes[name]);
    }
    let edges: Vec<(String, String)> = expected["edges"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| {
            let pair = e.as_array().unwrap();
            (
                pair[0].as_str().unwrap().into(),
                pair[1].as_str().unwrap().into(),
            )
        })
        .collect();
    assert_eq!(graph.edges, edges, "{prefix}: edges");
}

#[test]
fn fixtures_read_as_python_reads_them() {
    for name in FIXTURES {
        let (file, json) = load(name);
        assert_eq!(file.version, json["nir_file_version"].as_str().unwrap());
        assert_eq!(file.version, NIR_VERSION);
        assert_graph(&format!("{name}:"), &file.graph, &json["graph"]);
        assert_metadata(name, &file.graph.metadata, &json["graph"]["metadata"]);
    }
}

/// The paper's network node by node, with numbers the script printed (not read back by the reader).
#[test]
fn paper_network_structure() {
    let (file, json) = load("paper");
    let g = &file.graph;
    let types: Vec<(&str, &str)> = g
        .nodes
        .iter()
        .map(|(k, n)| (k.as_str(), n.type_name()))
        .collect();
    assert_eq!(
        types,
        [
            ("fc1", "Affine"),
            ("fc2", "Affine"),
            ("input", "Input"),
            ("lif1", "LIF"),
            ("output", "Output"),
        ]
    );
    let edge = |a: &str, b: &str| (a.to_owned(), b.to_owned());
    assert_eq!(
        g.edges,
        [
            edge("input", "fc1"),
            edge("fc1", "lif1"),
            edge("lif1", "fc2"),
            edge("fc2", "output")
        ]
    );
    let NirNode::Input(input) = &g.nodes["input"] else {
        panic!("input")
    };
    assert_eq!(input.shape, Array::i64(vec![1], vec![5]));
    let NirNode::Affine(fc1) = &g.nodes["fc1"] else {
        panic!("fc1")
    };
    assert_eq!(
        (fc1.weight.shape.as_slice(), fc1.weight.dtype()),
        (&[24, 5][..], DType::F32)
    );
    let NirNode::Lif(lif) = &g.nodes["lif1"] else {
        panic!("lif1")
    };
    // snnTorch's export of beta = 0.9: tau = dt / (1 - beta) in float32, r = tau / dt.
    let beta = 0.9f32;
    let tau = 1e-4f32 / (1.0 - beta);
    assert_eq!(lif.tau, Array::f32(vec![24], vec![tau; 24]));
    assert_eq!(lif.r, Array::f32(vec![24], vec![tau / 1e-4f32; 24]));
    assert_eq!(lif.v_threshold, Array::f32(vec![24], vec![1.0; 24]));
    assert_eq!(lif.v_reset, Array::f32(vec![24], vec![0.0; 24]));
    // What snnTorch's importer derived from it, as the script recorded: beta = 1 - dt/tau.
    let imported = json["snntorch"]["imported"]["lif1"]["beta"]["data"][0]
        .as_f64()
        .unwrap();
    assert_eq!(imported, f64::from(1.0 - 1e-4f32 / tau));
}

/// The recurrent fixture nests the LIF and its recurrent Affine as snnTorch exports RLeaky.
#[test]
fn recurrent_subgraph() {
    let (file, _) = load("recurrent");
    let NirNode::Graph(rlif) = &file.graph.nodes["rlif"] else {
        panic!("rlif is not a graph")
    };
    assert!(matches!(rlif.nodes["lif"], NirNode::Lif(_)));
    let NirNode::Affine(w) = &rlif.nodes["w_rec"] else {
        panic!("w_rec")
    };
    assert_eq!(w.weight.shape, [16, 16]);
    assert!(rlif.edges.contains(&("w_rec".into(), "lif".into())));
    assert!(rlif.edges.contains(&("lif".into(), "w_rec".into())));
}

/// The zoo holds every supported type but the nested graph, with float64 and float32 arrays,
/// Python-scalar and array metadata, and Flatten's scalar dimensions.
#[test]
fn zoo_covers_every_leaf_type() {
    let (file, _) = load("zoo");
    let mut types: Vec<&str> = file.graph.nodes.values().map(NirNode::type_name).collect();
    types.sort_unstable();
    let mut all: Vec<&str> = SUPPORTED_TYPES
        .iter()
        .copied()
        .filter(|t| *t != "NIRGraph")
        .collect();
    all.sort_unstable();
    assert_eq!(types, all);
    let NirNode::Flatten(f) = &file.graph.nodes["flatten"] else {
        panic!("flatten")
    };
    assert_eq!(
        (f.start_dim, f.end_dim, f.input_type.clone()),
        (0, -1, Some(Array::i64(vec![2], vec![2, 3])))
    );
    let meta = file.graph.nodes["affine"].metadata();
    assert_eq!(meta["note"], MetaValue::Text("float64 affine".into()));
    assert_eq!(meta["dt"], MetaValue::Array(Array::f64(vec![], vec![1e-4])));
    assert_eq!(
        file.graph.metadata["steps"],
        MetaValue::Array(Array::i64(vec![], vec![12]))
    );
}
