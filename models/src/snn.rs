//! The paper's SNN (DESIGN §3.1): `Linear(5 → 24)`, 24 LIF neurons over 12 steps, spike rate,
//! `Linear(24 → 3)`, softmax; trained by surrogate-gradient back-propagation through time.
//!
//! Forward pass, per window, with snnTorch `Leaky` semantics (delayed reset, `u_0 = 0`):
//!
//! ```text
//! I_t     = W1 x_t + b1                          (5 → 24)
//! r_t     = S(u_{t-1} − θ)                       reset from the previous step (= s_{t-1})
//! u_t     = β u_{t-1} + I_t − r_t θ              ResetMode::Subtract (default)
//!         = β (1 − r_t) u_{t-1} + I_t            ResetMode::Zero
//!         = β u_{t-1} + I_t                      ResetMode::None
//! s_t     = S(u_t − θ)                           S = Heaviside, H(x) = 1 if x > 0
//! rate    = (1/12) Σ_t s_t
//! z       = W2 rate + b2                         (24 → 3)
//! p       = softmax(z),  L = Σ_i w_i (−log p_i[y_i]) / Σ_i w_i
//! ```
//!
//! The membrane update is the engine's LIF kernel ([`Lif::integrate`], delayed reset) in f32 or
//! f64 with graded resets ([`Graded`]: `r_t` is real-valued under the smooth
//! [`SpikeFn::Sigmoid`]); binary spikes are its `H(u − θ)`. So the trainer and the engine's
//! executors run the same step, operation for operation.
//!
//! β is `clamp(β, 0, 1)` as in snnTorch; learnable only with [`SnnConfig::learn_beta`].
//! Backward pass: exact BPTT of the equations above where `dS/du` is replaced by the
//! [`SpikeFn`]'s derivative (the surrogate). As in snnTorch the reset `r_t` is detached
//! (treated as a constant) unless [`SnnConfig::detach_reset`] is false, in which case the
//! gradient also flows through `r_t` with the same derivative.
//!
//! The spike function is pluggable: [`SpikeFn::Sigmoid`] replaces the Heaviside by a smooth
//! `σ(k (u − θ))` in the forward pass *and* uses its true derivative, so that the whole
//! backward pass can be checked against finite differences; the surrogates only swap that
//! derivative.
//!
//! # Parameter layout (the flat vector of [`Classifier::params`])
//!
//! | range     | name | shape   | meaning                                   |
//! |-----------|------|---------|-------------------------------------------|
//! | 0..120    | `w1` | `[24][5]` | row-major, `w1[h][f]` (PyTorch `fc1.weight`) |
//! | 120..144  | `b1` | `[24]`  | `fc1.bias`                                |
//! | 144..216  | `w2` | `[3][24]` | row-major, `w2[c][h]` (PyTorch `fc2.weight`) |
//! | 216..219  | `b2` | `[3]`   | `fc2.bias`                                |
//! | 219       | `beta` | `[1]` | only when `learn_beta` (220 parameters)   |
//!
//! Initialisation mirrors PyTorch `nn.Linear`: every weight and bias of a layer with `fan_in`
//! inputs is drawn from `U(−1/√fan_in, 1/√fan_in)` (seeded ChaCha8).
//!
//! # Speed
//! Each window is processed forward and backward at once (the loss is a sum over windows), with
//! the neuron dimension (24) innermost and contiguous in fixed-size arrays, so the loops
//! auto-vectorise on baseline x86-64 (SSE2) and nothing is allocated per batch.

#![allow(
    clippy::needless_range_loop,
    reason = "indexed loops over fixed-size [_; 24] arrays are the vectorisable kernel form"
)]

pub mod store;
use crate::classifier::{Batch, Classifier};
use crate::numeric::{Real, softmax};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use spikelane_datasets::{N_CLASSES, N_FEATURES, WINDOW_STEPS};
use spikelane_engine::{
    BuildError, Graded, InputKind, Lif, LifMath, LifParams, Network, NetworkBuilder, ReadoutKind,
    ResetMode, ResetTiming, Source,
};

/// Hidden LIF neurons (the paper's 24).
pub const HIDDEN: usize = 24;
/// Parameters with β fixed: 24·5 + 24 + 3·24 + 3.
pub const N_PARAMS: usize = HIDDEN * N_FEATURES + HIDDEN + N_CLASSES * HIDDEN + N_CLASSES;

const OFF_W1: usize = 0;
const OFF_B1: usize = OFF_W1 + HIDDEN * N_FEATURES;
const OFF_W2: usize = OFF_B1 + HIDDEN;
const OFF_B2: usize = OFF_W2 + N_CLASSES * HIDDEN;
const OFF_BETA: usize = OFF_B2 + N_CLASSES;
const WINDOW_LEN: usize = WINDOW_STEPS * N_FEATURES;

/// The spike non-linearity `S` and the derivative used for it in the backward pass.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum SpikeFn {
    /// Heaviside forward; snnTorch `surrogate.atan(alpha)` backward:
    /// `dS/du = (α/2) / (1 + (π α (u − θ) / 2)²)`; α = 2 gives `1 / (1 + (π (u − θ))²)`.
    Atan { alpha: f32 },
    /// Heaviside forward; snnTorch `surrogate.fast_sigmoid(slope)` backward:
    /// `dS/du = 1 / (1 + slope |u − θ|)²`.
    FastSigmoid { slope: f32 },
    /// Smooth forward `S(x) = σ(k x)` with its true derivative `k σ (1 − σ)`: not a spiking
    /// model, it exists so that the backward pass can be checked by finite differences.
    Sigmoid { k: f32 },
}

impl SpikeFn {
    /// True when the forward pass emits binary spikes (so the model can run on the engine).
    pub fn is_binary(self) -> bool {
        !matches!(self, SpikeFn::Sigmoid { .. })
    }
}

/// Hyper-parameters of the SNN.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SnnConfig {
    /// Membrane decay β (initial value when learnable); clamped to [0, 1] in the forward pass.
    pub beta: f32,
    /// Firing threshold θ.
    pub threshold: f32,
    /// What a spike does to the membrane (snnTorch `reset_mechanism`); delayed timing.
    pub reset: ResetMode,
    pub spike: SpikeFn,
    /// Train β as the 220th parameter.
    pub learn_beta: bool,
    /// Treat the reset `r_t` as a constant in the backward pass (snnTorch's behaviour).
    pub detach_reset: bool,
}

impl Default for SnnConfig {
    /// The paper's / snnTorch's defaults: β = 0.9, θ = 1, subtractive reset, atan(α = 2),
    /// β fixed, reset detached.
    fn default() -> Self {
        SnnConfig {
            beta: 0.9,
            threshold: 1.0,
            reset: ResetMode::Subtract,
            spike: SpikeFn::Atan { alpha: 2.0 },
            learn_beta: false,
            detach_reset: true,
        }
    }
}

impl SnnConfig {
    /// Length of the flat parameter vector (219, or 220 with a learnable β).
    pub fn n_params(&self) -> usize {
        N_PARAMS + usize::from(self.learn_beta)
    }

    /// Checks every field's range: β in [0, 1], θ finite and > 0, the spike function's
    /// parameter (`spike.alpha`, `spike.slope`, `spike.k`) finite and > 0.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad = |field, value: f32, expected| ConfigError {
            field,
            value: f64::from(value),
            expected,
        };
        if !(0.0..=1.0).contains(&self.beta) {
            return Err(bad("beta", self.beta, "a number in [0, 1]"));
        }
        if !(self.threshold.is_finite() && self.threshold > 0.0) {
            return Err(bad("threshold", self.threshold, "a finite number > 0"));
        }
        let (field, value) = match self.spike {
            SpikeFn::Atan { alpha } => ("spike.alpha", alpha),
            SpikeFn::FastSigmoid { slope } => ("spike.slope", slope),
            SpikeFn::Sigmoid { k } => ("spike.k", k),
        };
        if !(value.is_finite() && value > 0.0) {
            return Err(bad(field, value, "a finite number > 0"));
        }
        Ok(())
    }
}

/// A hyper-parameter outside its range: which, its value and what was expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field} is {value}, expected {expected}")]
pub struct ConfigError {
    pub field: &'static str,
    pub value: f64,
    pub expected: &'static str,
}

/// The paper's SNN: its configuration and flat parameters (layout in the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Snn {
    config: SnnConfig,
    params: Vec<f32>,
    /// Weight λ of the spike-count regulariser in the training loss (0: none); see
    /// [`Snn::with_spike_penalty`]. A training setting, not stored in model files.
    spike_penalty: f32,
}

/// Everything one window does inside the SNN (for inspection and engine comparisons).
#[derive(Debug, Clone, PartialEq)]
pub struct SnnTrace {
    /// Membrane potential `u_t[h]` after each step.
    pub membrane: [[f32; HIDDEN]; WINDOW_STEPS],
    /// Spike output `s_t[h]` of each step (0 or 1 for binary spike functions).
    pub spikes: [[f32; HIDDEN]; WINDOW_STEPS],
    /// Readout logits `z`.
    pub logits: [f32; N_CLASSES],
}

impl Snn {
    /// A model initialised like PyTorch `nn.Linear` from `seed`.
    pub fn new(config: SnnConfig, seed: u64) -> Snn {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut params = vec![0f32; config.n_params()];
        let bound1 = 1.0 / (N_FEATURES as f32).sqrt();
        let bound2 = 1.0 / (HIDDEN as f32).sqrt();
        for (i, p) in params[..OFF_BETA].iter_mut().enumerate() {
            let bound = if i < OFF_W2 { bound1 } else { bound2 };
            *p = rng.random_range(-bound..bound);
        }
        if config.learn_beta {
            params[OFF_BETA] = config.beta;
        }
        Snn {
            config,
            params,
            spike_penalty: 0.0,
        }
    }

    /// A model with the given flat parameters; `None` when the length does not match.
    pub fn from_params(config: SnnConfig, params: Vec<f32>) -> Option<Snn> {
        (params.len() == config.n_params()).then_some(Snn {
            config,
            params,
            spike_penalty: 0.0,
        })
    }

    /// The model trained with the loss `NLL + λ · r̄`, where `r̄ = (1/(T·H)) Σ_t Σ_h s_t[h]` is
    /// the window's mean firing rate (weighted over the batch like the NLL): a spike-count
    /// regulariser that trades accuracy for fewer spikes. `λ` must be finite and ≥ 0.
    pub fn with_spike_penalty(mut self, lambda: f32) -> Snn {
        self.spike_penalty = lambda;
        self
    }

    /// The spike penalty λ of the training loss.
    pub fn spike_penalty(&self) -> f32 {
        self.spike_penalty
    }

    /// The hyper-parameters.
    pub fn config(&self) -> &SnnConfig {
        &self.config
    }

    /// The β in use: the learned one when learnable, clamped to [0, 1].
    pub fn beta(&self) -> f32 {
        let beta = if self.config.learn_beta {
            self.params[OFF_BETA]
        } else {
            self.config.beta
        };
        beta.clamp(0.0, 1.0)
    }

    /// `w1[h][f]`, row-major `[24][5]`.
    pub fn w1(&self) -> &[f32] {
        &self.params[OFF_W1..OFF_B1]
    }
    /// `b1[h]`, `[24]`.
    pub fn b1(&self) -> &[f32] {
        &self.params[OFF_B1..OFF_W2]
    }
    /// `w2[c][h]`, row-major `[3][24]`.
    pub fn w2(&self) -> &[f32] {
        &self.params[OFF_W2..OFF_B2]
    }
    /// `b2[c]`, `[3]`.
    pub fn b2(&self) -> &[f32] {
        &self.params[OFF_B2..OFF_BETA]
    }

    /// Runs one normalised window (`x[t * 5 + f]`, length 60) and returns its full trace.
    pub fn trace(&self, x: &[f32]) -> SnnTrace {
        let k = Kernel::<f32>::new(&self.params, &self.config);
        let mut u = [[0f32; HIDDEN]; WINDOW_STEPS];
        let mut s = [[0f32; HIDDEN]; WINDOW_STEPS];
        let rate = k.forward(x, &mut u, &mut s);
        SnnTrace {
            membrane: u,
            spikes: s,
            logits: k.logits(&rate),
        }
    }
}

/// One input current or membrane row of the 24 hidden neurons.
pub type HiddenRow = [f32; HIDDEN];

/// The f32 forward pass of an [`Snn`] with its parameters unpacked once, for callers that run
/// many single windows (streaming), split into its stages so that a caller holding the input
/// currents of the last 12 steps computes each `I_t = W1 x_t + b1` once:
/// `proba_from_currents(current(x_0), …, current(x_11))` is, bit for bit,
/// [`Classifier::predict_proba`] of the window `x` (the same kernel code, in the same order).
#[derive(Debug, Clone)]
pub struct SnnForward {
    kernel: Kernel<f32>,
}

impl Snn {
    /// The prepared forward pass of this model.
    pub fn forward(&self) -> SnnForward {
        SnnForward {
            kernel: Kernel::new(&self.params, &self.config),
        }
    }
}

impl SnnForward {
    /// `I_t = W1 x_t + b1` of one normalised step.
    #[inline]
    pub fn current(&self, x_t: &[f32; N_FEATURES]) -> HiddenRow {
        self.kernel.current(x_t)
    }

    /// One LIF step from the state `(u, s)` of the previous step (`u_0 = s_0 = 0`).
    #[inline]
    pub fn step(&self, current: &HiddenRow, u: &mut HiddenRow, s: &mut HiddenRow) {
        self.kernel.membrane_step(current, u, s);
    }

    /// `softmax(W2 rate + b2)`.
    #[inline]
    pub fn proba_from_rate(&self, rate: &HiddenRow) -> [f32; N_CLASSES] {
        softmax(&self.kernel.logits(rate))
    }

    /// The class probabilities of the window whose 12 input currents are given, oldest first
    /// (the neurons start at rest; `rate = (1/12) Σ_t s_t`).
    #[inline]
    pub fn proba_from_currents<'a>(
        &self,
        currents: impl IntoIterator<Item = &'a HiddenRow>,
    ) -> [f32; N_CLASSES] {
        let mut u = [0f32; HIDDEN];
        let mut s = [0f32; HIDDEN];
        let mut count = [0f32; HIDDEN];
        for current in currents {
            self.kernel.membrane_step(current, &mut u, &mut s);
            for h in 0..HIDDEN {
                count[h] += s[h];
            }
        }
        let steps = WINDOW_STEPS as f32;
        self.proba_from_rate(&count.map(|c| c / steps))
    }
}

/// Why an SNN cannot run on the engine.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("the Sigmoid spike function is a gradient-check device, not a spiking model")]
    NotSpiking,
    #[error(transparent)]
    Build(#[from] BuildError),
}

impl Snn {
    /// The same network for the engine: input group `features` (5 real values, fed every
    /// step), projection `fc1` (W1, b1) onto population `lif` (24 LIF neurons with this β, θ and
    /// reset, delayed reset timing), readout `fc2` (W2, b2) of the spike rate. The engine's dense
    /// executor then reproduces [`Snn::trace`]'s spikes and logits bit for bit.
    pub fn to_network(&self) -> Result<Network, ExportError> {
        if !self.config.spike.is_binary() {
            return Err(ExportError::NotSpiking);
        }
        let lif = LifParams::new(self.beta(), self.config.threshold)
            .with_reset(self.config.reset)
            .with_timing(ResetTiming::Delayed);
        let mut b = NetworkBuilder::new();
        let input = b.input("features", N_FEATURES, InputKind::Real);
        let hidden = b.population("lif", HIDDEN, lif);
        b.projection(
            "fc1",
            Source::Input(input),
            hidden,
            self.w1().to_vec(),
            self.b1().to_vec(),
        );
        b.readout(
            "fc2",
            hidden,
            ReadoutKind::SpikeRate,
            self.w2().to_vec(),
            self.b2().to_vec(),
        );
        Ok(b.build()?)
    }
}

impl Classifier for Snn {
    fn params(&self) -> &[f32] {
        &self.params
    }

    fn params_mut(&mut self) -> &mut [f32] {
        &mut self.params
    }

    fn loss_grad(&mut self, batch: &Batch, grad: &mut [f32]) -> f32 {
        loss_grad_generic(
            &self.params,
            &self.config,
            lit(self.spike_penalty),
            batch,
            grad,
        )
    }

    fn predict_proba(&mut self, x: &[f32], probs: &mut [f32]) {
        let k = Kernel::<f32>::new(&self.params, &self.config);
        let mut u = [[0f32; HIDDEN]; WINDOW_STEPS];
        let mut s = [[0f32; HIDDEN]; WINDOW_STEPS];
        for (xi, pi) in x
            .chunks_exact(WINDOW_LEN)
            .zip(probs.chunks_exact_mut(N_CLASSES))
        {
            let rate = k.forward(xi, &mut u, &mut s);
            let p = softmax(&k.logits(&rate));
            pi.copy_from_slice(&p);
        }
    }
}

#[inline(always)]
fn lit<T: Real>(v: f32) -> T {
    <T as From<f32>>::from(v)
}

/// Loss and gradient of the SNN with parameters `params` in precision `T` (see
/// [`Classifier::loss_grad`]). `grad` is overwritten.
pub(crate) fn loss_grad_generic<T: Real>(
    params: &[T],
    config: &SnnConfig,
    spike_penalty: T,
    batch: &Batch,
    grad: &mut [T],
) -> T {
    let k = Kernel::new(params, config);
    let mut acc = Grads::<T>::zero();
    let total_weight: T = match batch.weight {
        Some(w) => w.iter().fold(T::zero(), |a, &v| a + lit(v)),
        None => lit(batch.len() as f32),
    };
    let mut loss = T::zero();
    let mut u = [[T::zero(); HIDDEN]; WINDOW_STEPS];
    let mut s = [[T::zero(); HIDDEN]; WINDOW_STEPS];
    if total_weight > T::zero() {
        let inv_total = T::one() / total_weight;
        for (i, xi) in batch.x.chunks_exact(WINDOW_LEN).enumerate() {
            let wi: T = batch.weight.map_or(T::one(), |w| lit(w[i]));
            let scale = wi * inv_total;
            let rate = k.forward(xi, &mut u, &mut s);
            let z = k.logits(&rate);
            let p = softmax(&z);
            let y = usize::from(batch.y[i]);
            loss = loss - scale * p[y].ln();
            // λ · r̄ with r̄ the mean of the rates, so ∂/∂s_t[h] = λ · scale / (T · H).
            let mean_rate = rate.iter().fold(T::zero(), |a, &r| a + r) / lit(HIDDEN as f32);
            loss = loss + spike_penalty * scale * mean_rate;
            let ds_penalty = spike_penalty * scale / lit((HIDDEN * WINDOW_STEPS) as f32);
            let mut dz = [T::zero(); N_CLASSES];
            for c in 0..N_CLASSES {
                let onehot = if c == y { T::one() } else { T::zero() };
                dz[c] = scale * (p[c] - onehot);
            }
            let upstream = Upstream { dz, ds_penalty };
            k.backward(xi, &u, &s, &rate, &upstream, &mut acc);
        }
    }
    acc.write(config, &k, grad);
    loss
}

/// The parameters unpacked into compute-friendly layouts (W1 transposed to `[f][h]`).
#[derive(Debug, Clone)]
struct Kernel<T> {
    w1t: [[T; HIDDEN]; N_FEATURES],
    b1: [T; HIDDEN],
    w2: [[T; HIDDEN]; N_CLASSES],
    b2: [T; N_CLASSES],
    /// β (clamped), θ and the reset mode, with delayed timing.
    lif: Lif<T>,
    /// 1 when `β` lies in [0, 1] (the clamp passes the gradient), else 0.
    beta_gate: T,
    spike: SpikeFn,
    detach_reset: bool,
    learn_beta: bool,
}

/// What the loss sends into one window's backward pass: `∂L/∂z` and the spike penalty's
/// `∂L/∂s_t[h]` (the same for every step and neuron).
struct Upstream<T> {
    dz: [T; N_CLASSES],
    ds_penalty: T,
}

/// Accumulated gradients in the kernel's layouts.
struct Grads<T> {
    w1t: [[T; HIDDEN]; N_FEATURES],
    b1: [T; HIDDEN],
    w2: [[T; HIDDEN]; N_CLASSES],
    b2: [T; N_CLASSES],
    beta: T,
}

impl<T: Real> Grads<T> {
    fn zero() -> Self {
        Grads {
            w1t: [[T::zero(); HIDDEN]; N_FEATURES],
            b1: [T::zero(); HIDDEN],
            w2: [[T::zero(); HIDDEN]; N_CLASSES],
            b2: [T::zero(); N_CLASSES],
            beta: T::zero(),
        }
    }

    /// Writes the gradients in the flat parameter layout.
    fn write(&self, config: &SnnConfig, k: &Kernel<T>, grad: &mut [T]) {
        for h in 0..HIDDEN {
            for f in 0..N_FEATURES {
                grad[OFF_W1 + h * N_FEATURES + f] = self.w1t[f][h];
            }
        }
        grad[OFF_B1..OFF_W2].copy_from_slice(&self.b1);
        for c in 0..N_CLASSES {
            grad[OFF_W2 + c * HIDDEN..OFF_W2 + (c + 1) * HIDDEN].copy_from_slice(&self.w2[c]);
        }
        grad[OFF_B2..OFF_BETA].copy_from_slice(&self.b2);
        if config.learn_beta {
            grad[OFF_BETA] = self.beta * k.beta_gate;
        }
    }
}

impl<T: Real> Kernel<T> {
    /// The engine kernel's arithmetic: `T` with graded resets.
    const GRADED: Graded<T> = Graded::new();

    fn new(params: &[T], config: &SnnConfig) -> Self {
        let mut w1t = [[T::zero(); HIDDEN]; N_FEATURES];
        for (h, row) in params[OFF_W1..OFF_B1].chunks_exact(N_FEATURES).enumerate() {
            for (f, &w) in row.iter().enumerate() {
                w1t[f][h] = w;
            }
        }
        let mut w2 = [[T::zero(); HIDDEN]; N_CLASSES];
        for (c, row) in params[OFF_W2..OFF_B2].chunks_exact(HIDDEN).enumerate() {
            w2[c].copy_from_slice(row);
        }
        let raw_beta: T = if config.learn_beta {
            params[OFF_BETA]
        } else {
            lit(config.beta)
        };
        let inside = raw_beta >= T::zero() && raw_beta <= T::one();
        Kernel {
            w1t,
            b1: params[OFF_B1..OFF_W2]
                .try_into()
                .expect("b1 has HIDDEN entries"),
            w2,
            b2: params[OFF_B2..OFF_BETA]
                .try_into()
                .expect("b2 has N_CLASSES entries"),
            lif: Lif {
                beta: raw_beta.max(T::zero()).min(T::one()),
                theta: lit(config.threshold),
                reset: config.reset,
                timing: ResetTiming::Delayed,
            },
            beta_gate: if inside { T::one() } else { T::zero() },
            spike: config.spike,
            detach_reset: config.detach_reset,
            learn_beta: config.learn_beta,
        }
    }

    /// `S(u − θ)` of one value.
    #[cfg(test)]
    fn spike(&self, u: T) -> T {
        let mut out = [T::zero(); HIDDEN];
        self.spike_row(&[u; HIDDEN], &mut out);
        out[0]
    }

    /// `dS/du` of one value.
    #[cfg(test)]
    fn spike_grad(&self, u: T) -> T {
        let mut out = [T::zero(); HIDDEN];
        self.spike_grad_row(&[u; HIDDEN], &mut out);
        out[0]
    }

    /// `out[h] = S(u[h] − θ)` (the kernel's `H` for binary spike functions); the match sits
    /// outside the loop so that each arm vectorises.
    #[inline(always)]
    fn spike_row(&self, u: &[T; HIDDEN], out: &mut [T; HIDDEN]) {
        let theta = self.lif.theta;
        match self.spike {
            SpikeFn::Atan { .. } | SpikeFn::FastSigmoid { .. } => {
                for h in 0..HIDDEN {
                    out[h] = Self::GRADED.fires(u[h], theta);
                }
            }
            SpikeFn::Sigmoid { k } => {
                let k = lit::<T>(k);
                for h in 0..HIDDEN {
                    out[h] = T::one() / (T::one() + (-(k * (u[h] - theta))).exp());
                }
            }
        }
    }

    /// `out[h] = dS/du` at `u[h]` (the surrogate for binary spike functions).
    #[inline(always)]
    fn spike_grad_row(&self, u: &[T; HIDDEN], out: &mut [T; HIDDEN]) {
        let theta = self.lif.theta;
        match self.spike {
            SpikeFn::Atan { alpha } => {
                let half = lit::<T>(alpha * 0.5);
                let scale = lit::<T>(std::f32::consts::PI) * half;
                for h in 0..HIDDEN {
                    let a = scale * (u[h] - theta);
                    out[h] = half / (T::one() + a * a);
                }
            }
            SpikeFn::FastSigmoid { slope } => {
                let slope = lit::<T>(slope);
                for h in 0..HIDDEN {
                    let d = T::one() + slope * (u[h] - theta).abs();
                    out[h] = T::one() / (d * d);
                }
            }
            SpikeFn::Sigmoid { k } => {
                let k = lit::<T>(k);
                for h in 0..HIDDEN {
                    let sig = T::one() / (T::one() + (-(k * (u[h] - theta))).exp());
                    out[h] = k * sig * (T::one() - sig);
                }
            }
        }
    }

    /// `I_t = W1 x_t + b1`, accumulated from `b1` in feature order.
    #[inline(always)]
    fn current(&self, xt: &[f32]) -> [T; HIDDEN] {
        let mut current = self.b1;
        for (f, &xf) in xt.iter().enumerate() {
            let xf: T = lit(xf);
            for h in 0..HIDDEN {
                current[h] = current[h] + self.w1t[f][h] * xf;
            }
        }
        current
    }

    /// One LIF step of the row: `u ← β u + I − s θ` (or the configured reset: the kernel's
    /// [`Lif::integrate`] with the previous spikes as resets), then `s ← S(u − θ)`.
    #[inline(always)]
    fn membrane_step(&self, current: &[T; HIDDEN], u: &mut [T; HIDDEN], s: &mut [T; HIDDEN]) {
        self.lif.specialise(
            #[inline(always)]
            |lif| self.step_row(&lif, current, u, s),
        );
    }

    /// [`membrane_step`](Self::membrane_step) with `lif`, whose reset mode is a constant where
    /// [`Lif::specialise`] inlines this, so that the loop has no branch on it and vectorises.
    #[inline(always)]
    fn step_row(
        &self,
        lif: &Lif<T>,
        current: &[T; HIDDEN],
        u: &mut [T; HIDDEN],
        s: &mut [T; HIDDEN],
    ) {
        for h in 0..HIDDEN {
            u[h] = lif.integrate(&Self::GRADED, u[h], s[h], current[h]);
        }
        self.spike_row(u, s);
    }

    /// Runs the 12 steps of window `x` (`x[t * 5 + f]`); stores `u_t` and `s_t`, returns the
    /// spike rate.
    #[inline]
    fn forward(
        &self,
        x: &[f32],
        u_hist: &mut [[T; HIDDEN]; WINDOW_STEPS],
        s_hist: &mut [[T; HIDDEN]; WINDOW_STEPS],
    ) -> [T; HIDDEN] {
        let mut u = [T::zero(); HIDDEN];
        let mut s = [T::zero(); HIDDEN];
        let mut count = [T::zero(); HIDDEN];
        // The reset mode is decided once per window.
        self.lif.specialise(
            #[inline(always)]
            |lif| {
                for (t, xt) in x.chunks_exact(N_FEATURES).enumerate() {
                    let current = self.current(xt);
                    self.step_row(&lif, &current, &mut u, &mut s);
                    for h in 0..HIDDEN {
                        count[h] = count[h] + s[h];
                    }
                    u_hist[t] = u;
                    s_hist[t] = s;
                }
            },
        );
        let steps = lit::<T>(WINDOW_STEPS as f32);
        count.map(|c| c / steps)
    }

    /// `z = W2 rate + b2`, accumulated from `b2` in neuron order (as the engine's readout, so
    /// that both give the same logits bit for bit).
    #[inline]
    fn logits(&self, rate: &[T; HIDDEN]) -> [T; N_CLASSES] {
        let mut z = self.b2;
        for c in 0..N_CLASSES {
            for h in 0..HIDDEN {
                z[c] = z[c] + self.w2[c][h] * rate[h];
            }
        }
        z
    }

    /// Back-propagates `dL/dz` of one window through time, accumulating into `g`.
    #[inline]
    fn backward(
        &self,
        x: &[f32],
        u_hist: &[[T; HIDDEN]; WINDOW_STEPS],
        s_hist: &[[T; HIDDEN]; WINDOW_STEPS],
        rate: &[T; HIDDEN],
        upstream: &Upstream<T>,
        g: &mut Grads<T>,
    ) {
        let (dz, ds_penalty) = (&upstream.dz, upstream.ds_penalty);
        let inv_steps = lit::<T>(1.0 / WINDOW_STEPS as f32);
        // dL/ds_t = (1/12) W2ᵀ dz + the spike penalty's constant, the same at every step.
        let mut ds = [T::zero(); HIDDEN];
        for c in 0..N_CLASSES {
            g.b2[c] = g.b2[c] + dz[c];
            for h in 0..HIDDEN {
                g.w2[c][h] = g.w2[c][h] + dz[c] * rate[h];
                ds[h] = ds[h] + self.w2[c][h] * dz[c];
            }
        }
        for d in ds.iter_mut() {
            *d = *d * inv_steps + ds_penalty;
        }
        // carry = dL/du_{t+1} · ∂u_{t+1}/∂u_t, accumulated from the last step backwards.
        let mut carry = [T::zero(); HIDDEN];
        let zero_row = [T::zero(); HIDDEN];
        for t in (0..WINDOW_STEPS).rev() {
            let u = &u_hist[t];
            let u_prev = if t > 0 { &u_hist[t - 1] } else { &zero_row };
            let r = if t > 0 { &s_hist[t - 1] } else { &zero_row };
            let mut du = [T::zero(); HIDDEN];
            self.spike_grad_row(u, &mut du);
            for h in 0..HIDDEN {
                du[h] = ds[h] * du[h] + carry[h];
            }
            // dL/dβ: ∂u_t/∂β = u_{t-1} (subtract, none) or (1 − r_t) u_{t-1} (zero).
            let mut dbeta = T::zero();
            match self.lif.reset {
                _ if !self.learn_beta => {}
                ResetMode::Subtract | ResetMode::None => {
                    for h in 0..HIDDEN {
                        dbeta = dbeta + du[h] * u_prev[h];
                    }
                }
                ResetMode::Zero => {
                    for h in 0..HIDDEN {
                        dbeta = dbeta + du[h] * (T::one() - r[h]) * u_prev[h];
                    }
                }
            }
            g.beta = g.beta + dbeta;
            // I_t = W1 x_t + b1.
            let xt = &x[t * N_FEATURES..(t + 1) * N_FEATURES];
            for h in 0..HIDDEN {
                g.b1[h] = g.b1[h] + du[h];
            }
            for (f, &xf) in xt.iter().enumerate() {
                let xf: T = lit(xf);
                for h in 0..HIDDEN {
                    g.w1t[f][h] = g.w1t[f][h] + du[h] * xf;
                }
            }
            // ∂u_t/∂u_{t-1} with r_t = S(u_{t-1} − θ).
            if t > 0 {
                self.carry_back(&du, u_prev, r, &mut carry);
            }
        }
    }

    /// `carry[h] = du_t[h] · ∂u_t/∂u_{t-1}`.
    #[inline(always)]
    fn carry_back(
        &self,
        du: &[T; HIDDEN],
        u_prev: &[T; HIDDEN],
        r: &[T; HIDDEN],
        carry: &mut [T; HIDDEN],
    ) {
        let (beta, theta) = (self.lif.beta, self.lif.theta);
        match (self.lif.reset, self.detach_reset) {
            (ResetMode::None, _) | (ResetMode::Subtract, true) => {
                for h in 0..HIDDEN {
                    carry[h] = du[h] * beta;
                }
            }
            (ResetMode::Subtract, false) => {
                let mut dr = [T::zero(); HIDDEN];
                self.spike_grad_row(u_prev, &mut dr);
                for h in 0..HIDDEN {
                    carry[h] = du[h] * (beta - theta * dr[h]);
                }
            }
            (ResetMode::Zero, true) => {
                for h in 0..HIDDEN {
                    carry[h] = du[h] * beta * (T::one() - r[h]);
                }
            }
            (ResetMode::Zero, false) => {
                let mut dr = [T::zero(); HIDDEN];
                self.spike_grad_row(u_prev, &mut dr);
                for h in 0..HIDDEN {
                    let d = beta * (T::one() - r[h]) - beta * u_prev[h] * dr[h];
                    carry[h] = du[h] * d;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random_batch(n: usize, seed: u64) -> (Vec<f32>, Vec<u8>, Vec<f32>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let x = (0..n * WINDOW_LEN)
            .map(|_| rng.random_range(-1.5f32..1.5))
            .collect();
        let y = (0..n).map(|_| rng.random_range(0..3u8)).collect();
        let w = (0..n).map(|_| rng.random_range(0.5f32..2.0)).collect();
        (x, y, w)
    }

    #[test]
    fn prepared_forward_matches_predict_proba_bit_for_bit() {
        for (reset, seed) in [
            (ResetMode::Subtract, 1),
            (ResetMode::Zero, 2),
            (ResetMode::None, 3),
        ] {
            let config = SnnConfig {
                reset,
                ..SnnConfig::default()
            };
            let mut snn = Snn::new(config, seed);
            let (x, _, _) = random_batch(16, seed);
            let mut expected = vec![0f32; 16 * N_CLASSES];
            snn.predict_proba(&x, &mut expected);
            let fwd = snn.forward();
            for (xi, want) in x
                .chunks_exact(WINDOW_LEN)
                .zip(expected.chunks_exact(N_CLASSES))
            {
                let currents: Vec<HiddenRow> = xi
                    .chunks_exact(N_FEATURES)
                    .map(|xt| fwd.current(xt.try_into().unwrap()))
                    .collect();
                assert_eq!(fwd.proba_from_currents(&currents), want);
            }
        }
    }

    /// Parameters scaled so that neurons cross threshold often (a real test of the reset paths).
    fn active_params(config: &SnnConfig, seed: u64) -> Vec<f64> {
        let snn = Snn::new(*config, seed);
        snn.params()
            .iter()
            .enumerate()
            .map(|(i, &p)| {
                let p = f64::from(p);
                if i < OFF_W2 { p * 3.0 + 0.2 } else { p }
            })
            .collect()
    }

    fn loss64(params: &[f64], config: &SnnConfig, penalty: f64, batch: &Batch) -> f64 {
        let mut g = vec![0f64; params.len()];
        loss_grad_generic(params, config, penalty, batch, &mut g)
    }

    /// Central finite differences in f64 against the analytic gradient, for every parameter.
    fn check_gradient(config: SnnConfig) {
        check_gradient_with(config, 0.0);
    }

    /// [`check_gradient`] of the loss with the spike penalty `penalty`.
    fn check_gradient_with(config: SnnConfig, penalty: f64) {
        let (x, y, w) = random_batch(6, 11);
        let batch = Batch {
            x: &x,
            y: &y,
            weight: Some(&w),
        };
        let params = active_params(&config, 3);
        let mut grad = vec![0f64; params.len()];
        loss_grad_generic(&params, &config, penalty, &batch, &mut grad);
        // Check the model actually spikes and is not saturated.
        let snn = Snn::from_params(config, params.iter().map(|&p| p as f32).collect()).unwrap();
        let tr = snn.trace(&x[..WINDOW_LEN]);
        let active: f32 = tr.spikes.iter().flatten().filter(|&&s| s > 0.5).count() as f32;
        assert!(active > 10.0 && active < 280.0, "spikes {active}");
        let h = 1e-5;
        let mut worst = 0f64;
        for i in 0..params.len() {
            let mut p = params.clone();
            p[i] = params[i] + h;
            let lp = loss64(&p, &config, penalty, &batch);
            p[i] = params[i] - h;
            let lm = loss64(&p, &config, penalty, &batch);
            let fd = (lp - lm) / (2.0 * h);
            // Relative error, with a floor far below typical gradients (~1e-2) so that tiny
            // gradients are judged by the finite differences' own round-off (~1e-10).
            let err = (fd - grad[i]).abs() / (fd.abs() + grad[i].abs()).max(1e-4);
            worst = worst.max(err);
            assert!(
                err < 1e-5,
                "{config:?}: param {i}: analytic {} vs finite difference {fd} (rel {err})",
                grad[i]
            );
        }
        assert!(worst.is_finite());
    }

    fn smooth(reset: ResetMode, learn_beta: bool) -> SnnConfig {
        SnnConfig {
            beta: 0.8,
            spike: SpikeFn::Sigmoid { k: 3.0 },
            reset,
            learn_beta,
            detach_reset: false,
            ..SnnConfig::default()
        }
    }

    #[test]
    fn gradient_matches_finite_differences_subtract() {
        check_gradient(smooth(ResetMode::Subtract, true));
    }

    #[test]
    fn gradient_matches_finite_differences_zero() {
        check_gradient(smooth(ResetMode::Zero, true));
    }

    #[test]
    fn gradient_matches_finite_differences_none() {
        check_gradient(smooth(ResetMode::None, true));
    }

    #[test]
    fn gradient_matches_finite_differences_fixed_beta() {
        check_gradient(smooth(ResetMode::Subtract, false));
    }

    /// The spike-count regulariser's term, for two reset modes and a large λ (so that a wrong
    /// term would dominate the gradient).
    #[test]
    fn gradient_with_spike_penalty_matches_finite_differences() {
        check_gradient_with(smooth(ResetMode::Subtract, true), 2.5);
        check_gradient_with(smooth(ResetMode::Zero, false), 0.7);
    }

    /// The penalty adds exactly `λ · mean rate` to the loss: by hand on one window whose spike
    /// count is read off the trace.
    #[test]
    fn spike_penalty_adds_lambda_times_the_mean_rate() {
        let config = SnnConfig::default();
        let params = active_params(&config, 3);
        let (x, y, _) = random_batch(1, 4);
        let batch = Batch {
            x: &x,
            y: &y,
            weight: None,
        };
        let snn = Snn::from_params(config, params.iter().map(|&p| p as f32).collect()).unwrap();
        let spikes = snn
            .trace(&x)
            .spikes
            .iter()
            .flatten()
            .filter(|&&v| v > 0.5)
            .count();
        assert!(spikes > 0);
        let base = loss64(&params, &config, 0.0, &batch);
        let with = loss64(&params, &config, 0.5, &batch);
        let mean_rate = spikes as f64 / (WINDOW_STEPS * HIDDEN) as f64;
        assert!(
            (with - base - 0.5 * mean_rate).abs() < 1e-12,
            "{with} {base} {mean_rate}"
        );
    }

    #[test]
    fn detached_reset_equals_attached_without_reset() {
        // With no reset there is no reset path: detaching must not change anything.
        let (x, y, _) = random_batch(5, 2);
        let batch = Batch {
            x: &x,
            y: &y,
            weight: None,
        };
        let mut a = smooth(ResetMode::None, true);
        let params = active_params(&a, 1);
        let mut ga = vec![0f64; params.len()];
        loss_grad_generic(&params, &a, 0.0, &batch, &mut ga);
        a.detach_reset = true;
        let mut gb = vec![0f64; params.len()];
        loss_grad_generic(&params, &a, 0.0, &batch, &mut gb);
        assert_eq!(ga, gb);
    }

    /// One neuron driven once, β = 0.5, θ = 1, atan surrogate, reset detached, β learnable:
    /// `w1[0][0] = 1.5`, `w2[0][0] = 1`, everything else 0; input `x_0[0] = 1`, then 0; label 1.
    /// Neuron 0 gets `I_0 = 1.5` and spikes at step 0 only (every other neuron stays at 0):
    ///
    /// ```text
    /// subtract: u_0 = 1.5, u_1 = 0.75 − 1 = −0.25, u_t = −0.25 · 0.5^(t−1)
    /// zero:     u_0 = 1.5, u_1 = 0.5 (1 − 1) 1.5 = 0, u_t = 0
    /// none:     u_0 = 1.5, u_t = 1.5 · 0.5^t            (u_1 = 0.75 < θ)
    /// ```
    ///
    /// `rate_0 = 1/12`, `z = (1/12, 0, 0)`, `L = −log p_1`, `∂L/∂z_0 = p_0`, so
    /// `ds = ∂L/∂s_t = p_0 / 12` at every step. With the reset detached,
    /// `du_t = ds S'(u_t) + c_{t+1} du_{t+1}` where `c_{t+1} = ∂u_{t+1}/∂u_t` is β for subtract
    /// and none and `β (1 − r_{t+1}) = β (1 − s_t)` for zero (0 at t = 0, β after). Hence
    /// `∂L/∂w1[0][0] = du_0` (only `x_0` is non-zero), `∂L/∂b1[0] = Σ_t du_t` and
    /// `∂L/∂β = Σ_{t≥1} du_t ∂u_t/∂β` with `∂u_t/∂β = u_{t−1}`, or `(1 − r_t) u_{t−1}` for zero
    /// (0 at t = 1 since r_1 = 1, and u_{t−1} = 0 after): zero reset's ∂L/∂β is exactly 0.
    #[test]
    fn detached_reset_gradients_match_a_hand_derivation() {
        // S'(u) = 1 / (1 + (π (u − θ))²); the trainer's π and 1/12 are f32 constants.
        let pi = f64::from(std::f32::consts::PI);
        let twelfth = f64::from(1.0f32 / 12.0);
        let sp = |u: f64| 1.0 / (1.0 + (pi * (u - 1.0)).powi(2));
        let beta = 0.5f64;
        let steps = WINDOW_STEPS;
        for reset in [ResetMode::Subtract, ResetMode::Zero, ResetMode::None] {
            let config = SnnConfig {
                beta: 0.5,
                reset,
                learn_beta: true,
                ..SnnConfig::default()
            };
            let mut params = vec![0f64; config.n_params()];
            params[OFF_W1] = 1.5;
            params[OFF_W2] = 1.0;
            params[OFF_BETA] = beta;
            let mut x = vec![0f32; WINDOW_LEN];
            x[0] = 1.0;
            let batch = Batch {
                x: &x,
                y: &[1],
                weight: None,
            };
            let mut grad = vec![0f64; params.len()];
            loss_grad_generic(&params, &config, 0.0, &batch, &mut grad);

            let u: Vec<f64> = (0..steps)
                .map(|t| match (reset, t) {
                    (_, 0) => 1.5,
                    (ResetMode::Subtract, t) => -0.25 * beta.powi(t as i32 - 1),
                    (ResetMode::Zero, _) => 0.0,
                    (ResetMode::None, t) => 1.5 * beta.powi(t as i32),
                })
                .collect();
            let e = (1.0f64 / 12.0).exp();
            let p0 = e / (e + 2.0);
            let ds = p0 * twelfth;
            // c_{t+1}: the carry from step t + 1 back to t.
            let c = |t: usize| match reset {
                ResetMode::Zero if t == 1 => 0.0,
                _ => beta,
            };
            let mut du = vec![0f64; steps];
            for t in (0..steps).rev() {
                let later = if t + 1 < steps {
                    c(t + 1) * du[t + 1]
                } else {
                    0.0
                };
                du[t] = ds * sp(u[t]) + later;
            }
            let dbeta: f64 = (1..steps)
                .map(|t| match reset {
                    ResetMode::Zero => 0.0,
                    _ => du[t] * u[t - 1],
                })
                .sum();
            let want = [
                ("w1[0][0]", OFF_W1, du[0]),
                ("b1[0]", OFF_B1, du.iter().sum()),
                ("beta", OFF_BETA, dbeta),
            ];
            for (name, i, want) in want {
                assert!(
                    (grad[i] - want).abs() < 1e-12,
                    "{reset:?} {name}: trainer {} vs hand {want}",
                    grad[i]
                );
            }
            // Zero reset: the spike cuts the chain, so w1 sees step 0 alone.
            if reset == ResetMode::Zero {
                assert!((grad[OFF_W1] - ds * sp(1.5)).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn detached_reset_drops_exactly_the_reset_term() {
        // Hand-derived single-neuron check of the carry: du_{t-1} gets β·du_t when detached and
        // (β − θ S'(u_{t-1}))·du_t when not.
        let mut cfg = smooth(ResetMode::Subtract, false);
        let params = active_params(&cfg, 5);
        let k = Kernel::<f64>::new(&params, &cfg);
        let du = [1.0; HIDDEN];
        let u_prev = [0.7; HIDDEN];
        let r = [k.spike(0.7); HIDDEN];
        let mut carry = [0.0; HIDDEN];
        k.carry_back(&du, &u_prev, &r, &mut carry);
        let beta = f64::from(0.8f32);
        let want = beta - k.spike_grad(0.7);
        assert!((carry[0] - want).abs() < 1e-12, "{} vs {want}", carry[0]);
        cfg.detach_reset = true;
        let k = Kernel::<f64>::new(&params, &cfg);
        k.carry_back(&du, &u_prev, &r, &mut carry);
        assert!((carry[0] - beta).abs() < 1e-12);
    }

    #[test]
    fn surrogates_match_snntorch_formulas() {
        let cfg = SnnConfig::default();
        let k = Kernel::<f64>::new(&active_params(&cfg, 0), &cfg);
        // atan, α = 2: 1 / (1 + (π (u − θ))²).
        let u = 1.3f64;
        let want = 1.0 / (1.0 + (std::f64::consts::PI * 0.3).powi(2));
        assert!((k.spike_grad(u) - want).abs() < 1e-6);
        assert_eq!(k.spike(1.0), 0.0, "H(0) = 0");
        assert_eq!(k.spike(1.0 + 1e-9), 1.0);
        let cfg = SnnConfig {
            spike: SpikeFn::FastSigmoid { slope: 25.0 },
            ..cfg
        };
        let k = Kernel::<f64>::new(&active_params(&cfg, 0), &cfg);
        let want = 1.0 / (1.0 + 25.0 * 0.3f64).powi(2);
        assert!((k.spike_grad(0.7) - want).abs() < 1e-6);
    }

    #[test]
    fn f32_and_f64_agree() {
        let cfg = SnnConfig::default();
        let (x, y, _) = random_batch(32, 4);
        let batch = Batch {
            x: &x,
            y: &y,
            weight: None,
        };
        let mut snn = Snn::new(cfg, 9);
        let mut g32 = vec![0f32; N_PARAMS];
        let l32 = snn.loss_grad(&batch, &mut g32);
        let p64: Vec<f64> = snn.params().iter().map(|&p| f64::from(p)).collect();
        let mut g64 = vec![0f64; N_PARAMS];
        let l64 = loss_grad_generic(&p64, &cfg, 0.0, &batch, &mut g64);
        assert!((f64::from(l32) - l64).abs() < 1e-5);
        for (a, b) in g32.iter().zip(&g64) {
            assert!(
                (f64::from(*a) - b).abs() < 1e-4 * (1.0 + b.abs()),
                "{a} vs {b}"
            );
        }
    }

    #[test]
    fn hand_computed_single_neuron_dynamics() {
        // One input feature drives neuron 0 with I = 0.6 per step, β = 0.9, θ = 1, subtract:
        // u1 = 0.6, u2 = 1.14 (spike), u3 = 0.9·1.14 + 0.6 − 1 = 0.626, u4 = 1.1634 (spike).
        let cfg = SnnConfig::default();
        let mut params = vec![0f32; N_PARAMS];
        params[OFF_W1] = 0.6; // w1[0][0]
        let snn = Snn::from_params(cfg, params).unwrap();
        let mut x = vec![0f32; WINDOW_LEN];
        for t in 0..WINDOW_STEPS {
            x[t * N_FEATURES] = 1.0;
        }
        let tr = snn.trace(&x);
        let u: Vec<f32> = tr.membrane.iter().take(4).map(|r| r[0]).collect();
        let want = [0.6, 1.14, 0.626, 1.1634];
        for (a, b) in u.iter().zip(want) {
            assert!((a - b).abs() < 1e-5, "{u:?}");
        }
        let s: Vec<f32> = tr.spikes.iter().take(4).map(|r| r[0]).collect();
        assert_eq!(s, [0.0, 1.0, 0.0, 1.0]);
        assert!(tr.membrane.iter().all(|r| r[1..].iter().all(|&v| v == 0.0)));
    }

    #[test]
    fn probabilities_sum_to_one_and_loss_matches() {
        let (x, y, _) = random_batch(10, 8);
        let mut snn = Snn::new(SnnConfig::default(), 1);
        let mut p = vec![0f32; 30];
        snn.predict_proba(&x, &mut p);
        let mut nll = 0f32;
        for (i, row) in p.chunks(3).enumerate() {
            assert!((row.iter().sum::<f32>() - 1.0).abs() < 1e-5);
            nll -= row[usize::from(y[i])].ln();
        }
        let mut g = vec![0f32; N_PARAMS];
        let loss = snn.loss_grad(
            &Batch {
                x: &x,
                y: &y,
                weight: None,
            },
            &mut g,
        );
        assert!((loss - nll / 10.0).abs() < 1e-5);
    }

    #[test]
    fn init_mirrors_pytorch_linear_bounds_and_is_seeded() {
        let a = Snn::new(SnnConfig::default(), 42);
        let b = Snn::new(SnnConfig::default(), 42);
        assert_eq!(a, b);
        assert_ne!(a, Snn::new(SnnConfig::default(), 43));
        assert_eq!(a.params().len(), 219);
        let b1 = 1.0 / 5f32.sqrt();
        let b2 = 1.0 / 24f32.sqrt();
        assert!(a.w1().iter().chain(a.b1()).all(|v| v.abs() <= b1));
        assert!(a.w2().iter().chain(a.b2()).all(|v| v.abs() <= b2));
        assert!(a.w1().iter().any(|v| v.abs() > b2));
    }
}
