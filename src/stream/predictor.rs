//! The per-vehicle SNN state on the engine ([`spikelane_engine::stream`]), and its two modes.
//!
//! Each model step is encoded into input events by a per-step encoder of
//! `spikelane-encoders` ([`Encoding`]: direct, every feature every step, the paper's; or
//! send-on-delta, a feature only when it moved by more than `δ` since its last event), and
//! enters the vehicle's [`VehicleNet`] through [`StreamNet::step`], which returns the logits
//! once 12 steps are held and what the step did ([`UpdateCounts`]).
//!
//! - [`Mode::Windowed`] (default): the vehicle keeps the input parts `b1 + W1 x_t` of its last
//!   12 steps; each update runs the neurons from rest over them. Under direct encoding this is
//!   the offline window ending at that step, so the probabilities (`softmax` of the logits)
//!   equal `spikelane eval`'s bit for bit.
//! - [`Mode::Continuous`]: the neurons run on from the vehicle's first step, never reset;
//!   the output reads the spike rate over the last 12 steps. One neuron step per update, but
//!   the answers differ from the offline windows (the membrane carries history from before the
//!   window) and the model was not trained so.
//!
//! A quantised model ([`IntegerMode`]) runs on the engine's fixed point: each normalised step
//! goes onto its input grid first, so a windowed update equals `spikelane eval` of the
//! quantised model on that window.
//!
//! A network [`StreamNet`] does not take (recurrent projections, current-based synapses,
//! several readout populations: imported NIR graphs) re-runs each vehicle's last 12 steps from
//! rest on the event-driven executor at every update, as `eval` runs a window.

use spikelane_datasets::{N_CLASSES, N_FEATURES, WINDOW_STEPS};
use spikelane_encoders::{EncoderState, SendOnDelta, StepEncoder};
use spikelane_engine::{
    BuildError, EventExecutor, Fixed, Float, FrameEvents, InputId, InputKind, Network, StepEvent,
    Stimulus, StreamMode, StreamNet, StreamPrecision, VehicleNet,
};
use spikelane_models::numeric::softmax;
use spikelane_models::quantise::IntegerMode;

pub use spikelane_engine::UpdateCounts;

/// How the network runs over a vehicle's steps (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    #[default]
    Windowed,
    Continuous,
}

/// How a step becomes input events.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Encoding {
    /// Every feature every step (the paper's).
    #[default]
    Direct,
    /// Send-on-delta with this threshold for every feature (normalised units).
    Delta(f32),
}

/// The network state of one vehicle: allocated once, on first sight.
#[derive(Debug, Clone)]
pub struct NetState {
    net: VehicleRun,
    encoder: EncoderState,
}

/// A vehicle's part of its [`Runner`].
#[derive(Debug, Clone)]
enum VehicleRun {
    /// Neuron state on the streaming network, in f32 or in fixed point.
    Float(VehicleNet<Float>),
    Fixed(VehicleNet<Fixed>),
    /// The vehicle's last steps, `steps[(k mod 12) * 5 + j]`, and how many are held.
    Window {
        steps: Vec<f32>,
        held: usize,
    },
}

impl NetState {
    /// Back to rest with no step held (a new trajectory).
    pub fn reset(&mut self) {
        match &mut self.net {
            VehicleRun::Float(n) => n.reset(),
            VehicleRun::Fixed(n) => n.reset(),
            VehicleRun::Window { held, .. } => *held = 0,
        }
        self.encoder.reset();
    }
}

/// How the engine runs a vehicle's steps.
enum Runner {
    /// [`StreamNet`]: per-vehicle neuron state, one step of work per update (feed-forward
    /// LIF networks read out from one population), in f32 or in a quantised model's fixed
    /// point.
    Float(StreamNet<Float>),
    Fixed(StreamNet<Fixed>, IntegerMode),
    /// Every update re-runs the vehicle's last 12 steps from rest on the event-driven
    /// executor, as `eval` and `profile` run a window: networks [`StreamNet`] does not take
    /// (recurrent projections, current-based synapses, several readout populations, a
    /// membrane-mean readout). Windowed mode, direct encoding and f32 only; the update's counts
    /// are the whole window's (its input MACs included), `membrane_updates` counting
    /// synaptic-current updates too.
    Window {
        exec: Box<EventExecutor<Float>>,
        stimulus: Stimulus,
        frames: Vec<f32>,
    },
}

/// One model step of a vehicle: its probabilities once 12 steps are held, and what it did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    pub probs: Option<[f32; N_CLASSES]>,
    pub counts: UpdateCounts,
}

/// A network on the engine, prepared for per-vehicle updates.
pub struct Predictor {
    runner: Runner,
    encoder: StepEncoder,
    mode: Mode,
    /// The events of the step being run.
    events: Vec<StepEvent>,
}

impl std::fmt::Debug for Predictor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Predictor")
            .field("mode", &self.mode)
            .field("encoder", &self.encoder.name())
            .finish_non_exhaustive()
    }
}

impl Predictor {
    /// `network` (one input group of the 5 features, 3 class scores: a trained SNN's
    /// [`Snn::to_network`](spikelane_models::Snn::to_network), or an imported one) in `mode`,
    /// its steps encoded by `encoding`, in f32 or (`integer`, a quantised SNN) in fixed point.
    pub fn new(
        network: &Network,
        mode: Mode,
        encoding: Encoding,
        integer: Option<IntegerMode>,
    ) -> anyhow::Result<Predictor> {
        let fits = matches!(network.inputs(), [g] if g.kind == InputKind::Real && g.size == N_FEATURES)
            && network.readout().outputs == N_CLASSES;
        if !fits {
            anyhow::bail!(
                "the network takes {} inputs and gives {} scores; streaming needs one real-valued input group of {N_FEATURES} and {N_CLASSES} scores",
                network.input_width(),
                network.readout().outputs
            );
        }
        let stream_mode = match mode {
            Mode::Windowed => StreamMode::Windowed,
            Mode::Continuous => StreamMode::Continuous,
        };
        let runner = match integer {
            Some(m) => Runner::Fixed(
                StreamNet::new(network, m.fixed(), stream_mode, WINDOW_STEPS)?,
                m,
            ),
            None => match StreamNet::new(network, Float, stream_mode, WINDOW_STEPS) {
                Ok(net) => Runner::Float(net),
                Err(BuildError::Stream(why)) => {
                    if mode != Mode::Windowed || encoding != Encoding::Direct {
                        anyhow::bail!(
                            "{why}; such a network streams only windowed with direct encoding (each update re-runs the window)"
                        );
                    }
                    tracing::info!(
                        "{why}: each update re-runs the vehicle's last {WINDOW_STEPS} steps on the event-driven executor"
                    );
                    Runner::Window {
                        exec: Box::new(EventExecutor::new(network, Float)?),
                        stimulus: Stimulus::new(WINDOW_STEPS as u32),
                        frames: vec![0.0; WINDOW_STEPS * N_FEATURES],
                    }
                }
                Err(e) => return Err(e.into()),
            },
        };
        let encoder = match encoding {
            Encoding::Direct => StepEncoder::direct(InputId(0), N_FEATURES),
            Encoding::Delta(d) => {
                StepEncoder::send_on_delta(&SendOnDelta::uniform(d)?, InputId(0), N_FEATURES)?
            }
        };
        Ok(Predictor {
            runner,
            encoder,
            mode,
            events: Vec::with_capacity(N_FEATURES),
        })
    }

    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// A new vehicle's state, at rest.
    pub fn state(&self) -> NetState {
        let net = match &self.runner {
            Runner::Float(n) => VehicleRun::Float(n.state()),
            Runner::Fixed(n, _) => VehicleRun::Fixed(n.state()),
            Runner::Window { .. } => VehicleRun::Window {
                steps: vec![0.0; WINDOW_STEPS * N_FEATURES],
                held: 0,
            },
        };
        NetState {
            net,
            encoder: self.encoder.state(),
        }
    }

    /// Consumes the vehicle's next normalised step (finite: the streamer's features are).
    #[inline]
    pub fn step(&mut self, state: &mut NetState, x: &[f32; N_FEATURES]) -> StepOutcome {
        let x = match &self.runner {
            Runner::Fixed(_, mode) => x.map(|v| mode.input(v)),
            _ => *x,
        };
        if let (
            Runner::Window {
                exec,
                stimulus,
                frames,
            },
            VehicleRun::Window { steps, held },
        ) = (&mut self.runner, &mut state.net)
        {
            return window_step(exec, stimulus, frames, steps, held, &x);
        }
        self.encoder
            .encode(&mut state.encoder, &x, &mut self.events)
            .expect("a step of N_FEATURES finite values encodes");
        match (&mut self.runner, &mut state.net) {
            (Runner::Float(n), VehicleRun::Float(v)) => run_step(n, v, &self.events),
            (Runner::Fixed(n, _), VehicleRun::Fixed(v)) => run_step(n, v, &self.events),
            _ => unreachable!("a vehicle's state comes from this predictor's `state`"),
        }
    }
}

/// The three logits as probabilities.
fn probs_of(z: &[f32]) -> [f32; N_CLASSES] {
    let z: &[f32; N_CLASSES] = z.try_into().expect("three logits");
    softmax(z)
}

/// One step of `events` through `net` on `state`.
#[inline]
fn run_step<P: StreamPrecision>(
    net: &mut StreamNet<P>,
    state: &mut VehicleNet<P>,
    events: &[StepEvent],
) -> StepOutcome {
    let out = net
        .step(state, events)
        .expect("the encoder's events fit the network");
    StepOutcome {
        probs: out.logits.map(probs_of),
        counts: out.counts,
    }
}

/// One step of [`Runner::Window`]: `x` joins the vehicle's `steps`; from the 12th on, the
/// window ending here runs from rest on `exec`.
fn window_step(
    exec: &mut EventExecutor<Float>,
    stimulus: &mut Stimulus,
    frames: &mut [f32],
    steps: &mut [f32],
    held: &mut usize,
    x: &[f32; N_FEATURES],
) -> StepOutcome {
    let slot = *held % WINDOW_STEPS;
    steps[slot * N_FEATURES..(slot + 1) * N_FEATURES].copy_from_slice(x);
    *held += 1;
    if *held < WINDOW_STEPS {
        return StepOutcome {
            probs: None,
            counts: UpdateCounts::default(),
        };
    }
    // Oldest step first: the window ending at this step.
    let first = *held % WINDOW_STEPS;
    for k in 0..WINDOW_STEPS {
        let from = (first + k) % WINDOW_STEPS * N_FEATURES;
        frames[k * N_FEATURES..(k + 1) * N_FEATURES]
            .copy_from_slice(&steps[from..from + N_FEATURES]);
    }
    stimulus.clear(WINDOW_STEPS as u32);
    stimulus
        .push_frames(InputId(0), N_FEATURES, frames, FrameEvents::EveryStep)
        .expect("a window of N_FEATURES per step");
    let record = exec.run(stimulus).expect("a window the network takes");
    let c = &record.counts;
    let (_, macs, acs) = c.synaptic_totals();
    StepOutcome {
        probs: Some(probs_of(&record.logits)),
        counts: UpdateCounts {
            macs,
            acs,
            membrane_updates: c.membrane_updates() + c.synapse_updates(),
            events: c.events(),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use spikelane_models::{Classifier, Snn, SnnConfig};

    fn steps(n: usize) -> Vec<[f32; N_FEATURES]> {
        (0..n)
            .map(|i| std::array::from_fn(|f| ((i * 7 + f * 3) % 11) as f32 * 0.4 - 2.0))
            .collect()
    }

    #[test]
    fn windowed_updates_equal_predict_proba_of_the_last_twelve_steps() {
        let mut snn = Snn::new(SnnConfig::default(), 7);
        let mut p = Predictor::new(
            &snn.to_network().unwrap(),
            Mode::Windowed,
            Encoding::Direct,
            None,
        )
        .unwrap();
        let xs = steps(40);
        let mut net = p.state();
        for (i, x) in xs.iter().enumerate() {
            let got = p.step(&mut net, x);
            if i + 1 < WINDOW_STEPS {
                assert!(got.probs.is_none());
                continue;
            }
            let window: Vec<f32> = xs[i + 1 - WINDOW_STEPS..=i].concat();
            let mut want = [0f32; N_CLASSES];
            snn.predict_proba(&window, &mut want);
            assert_eq!(got.probs.unwrap(), want, "step {i}");
            // One new input part (5 inputs × 24 neurons), 12 × 24 neuron steps, 5 events.
            assert_eq!(got.counts.membrane_updates, 12 * 24);
            assert!(got.counts.events >= 5);
        }
    }

    #[test]
    fn continuous_mode_keeps_membrane_history_and_matches_a_hand_run() {
        let snn = Snn::new(SnnConfig::default(), 3);
        let fwd = snn.forward();
        let mut p = Predictor::new(
            &snn.to_network().unwrap(),
            Mode::Continuous,
            Encoding::Direct,
            None,
        )
        .unwrap();
        let xs: Vec<[f32; N_FEATURES]> = (0..30)
            .map(|i| std::array::from_fn(|f| (i as f32 * 0.37 + f as f32).sin() * 2.5))
            .collect();
        // Reference: one long run of the LIF neurons, rate over the last 12 spike rows.
        const H: usize = spikelane_models::snn::HIDDEN;
        let (mut u, mut s) = ([0f32; H], [0f32; H]);
        let mut spikes = Vec::new();
        let mut net = p.state();
        for (i, x) in xs.iter().enumerate() {
            fwd.step(&fwd.current(x), &mut u, &mut s);
            spikes.push(s);
            let got = p.step(&mut net, x);
            assert_eq!(got.counts.membrane_updates, H as u64);
            if i + 1 < WINDOW_STEPS {
                continue;
            }
            let mut rate = [0f32; H];
            for row in &spikes[i + 1 - WINDOW_STEPS..=i] {
                for h in 0..H {
                    rate[h] += row[h];
                }
            }
            let want = fwd.proba_from_rate(&rate.map(|c| c / WINDOW_STEPS as f32));
            assert_eq!(got.probs.unwrap(), want, "step {i}");
        }
    }

    #[test]
    fn send_on_delta_sends_fewer_events_than_direct() {
        let snn = Snn::new(SnnConfig::default(), 5);
        let run = |encoding| {
            let mut p =
                Predictor::new(&snn.to_network().unwrap(), Mode::Windowed, encoding, None).unwrap();
            let mut net = p.state();
            let x = [0.5f32; N_FEATURES];
            (0..30)
                .map(|_| p.step(&mut net, &x).counts.events)
                .sum::<u64>()
        };
        assert!(run(Encoding::Delta(0.1)) < run(Encoding::Direct));
    }
}
