//! Where each tensor of the LSTM sits in the flat parameter vector.

use spikelane_datasets::window::{N_CLASSES, N_FEATURES};
use std::ops::Range;

/// Offsets of `W_ih` (4H×5), `W_hh` (4H×H), `b` (4H), `W_out` (3×H), `b_out` (3), in that order,
/// each row-major.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LstmLayout {
    /// Hidden units `H`.
    pub hidden: usize,
}

impl LstmLayout {
    /// The layout for `hidden` units; `None` for 0.
    pub fn new(hidden: usize) -> Option<Self> {
        (hidden > 0).then_some(LstmLayout { hidden })
    }

    /// `W_ih`: input-to-gate weights, 4H × 5.
    pub fn w_ih(&self) -> Range<usize> {
        0..4 * self.hidden * N_FEATURES
    }

    /// `W_hh`: hidden-to-gate weights, 4H × H.
    pub fn w_hh(&self) -> Range<usize> {
        let start = self.w_ih().end;
        start..start + 4 * self.hidden * self.hidden
    }

    /// `b`: gate biases, 4H.
    pub fn bias(&self) -> Range<usize> {
        let start = self.w_hh().end;
        start..start + 4 * self.hidden
    }

    /// `W_out`: readout weights, 3 × H.
    pub fn w_out(&self) -> Range<usize> {
        let start = self.bias().end;
        start..start + N_CLASSES * self.hidden
    }

    /// `b_out`: readout biases, 3.
    pub fn b_out(&self) -> Range<usize> {
        let start = self.w_out().end;
        start..start + N_CLASSES
    }

    /// The total parameter count `4 (H (5 + H) + H) + 3 (H + 1)`.
    pub fn len(&self) -> usize {
        self.b_out().end
    }

    /// Always false: a layout has at least one unit.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Every tensor with its name, range and shape, in layout order.
    pub fn tensors(&self) -> [(&'static str, Range<usize>, Vec<usize>); 5] {
        let (h, g) = (self.hidden, 4 * self.hidden);
        [
            ("w_ih", self.w_ih(), vec![g, N_FEATURES]),
            ("w_hh", self.w_hh(), vec![g, h]),
            ("b", self.bias(), vec![g]),
            ("w_out", self.w_out(), vec![N_CLASSES, h]),
            ("b_out", self.b_out(), vec![N_CLASSES]),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_size_has_269_059_parameters() {
        let l = LstmLayout::new(256).unwrap();
        assert_eq!(l.len(), 269_059);
        assert_eq!(l.len(), 4 * (256 * (5 + 256) + 256) + 3 * (256 + 1));
        let t = l.tensors();
        assert_eq!(t[0].1.start, 0);
        for w in t.windows(2) {
            assert_eq!(w[0].1.end, w[1].1.start);
        }
        for (_, range, shape) in &t {
            assert_eq!(range.len(), shape.iter().product::<usize>());
        }
        assert!(LstmLayout::new(0).is_none());
    }
}
