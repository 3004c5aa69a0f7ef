//! `N` worker threads for the lines of [`super`] (see its docs): the reader routes, the workers
//! compute, a writer merges.
//!
//! The reader finds each line of a chunk and its vehicle's shard ([`Router`]) and hands the
//! chunk with that index ([`Job`]) to every worker; worker `s` runs its shard's lines and sends
//! its update lines, with where each line's updates end, to the writer, which merges them by the
//! index and writes the chunk's lines in input order with one vectored write, straight from the
//! workers' buffers, and hands the buffers back.

use super::{Chunk, Out, Pool, Reader, TooLong, Worker};
use crate::stream::signal::Stop;
use crate::stream::sink::LiveOut;
use crate::stream::source::parse_line;
use crate::stream::state::fnv1a;
use std::io::IoSlice;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender, SyncSender, channel, sync_channel};

/// Chunks queued per worker.
const QUEUE: usize = 4;

/// The lines of a chunk: where each ends and whose shard it is.
#[derive(Default)]
struct Index {
    /// Number of the chunk's first line.
    first: u64,
    /// Offset of each line's `\n` in the chunk.
    ends: Vec<u32>,
    /// Each line's shard.
    shards: Vec<u32>,
}

/// A chunk and its index, shared by the workers.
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

/// A worker's updates of a job's lines (its lines marked), and the job's index.
struct Part {
    out: Out,
    index: Arc<Index>,
}

/// The vehicle shard of a raw line: `FNV-1a-64(id text) mod n`.
pub(super) struct Router {
    n: u64,
}

impl Router {
    pub(super) fn new(n: usize) -> Router {
        Router { n: n as u64 }
    }

    #[inline]
    pub(super) fn shard(&self, line: &[u8]) -> usize {
        let h = match id(line) {
            Some(Ok(id)) => fnv1a(id),
            Some(Err(())) | None => slow_id(line),
        };
        (h % self.n) as usize
    }

    /// Fills `index` with the lines of `chunk` and their shards.
    fn route(&self, chunk: &Chunk, index: &mut Index) {
        index.first = chunk.first;
        index.ends.clear();
        index.shards.clear();
        let bytes = chunk.bytes();
        let mut start = 0;
        for end in memchr::memchr_iter(b'\n', bytes) {
            index.shards.push(self.shard(&bytes[start..end]) as u32);
            index.ends.push(end as u32);
            start = end + 1;
        }
    }
}

/// The id's text as written after the line's first `"vehicle"` and a colon (`Err` for a
/// string with escapes), found by a scan, no parse.
#[inline]
fn id(line: &[u8]) -> Option<Result<&[u8], ()>> {
    let rest = &line[after_key(line)?..];
    let rest = rest
        .trim_ascii_start()
        .strip_prefix(b":")?
        .trim_ascii_start();
    if let Some(s) = rest.strip_prefix(b"\"") {
        let j = s.iter().position(|&c| c == b'"' || c == b'\\')?;
        return Some(if s[j] == b'"' { Ok(&s[..j]) } else { Err(()) });
    }
    let digits = rest.iter().take_while(|b| b.is_ascii_digit()).count();
    (digits > 0).then(|| Ok(&rest[..digits]))
}

/// The offset just past the first `"vehicle"` of `line`: its quotes found eight bytes at a
/// time, each one checked.
#[inline]
fn after_key(line: &[u8]) -> Option<usize> {
    const KEY: &[u8] = b"\"vehicle\"";
    const ONES: u64 = 0x0101_0101_0101_0101;
    let is_key = |i: usize| line[i..].starts_with(KEY).then_some(i + KEY.len());
    let mut i = 0;
    while let Some(bytes) = line.get(i..i + 8) {
        let x = u64::from_le_bytes(bytes.try_into().expect("8 bytes")) ^ (ONES * u64::from(b'"'));
        // A high bit for each zero byte of `x` (and maybe for some bytes above one).
        let mut quotes = x.wrapping_sub(ONES) & !x & (ONES << 7);
        while quotes != 0 {
            let at = i + quotes.trailing_zeros() as usize / 8;
            if let Some(end) = is_key(at) {
                return Some(end);
            }
            quotes &= quotes - 1;
        }
        i += 8;
    }
    (i..line.len()).find_map(is_key)
}

/// The hash of the id as the parser reads it (escapes, odd spacing); 0 for a line that does
/// not parse (its error is reported by whichever worker gets it).
#[cold]
fn slow_id(line: &[u8]) -> u64 {
    let parsed = std::str::from_utf8(line)
        .ok()
        .and_then(|t| parse_line(t, 0, 1.0).ok().flatten());
    parsed.map_or(0, |s| fnv1a(s.vehicle.as_str().as_bytes()))
}

/// The reader on this thread, `n` workers and a writer (see the module docs).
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
    std::thread::scope(|scope| {
        let mut to_workers: Vec<SyncSender<Arc<Job>>> = Vec::with_capacity(n);
        let mut from_workers: Vec<Receiver<Part>> = Vec::with_capacity(n);
        let mut back_to_workers: Vec<Sender<Out>> = Vec::with_capacity(n);
        let mut handles = Vec::with_capacity(n);
        for s in 0..n {
            let (tx, rx) = sync_channel::<Arc<Job>>(QUEUE);
            let (done_tx, done_rx) = sync_channel::<Part>(QUEUE);
            let (back_tx, back_rx) = channel::<Out>();
            to_workers.push(tx);
            from_workers.push(done_rx);
            back_to_workers.push(back_tx);
            handles.push(scope.spawn(move || {
                let mut w = worker();
                let mut failed = false;
                for job in rx {
                    let mut o = back_rx.try_recv().unwrap_or_default();
                    if !failed && let Err(e) = w.run(job.lines(s), &mut o, true, warned) {
                        o.error = Some(e);
                        failed = true;
                    }
                    let index = job.index.clone();
                    drop(job);
                    if done_tx.send(Part { out: o, index }).is_err() {
                        break;
                    }
                }
                w
            }));
        }
        let writer = scope.spawn(move || merge(from_workers, back_to_workers, out, abort, stop));
        let mut read = || -> anyhow::Result<()> {
            let mut indices: Pool<Index> = Pool::default();
            while !abort.load(Ordering::Relaxed) {
                let more = reader.next(too_long, &mut |chunk| {
                    let mut index = indices.take().unwrap_or_default();
                    router.route(&chunk, &mut index);
                    let job = Arc::new(Job {
                        chunk,
                        index: indices.share(index),
                    });
                    for tx in &to_workers {
                        if tx.send(job.clone()).is_err() {
                            abort.store(true, Ordering::Relaxed);
                        }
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
        drop(to_workers);
        let workers: Vec<Worker> = handles
            .into_iter()
            .map(|h| h.join().expect("a stream worker panicked"))
            .collect();
        let written = writer.join().expect("the stream writer panicked");
        read_result?;
        written?;
        Ok(workers)
    })
}

/// The writer: each chunk's outputs of every worker, merged by input line, in one vectored
/// write; the buffers then go back to their workers.
fn merge(
    from: Vec<Receiver<Part>>,
    back: Vec<Sender<Out>>,
    out: &mut LiveOut,
    abort: &AtomicBool,
    stop: &Stop,
) -> anyhow::Result<()> {
    let mut parts: Vec<Out> = Vec::with_capacity(from.len());
    let mut runs: Vec<(usize, usize, usize)> = Vec::new();
    loop {
        let mut index = None;
        for rx in &from {
            match rx.recv() {
                Ok(p) => {
                    parts.push(p.out);
                    index = Some(p.index);
                }
                Err(_) => return out.flush(),
            }
        }
        let index = index.expect("at least one worker");
        let error = parts
            .iter()
            .filter_map(|p| p.error.as_ref())
            .min_by_key(|e| e.line)
            .cloned();
        let lines = error
            .as_ref()
            .map_or(index.shards.len(), |e| (e.line - index.first) as usize);
        in_order(&index.shards[..lines], &parts, &mut runs);
        drop(index);
        let mut slices: Vec<IoSlice<'_>> = runs
            .iter()
            .map(|&(s, a, b)| IoSlice::new(&parts[s].bytes[a..b]))
            .collect();
        let written = out.write_slices(&mut slices);
        drop(slices);
        for (p, tx) in parts.drain(..).zip(&back) {
            // A worker that has ended does not need its buffer back.
            let _ = tx.send(p.cleared());
        }
        // On an error, returning drops the channels: the workers and the reader stop.
        let stopping = |e: anyhow::Error| {
            abort.store(true, Ordering::Relaxed);
            stop.wake();
            Err(e)
        };
        if let Err(e) = written {
            return stopping(e);
        }
        if let Some(e) = error {
            return stopping(anyhow::anyhow!("stdin {e}"));
        }
    }
}

/// The update lines of the lines of `shards` (each line's shard, every one marked in its
/// part), in input order, as runs `(part, start, end)` of consecutive bytes of one part.
fn in_order(shards: &[u32], parts: &[Out], runs: &mut Vec<(usize, usize, usize)>) {
    runs.clear();
    let mut next = vec![0usize; parts.len()];
    let mut from = vec![0usize; parts.len()];
    let mut run: Option<(usize, usize)> = None;
    for &s in shards {
        let s = s as usize;
        let end = parts[s].ends[next[s]];
        next[s] += 1;
        if end == from[s] {
            continue;
        }
        match run {
            Some((r, _)) if r == s => {}
            _ => {
                if let Some((r, start)) = run {
                    runs.push((r, start, from[r]));
                }
                run = Some((s, from[s]));
            }
        }
        from[s] = end;
    }
    if let Some((r, start)) = run {
        runs.push((r, start, from[r]));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shard_is_the_hash_of_the_id_as_text() {
        let r = Router::new(7);
        let shard = |line: &[u8]| r.shard(line);
        let want = (fnv1a(b"31") % 7) as usize;
        assert_eq!(shard(br#"{"frame":1,"vehicle":31,"features":[]}"#), want);
        assert_eq!(shard(br#"{"vx":3,"vehicle" : "31","frame":1}"#), want);
        // Escapes and odd keys go through the parser.
        assert_eq!(
            shard(br#"{"vehicle":"3\u0031","frame":1,"features":[0,0,0,0,0]}"#),
            want
        );
        assert_eq!(shard(b"not json"), 0);
        // The key at every offset, also across and after the eight-byte steps.
        for pad in 0..20 {
            let line = format!(r#"{{"lon":{}1,"vehicle":31,"frame":1}}"#, "0".repeat(pad));
            assert_eq!(after_key(line.as_bytes()), Some(pad + 18), "{line}");
            assert_eq!(shard(line.as_bytes()), want, "{line}");
        }
        assert_eq!(after_key(br#"{"vehicles":1,"vehicle""#), Some(23));
        assert_eq!(after_key(br#"{"vehicl":1}"#), None);
    }

    #[test]
    fn runs_follow_the_input_lines() {
        let part = |ends: &[usize]| Out {
            bytes: vec![0; ends.last().copied().unwrap_or(0)],
            ends: ends.to_vec(),
            error: None,
        };
        // Lines of parts 0, 0, 1, 1, 0 (no update), 0, 1: two updates of 10 bytes, then one.
        let parts = [part(&[10, 30, 30, 40]), part(&[5, 9, 12])];
        let mut runs = Vec::new();
        in_order(&[0, 0, 1, 1, 0, 0, 1], &parts, &mut runs);
        assert_eq!(runs, [(0, 0, 30), (1, 0, 9), (0, 30, 40), (1, 9, 12)]);
        // A line without updates does not break a run; the first four lines only.
        in_order(&[0, 1, 0, 0], &[part(&[10, 10, 20]), part(&[0])], &mut runs);
        assert_eq!(runs, [(0, 0, 20)]);
        in_order(&[0, 0, 1, 1], &parts, &mut runs);
        assert_eq!(runs, [(0, 0, 30), (1, 0, 9)]);
    }
}
