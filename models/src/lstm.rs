//! The LSTM baseline (DESIGN §3.2): one layer of `H` cells over the 12 steps, readout on `h_12`.
//!
//! PyTorch `nn.LSTM` semantics, gates in PyTorch's order `i, f, g, o`:
//! ```text
//! a_t = W_ih x_t + W_hh h_{t−1} + b              (4H pre-activations; h_0 = c_0 = 0)
//! i = σ(a_i)   f = σ(a_f)   g = tanh(a_g)   o = σ(a_o)
//! c_t = f ⊙ c_{t−1} + i ⊙ g
//! h_t = o ⊙ tanh(c_t)
//! z = W_out h_12 + b_out,  p = softmax(z)
//! ```
//! One bias vector per gate (PyTorch keeps two, `b_ih + b_hh`, which is the same function with
//! redundant parameters). With `H = 256`: `4 (256 (5 + 256) + 256) + 3 (256 + 1) = 269,059`
//! parameters.
//!
//! # Flat parameter layout ([`LstmLayout`])
//! `W_ih` (4H × 5, row-major, rows `i | f | g | o`), `W_hh` (4H × H), `b` (4H), `W_out` (3 × H),
//! `b_out` (3) — the order of PyTorch's `state_dict` with its two biases merged. In model files
//! ([`Lstm::named_arrays`]) they are `w_ih` (`lstm.weight_ih_l0`), `w_hh` (`lstm.weight_hh_l0`),
//! `b` (`lstm.bias_ih_l0 + lstm.bias_hh_l0`), `w_out` (`fc.weight`), `b_out` (`fc.bias`).
//!
//! # Initialisation
//! Every parameter ~ U(−1/√H, 1/√H), drawn in layout order from `ChaCha8Rng::seed_from_u64(seed)`:
//! PyTorch's LSTM init, and also its `nn.Linear(H, 3)` init (bound 1/√fan_in = 1/√H).
//!
//! # Back-propagation through time
//! Batched GEMMs (matrixmultiply, one thread): the input projection of all steps in one product,
//! `h_{t−1} W_hhᵀ` per step; backward `∂h_{t−1} = ∂a_t W_hh` per step and the weight gradients
//! `∂W_hh = Σ_t ∂a_tᵀ h_{t−1}`, `∂W_ih = Σ_t ∂a_tᵀ x_t` as single products over all steps.
//! Batches are processed in chunks of at most [`CHUNK`] windows (so memory stays bounded when a
//! caller passes a whole validation set); gradients accumulate across chunks, so the result is
//! the gradient of the whole batch's weighted mean loss. Scratch buffers live in the model and
//! only grow. The cell updates run in the CPU's widest vector unit
//! ([`crate::numeric::with_widest_simd`]).
//!
//! The model is generic over [`Real`]: `Lstm<f32>` (the default) is what trains and implements
//! [`Classifier`]; `Lstm<f64>` runs the same code for gradient checks against finite differences.
#![forbid(unsafe_code)]

mod cell;
mod layout;
mod scratch;

pub use layout::LstmLayout;

use crate::classifier::{Batch, Classifier};
use crate::model_file::{Architecture, Storable};
use crate::named::{self, ArrayError, NamedArray};
use crate::numeric::{MatMut, MatRef, Real, gemm, softmax_in_place, with_widest_simd};
use crate::softmax_readout;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scratch::Scratch;
use serde::{Deserialize, Serialize};
use spikelane_datasets::window::{N_CLASSES, N_FEATURES, WINDOW_STEPS};

/// The largest number of windows one forward/backward pass holds in memory.
pub const CHUNK: usize = 256;

/// Hyper-parameters of the LSTM.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LstmConfig {
    /// Hidden units `H` (default 256, the paper's).
    pub hidden: usize,
    /// Seed of the initialisation.
    pub seed: u64,
}

impl Default for LstmConfig {
    fn default() -> Self {
        LstmConfig {
            hidden: 256,
            seed: 0,
        }
    }
}

impl LstmConfig {
    /// The largest hidden size accepted (67 M parameters).
    pub const MAX_HIDDEN: usize = 4096;

    /// Checks the hidden size: 1 to [`Self::MAX_HIDDEN`].
    pub fn validate(&self) -> Result<(), LstmError> {
        if (1..=Self::MAX_HIDDEN).contains(&self.hidden) {
            Ok(())
        } else {
            Err(LstmError::HiddenRange(self.hidden))
        }
    }
}

/// Why an LSTM could not be built from a configuration or saved parts.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LstmError {
    #[error("LSTM hidden size must be at least 1, got {0}")]
    ZeroHidden(usize),
    #[error("hidden is {0}, expected 1 to {max}", max = LstmConfig::MAX_HIDDEN)]
    HiddenRange(usize),
    #[error("LSTM with hidden size {hidden} has {expected} parameters, but {found} were given")]
    ParamCount {
        hidden: usize,
        expected: usize,
        found: usize,
    },
    #[error("LSTM parameter {index} is not finite ({value})")]
    NonFinite { index: usize, value: f64 },
    #[error("LSTM {0}")]
    Array(#[from] ArrayError),
}

/// A one-layer LSTM classifier of 12-step windows.
#[derive(Debug, Clone)]
pub struct Lstm<T: Real = f32> {
    config: LstmConfig,
    layout: LstmLayout,
    params: Vec<T>,
    scratch: Scratch<T>,
}

impl<T: Real> Lstm<T> {
    /// A freshly initialised LSTM (see the module docs for the distribution).
    pub fn new(config: &LstmConfig) -> Result<Self, LstmError> {
        let layout = LstmLayout::new(config.hidden).ok_or(LstmError::ZeroHidden(config.hidden))?;
        let bound = 1.0 / (config.hidden as f32).sqrt();
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let params = (0..layout.len())
            .map(|_| T::from_f64(f64::from(rng.random_range(-bound..bound))))
            .collect();
        Ok(Self::assemble(config.clone(), layout, params))
    }

    /// An LSTM with saved parameters (layout as [`LstmLayout`]); checks the count and finiteness.
    pub fn from_parts(config: LstmConfig, params: Vec<T>) -> Result<Self, LstmError> {
        let layout = LstmLayout::new(config.hidden).ok_or(LstmError::ZeroHidden(config.hidden))?;
        if params.len() != layout.len() {
            return Err(LstmError::ParamCount {
                hidden: config.hidden,
                expected: layout.len(),
                found: params.len(),
            });
        }
        if let Some((index, &v)) = params.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(LstmError::NonFinite {
                index,
                value: v.to_f64(),
            });
        }
        Ok(Self::assemble(config, layout, params))
    }

    fn assemble(config: LstmConfig, layout: LstmLayout, params: Vec<T>) -> Self {
        Lstm {
            config,
            layout,
            params,
            scratch: Scratch::default(),
        }
    }

    /// The configuration.
    pub fn config(&self) -> &LstmConfig {
        &self.config
    }

    /// Where each tensor sits in the flat parameter vector.
    pub fn layout(&self) -> &LstmLayout {
        &self.layout
    }

    /// The flat parameters.
    pub fn parameters(&self) -> &[T] {
        &self.params
    }

    /// Mutable flat parameters.
    pub fn parameters_mut(&mut self) -> &mut [T] {
        &mut self.params
    }

    /// The weighted mean NLL of windows `x` (layout as [`Batch::x`]) with labels `y`; overwrites
    /// `grad` with its gradient. See [`Classifier::loss_grad`].
    pub fn loss_and_grad(
        &mut self,
        x: &[T],
        y: &[u8],
        weight: Option<&[f32]>,
        grad: &mut [T],
    ) -> f64 {
        let n = y.len();
        assert_eq!(
            x.len(),
            n * WINDOW_STEPS * N_FEATURES,
            "LSTM: x holds {} values for {n} windows",
            x.len()
        );
        assert_eq!(grad.len(), self.params.len(), "LSTM: gradient length");
        grad.fill(T::ZERO);
        let total = softmax_readout::total_weight(n, weight);
        self.transpose_w_hh();
        let mut loss = 0.0;
        for start in (0..n).step_by(CHUNK) {
            let end = (start + CHUNK).min(n);
            let xs = &x[start * WINDOW_STEPS * N_FEATURES..end * WINDOW_STEPS * N_FEATURES];
            let (y, w) = (&y[start..end], weight.map(|w| &w[start..end]));
            loss += with_widest_simd(
                #[inline(always)]
                || {
                    self.forward(xs, end - start);
                    self.backward(y, w, total, grad)
                },
            );
        }
        loss
    }

    /// Class probabilities of windows `x`, written to `probs[i * 3 + c]`.
    pub fn probabilities(&mut self, x: &[T], probs: &mut [T]) {
        let n = probs.len() / N_CLASSES;
        assert_eq!(probs.len(), n * N_CLASSES, "LSTM: probs length");
        assert_eq!(
            x.len(),
            n * WINDOW_STEPS * N_FEATURES,
            "LSTM: x holds {} values for {n} windows",
            x.len()
        );
        // The parameters may have changed since the last call (an optimiser step, a load).
        self.transpose_w_hh();
        for start in (0..n).step_by(CHUNK) {
            let end = (start + CHUNK).min(n);
            let xs = &x[start * WINDOW_STEPS * N_FEATURES..end * WINDOW_STEPS * N_FEATURES];
            with_widest_simd(
                #[inline(always)]
                || self.forward(xs, end - start),
            );
            let out = &mut probs[start * N_CLASSES..end * N_CLASSES];
            out.copy_from_slice(&self.scratch.z);
            out.chunks_exact_mut(N_CLASSES).for_each(softmax_in_place);
        }
    }

    /// Copies `W_hh` (4H × H) transposed into `scratch.w_hh_t` (H × 4H, row-major), so that the
    /// per-step products `h_{t−1} W_hhᵀ` read (and pack) their right operand contiguously.
    fn transpose_w_hh(&mut self) {
        let h = self.layout.hidden;
        let g = 4 * h;
        let w_hh = &self.params[self.layout.w_hh()];
        let t = &mut self.scratch.w_hh_t;
        t.resize(h * g, T::ZERO);
        for (r, row) in w_hh.chunks_exact(h).enumerate() {
            for (c, &v) in row.iter().enumerate() {
                t[c * g + r] = v;
            }
        }
    }

    /// Runs the `n` windows `x` forward, keeping every step's gates and states for
    /// [`Lstm::backward`], and the logits in `scratch.z`.
    #[inline(always)]
    fn forward(&mut self, x: &[T], n: usize) {
        let h = self.layout.hidden;
        let g = 4 * h;
        let p = &self.params;
        let l = &self.layout;
        let s = &mut self.scratch;
        s.resize(n, h);
        for i in 0..n {
            for t in 0..WINDOW_STEPS {
                let src = &x[(i * WINDOW_STEPS + t) * N_FEATURES..][..N_FEATURES];
                s.xt[(t * n + i) * N_FEATURES..][..N_FEATURES].copy_from_slice(src);
            }
        }
        for row in s.gates.chunks_exact_mut(g) {
            row.copy_from_slice(&p[l.bias()]);
        }
        gemm(
            WINDOW_STEPS * n,
            N_FEATURES,
            g,
            T::ONE,
            MatRef::rows(&s.xt, N_FEATURES),
            MatRef::transposed(&p[l.w_ih()], N_FEATURES),
            T::ONE,
            MatMut::rows(&mut s.gates, g),
        );
        for t in 0..WINDOW_STEPS {
            let gates = &mut s.gates[t * n * g..(t + 1) * n * g];
            if t > 0 {
                let h_prev = &s.hs[(t - 1) * n * h..t * n * h];
                gemm(
                    n,
                    h,
                    g,
                    T::ONE,
                    MatRef::rows(h_prev, h),
                    MatRef::rows(&s.w_hh_t, g),
                    T::ONE,
                    MatMut::rows(gates, g),
                );
            }
            let (c_done, c_rest) = s.cs.split_at_mut(t * n * h);
            let c_prev = (t > 0).then(|| &c_done[(t - 1) * n * h..]);
            let c_now = &mut c_rest[..n * h];
            let tanh_c = &mut s.tanh_c[t * n * h..(t + 1) * n * h];
            let h_now = &mut s.hs[t * n * h..(t + 1) * n * h];
            for i in 0..n {
                let rows = i * h..(i + 1) * h;
                cell::forward(
                    &mut gates[i * g..(i + 1) * g],
                    c_prev.map(|c| &c[rows.clone()]),
                    &mut c_now[rows.clone()],
                    &mut tanh_c[rows.clone()],
                    &mut h_now[rows],
                );
            }
        }
        let h_last = &s.hs[(WINDOW_STEPS - 1) * n * h..];
        softmax_readout::logits(&p[l.w_out()], &p[l.b_out()], h_last, h, &mut s.z);
    }

    /// Back-propagates the loss of the chunk just run forward (weights summing to `total` over
    /// the whole batch), adding its gradient to `grad`; returns its share of the loss.
    #[inline(always)]
    fn backward(&mut self, y: &[u8], weight: Option<&[f32]>, total: f64, grad: &mut [T]) -> f64 {
        let n = y.len();
        let h = self.layout.hidden;
        let g = 4 * h;
        let p = &self.params;
        let l = &self.layout;
        let s = &mut self.scratch;
        let loss = softmax_readout::nll_backward(&mut s.z, y, weight, total);
        let h_last = &s.hs[(WINDOW_STEPS - 1) * n * h..];
        let (grad_head, grad_out) = grad.split_at_mut(l.w_out().start);
        let (grad_w_out, grad_b_out) = grad_out.split_at_mut(N_CLASSES * h);
        softmax_readout::backward(
            &s.z,
            h_last,
            h,
            &p[l.w_out()],
            grad_w_out,
            grad_b_out,
            Some(&mut s.dh),
        );
        s.dc.fill(T::ZERO);
        for t in (0..WINDOW_STEPS).rev() {
            let gates = &mut s.gates[t * n * g..(t + 1) * n * g];
            let c_prev = (t > 0).then(|| &s.cs[(t - 1) * n * h..t * n * h]);
            let tanh_c = &s.tanh_c[t * n * h..(t + 1) * n * h];
            for i in 0..n {
                let rows = i * h..(i + 1) * h;
                cell::backward(
                    &mut gates[i * g..(i + 1) * g],
                    c_prev.map(|c| &c[rows.clone()]),
                    &tanh_c[rows.clone()],
                    &s.dh[rows.clone()],
                    &mut s.dc[rows],
                );
            }
            if t > 0 {
                gemm(
                    n,
                    g,
                    h,
                    T::ONE,
                    MatRef::rows(gates, g),
                    MatRef::rows(&p[l.w_hh()], h),
                    T::ZERO,
                    MatMut::rows(&mut s.dh, h),
                );
            }
        }
        let (grad_w_ih, rest) = grad_head.split_at_mut(l.w_hh().start);
        let (grad_w_hh, grad_b) = rest.split_at_mut(g * h);
        gemm(
            g,
            (WINDOW_STEPS - 1) * n,
            h,
            T::ONE,
            MatRef::transposed(&s.gates[n * g..], g),
            MatRef::rows(&s.hs[..(WINDOW_STEPS - 1) * n * h], h),
            T::ONE,
            MatMut::rows(grad_w_hh, h),
        );
        gemm(
            g,
            WINDOW_STEPS * n,
            N_FEATURES,
            T::ONE,
            MatRef::transposed(&s.gates, g),
            MatRef::rows(&s.xt, N_FEATURES),
            T::ONE,
            MatMut::rows(grad_w_ih, N_FEATURES),
        );
        for row in s.gates.chunks_exact(g) {
            for (gb, &d) in grad_b.iter_mut().zip(row) {
                *gb = *gb + d;
            }
        }
        loss
    }
}

impl Lstm<f32> {
    /// The parameters as named row-major arrays (see the module docs for the names).
    pub fn named_arrays(&self) -> Vec<NamedArray> {
        self.layout
            .tensors()
            .into_iter()
            .map(|(name, range, shape)| named::array(name, &shape, &self.params[range]))
            .collect()
    }

    /// An LSTM from the named arrays of a model file; says which array is missing or misshapen.
    pub fn from_named_arrays(config: LstmConfig, arrays: &[NamedArray]) -> Result<Self, LstmError> {
        let layout = LstmLayout::new(config.hidden).ok_or(LstmError::ZeroHidden(config.hidden))?;
        let tensors = layout.tensors();
        let names: Vec<&str> = tensors.iter().map(|t| t.0).collect();
        named::reject_unknown(arrays, &names)?;
        let mut params = Vec::with_capacity(layout.len());
        for (name, _, shape) in &tensors {
            params.extend_from_slice(named::find(arrays, name, shape)?);
        }
        Self::from_parts(config, params)
    }
}

impl Storable for Lstm<f32> {
    fn architecture(&self) -> Architecture {
        Architecture::Lstm(self.config().clone())
    }

    fn weights(&self) -> Vec<NamedArray> {
        self.named_arrays()
    }
}

impl Classifier for Lstm<f32> {
    fn params(&self) -> &[f32] {
        &self.params
    }

    fn params_mut(&mut self) -> &mut [f32] {
        &mut self.params
    }

    fn loss_grad(&mut self, batch: &Batch, grad: &mut [f32]) -> f32 {
        self.loss_and_grad(batch.x, batch.y, batch.weight, grad) as f32
    }

    fn predict_proba(&mut self, x: &[f32], probs: &mut [f32]) {
        self.probabilities(x, probs);
    }
}
