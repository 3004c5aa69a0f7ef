//! A [`Network`] converted to one precision, laid out for execution: column-major weights
//! (`W[:, j]` contiguous), per-column non-zero counts for op counting, summed biases.

use crate::counts::{OpCounts, PopulationCounts, ProjectionCounts};
use crate::error::{BuildError, RunError};
use crate::lif::{Lif, LifParams, ResetMode};
use crate::network::{InputKind, Network, ReadoutKind, Source};
use crate::precision::{Decay, Precision};
use crate::stimulus::{EventKind, Stimulus};

pub(crate) struct CompiledProjection<P: Precision> {
    pub source: Source,
    pub target: usize,
    pub n_in: usize,
    pub n_out: usize,
    pub real_valued: bool,
    /// Column-major: `w_col[j * n_out + i] = W[i][j]`.
    pub w_col: Vec<P::Value>,
    /// Non-zero weights per column.
    pub nnz_col: Vec<u64>,
    /// Per column, a bit set of the targets with a non-zero weight (`words` u64 per column).
    pub masks: Vec<u64>,
    pub words: usize,
    /// One step late (a recurrent projection).
    pub delayed: bool,
}

pub(crate) struct CompiledPopulation<P: Precision> {
    pub size: usize,
    pub lif: Lif<P::Value>,
    pub decay: Decay,
    /// The synapse as a kernel without reset (`β = α`): `syn_t = integrate(syn_{t-1}, I_t)`.
    pub synapse: Option<Lif<P::Value>>,
    /// `Σ_p b_p` over the projections without delay, summed in projection order, as an
    /// accumulator: the bias current of step 0.
    pub bias: Vec<P::Acc>,
    /// `Σ_p b_p` over all incoming projections, in projection order: the bias current from
    /// step 1 on (equal to `bias` without delayed projections).
    pub bias_all: Vec<P::Acc>,
    /// `Σ_p b_p` over the delayed projections (what the bias current gains at step 1), and a
    /// bit set of the neurons where it is non-zero.
    pub late_bias: Vec<P::Acc>,
    pub late_mask: Vec<u64>,
    /// Incoming projections, in projection order.
    pub incoming: Vec<usize>,
    /// The incoming projections fed by real-valued inputs, as `(input group, projection)`.
    pub real_inputs: Vec<(usize, usize)>,
    /// The incoming projections without delay fed by spikes (spike inputs or earlier
    /// populations).
    pub spike_inputs: Vec<usize>,
    /// The incoming delayed projections (spikes of the previous step).
    pub delayed_inputs: Vec<usize>,
    /// Read by a [`ReadoutKind::MembraneMean`] term: the executors sum its membranes.
    pub mean_read: bool,
    /// Stepped at every step by the event executor: a population with a synapse (its two
    /// coupled states have no closed form) or read by a membrane mean.
    pub clocked: bool,
}

/// One term of the readout.
pub(crate) struct CompiledTerm {
    pub source: usize,
    pub kind: ReadoutKind,
    pub n_in: usize,
    /// Row-major `[outputs][n_in]`.
    pub w_row: Vec<f32>,
    pub nnz_col: Vec<u64>,
}

pub(crate) struct CompiledReadout {
    pub outputs: usize,
    pub bias: Vec<f32>,
    /// The terms in summation order; their `r` lie side by side in a rates buffer.
    pub terms: Vec<CompiledTerm>,
    /// Length of the rates buffer, `Σ n_in`.
    pub n_in: usize,
}

pub(crate) struct Compiled<P: Precision> {
    pub precision: P,
    pub network: Network,
    /// Offset of each input group in a dense frame.
    pub input_offsets: Vec<usize>,
    pub projections: Vec<CompiledProjection<P>>,
    pub populations: Vec<CompiledPopulation<P>>,
    pub readout: CompiledReadout,
}

fn column_major<T: Copy>(
    weights: &[f32],
    n_out: usize,
    n_in: usize,
    f: impl Fn(f32) -> T,
) -> Vec<T> {
    (0..n_in)
        .flat_map(|j| (0..n_out).map(move |i| (j, i)))
        .map(|(j, i)| f(weights[i * n_in + j]))
        .collect()
}

fn nnz_columns<T: Copy>(w_col: &[T], n_out: usize, is_zero: impl Fn(T) -> bool) -> Vec<u64> {
    w_col
        .chunks(n_out.max(1))
        .map(|c| c.iter().filter(|&&w| !is_zero(w)).count() as u64)
        .collect()
}

impl<P: Precision> Compiled<P> {
    pub fn new(network: &Network, precision: P) -> Result<Self, BuildError> {
        let mut offset = 0;
        let input_offsets = network
            .inputs()
            .iter()
            .map(|g| {
                offset += g.size;
                offset - g.size
            })
            .collect();
        let mut projections = Vec::new();
        for spec in network.projections() {
            let n_in = network.source_size(spec.source);
            let n_out = spec.bias.len();
            let real_valued = match spec.source {
                Source::Input(id) => network.inputs()[id.0].kind == InputKind::Real,
                Source::Population(_) => false,
            };
            let w_col = column_major(&spec.weights, n_out, n_in, |w| precision.value(w));
            let nnz_col = nnz_columns(&w_col, n_out, P::is_zero);
            let words = n_out.div_ceil(64);
            let mut masks = vec![0u64; n_in * words];
            for j in 0..n_in {
                for i in (0..n_out).filter(|&i| !P::is_zero(w_col[j * n_out + i])) {
                    masks[j * words + i / 64] |= 1 << (i % 64);
                }
            }
            projections.push(CompiledProjection {
                source: spec.source,
                target: spec.target.0,
                n_in,
                n_out,
                real_valued,
                w_col,
                nnz_col,
                masks,
                words,
                delayed: spec.delayed,
            });
        }
        let spec = network.readout();
        let terms: Vec<CompiledTerm> = spec
            .terms()
            .map(|(source, kind, weights)| {
                let n_in = network.populations()[source.0].size;
                let w_col = column_major(weights, spec.outputs, n_in, |w| w);
                CompiledTerm {
                    source: source.0,
                    kind,
                    n_in,
                    w_row: weights.to_vec(),
                    nnz_col: nnz_columns(&w_col, spec.outputs, |w| w == 0.0),
                }
            })
            .collect();
        let readout = CompiledReadout {
            outputs: spec.outputs,
            bias: spec.bias.clone(),
            n_in: terms.iter().map(|t| t.n_in).sum(),
            terms,
        };
        let mut populations = Vec::new();
        for (p, spec) in network.populations().iter().enumerate() {
            let lif = precision.lif(&spec.lif);
            if P::EXACT && lif.theta <= P::Value::default() {
                return Err(BuildError::FixedPoint(format!(
                    "population '{}': threshold {} rounds to 0 with these fractional bits",
                    spec.name, spec.lif.threshold
                )));
            }
            let incoming: Vec<usize> = (0..projections.len())
                .filter(|&k| projections[k].target == p)
                .collect();
            let bias_of = |delayed: Option<bool>| {
                let mut bias = vec![P::Acc::default(); spec.size];
                for &k in incoming
                    .iter()
                    .filter(|&&k| delayed.is_none_or(|d| projections[k].delayed == d))
                {
                    for (acc, &b) in bias.iter_mut().zip(&network.projections()[k].bias) {
                        *acc = precision.add(*acc, precision.bias(precision.value(b)));
                    }
                }
                bias
            };
            let late_bias = bias_of(Some(true));
            let mut late_mask = vec![0u64; spec.size.div_ceil(64)];
            for &k in incoming.iter().filter(|&&k| projections[k].delayed) {
                for (i, &b) in network.projections()[k].bias.iter().enumerate() {
                    if !P::is_zero(precision.value(b)) {
                        late_mask[i / 64] |= 1 << (i % 64);
                    }
                }
            }
            let mean_read = readout
                .terms
                .iter()
                .any(|t| t.source == p && t.kind == ReadoutKind::MembraneMean);
            let synapse = spec
                .synapse
                .map(|s| precision.lif(&LifParams::new(s.alpha, 1.0).with_reset(ResetMode::None)));
            populations.push(CompiledPopulation {
                size: spec.size,
                lif,
                decay: Decay::new(spec.lif.beta, 64),
                bias: bias_of(Some(false)),
                bias_all: bias_of(None),
                late_bias,
                late_mask,
                real_inputs: incoming
                    .iter()
                    .filter_map(|&k| match projections[k].source {
                        Source::Input(id) if projections[k].real_valued => Some((id.0, k)),
                        _ => None,
                    })
                    .collect(),
                spike_inputs: incoming
                    .iter()
                    .copied()
                    .filter(|&k| !projections[k].real_valued && !projections[k].delayed)
                    .collect(),
                delayed_inputs: incoming
                    .iter()
                    .copied()
                    .filter(|&k| projections[k].delayed)
                    .collect(),
                incoming,
                mean_read,
                clocked: synapse.is_some() || mean_read,
                synapse,
            });
        }
        let compiled = Self {
            precision,
            network: network.clone(),
            input_offsets,
            projections,
            populations,
            readout,
        };
        if P::EXACT {
            compiled.check_accumulator_bound()?;
        }
        Ok(compiled)
    }

    /// Fixed point: `Σ_p (fan_in_p · max|w| · 2^31 + max|b| · 2^F)` must stay below `2^62`, so
    /// the exact `i64` accumulators (and their rounding offset) can never overflow.
    fn check_accumulator_bound(&self) -> Result<(), BuildError> {
        for (p, pop) in self.populations.iter().enumerate() {
            let bound: f64 = pop
                .incoming
                .iter()
                .map(|&k| {
                    let proj = &self.projections[k];
                    let bias: Vec<P::Value> = self.network.projections()[k]
                        .bias
                        .iter()
                        .map(|&b| self.precision.value(b))
                        .collect();
                    self.precision
                        .accumulator_bound(proj.n_in, &proj.w_col, &bias)
                })
                .sum();
            if bound >= 2f64.powi(62) {
                return Err(BuildError::FixedPoint(format!(
                    "population '{}': the current accumulator could overflow i64 (bound {bound:.3e} >= 2^62); use fewer fractional bits or smaller weights",
                    self.network.populations()[p].name
                )));
            }
        }
        Ok(())
    }

    pub fn grow_decay(&mut self, steps: u32) {
        for (pop, spec) in self.populations.iter_mut().zip(self.network.populations()) {
            pop.decay.extend(spec.lif.beta, steps as usize + 1);
        }
    }

    /// Checks every event of `stimulus` against the network.
    pub fn validate(&self, stimulus: &Stimulus) -> Result<(), RunError> {
        if stimulus.steps() == 0 {
            return Err(RunError::NoSteps);
        }
        let groups = self.network.inputs();
        for (n, event) in stimulus.events().iter().enumerate() {
            let group = groups.get(event.group.0).ok_or(RunError::UnknownGroup {
                event: n,
                group: event.group.0,
                groups: groups.len(),
            })?;
            if event.index >= group.size {
                return Err(RunError::IndexOutOfRange {
                    event: n,
                    group: group.name.clone(),
                    index: event.index,
                    size: group.size,
                });
            }
            let kind_ok = matches!(
                (group.kind, event.kind),
                (InputKind::Real, EventKind::Set(_)) | (InputKind::Spike, EventKind::Spike)
            );
            if !kind_ok {
                let expected = if group.kind == InputKind::Real {
                    "value (Set)"
                } else {
                    "spike"
                };
                return Err(RunError::KindMismatch {
                    event: n,
                    group: group.name.clone(),
                    expected,
                });
            }
        }
        Ok(())
    }

    /// Zeroed counts shaped like this network, before any run.
    pub fn idle_counts(&self) -> OpCounts {
        OpCounts {
            runs: 0,
            ..self.empty_counts(0)
        }
    }

    /// Zeroed counts shaped like this network, for one run of `steps` steps.
    pub fn empty_counts(&self, steps: u32) -> OpCounts {
        let net = &self.network;
        OpCounts {
            runs: 1,
            steps: u64::from(steps),
            input_events: 0,
            projections: net
                .projections()
                .iter()
                .zip(&self.projections)
                .map(|(spec, proj)| ProjectionCounts {
                    name: spec.name.clone(),
                    target: Some(proj.target),
                    real_valued: proj.real_valued,
                    inputs: proj.n_in as u64,
                    outputs: proj.n_out as u64,
                    ..ProjectionCounts::default()
                })
                .collect(),
            populations: net
                .populations()
                .iter()
                .map(|p| PopulationCounts {
                    name: p.name.clone(),
                    neurons: p.size as u64,
                    neuron_steps: p.size as u64 * u64::from(steps),
                    ..PopulationCounts::default()
                })
                .collect(),
            readout: ProjectionCounts {
                name: net.readout().name.clone(),
                target: None,
                real_valued: true,
                inputs: self.readout.n_in as u64,
                outputs: self.readout.outputs as u64,
                ..ProjectionCounts::default()
            },
        }
    }

    /// `z_k = b_k + Σ_terms Σ_j W[k][j] r_j` in f32, accumulated in term order, then `j`
    /// order (`r` holds the terms' inputs side by side); counts the readout's ops.
    pub fn readout_logits(&self, r: &[f32], logits: &mut [f32], counts: &mut ProjectionCounts) {
        let ro = &self.readout;
        logits.copy_from_slice(&ro.bias);
        let mut offset = 0;
        for term in &ro.terms {
            let x = &r[offset..offset + term.n_in];
            offset += term.n_in;
            for (z, row) in logits.iter_mut().zip(term.w_row.chunks_exact(term.n_in)) {
                *z = row.iter().zip(x).fold(*z, |acc, (&w, &x)| acc + w * x);
            }
            counts.effective_macs += x
                .iter()
                .zip(&term.nnz_col)
                .filter(|(x, _)| **x != 0.0)
                .map(|(_, &n)| n)
                .sum::<u64>();
        }
        counts.dense_synops += (ro.outputs * ro.n_in) as u64;
    }
}
