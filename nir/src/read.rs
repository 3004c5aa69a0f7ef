//! HDF5 → [`NirGraph`], following `nir.read` of the `nir` package 1.0.8.

use crate::array::{Array, Data};
use crate::error::NirError;
use crate::node::*;
use hdf5_pure::{DType as H5Type, Dataset, File, Group};
use std::collections::BTreeMap;

/// What one dataset holds.
enum Value {
    Array(Array),
    Strings(Vec<usize>, Vec<String>),
    /// An element type no parameter has (the HDF5 type's name).
    Other(String),
}

const EXPECTED_DTYPES: &str = "float32, float64, int32 or int64";

fn hdf5(object: &str) -> impl FnOnce(hdf5_pure::Error) -> NirError + '_ {
    move |source| NirError::Hdf5 {
        object: object.to_owned(),
        source,
    }
}

fn read_value(ds: &Dataset, object: &str) -> Result<Value, NirError> {
    let shape: Vec<usize> = ds
        .shape()
        .map_err(hdf5(object))?
        .into_iter()
        .map(|d| d as usize)
        .collect();
    let data = match ds.dtype().map_err(hdf5(object))? {
        H5Type::F32 => Data::F32(ds.read_f32().map_err(hdf5(object))?),
        H5Type::F64 => Data::F64(ds.read_f64().map_err(hdf5(object))?),
        H5Type::I32 => Data::I32(ds.read_i32().map_err(hdf5(object))?),
        H5Type::I64 => Data::I64(ds.read_i64().map_err(hdf5(object))?),
        H5Type::String | H5Type::VariableLengthString => {
            let strings = ds.read_string().map_err(hdf5(object))?;
            return Ok(Value::Strings(shape, strings));
        }
        other => return Ok(Value::Other(other.to_string())),
    };
    Ok(Value::Array(Array { shape, data }))
}

/// A scalar string dataset (`type`, `version`, string metadata).
fn read_text(group: &Group, name: &str, object: &str) -> Result<Option<String>, NirError> {
    if !group
        .datasets()
        .map_err(hdf5(object))?
        .iter()
        .any(|d| d == name)
    {
        return Ok(None);
    }
    let path = format!("{object}/{name}");
    match read_value(&group.dataset(name).map_err(hdf5(&path))?, &path)? {
        Value::Strings(shape, mut s) if shape.is_empty() && s.len() == 1 => Ok(s.pop()),
        _ => Err(NirError::Layout(format!("`{path}` is not a scalar string"))),
    }
}

/// Reads the file's `/version` and the graph in `/node`, and validates the graph.
pub(crate) fn read_file(file: &File) -> Result<(String, NirGraph), NirError> {
    let root = file.root();
    let version = read_text(&root, "version", "")?
        .ok_or_else(|| NirError::Layout("no `/version` string".to_owned()))?;
    if !root
        .groups()
        .map_err(hdf5("/"))?
        .iter()
        .any(|g| g == "node")
    {
        return Err(NirError::Layout("no `/node` group".to_owned()));
    }
    let node = root.group("node").map_err(hdf5("/node"))?;
    match read_text(&node, "type", "/node")?.as_deref() {
        Some("NIRGraph") => {}
        Some(other) => {
            return Err(NirError::Layout(format!(
                "`/node` has type `{other}`, expected `NIRGraph`"
            )));
        }
        None => return Err(NirError::Layout("`/node` has no `type`".to_owned())),
    }
    let graph = read_graph(&node, "/node", "")?;
    graph.validate()?;
    Ok((version, graph))
}

/// A node group's datasets (but `type`) and subgroups, taken one by one by the node's reader;
/// whatever is left over is an unknown parameter.
struct Fields<'a> {
    node: &'a str,
    type_name: &'static str,
    arrays: BTreeMap<String, Array>,
    groups: Vec<String>,
    expected: &'static [&'static str],
}

impl Fields<'_> {
    fn take_opt(&mut self, name: &'static str) -> Option<Array> {
        self.arrays.remove(name)
    }

    fn take(&mut self, name: &'static str) -> Result<Array, NirError> {
        self.take_opt(name)
            .ok_or_else(|| NirError::MissingParameter {
                node: self.node.to_owned(),
                type_name: self.type_name,
                parameter: name,
            })
    }

    /// A scalar integer (`Flatten`'s dimensions), `default` if absent.
    fn take_int(&mut self, name: &'static str, default: i64) -> Result<i64, NirError> {
        let Some(a) = self.take_opt(name) else {
            return Ok(default);
        };
        match a.to_i64().as_deref() {
            Some(&[v]) if a.shape.is_empty() => Ok(v),
            _ => Err(NirError::Dtype {
                node: self.node.to_owned(),
                parameter: name.to_owned(),
                found: format!("{} of shape {:?}", a.dtype(), a.shape),
                expected: "a scalar integer",
            }),
        }
    }

    /// Fails on any dataset or group the node's type does not define.
    fn finish(self) -> Result<(), NirError> {
        let leftover = self.arrays.into_keys().chain(self.groups).next();
        match leftover {
            None => Ok(()),
            Some(parameter) => Err(NirError::UnknownParameter {
                node: self.node.to_owned(),
                type_name: self.type_name,
                parameter,
                expected: self.expected.join(", "),
            }),
        }
    }
}

/// `like`'s shape and dtype filled with `value` (the `nir` package's defaults for an absent
/// `v_reset`, zeros, and `w_in`, ones).
fn filled_like(like: &Array, value: i32) -> Array {
    let n = like.len();
    let data = match like.data {
        Data::F32(_) => Data::F32(vec![value as f32; n]),
        Data::F64(_) => Data::F64(vec![f64::from(value); n]),
        Data::I32(_) => Data::I32(vec![value; n]),
        Data::I64(_) => Data::I64(vec![i64::from(value); n]),
    };
    Array {
        shape: like.shape.clone(),
        data,
    }
}

/// The parameters each type defines (its datasets besides `type`), as `nir.write` stores them.
fn expected_fields(type_name: &str) -> &'static [&'static str] {
    match type_name {
        "Input" | "Output" => &["shape"],
        "Affine" => &["weight", "bias"],
        "Linear" => &["weight"],
        "Scale" => &["scale"],
        "Flatten" => &["start_dim", "end_dim", "input_type"],
        "Threshold" => &["threshold"],
        "Delay" => &["delay"],
        "I" => &["r"],
        "IF" => &["r", "v_threshold", "v_reset"],
        "LI" => &["tau", "r", "v_leak"],
        "LIF" => &["tau", "r", "v_leak", "v_threshold", "v_reset"],
        "CubaLI" => &["tau_syn", "tau_mem", "r", "v_leak", "w_in"],
        "CubaLIF" => &[
            "tau_syn",
            "tau_mem",
            "r",
            "v_leak",
            "v_threshold",
            "v_reset",
            "w_in",
        ],
        _ => &["edges", "nodes"],
    }
}

fn read_node(group: &Group, object: &str, path: &str) -> Result<NirNode, NirError> {
    let type_string = read_text(group, "type", object)?
        .ok_or_else(|| NirError::Layout(format!("node `{path}` has no `type` (at `{object}`)")))?;
    let type_name = SUPPORTED_TYPES
        .iter()
        .copied()
        .find(|t| *t == type_string)
        .ok_or_else(|| NirError::UnsupportedType {
            node: path.to_owned(),
            type_name: type_string.clone(),
        })?;
    if type_name == "NIRGraph" {
        return Ok(NirNode::Graph(read_graph(
            group,
            object,
            &format!("{path}/"),
        )?));
    }
    let metadata = read_metadata(group, object, path)?;
    let mut fields = Fields {
        node: path,
        type_name,
        arrays: BTreeMap::new(),
        groups: group
            .groups()
            .map_err(hdf5(object))?
            .into_iter()
            .filter(|g| g != "metadata")
            .collect(),
        expected: expected_fields(type_name),
    };
    for name in group.datasets().map_err(hdf5(object))? {
        if name == "type" {
            continue;
        }
        let at = format!("{object}/{name}");
        match read_value(&group.dataset(&name).map_err(hdf5(&at))?, &at)? {
            Value::Array(a) => {
                fields.arrays.insert(name, a);
            }
            Value::Strings(..) => {
                return Err(NirError::Dtype {
                    node: path.to_owned(),
                    parameter: name,
                    found: "a string".to_owned(),
                    expected: "a numeric array",
                });
            }
            Value::Other(found) => {
                return Err(NirError::Dtype {
                    node: path.to_owned(),
                    parameter: name,
                    found: format!("of HDF5 type {found}"),
                    expected: EXPECTED_DTYPES,
                });
            }
        }
    }
    let f = &mut fields;
    let node = match type_name {
        "Input" => NirNode::Input(Input {
            shape: f.take("shape")?,
            metadata,
        }),
        "Output" => NirNode::Output(Output {
            shape: f.take("shape")?,
            metadata,
        }),
        "Affine" => NirNode::Affine(Affine {
            weight: f.take("weight")?,
            bias: f.take("bias")?,
            metadata,
        }),
        "Linear" => NirNode::Linear(Linear {
            weight: f.take("weight")?,
            metadata,
        }),
        "Scale" => NirNode::Scale(Scale {
            scale: f.take("scale")?,
            metadata,
        }),
        "Flatten" => NirNode::Flatten(Flatten {
            start_dim: f.take_int("start_dim", 1)?,
            end_dim: f.take_int("end_dim", -1)?,
            input_type: f.take_opt("input_type"),
            metadata,
        }),
        "Threshold" => NirNode::Threshold(Threshold {
            threshold: f.take("threshold")?,
            metadata,
        }),
        "Delay" => NirNode::Delay(Delay {
            delay: f.take("delay")?,
            metadata,
        }),
        "I" => NirNode::I(I {
            r: f.take("r")?,
            metadata,
        }),
        "IF" => {
            let v_threshold = f.take("v_threshold")?;
            NirNode::If(If {
                r: f.take("r")?,
                v_reset: f
                    .take_opt("v_reset")
                    .unwrap_or_else(|| filled_like(&v_threshold, 0)),
                v_threshold,
                metadata,
            })
        }
        "LI" => NirNode::Li(Li {
            tau: f.take("tau")?,
            r: f.take("r")?,
            v_leak: f.take("v_leak")?,
            metadata,
        }),
        "LIF" => {
            let v_threshold = f.take("v_threshold")?;
            NirNode::Lif(Lif {
                tau: f.take("tau")?,
                r: f.take("r")?,
                v_leak: f.take("v_leak")?,
                v_reset: f
                    .take_opt("v_reset")
                    .unwrap_or_else(|| filled_like(&v_threshold, 0)),
                v_threshold,
                metadata,
            })
        }
        "CubaLI" => {
            let v_leak = f.take("v_leak")?;
            NirNode::CubaLi(CubaLi {
                tau_syn: f.take("tau_syn")?,
                tau_mem: f.take("tau_mem")?,
                r: f.take("r")?,
                w_in: f
                    .take_opt("w_in")
                    .unwrap_or_else(|| filled_like(&v_leak, 1)),
                v_leak,
                metadata,
            })
        }
        "CubaLIF" => {
            let v_threshold = f.take("v_threshold")?;
            NirNode::CubaLif(CubaLif {
                tau_syn: f.take("tau_syn")?,
                tau_mem: f.take("tau_mem")?,
                r: f.take("r")?,
                v_leak: f.take("v_leak")?,
                v_reset: f
                    .take_opt("v_reset")
                    .unwrap_or_else(|| filled_like(&v_threshold, 0)),
                w_in: f
                    .take_opt("w_in")
                    .unwrap_or_else(|| filled_like(&v_threshold, 1)),
                v_threshold,
                metadata,
            })
        }
        _ => unreachable!("every supported type but NIRGraph is matched"),
    };
    fields.finish()?;
    Ok(node)
}

/// A `NIRGraph` group: `nodes/<name>`, `edges` (string pairs, or an empty numeric dataset when
/// the graph has no edge, as `nir.write` stores `[]`) and `metadata`.
fn read_graph(group: &Group, object: &str, prefix: &str) -> Result<NirGraph, NirError> {
    let path = if prefix.is_empty() {
        "/"
    } else {
        prefix.trim_end_matches('/')
    };
    let unknown = |parameter: String| NirError::UnknownParameter {
        node: path.to_owned(),
        type_name: "NIRGraph",
        parameter,
        expected: "edges, nodes".to_owned(),
    };
    let mut nodes = BTreeMap::new();
    let mut has_nodes = false;
    for name in group.groups().map_err(hdf5(object))? {
        match name.as_str() {
            "metadata" => {}
            "nodes" => {
                has_nodes = true;
                let at = format!("{object}/nodes");
                let nodes_group = group.group("nodes").map_err(hdf5(&at))?;
                for child in nodes_group.groups().map_err(hdf5(&at))? {
                    let child_at = format!("{at}/{child}");
                    let g = nodes_group.group(&child).map_err(hdf5(&child_at))?;
                    let node = read_node(&g, &child_at, &format!("{prefix}{child}"))?;
                    nodes.insert(child, node);
                }
            }
            _ => return Err(unknown(name)),
        }
    }
    let mut edges = None;
    for name in group.datasets().map_err(hdf5(object))? {
        match name.as_str() {
            "type" => {}
            "edges" => {
                let at = format!("{object}/edges");
                let value = read_value(&group.dataset("edges").map_err(hdf5(&at))?, &at)?;
                edges = Some(read_edges(value, path)?);
            }
            _ => return Err(unknown(name)),
        }
    }
    let missing = |parameter| NirError::MissingParameter {
        node: path.to_owned(),
        type_name: "NIRGraph",
        parameter,
    };
    if !has_nodes {
        return Err(missing("nodes"));
    }
    Ok(NirGraph {
        nodes,
        edges: edges.ok_or_else(|| missing("edges"))?,
        metadata: read_metadata(group, object, path)?,
    })
}

fn read_edges(value: Value, path: &str) -> Result<Vec<(String, String)>, NirError> {
    match value {
        Value::Strings(shape, names) if shape.len() == 2 && shape[1] == 2 => {
            let mut names = names.into_iter();
            Ok(std::iter::from_fn(|| Some((names.next()?, names.next()?))).collect())
        }
        Value::Array(a) if a.is_empty() => Ok(Vec::new()),
        Value::Strings(shape, _) => Err(NirError::Dtype {
            node: path.to_owned(),
            parameter: "edges".to_owned(),
            found: format!("strings of shape {shape:?}"),
            expected: "strings of shape [n, 2]",
        }),
        Value::Array(a) => Err(NirError::Dtype {
            node: path.to_owned(),
            parameter: "edges".to_owned(),
            found: format!("{} of shape {:?}", a.dtype(), a.shape),
            expected: "strings of shape [n, 2]",
        }),
        Value::Other(found) => Err(NirError::Dtype {
            node: path.to_owned(),
            parameter: "edges".to_owned(),
            found: format!("of HDF5 type {found}"),
            expected: "strings of shape [n, 2]",
        }),
    }
}

/// The `metadata` group of node (or graph) `node`, empty if there is none.
fn read_metadata(group: &Group, object: &str, node: &str) -> Result<Metadata, NirError> {
    if !group
        .groups()
        .map_err(hdf5(object))?
        .iter()
        .any(|g| g == "metadata")
    {
        return Ok(Metadata::new());
    }
    let at = format!("{object}/metadata");
    let metadata = group.group("metadata").map_err(hdf5(&at))?;
    read_map(&metadata, &at, node, "metadata")
}

/// Metadata group `object`, entry `key` (`metadata/...`) of node `node`.
fn read_map(group: &Group, object: &str, node: &str, key: &str) -> Result<Metadata, NirError> {
    let mut map = Metadata::new();
    for name in group.datasets().map_err(hdf5(object))? {
        let at = format!("{object}/{name}");
        let value = match read_value(&group.dataset(&name).map_err(hdf5(&at))?, &at)? {
            Value::Array(a) => MetaValue::Array(a),
            Value::Strings(shape, mut s) if shape.is_empty() && s.len() == 1 => {
                MetaValue::Text(s.pop().unwrap_or_default())
            }
            Value::Strings(shape, _) => {
                return Err(NirError::Dtype {
                    node: node.to_owned(),
                    parameter: format!("{key}/{name}"),
                    found: format!("strings of shape {shape:?}"),
                    expected: "a scalar string or a numeric array",
                });
            }
            Value::Other(found) => {
                return Err(NirError::Dtype {
                    node: node.to_owned(),
                    parameter: format!("{key}/{name}"),
                    found: format!("of HDF5 type {found}"),
                    expected: EXPECTED_DTYPES,
                });
            }
        };
        map.insert(name, value);
    }
    for name in group.groups().map_err(hdf5(object))? {
        let at = format!("{object}/{name}");
        let sub = read_map(
            &group.group(&name).map_err(hdf5(&at))?,
            &at,
            node,
            &format!("{key}/{name}"),
        )?;
        map.insert(name, MetaValue::Map(sub));
    }
    Ok(map)
}
