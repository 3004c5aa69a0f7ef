//! NIR graphs to and from `spikelane-engine` networks, in the discrete time snnTorch runs them
//! (`docs/nir.md`): [`to_network`] and [`from_network`].
//!
//! # Import ([`to_network`])
//!
//! Nested graphs are flattened (their `Input` and `Output` become identities; a node is named
//! by its path, `rlif/lif`). Nodes run in nirtorch's order: from the `Input`, a node runs once
//! every input it does not itself feed (through a cycle) has run; among those ready, the one
//! reached first by a breadth-first walk from the `Input` along the edges in file order. An
//! edge whose source runs after its destination (or a self-loop) carries the source's output
//! of the previous step, zero at step 0, and becomes one step of delay.
//!
//! Every spiking or integrating node becomes an engine population; the `Affine`, `Linear`,
//! `Scale`, `Flatten` and identity nodes between two of them compose (in f64, rounded once to
//! f32) into one projection per source and delay; what reaches the `Output` becomes the
//! readout, whose class scores are the mean over the steps of the `Output` (for a linear path
//! that is `W · rate + b`). With `dt` = [`DT`] and every derived number computed in the file's
//! dtype, as snnTorch's importer does:
//!
//! | node | population |
//! |---|---|
//! | `LIF` | `β = 1 − dt/τ`, `θ = v_threshold / (r·dt/τ)` unless `r·dt/τ ≈ 1`, immediate reset to zero |
//! | `CubaLIF` | a synapse `α = 1 − dt/τ_syn`, `β = 1 − dt/τ_mem`, `θ = v_threshold / (w_in·dt/τ_syn)` unless ≈ 1; needs `r ≈ τ_mem/dt` |
//! | `IF` | `β = 1` (`v_t = u_{t−1} + r I_t`, Norse's `IAFCell` with `r`), `θ = v_threshold / r` unless `r ≈ 1`, reset to zero |
//! | `Threshold` | `β = 0`, no reset: `s_t = H(I_t − θ)` |
//! | `LI`, `I`, `CubaLI` | never spike (`θ` = `f32::MAX`); input scale `r·dt/τ` (`I`: `r`; `CubaLI`: `w_in·dt/τ_syn · r·dt/τ_mem`) folded into their projections; read by the `Output` only, as the mean membrane |
//!
//! (`≈` is numpy's `allclose`.) Refused, naming the node, its type and what is missing: `v_leak ≠
//! 0`, `v_reset ≠ 0`, per-neuron `τ` (one β per population), per-neuron thresholds, `β` outside
//! `[0, 1]` (`τ < dt`), input scales `≤ 0`, `Delay`, weights of more than two dimensions,
//! sizes that disagree, cycles without a neuron, two delays on one path, delayed edges from
//! the `Input` or into the `Output`, an `Output` reading the `Input` without a neuron, and an
//! integrator (`LI`, `I`, `CubaLI`) feeding anything but the `Output`.
//!
//! # Export ([`from_network`])
//!
//! The inverse for networks the import gives back exactly: one real-valued input group, LIF
//! populations with reset to zero (as `LIF`, or `CubaLIF` with a synapse: `τ = dt/(1 − β)`,
//! `r = τ/dt`, `τ_syn = dt/(1 − α)`, `w_in = τ_syn/dt`, all float64; `v_threshold = θ`,
//! `v_leak = v_reset = 0`, float32), one `Affine` per projection, a population with a
//! recurrent projection onto itself as a nested graph `{input → lif ↔ w_rec, lif → output}`
//! (snnTorch's `RLeaky` export, which nirtorch runs with the engine's delay), and the readout's
//! spike-rate terms as `Affine`s into the `Output` (the first with the bias).

use crate::array::{Array, Data};
use crate::error::NirError;
use crate::node::{Affine, CubaLif, Input, Lif, Metadata, NirGraph, NirNode, Output};
use spikelane_engine::{
    InputKind, LifParams, Network, NetworkBuilder, PopulationId, ReadoutKind, ResetMode,
    ResetTiming, Source,
};
use std::collections::{BTreeMap, VecDeque};

/// The time step snnTorch's importer and exporter fix, and the one the mapping uses.
pub const DT: f64 = 1e-4;

/// An imported graph: the network, and per population the node it came from.
#[derive(Clone, Debug, PartialEq)]
pub struct Imported {
    pub network: Network,
    /// Per engine population (by index): the node's path and NIR type.
    pub populations: Vec<(String, &'static str)>,
    /// One line per population on how it was mapped (β, θ, scales), for reports.
    pub notes: Vec<String>,
}

/// What a flattened node is.
#[derive(Clone, Copy)]
enum Kind<'a> {
    /// The top-level `Input`.
    Input,
    /// The top-level `Output`.
    Output,
    /// A nested graph's `Input` or `Output`, or a `Flatten`.
    Identity,
    Node(&'a NirNode),
}

struct FlatNode<'a> {
    path: String,
    type_name: &'static str,
    kind: Kind<'a>,
    node: &'a NirNode,
}

/// The graph with nested graphs inlined.
struct Flat<'a> {
    nodes: Vec<FlatNode<'a>>,
    edges: Vec<(usize, usize)>,
}

fn unsupported(node: &str, type_name: &'static str, problem: impl Into<String>) -> NirError {
    NirError::Unsupported {
        node: node.to_owned(),
        type_name,
        problem: problem.into(),
    }
}

impl<'a> Flat<'a> {
    /// Inlines `graph` (at `prefix`); returns the ids of its `Input` and `Output`.
    fn add(
        &mut self,
        graph: &'a NirGraph,
        prefix: &str,
        top: bool,
    ) -> Result<(usize, usize), NirError> {
        let name = if prefix.is_empty() {
            "/"
        } else {
            prefix.trim_end_matches('/')
        };
        let mut ends: BTreeMap<&str, (usize, usize)> = BTreeMap::new();
        let (mut inputs, mut outputs) = (Vec::new(), Vec::new());
        for (key, node) in &graph.nodes {
            let path = format!("{prefix}{key}");
            let ids = match node {
                NirNode::Graph(g) => self.add(g, &format!("{path}/"), false)?,
                _ => {
                    let kind = match node {
                        NirNode::Input(_) if top => Kind::Input,
                        NirNode::Output(_) if top => Kind::Output,
                        NirNode::Input(_) | NirNode::Output(_) | NirNode::Flatten(_) => {
                            Kind::Identity
                        }
                        _ => Kind::Node(node),
                    };
                    self.nodes.push(FlatNode {
                        path,
                        type_name: node.type_name(),
                        kind,
                        node,
                    });
                    let id = self.nodes.len() - 1;
                    (id, id)
                }
            };
            match node {
                NirNode::Input(_) => inputs.push(ids.0),
                NirNode::Output(_) => outputs.push(ids.1),
                _ => {}
            }
            ends.insert(key, ids);
        }
        let ([input], [output]) = (&inputs[..], &outputs[..]) else {
            return Err(unsupported(
                name,
                "NIRGraph",
                format!(
                    "a graph needs exactly one Input and one Output, this one has {} and {}",
                    inputs.len(),
                    outputs.len()
                ),
            ));
        };
        for (src, dst) in &graph.edges {
            self.edges
                .push((ends[src.as_str()].1, ends[dst.as_str()].0));
        }
        Ok((*input, *output))
    }
}

/// An affine function of the populations' spikes (and the input) at delays 0 and 1:
/// `Σ_(source, delay) M x_source,t−delay + bias[0] + bias[1]·[t ≥ 1]`.
#[derive(Clone)]
struct Expr {
    size: usize,
    /// `(source, delay)` → row-major `[size][source size]`, and the linear nodes it went through.
    terms: BTreeMap<(Src, usize), (Vec<f64>, Vec<String>)>,
    bias: [Vec<f64>; 2],
}

/// Where a term comes from: the input, or a population (by flat node id).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Src {
    Input,
    Node(usize),
}

impl Expr {
    fn source(src: Src, size: usize) -> Self {
        let mut identity = vec![0.0; size * size];
        for i in 0..size {
            identity[i * size + i] = 1.0;
        }
        Self {
            size,
            terms: BTreeMap::from([((src, 0), (identity, Vec::new()))]),
            bias: [vec![0.0; size], vec![0.0; size]],
        }
    }

    fn zero(size: usize) -> Self {
        Self {
            size,
            terms: BTreeMap::new(),
            bias: [vec![0.0; size], vec![0.0; size]],
        }
    }

    fn add(&mut self, other: Expr) {
        for (key, (m, via)) in other.terms {
            match self.terms.get_mut(&key) {
                Some((sum, names)) => {
                    for (a, b) in sum.iter_mut().zip(&m) {
                        *a += b;
                    }
                    for v in via {
                        if !names.contains(&v) {
                            names.push(v);
                        }
                    }
                }
                None => {
                    self.terms.insert(key, (m, via));
                }
            }
        }
        for (a, b) in self.bias.iter_mut().zip(other.bias) {
            for (x, y) in a.iter_mut().zip(b) {
                *x += y;
            }
        }
    }

    /// One step later (an edge that carries the previous step's value); `None` past delay 1.
    fn delayed(self) -> Option<Self> {
        if self.terms.keys().any(|&(_, d)| d > 0) || self.bias[1].iter().any(|&b| b != 0.0) {
            return None;
        }
        let [now, _] = self.bias;
        Some(Self {
            size: self.size,
            terms: self
                .terms
                .into_iter()
                .map(|((src, d), v)| ((src, d + 1), v))
                .collect(),
            bias: [vec![0.0; now.len()], now],
        })
    }

    /// `W · self` for `W` row-major `[rows][self.size]`, through the node `name`.
    fn map(self, w: &[f64], rows: usize, name: &str) -> Self {
        let n = self.size;
        let apply = |m: &[f64], cols: usize| {
            let mut out = vec![0.0; rows * cols];
            for r in 0..rows {
                for k in 0..n {
                    let wk = w[r * n + k];
                    if wk != 0.0 {
                        for c in 0..cols {
                            out[r * cols + c] += wk * m[k * cols + c];
                        }
                    }
                }
            }
            out
        };
        Self {
            size: rows,
            terms: self
                .terms
                .into_iter()
                .map(|(key, (m, mut via))| {
                    let cols = m.len() / n.max(1);
                    via.push(name.to_owned());
                    (key, (apply(&m, cols), via))
                })
                .collect(),
            bias: self.bias.map(|b| apply(&b, 1)),
        }
    }

    /// Row `i` scaled by `s_i` (matrices and biases).
    fn scale_rows(&mut self, s: &[f64]) {
        for (m, _) in self.terms.values_mut() {
            let cols = m.len() / self.size.max(1);
            for (row, &k) in m.chunks_mut(cols.max(1)).zip(s) {
                row.iter_mut().for_each(|x| *x *= k);
            }
        }
        for b in &mut self.bias {
            b.iter_mut().zip(s).for_each(|(x, &k)| *x *= k);
        }
    }
}

/// A parameter array's values in its dtype, for snnTorch's arithmetic (numpy's type
/// promotion: float32 with float32 stays float32, anything with float64 or an integer array
/// is float64).
#[derive(Clone, Debug)]
enum Num {
    F32(Vec<f32>),
    F64(Vec<f64>),
}

impl Num {
    fn of(a: &Array) -> Self {
        match &a.data {
            Data::F32(v) => Num::F32(v.clone()),
            _ => Num::F64(a.to_f64()),
        }
    }

    fn f64s(&self) -> Vec<f64> {
        match self {
            Num::F32(v) => v.iter().map(|&x| f64::from(x)).collect(),
            Num::F64(v) => v.clone(),
        }
    }

    /// Element-wise `f(a, b)` in the promoted dtype (a scalar broadcasts).
    fn zip(&self, other: &Num, f32op: fn(f32, f32) -> f32, f64op: fn(f64, f64) -> f64) -> Num {
        let pick = |n: usize, i: usize| if n == 1 { 0 } else { i };
        match (self, other) {
            (Num::F32(a), Num::F32(b)) => {
                let n = a.len().max(b.len());
                Num::F32(
                    (0..n)
                        .map(|i| f32op(a[pick(a.len(), i)], b[pick(b.len(), i)]))
                        .collect(),
                )
            }
            _ => {
                let (a, b) = (self.f64s(), other.f64s());
                let n = a.len().max(b.len());
                Num::F64(
                    (0..n)
                        .map(|i| f64op(a[pick(a.len(), i)], b[pick(b.len(), i)]))
                        .collect(),
                )
            }
        }
    }

    /// The scalar `x` as a weak Python float: in this array's dtype.
    fn scalar(&self, x: f64) -> Num {
        match self {
            Num::F32(_) => Num::F32(vec![x as f32]),
            Num::F64(_) => Num::F64(vec![x]),
        }
    }

    /// Values as the engine's f32 (f64 rounded to nearest, as torch's cast).
    fn f32s(&self) -> Vec<f32> {
        match self {
            Num::F32(v) => v.clone(),
            Num::F64(v) => v.iter().map(|&x| x as f32).collect(),
        }
    }

    /// `1 − dt / τ`.
    fn decay(tau: &Num) -> Num {
        let dt_over = tau.scalar(DT).zip(tau, |a, b| a / b, |a, b| a / b);
        tau.scalar(1.0).zip(&dt_over, |a, b| a - b, |a, b| a - b)
    }
}

/// numpy's `allclose(a, b)` (`|a − b| ≤ 1e-8 + 1e-5 |b|` for every element).
fn allclose(a: &[f64], b: f64) -> bool {
    a.iter().all(|&x| (x - b).abs() <= 1e-8 + 1e-5 * b.abs())
}

/// `v` if all its elements are equal.
fn uniform(v: &[f32]) -> Option<f32> {
    let first = *v.first()?;
    v.iter()
        .all(|&x| x.to_bits() == first.to_bits())
        .then_some(first)
}

/// How a neuron node runs.
struct NeuronMap {
    lif: LifParams,
    alpha: Option<f32>,
    /// Per-neuron input scale folded into the incoming projections (integrators only).
    fold: Option<Vec<f64>>,
    /// Whether it spikes (else it is read as a mean membrane).
    spiking: bool,
    note: String,
}

fn neuron(path: &str, node: &NirNode) -> Result<NeuronMap, NirError> {
    let t = node.type_name();
    let fail = |problem: String| unsupported(path, t, problem);
    let zero = |name: &str, a: &Array, why: &str| {
        if allclose(&a.to_f64(), 0.0) {
            Ok(())
        } else {
            Err(fail(format!(
                "`{name}` must be 0 ({why}); it is {:?}",
                a.to_f64()
            )))
        }
    };
    let one_beta =
        |what: &str, v: Num| -> Result<f32, NirError> {
            let v = v.f32s();
            let b = uniform(&v).ok_or_else(|| {
            let (lo, hi) = v.iter().fold((f32::MAX, f32::MIN), |(l, h), &x| (l.min(x), h.max(x)));
            fail(format!(
                "{what} differs across neurons ({lo} to {hi}): spikelane runs one per population"
            ))
        })?;
            if !(0.0..=1.0).contains(&b) {
                return Err(fail(format!(
                    "{what} = 1 − dt/τ = {b} is outside [0, 1] (τ < dt = {DT})"
                )));
            }
            Ok(b)
        };
    // θ' = v_threshold / w unless w ≈ 1 (snnTorch's "hack_w_scale"), one value for all.
    let threshold = |v_thr: &Array, w: &Num, what: &str| -> Result<(f32, String), NirError> {
        let thr = Num::of(v_thr);
        let wf = w.f64s();
        let (theta, how) = if allclose(&wf, 1.0) {
            (thr, format!("{what} ≈ 1"))
        } else {
            if wf.iter().any(|&x| x <= 0.0) {
                return Err(fail(format!(
                    "the input scale {what} must be > 0, it is {wf:?}"
                )));
            }
            (
                thr.zip(w, |a, b| a / b, |a, b| a / b),
                format!("divided by {what} = {}", wf[0]),
            )
        };
        let theta = uniform(&theta.f32s()).ok_or_else(|| {
            fail(format!("v_threshold (after {how}) differs across neurons: spikelane runs one θ per population"))
        })?;
        if !(theta.is_finite() && theta > 0.0) {
            return Err(fail(format!(
                "the threshold {theta} must be finite and > 0"
            )));
        }
        Ok((theta, how))
    };
    let reset_zero = |a: &Array| {
        zero(
            "v_reset",
            a,
            "snnTorch ignores v_reset and resets to 0; spikelane refuses rather than guess",
        )
    };
    let leak_zero = |a: &Array| zero("v_leak", a, "snnTorch's importer asserts it");
    let spiking = |beta: f32, theta: f32| {
        LifParams::new(beta, theta)
            .with_reset(ResetMode::Zero)
            .with_timing(ResetTiming::Immediate)
    };
    let silent = |beta: f32| {
        LifParams::new(beta, f32::MAX)
            .with_reset(ResetMode::None)
            .with_timing(ResetTiming::Immediate)
    };
    let ratio = |a: &Num, b: &Num| a.zip(b, |a, b| a / b, |a, b| a / b);
    let product = |a: &Num, b: &Num| a.zip(b, |a, b| a * b, |a, b| a * b);
    Ok(match node {
        NirNode::Lif(n) => {
            leak_zero(&n.v_leak)?;
            reset_zero(&n.v_reset)?;
            let tau = Num::of(&n.tau);
            let beta = one_beta("β", Num::decay(&tau))?;
            let r = Num::of(&n.r);
            let w = ratio(&product(&r, &r.scalar(DT)), &tau);
            let wf = w.f64s();
            if !allclose(&wf, 1.0) && wf.iter().any(|&x| x.to_bits() != wf[0].to_bits()) {
                return Err(fail("the input scale r·dt/τ differs across neurons".into()));
            }
            let w = w.scalar(wf[0]);
            let (theta, how) = threshold(&n.v_threshold, &w, "r·dt/τ")?;
            NeuronMap {
                lif: spiking(beta, theta),
                alpha: None,
                fold: None,
                spiking: true,
                note: format!(
                    "β = {beta}, θ = {theta} (v_threshold, {how}), immediate reset to zero"
                ),
            }
        }
        NirNode::CubaLif(n) => {
            leak_zero(&n.v_leak)?;
            reset_zero(&n.v_reset)?;
            let (tau_syn, tau_mem) = (Num::of(&n.tau_syn), Num::of(&n.tau_mem));
            let alpha = one_beta("α", Num::decay(&tau_syn))?;
            let beta = one_beta("β", Num::decay(&tau_mem))?;
            let r_want = ratio(&tau_mem, &tau_mem.scalar(DT)).f64s();
            if n.r
                .to_f64()
                .iter()
                .zip(&r_want)
                .any(|(&r, &w)| (r - w).abs() > 1e-8 + 1e-5 * w.abs())
            {
                return Err(fail(format!(
                    "r must be τ_mem/dt (the membrane's input scale r·dt/τ_mem = 1, as snnTorch asserts); it is {:?}",
                    n.r.to_f64()
                )));
            }
            let w_in = Num::of(&n.w_in);
            let w = product(&w_in, &ratio(&tau_syn.scalar(DT), &tau_syn));
            let (theta, how) = threshold(&n.v_threshold, &w, "w_in·dt/τ_syn")?;
            NeuronMap {
                lif: spiking(beta, theta),
                alpha: Some(alpha),
                fold: None,
                spiking: true,
                note: format!(
                    "synapse α = {alpha}, β = {beta}, θ = {theta} (v_threshold, {how}), immediate reset to zero"
                ),
            }
        }
        NirNode::If(n) => {
            reset_zero(&n.v_reset)?;
            let r = Num::of(&n.r);
            let rf = r.f64s();
            if !allclose(&rf, 1.0) && rf.iter().any(|&x| x.to_bits() != rf[0].to_bits()) {
                return Err(fail("r differs across neurons".into()));
            }
            let (theta, how) = threshold(&n.v_threshold, &r.scalar(rf[0]), "r")?;
            NeuronMap {
                lif: spiking(1.0, theta),
                alpha: None,
                fold: None,
                spiking: true,
                note: format!(
                    "β = 1 (v = u + r I), θ = {theta} (v_threshold, {how}), immediate reset to zero"
                ),
            }
        }
        NirNode::Threshold(n) => {
            let v = Num::of(&n.threshold).f32s();
            let theta = uniform(&v).ok_or_else(|| {
                fail("threshold differs across neurons: spikelane runs one θ per population".into())
            })?;
            if !(theta.is_finite() && theta > 0.0) {
                return Err(fail(format!(
                    "the threshold {theta} must be finite and > 0"
                )));
            }
            NeuronMap {
                lif: LifParams::new(0.0, theta)
                    .with_reset(ResetMode::None)
                    .with_timing(ResetTiming::Immediate),
                alpha: None,
                fold: None,
                spiking: true,
                note: format!("β = 0, no reset: s = H(I − {theta})"),
            }
        }
        NirNode::Li(n) => {
            leak_zero(&n.v_leak)?;
            let tau = Num::of(&n.tau);
            let beta = one_beta("β", Num::decay(&tau))?;
            let r = Num::of(&n.r);
            let w = ratio(&product(&r, &r.scalar(DT)), &tau).f64s();
            NeuronMap {
                lif: silent(beta),
                alpha: None,
                note: format!(
                    "β = {beta}, input scaled by r·dt/τ = {}, no spikes (read as its mean membrane)",
                    w[0]
                ),
                fold: Some(w),
                spiking: false,
            }
        }
        NirNode::I(n) => NeuronMap {
            lif: silent(1.0),
            alpha: None,
            note: "β = 1, input scaled by r, no spikes (read as its mean membrane)".into(),
            fold: Some(n.r.to_f64()),
            spiking: false,
        },
        NirNode::CubaLi(n) => {
            leak_zero(&n.v_leak)?;
            let (tau_syn, tau_mem) = (Num::of(&n.tau_syn), Num::of(&n.tau_mem));
            let alpha = one_beta("α", Num::decay(&tau_syn))?;
            let beta = one_beta("β", Num::decay(&tau_mem))?;
            let w_syn = product(&Num::of(&n.w_in), &ratio(&tau_syn.scalar(DT), &tau_syn));
            let r = Num::of(&n.r);
            let w_mem = ratio(&product(&r, &r.scalar(DT)), &tau_mem);
            let w = product(&w_syn, &w_mem).f64s();
            NeuronMap {
                lif: silent(beta),
                alpha: Some(alpha),
                note: format!(
                    "synapse α = {alpha}, β = {beta}, input scaled by w_in·dt/τ_syn · r·dt/τ_mem = {}, no spikes (read as its mean membrane)",
                    w[0]
                ),
                fold: Some(w),
                spiking: false,
            }
        }
        _ => unreachable!("only neuron nodes are mapped here"),
    })
}

/// Whether a node type becomes a population.
fn is_neuron(node: &NirNode) -> bool {
    matches!(
        node,
        NirNode::Lif(_)
            | NirNode::CubaLif(_)
            | NirNode::If(_)
            | NirNode::Threshold(_)
            | NirNode::Li(_)
            | NirNode::I(_)
            | NirNode::CubaLi(_)
    )
}

/// The population size of a neuron node (the length of its parameters).
fn neuron_size(node: &NirNode) -> usize {
    node.arrays().first().map_or(0, |(_, a)| a.len())
}

/// Maps `graph` onto an engine network (see the module docs), or says which node cannot run
/// and why.
pub fn to_network(graph: &NirGraph) -> Result<Imported, NirError> {
    let mut flat = Flat {
        nodes: Vec::new(),
        edges: Vec::new(),
    };
    let (input, output) = flat.add(graph, "", true)?;
    let n = flat.nodes.len();
    let ins: Vec<Vec<usize>> = (0..n)
        .map(|d| {
            flat.edges
                .iter()
                .filter(|e| e.1 == d)
                .map(|e| e.0)
                .collect()
        })
        .collect();
    let outs: Vec<Vec<usize>> = (0..n)
        .map(|s| {
            flat.edges
                .iter()
                .filter(|e| e.0 == s)
                .map(|e| e.1)
                .collect()
        })
        .collect();
    // Breadth-first rank from the Input, successors in edge order.
    let mut rank = vec![usize::MAX; n];
    let mut queue = VecDeque::from([input]);
    rank[input] = 0;
    let mut next = 1;
    while let Some(a) = queue.pop_front() {
        for &b in &outs[a] {
            if rank[b] == usize::MAX {
                rank[b] = next;
                next += 1;
                queue.push_back(b);
            }
        }
    }
    if let Some(lost) = (0..n).find(|&i| rank[i] == usize::MAX) {
        let node = &flat.nodes[lost];
        return Err(unsupported(
            &node.path,
            node.type_name,
            "not reachable from the Input",
        ));
    }
    let reach: Vec<Vec<bool>> = (0..n)
        .map(|a| {
            let mut seen = vec![false; n];
            let mut stack = outs[a].clone();
            while let Some(b) = stack.pop() {
                if !seen[b] {
                    seen[b] = true;
                    stack.extend(&outs[b]);
                }
            }
            seen
        })
        .collect();
    // nirtorch's order: ready when every input not fed back (through a cycle) has run.
    let mut pos = vec![usize::MAX; n];
    for step in 0..n {
        let ready = (0..n)
            .filter(|&d| pos[d] == usize::MAX)
            .filter(|&d| ins[d].iter().all(|&s| pos[s] != usize::MAX || reach[d][s]))
            .min_by_key(|&d| rank[d])
            .expect("a node reachable from the Input is always ready once its cycle is reached");
        pos[ready] = step;
    }
    let delayed = |s: usize, d: usize| pos[s] >= pos[d];

    // Output sizes, and the affine expressions every node computes.
    let mut ctx = Ctx {
        flat: &flat,
        ins: &ins,
        delayed: &delayed,
        exprs: vec![None; n],
        busy: vec![false; n],
    };
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by_key(|&i| pos[i]);
    let neurons: Vec<usize> = order
        .iter()
        .copied()
        .filter(|&i| matches!(flat.nodes[i].kind, Kind::Node(node) if is_neuron(node)))
        .collect();
    let pop_of: BTreeMap<usize, usize> = neurons.iter().enumerate().map(|(p, &i)| (i, p)).collect();
    let maps: Vec<NeuronMap> = neurons
        .iter()
        .map(|&i| match flat.nodes[i].kind {
            Kind::Node(node) => neuron(&flat.nodes[i].path, node),
            _ => unreachable!(),
        })
        .collect::<Result<_, _>>()?;
    let mut b = NetworkBuilder::new();
    let input_size = ctx.input_size(input)?;
    let group = b.input(&flat.nodes[input].path, input_size, InputKind::Real);
    for (p, &i) in neurons.iter().enumerate() {
        let node = &flat.nodes[i];
        let Kind::Node(nir) = node.kind else {
            unreachable!()
        };
        let size = neuron_size(nir);
        let map = &maps[p];
        match map.alpha {
            Some(alpha) => b.synaptic_population(&node.path, size, map.lif, alpha),
            None => b.population(&node.path, size, map.lif),
        };
    }
    let mut names = NameSet::new(
        &flat.nodes[input].path,
        neurons.iter().map(|&i| &flat.nodes[i].path),
    );
    for (p, &i) in neurons.iter().enumerate() {
        let node = &flat.nodes[i];
        let size = ctx.sizes_in(i, neuron_size_of(&flat, i))?;
        let mut expr = ctx.input_expr(i, size)?;
        if let Some(fold) = &maps[p].fold {
            expr.scale_rows(fold);
        }
        let mut projections: Vec<Projection> = Vec::new();
        for (&(src, delay), (m, via)) in &expr.terms {
            let from = match src {
                Src::Input if delay > 0 => {
                    return Err(unsupported(
                        &node.path,
                        node.type_name,
                        "a recurrent (delayed) edge from the Input: the engine delays population spikes only",
                    ));
                }
                Src::Input => None,
                Src::Node(q) => {
                    if !maps[pop_of[&q]].spiking {
                        let s = &flat.nodes[q];
                        return Err(unsupported(
                            &s.path,
                            s.type_name,
                            format!(
                                "its output is a membrane potential, not spikes; only the Output may read it (it feeds `{}`)",
                                node.path
                            ),
                        ));
                    }
                    Some(PopulationId(pop_of[&q]))
                }
            };
            let source_name = match src {
                Src::Input => flat.nodes[input].path.clone(),
                Src::Node(q) => flat.nodes[q].path.clone(),
            };
            projections.push(Projection {
                name: names.projection(via, &source_name, &node.path),
                source: from.map_or(Source::Input(group), Source::Population),
                delayed: delay > 0,
                weights: m.iter().map(|&x| x as f32).collect(),
                bias: vec![0.0; size],
            });
        }
        // The biases go to the first projection of their delay.
        for (d, bias) in expr.bias.iter().enumerate() {
            if bias.iter().all(|&x| x == 0.0) {
                continue;
            }
            let Some(carrier) = projections.iter_mut().find(|k| k.delayed == (d > 0)) else {
                return Err(unsupported(
                    &node.path,
                    node.type_name,
                    "a bias with no projection (of the same delay) to carry it",
                ));
            };
            carrier.bias = bias.iter().map(|&x| x as f32).collect();
        }
        for k in projections {
            let target = PopulationId(p);
            match k.source {
                Source::Population(q) if k.delayed => {
                    b.recurrent_projection(&k.name, q, target, k.weights, k.bias)
                }
                source => b.projection(&k.name, source, target, k.weights, k.bias),
            };
        }
    }
    let out = &flat.nodes[output];
    let NirNode::Output(o) = out.node else {
        unreachable!()
    };
    let size = ctx.sizes_in(output, Some(shape_len(&o.shape)))?;
    let expr = ctx.input_expr(output, size)?;
    if expr.bias[1].iter().any(|&x| x != 0.0) || expr.terms.keys().any(|&(_, d)| d > 0) {
        return Err(unsupported(
            &out.path,
            out.type_name,
            "a recurrent (delayed) edge into the Output: its mean over the steps is not a readout of rates",
        ));
    }
    let mut terms = Vec::new();
    let mut via_all: Vec<String> = Vec::new();
    for (&(src, _), (m, via)) in &expr.terms {
        let Src::Node(q) = src else {
            return Err(unsupported(
                &out.path,
                out.type_name,
                "it reads the Input through linear nodes, without a neuron in between",
            ));
        };
        let p = pop_of[&q];
        let kind = if maps[p].spiking {
            ReadoutKind::SpikeRate
        } else {
            ReadoutKind::MembraneMean
        };
        for v in via {
            if !via_all.contains(v) {
                via_all.push(v.clone());
            }
        }
        terms.push((
            PopulationId(p),
            kind,
            m.iter().map(|&x| x as f32).collect::<Vec<f32>>(),
        ));
    }
    let mut terms = terms.into_iter();
    let Some((source, kind, weights)) = terms.next() else {
        return Err(unsupported(
            &out.path,
            out.type_name,
            "no neuron feeds the Output",
        ));
    };
    let bias = expr.bias[0].iter().map(|&x| x as f32).collect();
    b.readout(
        &names.readout(&via_all, &out.path),
        source,
        kind,
        weights,
        bias,
    );
    for (source, kind, weights) in terms {
        b.readout_term(source, kind, weights);
    }
    let network = b.build().map_err(|e| {
        unsupported(
            "/",
            "NIRGraph",
            format!("the mapped network is invalid: {e}"),
        )
    })?;
    Ok(Imported {
        populations: neurons
            .iter()
            .map(|&i| (flat.nodes[i].path.clone(), flat.nodes[i].type_name))
            .collect(),
        notes: neurons
            .iter()
            .zip(&maps)
            .map(|(&i, m)| {
                format!(
                    "{} ({}): {}",
                    flat.nodes[i].path, flat.nodes[i].type_name, m.note
                )
            })
            .collect(),
        network,
    })
}

/// A projection of a population being mapped.
struct Projection {
    name: String,
    source: Source,
    delayed: bool,
    weights: Vec<f32>,
    bias: Vec<f32>,
}

/// The number of values a shape array declares.
fn shape_len(shape: &Array) -> usize {
    shape
        .to_i64()
        .unwrap_or_default()
        .iter()
        .map(|&d| d.max(0) as usize)
        .product()
}

fn neuron_size_of(flat: &Flat<'_>, i: usize) -> Option<usize> {
    match flat.nodes[i].kind {
        Kind::Node(node) if is_neuron(node) => Some(neuron_size(node)),
        _ => None,
    }
}

/// Unique engine names: population and input names are node paths; a projection is named by
/// the linear nodes it went through (`fc1`, `norm+fc1`), else `source->target`.
struct NameSet {
    taken: std::collections::BTreeSet<String>,
}

impl NameSet {
    fn new<'a>(input: &str, pops: impl Iterator<Item = &'a String>) -> Self {
        let mut taken: std::collections::BTreeSet<String> = pops.cloned().collect();
        taken.insert(input.to_owned());
        Self { taken }
    }

    fn unique(&mut self, base: String, alternative: String) -> String {
        for candidate in [base.clone(), alternative.clone()] {
            if self.taken.insert(candidate.clone()) {
                return candidate;
            }
        }
        (2..)
            .map(|k| format!("{alternative} #{k}"))
            .find(|c| self.taken.insert(c.clone()))
            .expect("some suffix is free")
    }

    fn projection(&mut self, via: &[String], source: &str, target: &str) -> String {
        let direct = format!("{source}->{target}");
        if via.is_empty() {
            return self.unique(direct.clone(), direct);
        }
        self.unique(via.join("+"), format!("{} ({direct})", via.join("+")))
    }

    fn readout(&mut self, via: &[String], output: &str) -> String {
        let base = if via.is_empty() {
            output.to_owned()
        } else {
            via.join("+")
        };
        self.unique(base, format!("readout->{output}"))
    }
}

/// Sizes and affine expressions of the flattened nodes (memoised).
struct Ctx<'a, 'g> {
    flat: &'a Flat<'g>,
    ins: &'a [Vec<usize>],
    delayed: &'a dyn Fn(usize, usize) -> bool,
    exprs: Vec<Option<Expr>>,
    busy: Vec<bool>,
}

impl Ctx<'_, '_> {
    fn fail(&self, i: usize, problem: impl Into<String>) -> NirError {
        let node = &self.flat.nodes[i];
        unsupported(&node.path, node.type_name, problem)
    }

    /// The size of the top-level Input `i`, from its shape.
    fn input_size(&self, i: usize) -> Result<usize, NirError> {
        let NirNode::Input(input) = self.flat.nodes[i].node else {
            unreachable!("node {i} is the Input")
        };
        match shape_len(&input.shape) {
            0 => Err(self.fail(
                i,
                format!("its shape {:?} holds no value", input.shape.to_i64()),
            )),
            n => Ok(n),
        }
    }

    /// The size of node `i`'s input: the common size of its incoming edges' sources, which
    /// must be `want` when given.
    fn sizes_in(&mut self, i: usize, want: Option<usize>) -> Result<usize, NirError> {
        let mut size = want;
        for &s in &self.ins[i].clone() {
            let got = self.expr(s)?.size;
            match size {
                Some(n) if n != got => {
                    return Err(self.fail(
                        i,
                        format!(
                            "its inputs have different sizes: `{}` gives {got}, expected {n}",
                            self.flat.nodes[s].path
                        ),
                    ));
                }
                _ => size = Some(got),
            }
        }
        size.ok_or_else(|| self.fail(i, "it has no input"))
    }

    /// The sum of node `i`'s incoming edges, delayed edges shifted by a step.
    fn input_expr(&mut self, i: usize, size: usize) -> Result<Expr, NirError> {
        let mut sum = Expr::zero(size);
        for &s in &self.ins[i].clone() {
            let e = self.expr(s)?.clone();
            let e = if (self.delayed)(s, i) {
                e.delayed().ok_or_else(|| self.fail(i, format!(
                    "two recurrent (delayed) edges on one path to it (via `{}`): the engine delays by one step only",
                    self.flat.nodes[s].path
                )))?
            } else {
                e
            };
            sum.add(e);
        }
        Ok(sum)
    }

    /// Node `i`'s output as an affine expression of the sources.
    fn expr(&mut self, i: usize) -> Result<&Expr, NirError> {
        if self.exprs[i].is_none() {
            if self.busy[i] {
                return Err(self.fail(i, "it lies on a cycle without a neuron"));
            }
            self.busy[i] = true;
            let e = self.compute(i)?;
            self.busy[i] = false;
            self.exprs[i] = Some(e);
        }
        Ok(self.exprs[i].as_ref().expect("just computed"))
    }

    fn compute(&mut self, i: usize) -> Result<Expr, NirError> {
        let node = &self.flat.nodes[i];
        let nir = match node.kind {
            Kind::Input => return Ok(Expr::source(Src::Input, self.input_size(i)?)),
            Kind::Output => return Err(self.fail(i, "the Output feeds another node")),
            Kind::Identity => {
                let size = self.sizes_in(i, None)?;
                return self.input_expr(i, size);
            }
            Kind::Node(nir) => nir,
        };
        if is_neuron(nir) {
            return Ok(Expr::source(Src::Node(i), neuron_size(nir)));
        }
        let path = node.path.clone();
        let matrix = |w: &Array| -> Result<(usize, usize, Vec<f64>), NirError> {
            match w.shape[..] {
                [rows, cols] => Ok((rows, cols, w.to_f64())),
                _ => Err(self.fail(
                    i,
                    format!(
                        "`weight` of shape {:?}: only 2-d weights [out, in] are supported",
                        w.shape
                    ),
                )),
            }
        };
        match nir {
            NirNode::Affine(a) => {
                let (rows, cols, w) = matrix(&a.weight)?;
                let size = self.sizes_in(i, Some(cols))?;
                let mut e = self.input_expr(i, size)?.map(&w, rows, &path);
                for (x, b) in e.bias[0].iter_mut().zip(a.bias.to_f64()) {
                    *x += b;
                }
                Ok(e)
            }
            NirNode::Linear(l) => {
                let (rows, cols, w) = matrix(&l.weight)?;
                let size = self.sizes_in(i, Some(cols))?;
                Ok(self.input_expr(i, size)?.map(&w, rows, &path))
            }
            NirNode::Scale(s) => {
                let scale = s.scale.to_f64();
                let size = self.sizes_in(i, Some(scale.len()))?;
                let mut e = self.input_expr(i, size)?;
                e.scale_rows(&scale);
                for (_, via) in e.terms.values_mut() {
                    via.push(path.clone());
                }
                Ok(e)
            }
            NirNode::Delay(_) => Err(self.fail(i, "Delay is not supported: the engine's only delay is the one step of a recurrent edge")),
            other => Err(self.fail(i, format!("{} has no mapping", other.type_name()))),
        }
    }
}

/// Writes `network` as a NIR graph (see the module docs), or says what cannot be written.
pub fn from_network(network: &Network) -> Result<NirGraph, NirError> {
    let [group] = network.inputs() else {
        return Err(unsupported(
            "/",
            "NIRGraph",
            format!(
                "a NIR graph has one Input; the network has {} input groups",
                network.inputs().len()
            ),
        ));
    };
    if group.kind != InputKind::Real {
        return Err(unsupported(
            &group.name,
            "Input",
            "a spike input group: NIR's Input carries the raw values",
        ));
    }
    let mut taken = std::collections::BTreeSet::from(["output".to_owned()]);
    let mut node_name = |name: &str| {
        let base = name.replace('/', "_");
        let name = (1..)
            .map(|k| {
                if k == 1 {
                    base.clone()
                } else {
                    format!("{base}_{k}")
                }
            })
            .find(|c| !taken.contains(c))
            .expect("some suffix is free");
        taken.insert(name.clone());
        name
    };
    let mut nodes = BTreeMap::new();
    let mut edges = Vec::new();
    let shape = |n: usize| Array::i64(vec![1], vec![n as i64]);
    let input = node_name(&group.name);
    nodes.insert(
        input.clone(),
        NirNode::Input(Input {
            shape: shape(group.size),
            metadata: Metadata::new(),
        }),
    );
    let affine = |weights: &[f32], bias: &[f32]| {
        let (rows, cols) = (bias.len(), weights.len() / bias.len().max(1));
        NirNode::Affine(Affine {
            weight: Array::f32(vec![rows, cols], weights.to_vec()),
            bias: Array::f32(vec![rows], bias.to_vec()),
            metadata: Metadata::new(),
        })
    };
    let pops = network.populations();
    let mut pop_nodes = Vec::with_capacity(pops.len());
    for (p, pop) in pops.iter().enumerate() {
        let name = node_name(&pop.name);
        let fail = |problem: String| unsupported(&pop.name, "population", problem);
        if pop.lif.reset != ResetMode::Zero {
            return Err(fail(format!(
                "reset {:?}: NIR's LIF resets to v_reset (snnTorch's importer: to zero), so only a reset to zero is written exactly",
                pop.lif.reset
            )));
        }
        let tau = |decay: f32, what: &str| {
            if (0.0..1.0).contains(&decay) {
                Ok(DT / (1.0 - f64::from(decay)))
            } else {
                Err(fail(format!(
                    "{what} = {decay}: τ = dt/(1 − {what}) needs 0 ≤ {what} < 1"
                )))
            }
        };
        let n = pop.size;
        let tau_mem = tau(pop.lif.beta, "β")?;
        let f64s = |x: f64| Array::f64(vec![n], vec![x; n]);
        let f32s = |x: f32| Array::f32(vec![n], vec![x; n]);
        let neuron = match pop.synapse {
            None => NirNode::Lif(Lif {
                tau: f64s(tau_mem),
                r: f64s(tau_mem / DT),
                v_leak: f32s(0.0),
                v_threshold: f32s(pop.lif.threshold),
                v_reset: f32s(0.0),
                metadata: Metadata::new(),
            }),
            Some(synapse) => {
                let tau_syn = tau(synapse.alpha, "α")?;
                NirNode::CubaLif(CubaLif {
                    tau_syn: f64s(tau_syn),
                    tau_mem: f64s(tau_mem),
                    r: f64s(tau_mem / DT),
                    v_leak: f32s(0.0),
                    v_threshold: f32s(pop.lif.threshold),
                    v_reset: f32s(0.0),
                    w_in: f64s(tau_syn / DT),
                    metadata: Metadata::new(),
                })
            }
        };
        let recurrent: Vec<_> = network
            .projections()
            .iter()
            .filter(|k| k.delayed && k.target.0 == p)
            .collect();
        let node = match recurrent[..] {
            [] => neuron,
            [k] if k.source == Source::Population(PopulationId(p)) => {
                let inner = BTreeMap::from([
                    (
                        "input".to_owned(),
                        NirNode::Input(Input {
                            shape: shape(n),
                            metadata: Metadata::new(),
                        }),
                    ),
                    ("lif".to_owned(), neuron),
                    ("w_rec".to_owned(), affine(&k.weights, &k.bias)),
                    (
                        "output".to_owned(),
                        NirNode::Output(Output {
                            shape: shape(n),
                            metadata: Metadata::new(),
                        }),
                    ),
                ]);
                let inner_edges = [
                    ("input", "lif"),
                    ("lif", "w_rec"),
                    ("w_rec", "lif"),
                    ("lif", "output"),
                ];
                NirNode::Graph(NirGraph::new(
                    inner,
                    inner_edges
                        .iter()
                        .map(|&(a, b)| (a.to_owned(), b.to_owned()))
                        .collect(),
                ))
            }
            _ => {
                return Err(fail(
                    "only one recurrent projection of a population onto itself is written (nested, as snnTorch exports RLeaky)".into(),
                ));
            }
        };
        nodes.insert(name.clone(), node);
        pop_nodes.push(name);
    }
    for k in network.projections().iter().filter(|k| !k.delayed) {
        let name = node_name(&k.name);
        let source = match k.source {
            Source::Input(_) => input.clone(),
            Source::Population(q) => pop_nodes[q.0].clone(),
        };
        nodes.insert(name.clone(), affine(&k.weights, &k.bias));
        edges.push((source, name.clone()));
        edges.push((name, pop_nodes[k.target.0].clone()));
    }
    let ro = network.readout();
    let zeros = vec![0.0; ro.outputs];
    for (t, (source, kind, weights)) in ro.terms().enumerate() {
        if kind != ReadoutKind::SpikeRate {
            return Err(unsupported(
                &ro.name,
                "readout",
                format!(
                    "a {kind:?} term: NIR's Output is read every step, so only spike rates (the mean over steps of W s_t) are written"
                ),
            ));
        }
        let name = node_name(&ro.name);
        let bias = if t == 0 { &ro.bias } else { &zeros };
        nodes.insert(name.clone(), affine(weights, bias));
        edges.push((pop_nodes[source.0].clone(), name.clone()));
        edges.push((name, "output".to_owned()));
    }
    nodes.insert(
        "output".to_owned(),
        NirNode::Output(Output {
            shape: shape(ro.outputs),
            metadata: Metadata::new(),
        }),
    );
    let graph = NirGraph::new(nodes, edges);
    graph.validate()?;
    Ok(graph)
}
