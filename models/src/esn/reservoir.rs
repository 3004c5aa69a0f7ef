//! The fixed, seeded reservoir of the ESN and its leaky-integrator state update.
//!
//! ```text
//! h_t = (1 − a) h_{t−1} + a tanh(W_in x_t + W h_{t−1} + b),   h_0 = 0,   t = 1..12
//! ```
//! `W_in` (N × 5) and `b` (N) are dense, ~ U(−1, 1) times `input_scaling` / `bias_scaling`.
//! `W` (N × N) is sparse in CSR form: every unit receives exactly `k = max(1, round(connectivity ·
//! N))` connections from distinct units (a fixed in-degree, as Lukoševičius's practical guide
//! recommends, so that the cost is linear in N), with weights ~ U(−1, 1), then scaled so that its
//! spectral radius (power iteration, [`super::spectral`]) equals `spectral_radius`.
//!
//! States are computed for chunks of [`LANES`] windows at once, unit-major (`h[u][window]`), so
//! that every synapse is one fixed-width multiply-add over the chunk that the compiler vectorises.
#![forbid(unsafe_code)]

use super::spectral::spectral_radius;
use super::{EsnConfig, EsnError};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use spikelane_datasets::window::{N_FEATURES, WINDOW_STEPS};

/// Windows processed together by [`Reservoir::final_states`].
pub const LANES: usize = 32;

/// A reservoir: input weights, bias, sparse recurrent weights and leak rate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Reservoir {
    /// Units `N`.
    pub units: usize,
    /// Leak rate `a ∈ (0, 1]`.
    pub leak_rate: f32,
    /// `W_in`, N × 5 row-major.
    pub w_in: Vec<f32>,
    /// `b`, N.
    pub bias: Vec<f32>,
    /// CSR row pointers of `W` (N + 1 entries).
    pub row_ptr: Vec<u32>,
    /// CSR column indices of `W` (presynaptic units).
    pub col: Vec<u32>,
    /// CSR values of `W`.
    pub val: Vec<f32>,
}

impl Reservoir {
    /// Builds the reservoir of `config` (validated by the caller) from `rng`.
    pub(super) fn generate(config: &EsnConfig, rng: &mut ChaCha8Rng) -> Result<Self, EsnError> {
        let n = config.units;
        let w_in = (0..n * N_FEATURES)
            .map(|_| rng.random_range(-1.0..1.0f32) * config.input_scaling)
            .collect();
        let bias = (0..n)
            .map(|_| rng.random_range(-1.0..1.0f32) * config.bias_scaling)
            .collect();
        let k = config.in_degree();
        let mut row_ptr = Vec::with_capacity(n + 1);
        let mut col = Vec::with_capacity(n * k);
        let mut val = Vec::with_capacity(n * k);
        row_ptr.push(0u32);
        for _ in 0..n {
            let mut sources = rand::seq::index::sample(rng, n, k).into_vec();
            sources.sort_unstable();
            for s in sources {
                col.push(u32::try_from(s).map_err(|_| EsnError::TooManyUnits(n))?);
                val.push(rng.random_range(-1.0..1.0f32));
            }
            row_ptr.push(u32::try_from(col.len()).map_err(|_| EsnError::TooManyUnits(n))?);
        }
        let mut reservoir = Reservoir {
            units: n,
            leak_rate: config.leak_rate,
            w_in,
            bias,
            row_ptr,
            col,
            val,
        };
        let rho = reservoir.spectral_radius(config.seed);
        if rho.is_nan() || rho <= 0.0 {
            return Err(EsnError::NilpotentReservoir);
        }
        let scale = f64::from(config.spectral_radius) / rho;
        reservoir
            .val
            .iter_mut()
            .for_each(|v| *v = (f64::from(*v) * scale) as f32);
        Ok(reservoir)
    }

    /// The spectral radius of `W` by power iteration (seeded start vector).
    pub fn spectral_radius(&self, seed: u64) -> f64 {
        spectral_radius(self.units, seed, |v, out| {
            for (u, o) in out.iter_mut().enumerate() {
                let (s, e) = (self.row_ptr[u] as usize, self.row_ptr[u + 1] as usize);
                *o = self.col[s..e]
                    .iter()
                    .zip(&self.val[s..e])
                    .map(|(&c, &w)| f64::from(w) * v[c as usize])
                    .sum();
            }
        })
    }

    /// Checks that the parts have consistent shapes, valid indices and finite values.
    pub fn validate(&self) -> Result<(), EsnError> {
        let n = self.units;
        let bad = |what: &str| Err(EsnError::BadReservoir(what.to_string()));
        if self.w_in.len() != n * N_FEATURES {
            return bad(&format!(
                "w_in has {} values, expected {}",
                self.w_in.len(),
                n * N_FEATURES
            ));
        }
        if self.bias.len() != n {
            return bad(&format!(
                "bias has {} values, expected {n}",
                self.bias.len()
            ));
        }
        if self.row_ptr.len() != n + 1
            || self.row_ptr[0] != 0
            || self.row_ptr.windows(2).any(|w| w[0] > w[1])
        {
            return bad("row_ptr must hold units + 1 non-decreasing offsets starting at 0");
        }
        let nnz = self.row_ptr[n] as usize;
        if self.col.len() != nnz || self.val.len() != nnz {
            return bad(&format!(
                "col/val hold {}/{} entries, row_ptr says {nnz}",
                self.col.len(),
                self.val.len()
            ));
        }
        if let Some(c) = self.col.iter().find(|&&c| c as usize >= n) {
            return bad(&format!("column index {c} out of range for {n} units"));
        }
        if !(self.leak_rate > 0.0 && self.leak_rate <= 1.0) {
            return bad(&format!("leak rate {} not in (0, 1]", self.leak_rate));
        }
        if self
            .w_in
            .iter()
            .chain(&self.bias)
            .chain(&self.val)
            .any(|v| !v.is_finite())
        {
            return bad("non-finite weight");
        }
        Ok(())
    }

    /// The final states `h_12` of the `n` windows `x` (layout as [`crate::Batch::x`]), written
    /// row-major to `out` (`n × N`).
    pub fn final_states(&self, x: &[f32], out: &mut [f32]) {
        crate::numeric::with_widest_simd(
            #[inline(always)]
            || self.final_states_kernel(x, out),
        );
    }

    #[inline(always)]
    fn final_states_kernel(&self, x: &[f32], out: &mut [f32]) {
        let n_units = self.units;
        let n = out.len() / n_units.max(1);
        assert_eq!(out.len(), n * n_units, "reservoir: output length");
        assert_eq!(
            x.len(),
            n * WINDOW_STEPS * N_FEATURES,
            "reservoir: x holds {} values for {n} windows",
            x.len()
        );
        let a = self.leak_rate;
        let mut h = vec![[0.0f32; LANES]; n_units];
        let mut pre = vec![[0.0f32; LANES]; n_units];
        let mut xin = [[0.0f32; LANES]; N_FEATURES];
        for start in (0..n).step_by(LANES) {
            let m = LANES.min(n - start);
            h.iter_mut().for_each(|r| *r = [0.0; LANES]);
            for t in 0..WINDOW_STEPS {
                for (lane, i) in (start..start + m).enumerate() {
                    for (f, xf) in xin.iter_mut().enumerate() {
                        xf[lane] = x[(i * WINDOW_STEPS + t) * N_FEATURES + f];
                    }
                }
                for (u, p) in pre.iter_mut().enumerate() {
                    // A local accumulator, so that it stays in registers across the synapses.
                    let mut acc = [self.bias[u]; LANES];
                    for (xf, &w) in xin
                        .iter()
                        .zip(&self.w_in[u * N_FEATURES..(u + 1) * N_FEATURES])
                    {
                        axpy(&mut acc, w, xf);
                    }
                    if t > 0 {
                        let (s, e) = (self.row_ptr[u] as usize, self.row_ptr[u + 1] as usize);
                        for (&c, &w) in self.col[s..e].iter().zip(&self.val[s..e]) {
                            axpy(&mut acc, w, &h[c as usize]);
                        }
                    }
                    *p = acc;
                }
                for (hu, pu) in h.iter_mut().zip(&pre) {
                    for (hv, &pv) in hu.iter_mut().zip(pu) {
                        *hv = (1.0 - a) * *hv + a * crate::numeric::tanh_f32(pv);
                    }
                }
            }
            for lane in 0..m {
                let row = &mut out[(start + lane) * n_units..(start + lane + 1) * n_units];
                for (o, hu) in row.iter_mut().zip(&h) {
                    *o = hu[lane];
                }
            }
        }
    }
}

/// `y ← y + w x` over one chunk of lanes.
#[inline(always)]
fn axpy(y: &mut [f32; LANES], w: f32, x: &[f32; LANES]) {
    for (yv, &xv) in y.iter_mut().zip(x) {
        *yv += w * xv;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn widest_simd_path_is_bit_identical_to_the_baseline_path() {
        let config = EsnConfig {
            units: 80,
            connectivity: 0.1,
            ..EsnConfig::default()
        };
        let r = Reservoir::generate(&config, &mut rand::SeedableRng::seed_from_u64(4)).unwrap();
        let x: Vec<f32> = (0..45 * WINDOW_STEPS * N_FEATURES)
            .map(|i| ((i * 7919) % 1000) as f32 / 300.0 - 1.6)
            .collect();
        let (mut wide, mut base) = (vec![0.0; 45 * 80], vec![0.0; 45 * 80]);
        r.final_states(&x, &mut wide);
        r.final_states_kernel(&x, &mut base);
        assert!(
            wide.iter()
                .zip(&base)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
    }
}
