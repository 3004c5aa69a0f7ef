//! `N` worker threads for the lines of [`super`] (see its docs).
//!
//! The reader (the calling thread) finds each line of a chunk and its vehicle's shard
//! ([`route`](super::route)) and queues the chunk with that index for every worker
//! ([`broadcast`](super::broadcast)); worker `s` runs its shard's lines of each chunk into its
//! own buffer, marking where each line's updates end, and hands it to the [`Merger`], where the
//! last worker done with a chunk writes its lines in input order.

use super::broadcast::Broadcast;
use super::merge::Merger;
use super::route::{Index, Router};
use super::{Chunk, Out, Pool, Reader, TooLong, Worker};
use crate::stream::signal::Stop;
use crate::stream::sink::LiveOut;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// A chunk and its index, shared by the workers.
#[derive(Clone)]
struct Job {
    chunk: Chunk,
    index: Arc<Index>,
}

impl Job {
    /// The lines of shard `s`, each with its number.
    fn lines(&self, s: usize) -> impl Iterator<Item = (&[u8], u64)> {
        let (bytes, index) = (self.chunk.bytes(), &*self.index);
        let mut start = 0;
        let lines = index.ends.iter().zip(&index.shards).enumerate();
        lines.filter_map(move |(i, (&end, &shard))| {
            let line = &bytes[start..end as usize];
            start = end as usize + 1;
            (shard as usize == s).then_some((line, index.first + i as u64))
        })
    }
}

/// Takes a worker out of the queue when it ends, panicking or not.
struct Leave<'q>(&'q Broadcast<Job>, usize);

impl Drop for Leave<'_> {
    fn drop(&mut self) {
        self.0.leave(self.1);
    }
}

/// The reader on this thread and `n` workers (see the module docs).
pub(super) fn run_sharded(
    n: usize,
    reader: &mut Reader<'_, '_>,
    (abort, stop): (&AtomicBool, &Stop),
    worker: &(dyn Fn() -> Worker + Sync),
    warned: &AtomicU64,
    too_long: &mut dyn FnMut(TooLong),
    out: &mut LiveOut,
) -> anyhow::Result<Vec<Worker>> {
    let router = Router::new(n);
    let queue = Broadcast::<Job>::new(n);
    let merger = Merger::new(out, n);
    let workers = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..n)
            .map(|s| {
                let (queue, merger) = (&queue, &merger);
                scope.spawn(move || {
                    let _leave = Leave(queue, s);
                    let mut w = worker();
                    let mut failed = false;
                    let mut o = Out::default();
                    while let Some((seq, job)) = queue.take(s) {
                        if !failed && let Err(e) = w.run(job.lines(s), &mut o, true, warned) {
                            o.error = Some(e);
                            failed = true;
                        }
                        let ended;
                        (o, ended) = merger.done(seq, &job.index, s, o);
                        if ended {
                            abort.store(true, Ordering::Relaxed);
                            stop.wake();
                        }
                    }
                    w
                })
            })
            .collect();
        let mut read = || -> anyhow::Result<()> {
            let mut indices: Pool<Index> = Pool::default();
            while !abort.load(Ordering::Relaxed) {
                let more = reader.next(too_long, &mut |chunk| {
                    let mut index = indices.take().unwrap_or_default();
                    router.route(&chunk, &mut index);
                    let job = Job {
                        chunk,
                        index: indices.share(index),
                    };
                    if !queue.push(job) {
                        abort.store(true, Ordering::Relaxed);
                    }
                    Ok(())
                })?;
                if !more {
                    break;
                }
            }
            Ok(())
        };
        let read_result = read();
        queue.close();
        let workers: Vec<Worker> = handles
            .into_iter()
            .map(|h| h.join().expect("a stream worker panicked"))
            .collect();
        read_result.map(|()| workers)
    });
    let written = merger.finish();
    let workers = workers?;
    written?;
    Ok(workers)
}
