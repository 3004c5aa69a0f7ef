//! The committed fixtures (tests/fixtures/nir) imported onto the engine reproduce what snnTorch
//! (and for `cubalif` Norse) computed on them: every spike equal, class scores (the mean over
//! the steps of the Output) within `OUTPUT_TOLERANCE · max(1, |z|)`, on the dense executor and
//! on the event executor with both kinds of scheduler. The fixtures' smallest `|v − θ|`
//! (`margin` in NAME.json, at least 2.3e-4) is far above f32 rounding, so no spike may differ.
//! Exports read back as the same network; unsupported graphs are refused naming the node.

use serde_json::Value;
use spikelane_engine::{
    DenseExecutor, EventExecutor, Executor, Float, FrameEvents, InputId, InputKind, LifParams,
    Network, NetworkBuilder, PopulationId, ReadoutKind, ResetMode, ResetTiming, SchedulerKind,
    Source, Stimulus, Synapse,
};
use spikelane_nir::*;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Class scores agree within this, relative to `max(1, |z|)`.
const OUTPUT_TOLERANCE: f64 = 1e-5;

fn fixture(name: &str) -> (NirGraph, Value) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/nir");
    let graph = NirGraph::read(dir.join(format!("{name}.nir"))).unwrap();
    let json = std::fs::read_to_string(dir.join(format!("{name}.json"))).unwrap();
    (graph, serde_json::from_str(&json).unwrap())
}

fn f32s(v: &Value) -> Vec<f32> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap() as f32)
        .collect()
}

/// How one library's run of a fixture compares with the engine's.
#[derive(Debug, Default)]
struct Agreement {
    spikes_compared: usize,
    spike_mismatches: usize,
    max_output_error: f64,
}

/// Runs every sample of the fixture on `exec` and compares with `lib` (`snntorch`, `norse`).
fn compare(exec: &mut dyn Executor, imported: &Imported, record: &Value, lib: &str) -> Agreement {
    let (steps, batch) = (
        record["steps"].as_u64().unwrap() as usize,
        record["batch"].as_u64().unwrap() as usize,
    );
    let input = &record["input"];
    let want = &record[lib];
    let width = imported.network.input_width();
    let mut out = Agreement::default();
    for sample in 0..batch {
        let frames: Vec<f32> = (0..steps).flat_map(|t| f32s(&input[t][sample])).collect();
        let mut stimulus = Stimulus::new(steps as u32);
        stimulus
            .push_frames(InputId(0), width, &frames, FrameEvents::EveryStep)
            .unwrap();
        let run = exec.run(&stimulus).unwrap();
        for (p, (path, _)) in imported.populations.iter().enumerate() {
            let spikes = &want["spikes"][path];
            let n = imported.network.populations()[p].size;
            let mut fired = vec![vec![false; n]; steps];
            for s in &run.spikes[p] {
                fired[s.step as usize][s.neuron as usize] = true;
            }
            for (t, row) in fired.iter().enumerate() {
                for (i, &f) in row.iter().enumerate() {
                    let lib_spike = spikes[t][sample][i].as_i64().unwrap() == 1;
                    out.spikes_compared += 1;
                    out.spike_mismatches += usize::from(f != lib_spike);
                }
            }
        }
        for (k, &z) in run.logits.iter().enumerate() {
            let mean = (0..steps)
                .map(|t| want["output"][t][sample][k].as_f64().unwrap())
                .sum::<f64>()
                / steps as f64;
            let error = (f64::from(z) - mean).abs() / mean.abs().max(1.0);
            out.max_output_error = out.max_output_error.max(error);
        }
    }
    out
}

fn executors(net: &Network) -> Vec<(&'static str, Box<dyn Executor>)> {
    vec![
        ("dense", Box::new(DenseExecutor::new(net, Float).unwrap())),
        ("event", Box::new(EventExecutor::new(net, Float).unwrap())),
        (
            "event/calendar",
            Box::new(EventExecutor::with_scheduler(net, Float, SchedulerKind::Calendar).unwrap()),
        ),
    ]
}

fn check_fixture(name: &str, libs: &[&str]) {
    let (graph, record) = fixture(name);
    let imported = to_network(&graph).unwrap_or_else(|e| panic!("{name}: {e}"));
    // The parameters snnTorch's importer derived, bit for bit.
    for (p, (path, _)) in imported.populations.iter().enumerate() {
        let got = &imported.network.populations()[p];
        let want = &record["snntorch"]["imported"][path];
        assert_eq!(
            got.lif.beta,
            f32s(&want["beta"]["data"])[0],
            "{name} {path}: β"
        );
        assert_eq!(
            got.lif.threshold,
            f32s(&want["threshold"]["data"])[0],
            "{name} {path}: θ"
        );
        let alpha = want.get("alpha").map(|a| f32s(&a["data"])[0]);
        assert_eq!(got.synapse.map(|s| s.alpha), alpha, "{name} {path}: α");
        assert_eq!(
            (got.lif.reset, got.lif.timing),
            (ResetMode::Zero, ResetTiming::Immediate)
        );
    }
    for lib in libs {
        for (exec_name, mut exec) in executors(&imported.network) {
            let a = compare(exec.as_mut(), &imported, &record, lib);
            eprintln!(
                "{name} vs {lib} on {exec_name}: {} of {} spikes equal, class scores within {:.2e}",
                a.spikes_compared - a.spike_mismatches,
                a.spikes_compared,
                a.max_output_error
            );
            assert_eq!(a.spike_mismatches, 0, "{name} vs {lib} on {exec_name}");
            assert!(
                a.max_output_error <= OUTPUT_TOLERANCE,
                "{name} vs {lib} on {exec_name}: {a:?}"
            );
        }
    }
}

#[test]
fn paper_reproduces_snntorch() {
    check_fixture("paper", &["snntorch"]);
}

#[test]
fn two_hidden_reproduces_snntorch() {
    check_fixture("two_hidden", &["snntorch"]);
}

#[test]
fn recurrent_reproduces_snntorch() {
    check_fixture("recurrent", &["snntorch"]);
}

#[test]
fn cubalif_reproduces_snntorch_and_norse() {
    check_fixture("cubalif", &["snntorch", "norse"]);
}

#[test]
fn fixtures_map_as_documented() {
    let (graph, _) = fixture("paper");
    let net = to_network(&graph).unwrap().network;
    assert_eq!(net.inputs()[0].name, "input");
    assert_eq!(net.populations()[0].name, "lif1");
    assert_eq!(net.projections()[0].name, "fc1");
    assert_eq!(net.readout().name, "fc2");
    let (graph, _) = fixture("recurrent");
    let imported = to_network(&graph).unwrap();
    let net = &imported.network;
    let names: Vec<(&str, bool)> = net
        .projections()
        .iter()
        .map(|p| (p.name.as_str(), p.delayed))
        .collect();
    assert_eq!(names, [("fc1", false), ("rlif/w_rec", true)]);
    assert_eq!(imported.populations, [("rlif/lif".to_owned(), "LIF")]);
    let (graph, _) = fixture("cubalif");
    let imported = to_network(&graph).unwrap();
    assert!(
        imported.notes[0].starts_with("lif1 (CubaLIF): synapse α = 0.8"),
        "{:?}",
        imported.notes
    );
}

/// The same network up to names: parameters, weights and biases bit for bit.
fn assert_same_network(a: &Network, b: &Network) {
    let pops = |n: &Network| -> Vec<(usize, LifParams, Option<Synapse>)> {
        n.populations()
            .iter()
            .map(|p| (p.size, p.lif, p.synapse))
            .collect()
    };
    assert_eq!(pops(a), pops(b));
    /// Source, target, weight and bias bits, delayed.
    type Wiring = (Source, usize, Vec<u32>, Vec<u32>, bool);
    let projs = |n: &Network| -> Vec<Wiring> {
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect();
        let mut v: Vec<_> = n
            .projections()
            .iter()
            .map(|p| {
                (
                    p.source,
                    p.target.0,
                    bits(&p.weights),
                    bits(&p.bias),
                    p.delayed,
                )
            })
            .collect();
        v.sort_by_key(|p| (p.1, p.4));
        v
    };
    assert_eq!(projs(a), projs(b));
    let terms = |n: &Network| -> Vec<(PopulationId, ReadoutKind, Vec<f32>)> {
        n.readout()
            .terms()
            .map(|(s, k, w)| (s, k, w.to_vec()))
            .collect()
    };
    assert_eq!(terms(a), terms(b));
    assert_eq!(a.readout().bias, b.readout().bias);
}

#[test]
fn exports_read_back_as_the_same_network() {
    for name in ["paper", "two_hidden", "recurrent", "cubalif"] {
        let (graph, _) = fixture(name);
        let net = to_network(&graph).unwrap().network;
        let written = from_network(&net).unwrap_or_else(|e| panic!("{name}: {e}"));
        let bytes = NirFile::new(written).to_bytes().unwrap();
        let back = to_network(&NirFile::from_bytes(bytes).unwrap().graph).unwrap();
        assert_same_network(&net, &back.network);
    }
}

#[test]
fn beta_survives_the_round_trip_through_tau() {
    // τ = dt/(1 − β), r = τ/dt in float64; the import's 1 − dt/τ rounds back to β.
    let betas = (0..=2000)
        .map(|k| k as f32 / 2000.0 * 0.999_9)
        .chain([0.9, 0.95, 0.85, 0.5, 0.0, 0.999_999]);
    for beta in betas {
        let mut b = NetworkBuilder::new();
        let x = b.input("x", 1, InputKind::Real);
        let lif = LifParams::new(beta, 0.7).with_reset(ResetMode::Zero);
        let h = b.synaptic_population("h", 1, lif, beta);
        b.projection("w", Source::Input(x), h, vec![1.0], vec![0.0]);
        b.readout("r", h, ReadoutKind::SpikeRate, vec![1.0], vec![0.0]);
        let net = b.build().unwrap();
        let back = to_network(&from_network(&net).unwrap()).unwrap().network;
        let p = &back.populations()[0];
        assert_eq!((p.lif.beta, p.lif.threshold), (beta, 0.7), "β = {beta}");
        assert_eq!(p.synapse.unwrap().alpha, beta, "α = {beta}");
    }
}

fn shape(n: usize) -> Array {
    Array::i64(vec![1], vec![n as i64])
}

fn graph(nodes: Vec<(&str, NirNode)>, edges: &[(&str, &str)]) -> NirGraph {
    let nodes: BTreeMap<String, NirNode> =
        nodes.into_iter().map(|(k, v)| (k.to_owned(), v)).collect();
    NirGraph::new(
        nodes,
        edges.iter().map(|&(a, b)| (a.into(), b.into())).collect(),
    )
}

fn input(n: usize) -> NirNode {
    NirNode::Input(Input {
        shape: shape(n),
        metadata: Metadata::new(),
    })
}

fn output(n: usize) -> NirNode {
    NirNode::Output(Output {
        shape: shape(n),
        metadata: Metadata::new(),
    })
}

fn affine(rows: usize, cols: usize, w: f32, b: f32) -> NirNode {
    NirNode::Affine(Affine {
        weight: Array::f32(vec![rows, cols], vec![w; rows * cols]),
        bias: Array::f32(vec![rows], vec![b; rows]),
        metadata: Metadata::new(),
    })
}

/// snnTorch's export of `Leaky(beta, threshold)` for `n` neurons (float32).
fn leaky(n: usize, beta: f32, theta: f32) -> Lif {
    let tau = (DT as f32) / (1.0 - beta);
    Lif {
        tau: Array::f32(vec![n], vec![tau; n]),
        r: Array::f32(vec![n], vec![tau / DT as f32; n]),
        v_leak: Array::f32(vec![n], vec![0.0; n]),
        v_threshold: Array::f32(vec![n], vec![theta; n]),
        v_reset: Array::f32(vec![n], vec![0.0; n]),
        metadata: Metadata::new(),
    }
}

fn refused(g: &NirGraph) -> String {
    to_network(g).expect_err("refused").to_string()
}

#[test]
fn unsupported_graphs_are_refused_naming_node_type_and_reason() {
    let (zoo, _) = fixture("zoo");
    let msg = refused(&zoo);
    assert!(
        msg.contains("node `if` (IF)") && msg.contains("v_reset"),
        "{msg}"
    );
    let chain = |lif: NirNode| {
        graph(
            vec![
                ("in", input(2)),
                ("fc", affine(2, 2, 0.5, 0.0)),
                ("lif", lif),
                ("ro", affine(3, 2, 1.0, 0.0)),
                ("out", output(3)),
            ],
            &[("in", "fc"), ("fc", "lif"), ("lif", "ro"), ("ro", "out")],
        )
    };
    let mut lif = leaky(2, 0.9, 1.0);
    lif.tau = Array::f32(vec![2], vec![1e-3, 2e-3]);
    let msg = refused(&chain(NirNode::Lif(lif)));
    assert!(
        msg.contains("node `lif` (LIF)") && msg.contains("β differs across neurons"),
        "{msg}"
    );
    let mut lif = leaky(2, 0.9, 1.0);
    lif.v_leak = Array::f32(vec![2], vec![0.1; 2]);
    assert!(refused(&chain(NirNode::Lif(lif))).contains("`v_leak` must be 0"));
    let mut lif = leaky(2, 0.9, 1.0);
    lif.v_threshold = Array::f32(vec![2], vec![1.0, 2.0]);
    assert!(refused(&chain(NirNode::Lif(lif))).contains("v_threshold"));
    let delay = NirNode::Delay(Delay {
        delay: Array::f32(vec![2], vec![1.0; 2]),
        metadata: Metadata::new(),
    });
    let g = graph(
        vec![
            ("in", input(2)),
            ("d", delay),
            ("lif", NirNode::Lif(leaky(2, 0.9, 1.0))),
            ("out", output(2)),
        ],
        &[("in", "d"), ("d", "lif"), ("lif", "out")],
    );
    assert!(refused(&g).contains("node `d` (Delay)"));
    // An LI read by a LIF, a cycle through linear nodes, an Output reading the Input.
    let li = NirNode::Li(Li {
        tau: Array::f32(vec![2], vec![1e-3; 2]),
        r: Array::f32(vec![2], vec![10.0; 2]),
        v_leak: Array::f32(vec![2], vec![0.0; 2]),
        metadata: Metadata::new(),
    });
    let g = graph(
        vec![
            ("in", input(2)),
            ("li", li),
            ("fc", affine(2, 2, 1.0, 0.0)),
            ("lif", NirNode::Lif(leaky(2, 0.9, 1.0))),
            ("out", output(2)),
        ],
        &[("in", "li"), ("li", "fc"), ("fc", "lif"), ("lif", "out")],
    );
    let msg = refused(&g);
    assert!(
        msg.contains("node `li` (LI)") && msg.contains("only the Output may read it"),
        "{msg}"
    );
    let g = graph(
        vec![
            ("in", input(2)),
            ("a", affine(2, 2, 1.0, 0.0)),
            ("b", affine(2, 2, 1.0, 0.0)),
            ("lif", NirNode::Lif(leaky(2, 0.9, 1.0))),
            ("out", output(2)),
        ],
        &[
            ("in", "a"),
            ("a", "b"),
            ("b", "a"),
            ("b", "lif"),
            ("lif", "out"),
        ],
    );
    assert!(refused(&g).contains("cycle without a neuron"));
    let g = graph(
        vec![
            ("in", input(2)),
            ("a", affine(2, 2, 1.0, 0.0)),
            ("lif", NirNode::Lif(leaky(2, 0.9, 1.0))),
            ("out", output(2)),
        ],
        &[("in", "a"), ("a", "lif"), ("a", "out"), ("lif", "out")],
    );
    assert!(refused(&g).contains("reads the Input"));
    let g = graph(
        vec![
            ("in", input(2)),
            ("fc", affine(2, 5, 1.0, 0.0)),
            ("lif", NirNode::Lif(leaky(2, 0.9, 1.0))),
            ("out", output(2)),
        ],
        &[("in", "fc"), ("fc", "lif"), ("lif", "out")],
    );
    assert!(
        refused(&g).contains("node `fc` (Affine)") && refused(&g).contains("sizes"),
        "{}",
        refused(&g)
    );
}

#[test]
fn threshold_if_and_li_run_as_documented() {
    // in(1) -> Threshold(0.5) -> Affine(1) -> IF(θ 1.5, r 1) -> LI (τ = 2 dt, r = 2: β = 0.5,
    // scale r·dt/τ = 1) -> Output: x = 0.8, 0.2, 0.9, 0.9: threshold spikes 1, 0, 1, 1; the IF
    // integrates them (weight 1): 1, 1, 2 > 1.5 (spike, reset), 1; the LI reads the IF's
    // spikes: v = 0, 0, 1, 0.5; class score = mean v = 0.375.
    let g = graph(
        vec![
            ("in", input(1)),
            (
                "th",
                NirNode::Threshold(Threshold {
                    threshold: Array::f32(vec![1], vec![0.5]),
                    metadata: Metadata::new(),
                }),
            ),
            ("fc", affine(1, 1, 1.0, 0.0)),
            (
                "if",
                NirNode::If(If {
                    r: Array::f32(vec![1], vec![1.0]),
                    v_threshold: Array::f32(vec![1], vec![1.5]),
                    v_reset: Array::f32(vec![1], vec![0.0]),
                    metadata: Metadata::new(),
                }),
            ),
            (
                "li",
                NirNode::Li(Li {
                    tau: Array::f64(vec![1], vec![2.0 * DT]),
                    r: Array::f64(vec![1], vec![2.0]),
                    v_leak: Array::f64(vec![1], vec![0.0]),
                    metadata: Metadata::new(),
                }),
            ),
            ("out", output(1)),
        ],
        &[
            ("in", "th"),
            ("th", "fc"),
            ("fc", "if"),
            ("if", "li"),
            ("li", "out"),
        ],
    );
    let imported = to_network(&g).unwrap();
    let net = &imported.network;
    assert_eq!(net.readout().kind, ReadoutKind::MembraneMean);
    for (_, mut exec) in executors(net) {
        let mut s = Stimulus::new(4);
        s.push_frames(InputId(0), 1, &[0.8, 0.2, 0.9, 0.9], FrameEvents::EveryStep)
            .unwrap();
        let run = exec.run(&s).unwrap();
        let steps = |p: usize| run.spikes[p].iter().map(|s| s.step).collect::<Vec<_>>();
        assert_eq!(steps(0), [0, 2, 3]);
        assert_eq!(steps(1), [2]);
        assert!(run.spikes[2].is_empty());
        assert_eq!(run.logits, [0.375]);
    }
}

#[test]
fn an_output_fed_by_two_populations_reads_both() {
    // in(2) -> fc1 -> lif1 -> fc2 -> lif2; lif1 -> ro1 -> out; lif2 -> ro2 -> out; and a
    // recurrent edge lif2 -> back -> lif1 (lif2 runs after lif1: one step late).
    let lif = |n| NirNode::Lif(leaky(n, 0.9, 1.0));
    let g = graph(
        vec![
            ("in", input(2)),
            ("fc1", affine(3, 2, 0.5, 0.1)),
            ("lif1", lif(3)),
            ("fc2", affine(2, 3, 0.7, 0.0)),
            ("lif2", lif(2)),
            ("back", affine(3, 2, -0.2, 0.05)),
            ("ro1", affine(3, 3, 1.0, 0.25)),
            ("ro2", affine(3, 2, 2.0, 0.5)),
            ("out", output(3)),
        ],
        &[
            ("in", "fc1"),
            ("fc1", "lif1"),
            ("lif1", "fc2"),
            ("fc2", "lif2"),
            ("lif2", "back"),
            ("back", "lif1"),
            ("lif1", "ro1"),
            ("lif2", "ro2"),
            ("ro1", "out"),
            ("ro2", "out"),
        ],
    );
    let net = to_network(&g).unwrap().network;
    let wiring: Vec<(&str, bool, Vec<f32>)> = net
        .projections()
        .iter()
        .map(|p| (p.name.as_str(), p.delayed, p.bias.clone()))
        .collect();
    assert_eq!(
        wiring,
        [
            ("fc1", false, vec![0.1; 3]),
            ("back", true, vec![0.05; 3]),
            ("fc2", false, vec![0.0; 2])
        ]
    );
    let ro = net.readout();
    assert_eq!(ro.name, "ro1+ro2");
    let terms: Vec<(usize, ReadoutKind, Vec<f32>)> =
        ro.terms().map(|(s, k, w)| (s.0, k, w.to_vec())).collect();
    assert_eq!(
        terms,
        [
            (0, ReadoutKind::SpikeRate, vec![1.0; 9]),
            (1, ReadoutKind::SpikeRate, vec![2.0; 6])
        ]
    );
    assert_eq!(ro.bias, [0.75; 3]);
    // The recurrent block runs step-major in the event executor: the same spikes as dense.
    let mut s = Stimulus::new(10);
    s.push_frames(InputId(0), 2, &[1.5; 20], FrameEvents::EveryStep)
        .unwrap();
    let runs: Vec<_> = executors(&net)
        .into_iter()
        .map(|(_, mut e)| e.run(&s).unwrap().clone())
        .collect();
    assert!(runs[0].spikes.iter().all(|p| !p.is_empty()));
    for r in &runs[1..] {
        assert_eq!(r.spikes, runs[0].spikes);
        assert_eq!(r.logits, runs[0].logits);
    }
}

#[test]
fn delays_the_engine_cannot_run_are_refused() {
    let lif = |n| NirNode::Lif(leaky(n, 0.9, 1.0));
    let w = || affine(2, 2, 1.0, 0.0);
    // `m` runs before `q` (reached first, `q` feeds back into it): the edge q -> m is late,
    // and m feeds the Output.
    let g = graph(
        vec![
            ("in", input(2)),
            ("p", lif(2)),
            ("m", w()),
            ("q", lif(2)),
            ("out", output(2)),
        ],
        &[
            ("in", "p"),
            ("p", "m"),
            ("m", "out"),
            ("p", "q"),
            ("q", "m"),
            ("m", "q"),
        ],
    );
    let msg = refused(&g);
    assert!(
        msg.contains("node `out` (Output)") && msg.contains("delayed) edge into the Output"),
        "{msg}"
    );
    // m -> q is late and m mixes the Input in: a late edge from the Input.
    let g = graph(
        vec![
            ("in", input(2)),
            ("q", lif(2)),
            ("m", w()),
            ("out", output(2)),
        ],
        &[
            ("in", "q"),
            ("in", "m"),
            ("q", "m"),
            ("m", "q"),
            ("q", "out"),
        ],
    );
    let msg = refused(&g);
    assert!(
        msg.contains("node `q` (LIF)") && msg.contains("from the Input"),
        "{msg}"
    );
    // q runs first, then m (reached before p), then p: p -> m and m -> q are both late, so
    // p reaches q through two delays.
    let g = graph(
        vec![
            ("in", input(2)),
            ("q", lif(2)),
            ("m", w()),
            ("p", lif(2)),
            ("out", output(2)),
        ],
        &[
            ("in", "q"),
            ("q", "m"),
            ("q", "p"),
            ("p", "m"),
            ("m", "q"),
            ("q", "out"),
        ],
    );
    let msg = refused(&g);
    assert!(
        msg.contains("two recurrent (delayed) edges on one path"),
        "{msg}"
    );
}
