//! The interface between models and the trainer.

/// A batch of normalised windows.
///
/// `x` is row-major `[sample][step][feature]`: sample `i`, step `t`, feature `f` is at
/// `x[(i * WINDOW_STEPS + t) * N_FEATURES + f]`. `y[i]` is the class index (0 keep, 1 left,
/// 2 right). `weight`, when present, is a per-sample loss weight (class balancing).
#[derive(Debug, Clone, Copy)]
pub struct Batch<'a> {
    pub x: &'a [f32],
    pub y: &'a [u8],
    pub weight: Option<&'a [f32]>,
}

impl Batch<'_> {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.y.len()
    }

    /// True when the batch holds no sample.
    pub fn is_empty(&self) -> bool {
        self.y.is_empty()
    }
}

/// A differentiable 3-class classifier of 12-step windows with a flat parameter vector.
pub trait Classifier {
    /// The number of trainable parameters (the length of [`Classifier::params`]).
    fn n_params(&self) -> usize {
        self.params().len()
    }
    /// The trainable parameters, flattened in a documented, fixed order.
    fn params(&self) -> &[f32];
    /// Mutable access to the trainable parameters (the optimiser updates them in place).
    fn params_mut(&mut self) -> &mut [f32];
    /// Forward and backward pass: returns the loss `L = Σ_i w_i · (−log p_i[y_i]) / Σ_i w_i`
    /// (w_i = 1 without weights) and overwrites `grad` (length `n_params`) with `∂L/∂params`.
    /// Takes `&mut self` so that a model may keep its scratch buffers between calls.
    fn loss_grad(&mut self, batch: &Batch, grad: &mut [f32]) -> f32;
    /// Class probabilities for the `n` windows in `x` (layout as [`Batch::x`]), written to
    /// `probs[i * 3 + c]`.
    fn predict_proba(&mut self, x: &[f32], probs: &mut [f32]);
}
