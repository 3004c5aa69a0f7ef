//! A window of samples: `T` steps of `F` features, step-major (`x[t · F + f]`), already
//! normalised (the encoders' thresholds and ranges are in normalised units).

use crate::error::EncodeError;

/// A borrowed, checked window of samples.
#[derive(Clone, Copy, Debug)]
pub struct Samples<'a> {
    data: &'a [f32],
    features: usize,
}

impl<'a> Samples<'a> {
    /// A view of `data` (step-major, `features` per step); checks shape and finiteness.
    pub fn new(data: &'a [f32], features: usize) -> Result<Self, EncodeError> {
        if features == 0 || data.is_empty() || !data.len().is_multiple_of(features) {
            return Err(EncodeError::Shape {
                len: data.len(),
                features,
            });
        }
        if let Some(k) = data.iter().position(|v| !v.is_finite()) {
            return Err(EncodeError::NonFinite {
                step: k / features,
                feature: k % features,
                value: data[k],
            });
        }
        Ok(Self { data, features })
    }

    /// A view of rows `[[x_f; F]; T]`.
    pub fn from_rows<const F: usize>(rows: &'a [[f32; F]]) -> Result<Self, EncodeError> {
        Self::new(rows.as_flattened(), F)
    }

    /// Number of steps `T`.
    pub fn steps(&self) -> usize {
        self.data.len() / self.features
    }

    /// Number of features `F`.
    pub fn features(&self) -> usize {
        self.features
    }

    /// `x[t][f]`.
    pub fn at(&self, t: usize, f: usize) -> f32 {
        self.data[t * self.features + f]
    }
}
