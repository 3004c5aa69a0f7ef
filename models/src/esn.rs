//! The echo state network baseline (DESIGN §3.2): a fixed, seeded reservoir of leaky-integrator
//! units ([`Reservoir`]) and a trainable softmax readout on the final state.
//!
//! ```text
//! h_t = (1 − a) h_{t−1} + a tanh(W_in x_t + W h_{t−1} + b),  h_0 = 0,  t = 1..12
//! z = W_out h_12 + b_out,  p = softmax(z)
//! ```
//! Only the readout is trainable: 3 × (N + 1) parameters, 1,503 for N = 500. Flat layout: `W_out`
//! (3 × N, row-major), then `b_out` (3). Initial readout ~ U(−1/√N, 1/√N) (PyTorch's `Linear`).
//!
//! Two ways to train the readout:
//! - by gradient, through the shared trainer: [`Esn`] implements [`Classifier`]. Its
//!   [`Classifier::loss_grad`] and [`Classifier::predict_proba`] run the reservoir on every
//!   window they are given (sparse and vectorised: about 15 µs of CPU per window, see
//!   `benches/esn_ridge.rs`), unless the window was memoised by [`Esn::cache_states`]: call it
//!   once on the training and validation windows before training, and every epoch after costs
//!   only the readout (a hash look-up and a 1,503-parameter softmax regression per window).
//!   The readout's loss is convex.
//! - in closed form, [`Esn::fit_ridge`]: ridge regression of one-hot targets on `[h_12; 1]` (bias
//!   unpenalised, see [`crate::ridge`]). The readout then outputs regression scores; probabilities
//!   are their softmax (the scores lie near [0, 1], so these probabilities are soft, but their
//!   argmax is the ridge decision). Gradient training may start from the ridge solution.
//!
//! Chosen defaults (documented in [`EsnConfig`]) are the usual ESN starting points, not tuned.
//!
//! In model files ([`Esn::named_arrays`]) the reservoir is stored with the readout, so that a file
//! reproduces its predictions without re-generating anything: `w_in` `[N, 5]`, `b_res` `[N]`,
//! the CSR form of `W` as `w_row_ptr` `[N + 1]`, `w_col` `[nnz]` (indices stored as f32, exact
//! below 2^24) and `w_val` `[nnz]`, then `w_out` `[3, N]` and `b_out` `[3]`. The leak rate is the
//! config's.
#![forbid(unsafe_code)]

mod cache;
mod reservoir;
pub mod spectral;

pub use reservoir::Reservoir;

use crate::classifier::{Batch, Classifier};
use crate::model_file::{Architecture, Storable};
use crate::named::{self, ArrayError, NamedArray};
use crate::numeric::softmax_in_place;
use crate::ridge::{RidgeAccumulator, RidgeError};
use crate::softmax_readout;
use cache::StateCache;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use spikelane_datasets::window::{N_CLASSES, N_FEATURES, WINDOW_STEPS};

/// Windows whose reservoir states one [`Esn`] call holds at once.
pub const CHUNK: usize = 256;

/// Hyper-parameters of the ESN.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EsnConfig {
    /// Reservoir units `N` (default 500, the paper's).
    pub units: usize,
    /// Spectral radius `ρ(W)` the recurrent weights are scaled to (default 0.9: fading memory
    /// over the 12 steps).
    pub spectral_radius: f32,
    /// Leak rate `a ∈ (0, 1]` (default 0.5; 1 = no leak).
    pub leak_rate: f32,
    /// Scale of `W_in ~ U(−s, s)` (default 0.5: for z-scored inputs the pre-activations have a
    /// standard deviation of about 0.65, the moderately non-linear range of tanh).
    pub input_scaling: f32,
    /// Fraction of units feeding each unit (default 0.02: 10 connections per unit for N = 500).
    pub connectivity: f32,
    /// Scale of the reservoir bias `b ~ U(−s, s)` (default 0.2).
    pub bias_scaling: f32,
    /// Seed of the reservoir and the initial readout.
    pub seed: u64,
    /// Ridge penalty `λ` of [`Esn::fit_ridge`] (default 1e-4, per mean sample; see [`crate::ridge`]).
    pub ridge_lambda: f64,
}

impl Default for EsnConfig {
    fn default() -> Self {
        EsnConfig {
            units: 500,
            spectral_radius: 0.9,
            leak_rate: 0.5,
            input_scaling: 0.5,
            connectivity: 0.02,
            bias_scaling: 0.2,
            seed: 0,
            ridge_lambda: 1e-4,
        }
    }
}

impl EsnConfig {
    /// Connections per unit: `max(1, round(connectivity · N))`.
    pub fn in_degree(&self) -> usize {
        ((f64::from(self.connectivity) * self.units as f64).round() as usize)
            .clamp(1, self.units.max(1))
    }

    /// Trainable parameters: `3 (N + 1)`.
    pub fn n_params(&self) -> usize {
        N_CLASSES * (self.units + 1)
    }

    /// Checks every field's range.
    pub fn validate(&self) -> Result<(), EsnError> {
        let bad = |field: &'static str, value: f64, range: &'static str| {
            Err(EsnError::BadConfig {
                field,
                value,
                range,
            })
        };
        if self.units == 0 {
            return bad("units", 0.0, ">= 1");
        }
        if !(self.spectral_radius.is_finite() && self.spectral_radius >= 0.0) {
            return bad(
                "spectral_radius",
                f64::from(self.spectral_radius),
                "finite, >= 0",
            );
        }
        if !(self.leak_rate > 0.0 && self.leak_rate <= 1.0) {
            return bad("leak_rate", f64::from(self.leak_rate), "(0, 1]");
        }
        if !(self.input_scaling.is_finite() && self.input_scaling >= 0.0) {
            return bad(
                "input_scaling",
                f64::from(self.input_scaling),
                "finite, >= 0",
            );
        }
        if !(self.connectivity > 0.0 && self.connectivity <= 1.0) {
            return bad("connectivity", f64::from(self.connectivity), "(0, 1]");
        }
        if !(self.bias_scaling.is_finite() && self.bias_scaling >= 0.0) {
            return bad("bias_scaling", f64::from(self.bias_scaling), "finite, >= 0");
        }
        if !(self.ridge_lambda.is_finite() && self.ridge_lambda >= 0.0) {
            return bad("ridge_lambda", self.ridge_lambda, "finite, >= 0");
        }
        Ok(())
    }
}

/// Why an ESN could not be built, loaded or fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EsnError {
    #[error("ESN config field `{field}` = {value} is outside {range}")]
    BadConfig {
        field: &'static str,
        value: f64,
        range: &'static str,
    },
    #[error("ESN with {0} units does not fit 32-bit sparse indices")]
    TooManyUnits(usize),
    #[error(
        "ESN reservoir has spectral radius 0 and cannot be scaled; change the seed or connectivity"
    )]
    NilpotentReservoir,
    #[error("ESN reservoir is inconsistent: {0}")]
    BadReservoir(String),
    #[error("ESN reservoir has {found} units but the config says {expected}")]
    UnitsMismatch { expected: usize, found: usize },
    #[error("ESN readout with {units} units has {expected} parameters, but {found} were given")]
    ParamCount {
        units: usize,
        expected: usize,
        found: usize,
    },
    #[error("ESN readout parameter {index} is not finite ({value})")]
    NonFinite { index: usize, value: f32 },
    #[error("ESN training data: {0}")]
    BadData(String),
    #[error("ESN ridge fit: {0}")]
    Ridge(#[from] RidgeError),
    #[error("ESN {0}")]
    Array(#[from] ArrayError),
}

/// An echo state network: a fixed reservoir and a trainable readout.
#[derive(Debug, Clone)]
pub struct Esn {
    config: EsnConfig,
    reservoir: Reservoir,
    readout: Vec<f32>,
    states: Vec<f32>,
    cache: StateCache,
    misses: Vec<usize>,
    miss_x: Vec<f32>,
    miss_states: Vec<f32>,
}

impl Esn {
    /// Generates the reservoir (seeded) and a freshly initialised readout.
    pub fn new(config: &EsnConfig) -> Result<Self, EsnError> {
        config.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let reservoir = Reservoir::generate(config, &mut rng)?;
        let bound = 1.0 / (config.units as f32).sqrt();
        let readout = (0..config.n_params())
            .map(|_| rng.random_range(-bound..bound))
            .collect();
        Ok(Self::assemble(config.clone(), reservoir, readout))
    }

    /// An ESN from saved parts (config, reservoir, readout), each checked.
    pub fn from_parts(
        config: EsnConfig,
        reservoir: Reservoir,
        readout: Vec<f32>,
    ) -> Result<Self, EsnError> {
        config.validate()?;
        reservoir.validate()?;
        if reservoir.units != config.units {
            return Err(EsnError::UnitsMismatch {
                expected: config.units,
                found: reservoir.units,
            });
        }
        if reservoir.leak_rate != config.leak_rate {
            return Err(EsnError::BadReservoir(format!(
                "leak rate {} differs from the config's {}",
                reservoir.leak_rate, config.leak_rate
            )));
        }
        if readout.len() != config.n_params() {
            return Err(EsnError::ParamCount {
                units: config.units,
                expected: config.n_params(),
                found: readout.len(),
            });
        }
        if let Some((index, &value)) = readout.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(EsnError::NonFinite { index, value });
        }
        Ok(Self::assemble(config, reservoir, readout))
    }

    fn assemble(config: EsnConfig, reservoir: Reservoir, readout: Vec<f32>) -> Self {
        Esn {
            config,
            reservoir,
            readout,
            states: Vec::new(),
            cache: StateCache::default(),
            misses: Vec::new(),
            miss_x: Vec::new(),
            miss_states: Vec::new(),
        }
    }

    /// Memoises the final states of the windows `x` (see the module docs). Memory: `4 N` bytes
    /// per distinct window plus its 240-byte key.
    pub fn cache_states(&mut self, x: &[f32]) {
        let per_window = WINDOW_STEPS * N_FEATURES;
        let units = self.config.units;
        for (start, m) in chunks(x.len() / per_window) {
            let xs = &x[start * per_window..(start + m) * per_window];
            self.states.resize(m * units, 0.0);
            self.reservoir.final_states(xs, &mut self.states);
            for (window, state) in xs
                .chunks_exact(per_window)
                .zip(self.states.chunks_exact(units))
            {
                self.cache.insert(window, state);
            }
        }
    }

    /// Number of distinct windows memoised by [`Esn::cache_states`].
    pub fn cached_windows(&self) -> usize {
        self.cache.len()
    }

    /// Fills `self.states` with the final states of the `m` windows `xs`: memoised ones are
    /// copied, the others computed together.
    fn load_states(&mut self, xs: &[f32], m: usize) {
        let per_window = WINDOW_STEPS * N_FEATURES;
        let units = self.config.units;
        self.states.resize(m * units, 0.0);
        if self.cache.len() == 0 {
            self.reservoir.final_states(xs, &mut self.states);
            return;
        }
        self.misses.clear();
        self.miss_x.clear();
        for (i, window) in xs.chunks_exact(per_window).enumerate() {
            match self.cache.get(window, units) {
                Some(state) => self.states[i * units..(i + 1) * units].copy_from_slice(state),
                None => {
                    self.misses.push(i);
                    self.miss_x.extend_from_slice(window);
                }
            }
        }
        if self.misses.is_empty() {
            return;
        }
        self.miss_states.resize(self.misses.len() * units, 0.0);
        self.reservoir
            .final_states(&self.miss_x, &mut self.miss_states);
        for (&i, state) in self.misses.iter().zip(self.miss_states.chunks_exact(units)) {
            self.states[i * units..(i + 1) * units].copy_from_slice(state);
        }
    }

    /// The reservoir and readout as named row-major arrays (see the module docs).
    pub fn named_arrays(&self) -> Vec<NamedArray> {
        let r = &self.reservoir;
        let (n, nnz) = (r.units, r.col.len());
        let as_f32 = |v: &[u32]| v.iter().map(|&i| i as f32).collect::<Vec<f32>>();
        vec![
            named::array("w_in", &[n, N_FEATURES], &r.w_in),
            named::array("b_res", &[n], &r.bias),
            named::array("w_row_ptr", &[n + 1], &as_f32(&r.row_ptr)),
            named::array("w_col", &[nnz], &as_f32(&r.col)),
            named::array("w_val", &[nnz], &r.val),
            named::array("w_out", &[N_CLASSES, n], &self.readout[..N_CLASSES * n]),
            named::array("b_out", &[N_CLASSES], &self.readout[N_CLASSES * n..]),
        ]
    }

    /// An ESN from the named arrays of a model file; says which array is missing or wrong.
    pub fn from_named_arrays(config: EsnConfig, arrays: &[NamedArray]) -> Result<Self, EsnError> {
        config.validate()?;
        let n = config.units;
        named::reject_unknown(
            arrays,
            &[
                "w_in",
                "b_res",
                "w_row_ptr",
                "w_col",
                "w_val",
                "w_out",
                "b_out",
            ],
        )?;
        let row_ptr = named::indices("w_row_ptr", named::find(arrays, "w_row_ptr", &[n + 1])?)?;
        let nnz = row_ptr.last().copied().unwrap_or(0) as usize;
        let reservoir = Reservoir {
            units: n,
            leak_rate: config.leak_rate,
            w_in: named::find(arrays, "w_in", &[n, N_FEATURES])?.to_vec(),
            bias: named::find(arrays, "b_res", &[n])?.to_vec(),
            row_ptr,
            col: named::indices("w_col", named::find(arrays, "w_col", &[nnz])?)?,
            val: named::find(arrays, "w_val", &[nnz])?.to_vec(),
        };
        let mut readout = named::find(arrays, "w_out", &[N_CLASSES, n])?.to_vec();
        readout.extend_from_slice(named::find(arrays, "b_out", &[N_CLASSES])?);
        Self::from_parts(config, reservoir, readout)
    }

    /// The configuration.
    pub fn config(&self) -> &EsnConfig {
        &self.config
    }

    /// The fixed reservoir.
    pub fn reservoir(&self) -> &Reservoir {
        &self.reservoir
    }

    /// The final reservoir states `h_12` of the windows `x`, `n × N` row-major.
    pub fn features(&self, x: &[f32]) -> Vec<f32> {
        let n = x.len() / (WINDOW_STEPS * N_FEATURES);
        let mut out = vec![0.0; n * self.config.units];
        self.reservoir.final_states(x, &mut out);
        out
    }

    /// Fits the readout in closed form (ridge regression of one-hot targets on `[h_12; 1]`,
    /// penalty `lambda`, optional per-sample weights) and stores it.
    pub fn fit_ridge(
        &mut self,
        x: &[f32],
        y: &[u8],
        weight: Option<&[f32]>,
        lambda: f64,
    ) -> Result<(), EsnError> {
        let n = y.len();
        let per_window = WINDOW_STEPS * N_FEATURES;
        if x.len() != n * per_window {
            return Err(EsnError::BadData(format!(
                "{} input values for {n} labels (expected {per_window} each)",
                x.len()
            )));
        }
        if let Some(w) = weight {
            if w.len() != n {
                return Err(EsnError::BadData(format!(
                    "{} weights for {n} labels",
                    w.len()
                )));
            }
            if let Some(i) = w.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
                return Err(EsnError::BadData(format!(
                    "weight {i} is {} (must be finite, >= 0)",
                    w[i]
                )));
            }
        }
        if let Some(i) = y.iter().position(|&c| usize::from(c) >= N_CLASSES) {
            return Err(EsnError::BadData(format!(
                "label {i} is {} (classes are 0, 1, 2)",
                y[i]
            )));
        }
        let units = self.config.units;
        let d = units + 1;
        let mut acc = RidgeAccumulator::new(d);
        let mut feats = vec![0.0f32; CHUNK * d];
        for (start, m) in chunks(n) {
            self.load_states(&x[start * per_window..(start + m) * per_window], m);
            for (row, h) in feats
                .chunks_exact_mut(d)
                .zip(self.states.chunks_exact(units))
            {
                row[..units].copy_from_slice(h);
                row[units] = 1.0;
            }
            acc.add(
                &feats[..m * d],
                &y[start..start + m],
                weight.map(|w| &w[start..start + m]),
            );
        }
        let penalised: Vec<bool> = (0..d).map(|k| k < units).collect();
        let solution = acc.solve(lambda, &penalised)?;
        for c in 0..N_CLASSES {
            for k in 0..units {
                self.readout[c * units + k] = solution[k * N_CLASSES + c] as f32;
            }
            self.readout[N_CLASSES * units + c] = solution[units * N_CLASSES + c] as f32;
        }
        Ok(())
    }
}

/// `(start, len)` of the chunks of at most [`CHUNK`] windows covering `0..n`.
fn chunks(n: usize) -> impl Iterator<Item = (usize, usize)> {
    (0..n).step_by(CHUNK).map(move |s| (s, CHUNK.min(n - s)))
}

impl Storable for Esn {
    fn architecture(&self) -> Architecture {
        Architecture::Esn(self.config().clone())
    }

    fn weights(&self) -> Vec<NamedArray> {
        self.named_arrays()
    }
}

impl Classifier for Esn {
    fn params(&self) -> &[f32] {
        &self.readout
    }

    fn params_mut(&mut self) -> &mut [f32] {
        &mut self.readout
    }

    fn loss_grad(&mut self, batch: &Batch, grad: &mut [f32]) -> f32 {
        let (n, units) = (batch.len(), self.config.units);
        let per_window = WINDOW_STEPS * N_FEATURES;
        assert_eq!(
            batch.x.len(),
            n * per_window,
            "ESN: x holds {} values for {n} windows",
            batch.x.len()
        );
        assert_eq!(grad.len(), self.readout.len(), "ESN: gradient length");
        grad.fill(0.0);
        let total = softmax_readout::total_weight(n, batch.weight);
        let (grad_w, grad_b) = grad.split_at_mut(N_CLASSES * units);
        let mut loss = 0.0;
        let mut z = vec![0.0f32; CHUNK * N_CLASSES];
        for (start, m) in chunks(n) {
            self.load_states(&batch.x[start * per_window..(start + m) * per_window], m);
            let (w_out, b_out) = self.readout.split_at(N_CLASSES * units);
            let z = &mut z[..m * N_CLASSES];
            softmax_readout::logits(w_out, b_out, &self.states, units, z);
            loss += softmax_readout::nll_backward(
                z,
                &batch.y[start..start + m],
                batch.weight.map(|w| &w[start..start + m]),
                total,
            );
            softmax_readout::backward(z, &self.states, units, w_out, grad_w, grad_b, None);
        }
        loss as f32
    }

    fn predict_proba(&mut self, x: &[f32], probs: &mut [f32]) {
        let (n, units) = (probs.len() / N_CLASSES, self.config.units);
        let per_window = WINDOW_STEPS * N_FEATURES;
        assert_eq!(
            x.len(),
            n * per_window,
            "ESN: x holds {} values for {n} windows",
            x.len()
        );
        for (start, m) in chunks(n) {
            self.load_states(&x[start * per_window..(start + m) * per_window], m);
            let (w_out, b_out) = self.readout.split_at(N_CLASSES * units);
            let out = &mut probs[start * N_CLASSES..(start + m) * N_CLASSES];
            softmax_readout::logits(w_out, b_out, &self.states, units, out);
            out.chunks_exact_mut(N_CLASSES).for_each(softmax_in_place);
        }
    }
}
