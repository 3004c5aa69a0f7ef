//! A memo of final reservoir states keyed by the exact window, so that training the readout for
//! many epochs computes each window's reservoir run once.
//!
//! The reservoir is fixed and `h_12` is a pure function of the window's 60 values, so a hit
//! returns exactly what [`super::Reservoir::final_states`] would compute (keys compare the f32
//! bit patterns; `0.0` and `−0.0` are different keys, which only costs a recomputation).
#![forbid(unsafe_code)]

use spikelane_datasets::window::{N_FEATURES, WINDOW_STEPS};
use std::collections::HashMap;

const PER_WINDOW: usize = WINDOW_STEPS * N_FEATURES;

/// The bit patterns of one window's values.
type WindowKey = [u32; PER_WINDOW];

fn key(window: &[f32]) -> WindowKey {
    let mut k = [0u32; PER_WINDOW];
    for (slot, v) in k.iter_mut().zip(window) {
        *slot = v.to_bits();
    }
    k
}

/// Final states of the windows seen so far (`units` values each).
#[derive(Debug, Clone, Default)]
pub(super) struct StateCache {
    index: HashMap<WindowKey, usize>,
    states: Vec<f32>,
}

impl StateCache {
    /// Number of windows held.
    pub fn len(&self) -> usize {
        self.index.len()
    }

    /// The cached state of `window`, if any.
    pub fn get(&self, window: &[f32], units: usize) -> Option<&[f32]> {
        self.index
            .get(&key(window))
            .map(|&slot| &self.states[slot * units..(slot + 1) * units])
    }

    /// Stores `state` for `window` (a window already present keeps its first state).
    pub fn insert(&mut self, window: &[f32], state: &[f32]) {
        let slot = self.index.len();
        if let std::collections::hash_map::Entry::Vacant(e) = self.index.entry(key(window)) {
            e.insert(slot);
            self.states.extend_from_slice(state);
        }
    }
}
