//! Per-neuron predicted threshold crossings: at most one pending entry per neuron, whose step
//! is changed in place when the neuron's current changes.
//!
//! [`SchedulerKind::ActiveSet`] (the default) keeps no queue at all; see its docs.
//!
//! Two interchangeable queue implementations (same pops, same order, same op counts):
//! - [`SchedulerKind::PriorityQueue`]: a `priority_queue::PriorityQueue` keyed by neuron with
//!   priority `Reverse((step, neuron))`; rescheduling is `push` on an existing item.
//! - [`SchedulerKind::Calendar`]: because time is a bounded discrete step, a bucket per step
//!   plus `due[neuron]`; rescheduling writes `due` and appends to the new bucket, and entries
//!   whose `due` no longer matches are skipped when their bucket is drained (lazy deletion).
//!   Every operation is O(1); it measured faster than the priority queue (see the benches).
//!
//! Pops at a step come out in ascending neuron order in both (the executor sorts them anyway
//! through its bit set). Queue ops counted: each schedule (insert or in-place change), each
//! cancel of a pending entry, and each entry popped (stale calendar entries included).

use priority_queue::PriorityQueue;
use serde::{Deserialize, Serialize};
use std::cmp::Reverse;

/// Which scheduler an [`EventExecutor`](crate::EventExecutor) uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum SchedulerKind {
    /// No queue (default): a neuron that can still cross θ under its present current
    /// ([`Precision::can_cross`](crate::Precision::can_cross), an O(1) bound) stays in an
    /// *active* bit set until its current changes or it has just reset; blocks of
    /// [`LANES`](crate::LANES) neurons holding an active or touched neuron step every step, as
    /// one SIMD chunk; a block without one costs nothing. On windows of a few steps a predicted
    /// crossing is rarely further away than the steps it would save, so predicting and
    /// queueing measured slower than stepping (see the crate docs and the benches).
    #[default]
    ActiveSet,
    /// Bucket per step with lazy deletion.
    Calendar,
    /// `priority_queue::PriorityQueue` keyed by neuron.
    PriorityQueue,
}

const NONE: u32 = u32::MAX;

pub(crate) enum Scheduler {
    Calendar {
        due: Vec<u32>,
        buckets: Vec<Vec<u32>>,
    },
    Queue(PriorityQueue<u32, Reverse<(u32, u32)>>),
}

impl Scheduler {
    /// A calendar for `neurons` neurons.
    pub fn calendar(neurons: usize) -> Self {
        Scheduler::Calendar {
            due: vec![NONE; neurons],
            buckets: Vec::new(),
        }
    }

    /// A priority queue for `neurons` neurons.
    pub fn priority_queue(neurons: usize) -> Self {
        Scheduler::Queue(PriorityQueue::with_capacity(neurons))
    }

    /// Empties the scheduler for a run of `steps` steps.
    pub fn reset(&mut self, steps: u32) {
        match self {
            Scheduler::Calendar { due, buckets } => {
                due.fill(NONE);
                if buckets.len() < steps as usize {
                    buckets.resize_with(steps as usize, Vec::new);
                }
                for b in buckets.iter_mut() {
                    b.clear();
                }
            }
            Scheduler::Queue(queue) => queue.clear(),
        }
    }

    /// Sets neuron `n`'s pending crossing to `step` (inserting or moving it). Returns queue ops.
    #[inline]
    pub fn schedule(&mut self, n: u32, step: u32) -> u64 {
        match self {
            Scheduler::Calendar { due, buckets } => {
                if due[n as usize] != step {
                    due[n as usize] = step;
                    buckets[step as usize].push(n);
                }
            }
            Scheduler::Queue(queue) => {
                queue.push(n, Reverse((step, n)));
            }
        }
        1
    }

    /// Removes neuron `n`'s pending crossing, if any. Returns queue ops.
    #[inline]
    pub fn cancel(&mut self, n: u32) -> u64 {
        match self {
            Scheduler::Calendar { due, .. } => {
                let was = due[n as usize];
                due[n as usize] = NONE;
                u64::from(was != NONE)
            }
            Scheduler::Queue(queue) => u64::from(queue.remove(&n).is_some()),
        }
    }

    /// Pops every crossing due at step `t`, calling `f(neuron)`. Returns queue ops.
    #[inline]
    pub fn pop_due(&mut self, t: u32, mut f: impl FnMut(u32)) -> u64 {
        let mut ops = 0;
        match self {
            Scheduler::Calendar { due, buckets } => {
                if let Some(bucket) = buckets.get_mut(t as usize) {
                    for &n in bucket.iter() {
                        ops += 1;
                        if due[n as usize] == t {
                            due[n as usize] = NONE;
                            f(n);
                        }
                    }
                    bucket.clear();
                }
            }
            Scheduler::Queue(queue) => {
                while queue
                    .peek()
                    .is_some_and(|(_, Reverse((step, _)))| *step == t)
                {
                    if let Some((n, _)) = queue.pop() {
                        ops += 1;
                        f(n);
                    }
                }
            }
        }
        ops
    }
}
