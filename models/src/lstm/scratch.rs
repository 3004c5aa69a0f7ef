//! Buffers of one LSTM forward/backward pass, kept between calls (they only grow).

use crate::numeric::Real;
use spikelane_datasets::window::{N_CLASSES, N_FEATURES, WINDOW_STEPS};

/// Per-step activations of a chunk of `n` windows, time-major (`[t][i][..]`).
#[derive(Debug, Clone, Default)]
pub(super) struct Scratch<T> {
    /// Inputs `x_t`, `[t][i][5]`.
    pub xt: Vec<T>,
    /// Gate activations `i, f, g, o` (`[t][i][4H]`); backward overwrites them with `∂L/∂a_t`.
    pub gates: Vec<T>,
    /// Cell states `c_t`, `[t][i][H]`.
    pub cs: Vec<T>,
    /// `tanh(c_t)`, `[t][i][H]`.
    pub tanh_c: Vec<T>,
    /// Hidden states `h_t`, `[t][i][H]`.
    pub hs: Vec<T>,
    /// `∂L/∂h_t` of the step being back-propagated, `[i][H]`.
    pub dh: Vec<T>,
    /// `∂L/∂c_t` carried to the previous step, `[i][H]`.
    pub dc: Vec<T>,
    /// `W_hhᵀ`, H × 4H row-major (refreshed at every call).
    pub w_hh_t: Vec<T>,
    /// Logits, then `∂L/∂z`, `[i][3]`.
    pub z: Vec<T>,
}

impl<T: Real> Scratch<T> {
    /// Sizes every buffer for `n` windows of `h` hidden units (reusing capacity).
    pub fn resize(&mut self, n: usize, h: usize) {
        let steps = WINDOW_STEPS * n;
        self.xt.resize(steps * N_FEATURES, T::ZERO);
        self.gates.resize(steps * 4 * h, T::ZERO);
        self.cs.resize(steps * h, T::ZERO);
        self.tanh_c.resize(steps * h, T::ZERO);
        self.hs.resize(steps * h, T::ZERO);
        self.dh.resize(n * h, T::ZERO);
        self.dc.resize(n * h, T::ZERO);
        self.z.resize(n * N_CLASSES, T::ZERO);
    }
}
