//! The ESN's and LSTM's probabilities next to the SNN's (`spikelane serve --baseline FILE`):
//! every replayed state of a vehicle is resampled onto the model step grid exactly as the
//! streamer resamples it ([`StepGrid`], [`windowing::interpolate`], from warm states only; a
//! gap in a vehicle's frames starts it afresh), and each step that completes 12 steps gives
//! the window ending there to each baseline (z-scored with its own file's statistics), as the
//! SNN's windowed update of that step sees it. They run on the stream's thread.

use anyhow::Context;
use spikelane_datasets::features::FrameState;
use spikelane_datasets::windowing::{self, StepGrid};
use spikelane_datasets::{N_CLASSES, N_FEATURES, WINDOW_STEPS};
use spikelane_models::model_file::Architecture;
use spikelane_models::{Classifier, Esn, Lstm, ModelFile, Normalisation};
use std::collections::{HashMap, VecDeque};
use std::path::Path;

/// A baseline model with the statistics of its file.
pub struct Baseline {
    /// `esn` or `lstm`.
    pub kind: &'static str,
    model: Box<dyn Classifier + Send>,
    norm: Normalisation,
}

impl std::fmt::Debug for Baseline {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Baseline")
            .field("kind", &self.kind)
            .finish_non_exhaustive()
    }
}

impl Baseline {
    /// The ESN or LSTM of the model file at `path`, whose windows' step must be `step_s`.
    pub fn load(path: &Path, step_s: f64) -> anyhow::Result<Baseline> {
        let file = ModelFile::load(path)?;
        let shown = path.display();
        let step: f64 = file.step_seconds.to_string().parse()?;
        anyhow::ensure!(
            (step - step_s).abs() < 1e-9,
            "{shown}: windows of {step} s steps, the SNN's are {step_s} s"
        );
        let (kind, model): (_, Box<dyn Classifier + Send>) = match &file.architecture {
            Architecture::Esn(cfg) => (
                "esn",
                Box::new(
                    Esn::from_named_arrays(cfg.clone(), &file.weights)
                        .context(shown.to_string())?,
                ),
            ),
            Architecture::Lstm(cfg) => (
                "lstm",
                Box::new(
                    Lstm::from_named_arrays(cfg.clone(), &file.weights)
                        .context(shown.to_string())?,
                ),
            ),
            Architecture::Snn(_) => {
                anyhow::bail!("{shown}: a baseline is an ESN or an LSTM, not an SNN")
            }
        };
        Ok(Baseline {
            kind,
            model,
            norm: file.normalisation,
        })
    }
}

/// One window's probabilities from every baseline.
#[derive(Debug, Clone, PartialEq)]
pub struct Predicted {
    /// The frame whose arrival completed the window (its `end_frame`) and the step's time (s).
    pub frame: i64,
    pub t: f64,
    /// Per baseline, in the order given: keep, left, right.
    pub probs: Vec<[f32; N_CLASSES]>,
}

/// A vehicle's resampling state: its last state and the raw steps of its window.
#[derive(Debug)]
struct Vehicle {
    prev: FrameState,
    next_step: Option<i64>,
    steps: VecDeque<[f32; N_FEATURES]>,
}

/// The baselines over a recording's vehicles (see the module docs).
#[derive(Debug)]
pub struct Baselines {
    models: Vec<Baseline>,
    grid: StepGrid,
    step_s: f64,
    vehicles: HashMap<String, Vehicle>,
}

impl Baselines {
    /// `models` over steps of `step_s` (the SNN's), on recordings of `frame_rate` frames per
    /// second until [`Baselines::restart`].
    pub fn new(models: Vec<Baseline>, step_s: f64, frame_rate: f64) -> Baselines {
        Baselines {
            models,
            grid: StepGrid::new(step_s, frame_rate),
            step_s,
            vehicles: HashMap::new(),
        }
    }

    /// A new recording at `frame_rate`: every vehicle is forgotten.
    pub fn restart(&mut self, frame_rate: f64) {
        self.grid = StepGrid::new(self.step_s, frame_rate);
        self.vehicles.clear();
    }

    /// The baselines' kinds, in order.
    pub fn kinds(&self) -> Vec<&'static str> {
        self.models.iter().map(|b| b.kind).collect()
    }

    /// Vehicle `name`'s next state; the windows it completes, predicted. `last`: the
    /// vehicle's trajectory ends with it (its state is dropped).
    pub fn state(&mut self, name: &str, state: &FrameState, last: bool) -> Vec<Predicted> {
        let f = state.frame;
        let fresh = !self.vehicles.contains_key(name);
        let v = self
            .vehicles
            .entry(name.to_string())
            .or_insert_with(|| Vehicle {
                prev: *state,
                next_step: None,
                steps: VecDeque::with_capacity(WINDOW_STEPS),
            });
        if !fresh && f != v.prev.frame + 1 {
            // A gap: start afresh, as the streamer does.
            v.next_step = None;
            v.steps.clear();
        }
        let mut out = Vec::new();
        if state.warm {
            let mut k = *v
                .next_step
                .get_or_insert_with(|| self.grid.first_step_from(f));
            while self.grid.needs_frame(k) <= f {
                let (f0, frac) = self.grid.split(k);
                let x = if f0 >= f {
                    windowing::interpolate(state, None, frac)
                } else {
                    windowing::interpolate(&v.prev, Some(state), frac)
                };
                if v.steps.len() == WINDOW_STEPS {
                    v.steps.pop_front();
                }
                v.steps.push_back(x);
                if v.steps.len() == WINDOW_STEPS {
                    let probs = self
                        .models
                        .iter_mut()
                        .map(|b| predict(b, &v.steps))
                        .collect();
                    out.push(Predicted {
                        frame: f,
                        t: k as f64 * self.step_s,
                        probs,
                    });
                }
                k += 1;
            }
            v.next_step = Some(k);
        }
        v.prev = *state;
        if last {
            self.vehicles.remove(name);
        }
        out
    }
}

/// `b`'s probabilities on the raw window `steps`.
fn predict(b: &mut Baseline, steps: &VecDeque<[f32; N_FEATURES]>) -> [f32; N_CLASSES] {
    let x: Vec<f32> = steps.iter().flat_map(|s| b.norm.apply_step(s)).collect();
    let mut p = [0.0; N_CLASSES];
    b.model.predict_proba(&x, &mut p);
    p
}
