//! spikelane-models: the paper's SNN, the ESN and LSTM baselines, their shared trainer,
//! metrics and model files (DESIGN §3).
//!
//! Every model implements [`Classifier`]: a flat parameter vector, a fused forward + backward
//! pass over a batch, and a forward pass that returns class probabilities. The trainer (Adam,
//! early stopping, balancing) only ever sees that trait, so all three models train the same way.

pub mod alarm;
pub mod classifier;
pub mod dataset;
pub mod engine_check;
pub mod esn;
pub mod lstm;
pub mod metrics;
pub mod model_file;
pub mod named;
pub mod normalise;
pub mod numeric;
pub mod quantise;
pub mod ridge;
pub mod snn;
pub mod softmax_readout;
pub mod trainer;

pub use classifier::{Batch, Classifier};
pub use dataset::Dataset;
pub use esn::{Esn, EsnConfig};
pub use lstm::{Lstm, LstmConfig};
pub use metrics::Metrics;
pub use model_file::{ModelError, ModelFile, ModelSummary, Storable};
pub use normalise::Normalisation;
pub use snn::{Snn, SnnConfig, SpikeFn};
pub use spikelane_engine::ResetMode;
pub use trainer::{Balance, TrainConfig, TrainReport, train};
