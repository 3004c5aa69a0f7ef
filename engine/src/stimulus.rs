//! Input events for one run: `(t, input j, new value)` for real-valued inputs, which then hold
//! that value until the next event on the same input, and `(t, input j)` spikes.
//!
//! Events are kept in strictly increasing `(step, group, index)` order, which is also the order
//! in which the executors apply them within a step. A [`Stimulus`] is network-agnostic; an
//! executor checks it against its network at the start of every run.

use crate::error::StimulusError;
use crate::network::InputId;
use serde::{Deserialize, Serialize};

/// What an event does to its input.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum EventKind {
    /// A real-valued input takes this value from this step on (`Δx = value - held value`).
    Set(f32),
    /// A spike input is 1 in this step.
    Spike,
}

/// One input event.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct InputEvent {
    pub step: u32,
    pub group: InputId,
    pub index: usize,
    pub kind: EventKind,
}

/// How dense frames become events in [`Stimulus::push_frames`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum FrameEvents {
    /// Every value every step (the paper's direct encoding).
    EveryStep,
    /// Only values that differ from the input's held value (`x_{-1} = 0`).
    OnChange,
}

/// The events of one run of `steps` steps.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct Stimulus {
    steps: u32,
    events: Vec<InputEvent>,
}

impl Stimulus {
    /// An empty stimulus of `steps` steps.
    pub fn new(steps: u32) -> Self {
        Self {
            steps,
            events: Vec::new(),
        }
    }

    /// Empties the stimulus and sets its length, keeping the allocation.
    pub fn clear(&mut self, steps: u32) {
        self.steps = steps;
        self.events.clear();
    }

    /// Number of steps of the run.
    pub fn steps(&self) -> u32 {
        self.steps
    }

    /// The events, in `(step, group, index)` order.
    pub fn events(&self) -> &[InputEvent] {
        &self.events
    }

    /// Appends `x_{group,index} = value` from `step` on.
    pub fn set(
        &mut self,
        step: u32,
        group: InputId,
        index: usize,
        value: f32,
    ) -> Result<(), StimulusError> {
        if !value.is_finite() {
            return Err(StimulusError::NonFinite {
                step,
                group: group.0,
                index,
                value,
            });
        }
        self.push(InputEvent {
            step,
            group,
            index,
            kind: EventKind::Set(value),
        })
    }

    /// Appends a spike of input `(group, index)` at `step`.
    pub fn spike(&mut self, step: u32, group: InputId, index: usize) -> Result<(), StimulusError> {
        self.push(InputEvent {
            step,
            group,
            index,
            kind: EventKind::Spike,
        })
    }

    /// Appends the events of step-major frames `values[t * width + j]` for real-valued group
    /// `group` of `width` inputs over all steps of the stimulus. Because events stay in
    /// `(step, group, index)` order, a network with several input groups builds its stimulus
    /// step by step with [`set`](Self::set) / [`spike`](Self::spike) instead.
    pub fn push_frames(
        &mut self,
        group: InputId,
        width: usize,
        values: &[f32],
        mode: FrameEvents,
    ) -> Result<(), StimulusError> {
        let steps = self.steps as usize;
        if values.len() != steps * width {
            return Err(StimulusError::FrameShape {
                got: values.len(),
                steps,
                inputs: width,
            });
        }
        for t in 0..steps {
            for j in 0..width {
                let value = values[t * width + j];
                let held = if t == 0 {
                    0.0
                } else {
                    values[(t - 1) * width + j]
                };
                if mode == FrameEvents::EveryStep || value != held {
                    self.set(t as u32, group, j, value)?;
                }
            }
        }
        Ok(())
    }

    fn push(&mut self, event: InputEvent) -> Result<(), StimulusError> {
        if event.step >= self.steps {
            return Err(StimulusError::StepOutOfRange {
                step: event.step,
                steps: self.steps,
            });
        }
        if let Some(prev) = self.events.last()
            && (prev.step, prev.group.0, prev.index) >= (event.step, event.group.0, event.index)
        {
            return Err(StimulusError::OutOfOrder {
                step: event.step,
                group: event.group.0,
                index: event.index,
                prev_step: prev.step,
                prev_group: prev.group.0,
                prev_index: prev.index,
            });
        }
        self.events.push(event);
        Ok(())
    }
}
