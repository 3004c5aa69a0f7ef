//! The chunks' update lines of every worker, written in input order: the last worker to
//! finish a chunk merges it by the chunk's index and writes it, once the chunks before it are
//! written, in one vectored write straight from the workers' buffers.

use super::Out;
use super::route::Index;
use crate::stream::sink::LiveOut;
use std::collections::VecDeque;
use std::io::IoSlice;
use std::sync::{Arc, Mutex};

/// The merge of the chunks (see the module docs), shared by the workers.
pub(super) struct Merger<'o> {
    state: Mutex<State<'o>>,
}

struct State<'o> {
    out: &'o mut LiveOut,
    workers: usize,
    /// The chunks not written yet, oldest first: their index and each worker's part.
    pending: VecDeque<(Arc<Index>, Vec<Option<Out>>)>,
    /// Sequence number of `pending[0]`.
    first: u64,
    /// Emptied buffers, for any worker.
    spare: Vec<Out>,
    runs: Vec<(usize, usize, usize)>,
    /// Why nothing more is written (a strict error, a write error).
    ended: Option<anyhow::Error>,
}

impl<'o> Merger<'o> {
    pub(super) fn new(out: &'o mut LiveOut, workers: usize) -> Merger<'o> {
        Merger {
            state: Mutex::new(State {
                out,
                workers,
                pending: VecDeque::new(),
                first: 0,
                spare: Vec::new(),
                runs: Vec::new(),
                ended: None,
            }),
        }
    }

    /// Worker `w`'s part of chunk `seq` (indexed by `index`); writes the chunks that are
    /// complete. Returns an empty buffer for the next part, and `true` the first time the
    /// stream has ended (a strict error in a chunk, a write error).
    pub(super) fn done(&self, seq: u64, index: &Arc<Index>, w: usize, part: Out) -> (Out, bool) {
        let mut s = self.state.lock().unwrap_or_else(|e| e.into_inner());
        let s = &mut *s;
        let at = (seq - s.first) as usize;
        // Each worker hands in its chunks in order: a chunk's slot exists once one has.
        if at == s.pending.len() {
            let parts = (0..s.workers).map(|_| None).collect();
            s.pending.push_back((index.clone(), parts));
        }
        s.pending[at].1[w] = Some(part);
        let was_ended = s.ended.is_some();
        while s
            .pending
            .front()
            .is_some_and(|(_, p)| p.iter().all(Option::is_some))
        {
            let (index, parts) = s.pending.pop_front().expect("a complete chunk");
            s.first += 1;
            let parts: Vec<Out> = parts.into_iter().flatten().collect();
            if s.ended.is_none() {
                s.ended = write_chunk(s.out, &index, &parts, &mut s.runs).err();
            }
            s.spare.extend(parts.into_iter().map(Out::cleared));
        }
        (
            s.spare.pop().unwrap_or_default(),
            !was_ended && s.ended.is_some(),
        )
    }

    /// Why the stream ended early, if it did; else the final flush's outcome.
    pub(super) fn finish(self) -> anyhow::Result<()> {
        let s = self.state.into_inner().unwrap_or_else(|e| e.into_inner());
        match s.ended {
            Some(e) => Err(e),
            None => s.out.flush(),
        }
    }
}

/// Writes the update lines of a chunk's `parts` in input order, up to its first strict error,
/// which is then returned.
fn write_chunk(
    out: &mut LiveOut,
    index: &Index,
    parts: &[Out],
    runs: &mut Vec<(usize, usize, usize)>,
) -> anyhow::Result<()> {
    let error = parts
        .iter()
        .filter_map(|p| p.error.as_ref())
        .min_by_key(|e| e.line);
    let lines = error.map_or(index.shards.len(), |e| (e.line - index.first) as usize);
    in_order(&index.shards[..lines], parts, runs);
    let mut slices: Vec<IoSlice<'_>> = runs
        .iter()
        .map(|&(s, a, b)| IoSlice::new(&parts[s].bytes[a..b]))
        .collect();
    out.write_slices(&mut slices)?;
    match error {
        Some(e) => Err(anyhow::anyhow!("stdin {e}")),
        None => Ok(()),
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
