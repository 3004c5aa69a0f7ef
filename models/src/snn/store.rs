//! The SNN in model files (DESIGN §3.4): its [`Storable`] impl and [`Snn::from_named_arrays`],
//! its loader. The arrays follow the parameter layout of [`crate::snn`]: `w1` `[24, 5]`, `b1`
//! `[24]`, `w2` `[3, 24]`, `b2` `[3]`, and only with `learn_beta` the learned `beta` `[1]`.
#![forbid(unsafe_code)]

use super::{HIDDEN, N_PARAMS, Snn};
use crate::classifier::Classifier;
use crate::model_file::{Architecture, SnnArchitecture, Storable};
use crate::named::{self, ArrayError, NamedArray};
use spikelane_datasets::{N_CLASSES, N_FEATURES, WINDOW_STEPS};

/// Why the SNN of a model file could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SnnFileError {
    /// The sizes are not the ones this build runs.
    #[error("architecture (inputs, hidden, outputs, steps) is {got:?}, this build runs {want:?}")]
    Sizes {
        got: (usize, usize, usize, usize),
        want: (usize, usize, usize, usize),
    },
    /// A smooth spike function, which only gradient checks use.
    #[error("architecture.neuron.spike is Sigmoid, a gradient-check device, not a spiking model")]
    NotSpiking,
    #[error(transparent)]
    Array(#[from] ArrayError),
}

impl Storable for Snn {
    fn architecture(&self) -> Architecture {
        Architecture::Snn(SnnArchitecture {
            inputs: N_FEATURES,
            hidden: HIDDEN,
            outputs: N_CLASSES,
            steps: WINDOW_STEPS,
            neuron: *self.config(),
        })
    }

    fn weights(&self) -> Vec<NamedArray> {
        let mut out = vec![
            named::array("w1", &[HIDDEN, N_FEATURES], self.w1()),
            named::array("b1", &[HIDDEN], self.b1()),
            named::array("w2", &[N_CLASSES, HIDDEN], self.w2()),
            named::array("b2", &[N_CLASSES], self.b2()),
        ];
        if self.config().learn_beta {
            out.push(named::array("beta", &[1], &self.params()[N_PARAMS..]));
        }
        out
    }
}

impl Snn {
    /// The SNN of a model file's architecture and weights; says which array is missing or wrong.
    pub fn from_named_arrays(
        arch: &SnnArchitecture,
        arrays: &[NamedArray],
    ) -> Result<Snn, SnnFileError> {
        let want = (N_FEATURES, HIDDEN, N_CLASSES, WINDOW_STEPS);
        let got = (arch.inputs, arch.hidden, arch.outputs, arch.steps);
        if got != want {
            return Err(SnnFileError::Sizes { got, want });
        }
        if !arch.neuron.spike.is_binary() {
            return Err(SnnFileError::NotSpiking);
        }
        let mut known = vec!["w1", "b1", "w2", "b2"];
        let mut params = Vec::with_capacity(arch.neuron.n_params());
        params.extend_from_slice(named::find(arrays, "w1", &[HIDDEN, N_FEATURES])?);
        params.extend_from_slice(named::find(arrays, "b1", &[HIDDEN])?);
        params.extend_from_slice(named::find(arrays, "w2", &[N_CLASSES, HIDDEN])?);
        params.extend_from_slice(named::find(arrays, "b2", &[N_CLASSES])?);
        if arch.neuron.learn_beta {
            known.push("beta");
            params.extend_from_slice(named::find(arrays, "beta", &[1])?);
        }
        named::reject_unknown(arrays, &known)?;
        Ok(Snn::from_params(arch.neuron, params)
            .expect("the arrays found above hold exactly the configuration's parameters"))
    }
}
