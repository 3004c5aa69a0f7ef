//! A bounded queue whose every value is taken by each of `n` consumers, in order, with few
//! wake-ups: the producer waits while the slowest consumer has [`HIGH`] values ahead of it
//! and is woken only when that is down to [`LOW`]; a consumer is woken only when it had
//! nothing to take.

use std::collections::VecDeque;
use std::sync::{Condvar, Mutex, MutexGuard};

/// Values queued at most.
pub(super) const HIGH: usize = 8;
/// Queued values at which a waiting producer is woken.
pub(super) const LOW: usize = 4;

/// The queue (see the module docs).
pub(super) struct Broadcast<T> {
    state: Mutex<State<T>>,
    consumers: Condvar,
    producer: Condvar,
}

struct State<T> {
    /// Values some consumer has not taken yet, oldest first.
    values: VecDeque<T>,
    /// Sequence number of `values[0]`.
    first: u64,
    /// Each consumer's next value; `u64::MAX` once it has left.
    next: Vec<u64>,
    closed: bool,
    consumers_waiting: usize,
    producer_waiting: bool,
}

impl<T: Clone> Broadcast<T> {
    pub(super) fn new(consumers: usize) -> Broadcast<T> {
        Broadcast {
            state: Mutex::new(State {
                values: VecDeque::with_capacity(HIGH),
                first: 0,
                next: vec![0; consumers],
                closed: false,
                consumers_waiting: 0,
                producer_waiting: false,
            }),
            consumers: Condvar::new(),
            producer: Condvar::new(),
        }
    }

    fn lock(&self) -> MutexGuard<'_, State<T>> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Queues `value` (waiting while [`HIGH`] are queued); `false` when every consumer has
    /// left.
    pub(super) fn push(&self, value: T) -> bool {
        let mut s = self.lock();
        while s.values.len() >= HIGH && !s.all_left() {
            s.producer_waiting = true;
            s = self.producer.wait(s).unwrap_or_else(|e| e.into_inner());
        }
        if s.all_left() {
            return false;
        }
        s.values.push_back(value);
        if s.consumers_waiting > 0 {
            self.consumers.notify_all();
        }
        true
    }

    /// No more values: consumers take what is queued, then `None`.
    pub(super) fn close(&self) {
        let mut s = self.lock();
        s.closed = true;
        if s.consumers_waiting > 0 {
            self.consumers.notify_all();
        }
    }

    /// Consumer `c`'s next value and its sequence number (waiting for one); `None` once the
    /// queue is closed and `c` has taken everything.
    pub(super) fn take(&self, c: usize) -> Option<(u64, T)> {
        let mut s = self.lock();
        loop {
            let seq = s.next[c];
            if let Some(v) = s.values.get((seq - s.first) as usize) {
                let v = v.clone();
                s.next[c] += 1;
                s.drop_taken();
                if s.producer_waiting && s.values.len() <= LOW {
                    s.producer_waiting = false;
                    self.producer.notify_one();
                }
                return Some((seq, v));
            }
            if s.closed {
                return None;
            }
            s.consumers_waiting += 1;
            s = self.consumers.wait(s).unwrap_or_else(|e| e.into_inner());
            s.consumers_waiting -= 1;
        }
    }

    /// Consumer `c` takes nothing more (the producer no longer waits for it).
    pub(super) fn leave(&self, c: usize) {
        let mut s = self.lock();
        s.next[c] = u64::MAX;
        s.drop_taken();
        if s.producer_waiting {
            s.producer_waiting = false;
            self.producer.notify_one();
        }
    }
}

impl<T> State<T> {
    fn all_left(&self) -> bool {
        self.next.iter().all(|&n| n == u64::MAX)
    }

    /// Drops the values every consumer has taken.
    fn drop_taken(&mut self) {
        let slowest = self.next.iter().copied().min().unwrap_or(u64::MAX);
        while self.first < slowest && self.values.pop_front().is_some() {
            self.first += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_consumer_takes_every_value_in_order() {
        let q = Broadcast::new(3);
        let got: Vec<Vec<u64>> = std::thread::scope(|scope| {
            let consumers: Vec<_> = (0..3)
                .map(|c| {
                    let q = &q;
                    scope.spawn(move || {
                        let mut got = Vec::new();
                        while let Some((seq, v)) = q.take(c) {
                            assert_eq!(seq, v);
                            got.push(v);
                        }
                        got
                    })
                })
                .collect();
            for v in 0..100u64 {
                assert!(q.push(v));
            }
            q.close();
            consumers.into_iter().map(|h| h.join().unwrap()).collect()
        });
        for g in got {
            assert_eq!(g, (0..100).collect::<Vec<_>>());
        }
    }

    #[test]
    fn a_producer_does_not_wait_for_consumers_that_left() {
        let q = Broadcast::new(2);
        q.leave(0);
        for v in 0..HIGH as u64 {
            assert!(q.push(v));
        }
        std::thread::scope(|scope| {
            scope.spawn(|| q.leave(1));
            // Full: waits until consumer 1 leaves, then there is no one to push to.
            assert!(!q.push(99));
        });
    }
}
