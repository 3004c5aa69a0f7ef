//! JSON lines ([`super::source`]) through one or more worker threads, live.
//!
//! **Reading.** The input is read as it comes (`poll` then `read` of what is there, at most
//! [`CHUNK`] bytes), never waiting for a full buffer: a line in, its update out, even while the
//! producer pauses with its end of the pipe open. A signal (SIGINT, SIGTERM, see
//! [`super::signal`]) stops the reading; what was read is still computed and written.
//!
//! **One thread** (`threads = 1`): the calling thread parses, updates and formats each chunk
//! and writes its update lines before it reads again, and within a chunk whenever the oldest
//! unwritten line is 1 ms old (looked at every 64 lines).
//!
//! **`N` threads** ([`shard`]): the calling thread reads each chunk and finds each line's
//! vehicle shard, `FNV-1a-64(id) mod N` of the id's text (the characters of a string id, the
//! decimal digits of an integer id, found by a scan of the raw line for its `"vehicle"` key),
//! into one index of the chunk that every worker reads; each worker owns the vehicles of its
//! shard and parses, updates and formats its lines of the chunk into its own buffer; a writer
//! thread merges the workers' lines by the index, in input line order, and writes each chunk's
//! lines in one vectored `write` straight from the workers' buffers. So the output order is
//! the input order, exactly that of one thread, whatever `N` (a vehicle's updates in its
//! order, the vehicles interleaved as their lines were).
//!
//! A malformed line is counted and skipped (the first 20 are logged), or with `strict` ends the
//! stream: lines before it are written, none after. A line longer than [`MAX_LINE_BYTES`] is
//! skipped whole, as one malformed line.

use super::record::RecordWriter;
use super::signal::Stop;
use super::sink::LiveOut;
use super::source::{LineError, StateInput, parse_bytes};
use super::summary::{Latency, UpdateStats};
use super::{StreamCounts, Streamer};
use anyhow::{Context, bail};
use std::io::Read;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

mod shard;

/// Bytes read at most per chunk.
pub const CHUNK: usize = 128 * 1024;
/// The longest line accepted (bytes).
pub const MAX_LINE_BYTES: usize = 64 * 1024;
/// Lines run between two looks at the 1 ms flush deadline (one thread).
const BETWEEN_FLUSHES: usize = 64;
/// Malformed lines logged one by one (the rest are counted).
const WARN_LINES: u64 = 20;

/// The input: a reader, and its file descriptor when it can be polled.
pub struct Input<'a> {
    pub reader: &'a mut (dyn Read + Send),
    #[cfg(unix)]
    pub fd: Option<std::os::fd::RawFd>,
}

impl<'a> Input<'a> {
    /// An input that is read without polling (a slice, a file).
    pub fn plain(reader: &'a mut (dyn Read + Send)) -> Input<'a> {
        Input {
            reader,
            #[cfg(unix)]
            fd: None,
        }
    }
}

/// How to run the lines.
#[derive(Debug, Clone, Copy)]
pub struct LinesConfig {
    /// Worker threads (at least 1).
    pub threads: usize,
    pub frame_rate: f64,
    pub strict: bool,
}

/// What the workers counted.
#[derive(Debug, Clone)]
pub struct LinesOutcome {
    pub counts: StreamCounts,
    pub latency: Latency,
    pub stats: UpdateStats,
    pub malformed: u64,
}

/// A shard's vehicles and the formatting of their updates.
struct Worker {
    s: Streamer<String>,
    rec: RecordWriter,
    malformed: u64,
    frame_rate: f64,
    strict: bool,
}

/// Update lines and, for merging, where the updates of each line end.
#[derive(Default)]
struct Out {
    bytes: Vec<u8>,
    /// The length of `bytes` after each line run (when marking).
    ends: Vec<usize>,
    error: Option<LineError>,
}

impl Out {
    /// Emptied, its memory kept.
    fn cleared(mut self) -> Out {
        self.bytes.clear();
        self.ends.clear();
        self.error = None;
        self
    }
}

/// Values handed out to other threads behind an `Arc`, taken back for reuse once no other
/// thread holds them.
struct Pool<T>(Vec<Arc<T>>);

impl<T> Default for Pool<T> {
    fn default() -> Self {
        Pool(Vec::new())
    }
}

impl<T> Pool<T> {
    /// A value no other thread holds any more, if there is one.
    fn take(&mut self) -> Option<T> {
        let i = self.0.iter().position(|a| Arc::strong_count(a) == 1)?;
        Arc::try_unwrap(self.0.swap_remove(i)).ok()
    }

    /// `value`, shared; it returns to the pool when the other holders drop it.
    fn share(&mut self, value: T) -> Arc<T> {
        let a = Arc::new(value);
        self.0.push(a.clone());
        a
    }
}

impl Worker {
    /// Runs `lines` (each without its `\n`, with its number); their update lines go to `out`,
    /// and with `mark` the end of each line's updates. With `strict`, the first malformed line
    /// is returned (and not marked).
    fn run<'b>(
        &mut self,
        lines: impl Iterator<Item = (&'b [u8], u64)>,
        out: &mut Out,
        mark: bool,
        warned: &AtomicU64,
    ) -> Result<(), LineError> {
        for (line, n) in lines {
            self.line(line, n, &mut out.bytes, warned)?;
            if mark {
                out.ends.push(out.bytes.len());
            }
        }
        Ok(())
    }

    /// Runs line `n`, its update lines to `bytes`; a malformed line is counted and skipped, or
    /// with `strict` returned.
    #[inline]
    fn line(
        &mut self,
        line: &[u8],
        n: u64,
        bytes: &mut Vec<u8>,
        warned: &AtomicU64,
    ) -> Result<(), LineError> {
        let state = match parse_bytes(line, n, self.frame_rate) {
            Ok(Some(state)) => state,
            Ok(None) => return Ok(()),
            Err(e) if self.strict => return Err(e),
            Err(e) => {
                self.malformed += 1;
                warn_malformed(&e, warned);
                return Ok(());
            }
        };
        let name = state.vehicle.as_str();
        let rec = &mut self.rec;
        let emit = |u: super::Update<'_, str>| rec.write(bytes, name, &u);
        match &state.input {
            StateInput::Features(f) => self.s.push_state(name, f, emit),
            StateInput::Raw(o) => self.s.push_observation(name, o, emit),
        }
        Ok(())
    }
}

fn warn_malformed(e: &LineError, warned: &AtomicU64) {
    let k = warned.fetch_add(1, Ordering::Relaxed) + 1;
    if k <= WARN_LINES {
        tracing::warn!("stdin {e} (skipped)");
    } else if k == WARN_LINES + 1 {
        tracing::warn!("more malformed stdin lines: counted, not shown");
    }
}

/// Reads complete lines as they arrive (see the module docs).
struct Reader<'i, 'a> {
    input: Input<'i>,
    stop: &'a Stop,
    /// Set when the stream ends for another reason than the input (a strict error, a write
    /// error).
    abort: &'a AtomicBool,
    buf: Vec<u8>,
    /// Buffers handed out, reused once every worker is done with them.
    spare: Pool<Vec<u8>>,
    /// Bytes of `buf` holding an incomplete line.
    carry: usize,
    /// Number of the next line.
    line: u64,
    /// Skipping the rest of a line longer than [`MAX_LINE_BYTES`].
    skipping: bool,
    eof: bool,
}

/// A too-long line found while reading.
struct TooLong(LineError);

/// Complete lines read at once, shared by the workers: `data[..len]`, `\n`-terminated lines
/// numbered from `first`.
struct Chunk {
    data: Arc<Vec<u8>>,
    len: usize,
    first: u64,
}

impl Chunk {
    fn bytes(&self) -> &[u8] {
        &self.data[..self.len]
    }
}

impl<'i, 'a> Reader<'i, 'a> {
    fn new(input: Input<'i>, stop: &'a Stop, abort: &'a AtomicBool) -> Reader<'i, 'a> {
        #[cfg(target_os = "linux")]
        if let Some(fd) = input.fd {
            // A larger pipe lets a fast producer run ahead (best effort; fails on non-pipes).
            // SAFETY: fcntl on a descriptor we were given; errors are ignored.
            unsafe { libc::fcntl(fd, libc::F_SETPIPE_SZ, 1 << 20) };
        }
        Reader {
            input,
            stop,
            abort,
            buf: vec![0; MAX_LINE_BYTES + CHUNK],
            spare: Pool::default(),
            carry: 0,
            line: 1,
            skipping: false,
            eof: false,
        }
    }

    /// Reads what is there and hands the complete lines to `f`; `false` at the end of the
    /// input or on a stop.
    fn next(
        &mut self,
        too_long: &mut dyn FnMut(TooLong),
        f: &mut dyn FnMut(Chunk) -> anyhow::Result<()>,
    ) -> anyhow::Result<bool> {
        let stopped = |r: &Self| r.stop.signal().is_some() || r.abort.load(Ordering::Relaxed);
        if self.eof || stopped(self) {
            return Ok(false);
        }
        #[cfg(unix)]
        if let Some(fd) = self.input.fd {
            self.stop.wait_readable(fd);
            if stopped(self) {
                return Ok(false);
            }
        }
        let room = (self.buf.len() - self.carry).min(CHUNK);
        let n = loop {
            match self
                .input
                .reader
                .read(&mut self.buf[self.carry..self.carry + room])
            {
                Ok(n) => break n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {
                    if self.stop.signal().is_some() {
                        return Ok(false);
                    }
                }
                Err(e) => return Err(e).context("reading stdin"),
            }
        };
        let mut data_start = self.carry;
        let mut end = self.carry + n;
        if n == 0 {
            self.eof = true;
            if self.carry == 0 || self.skipping {
                self.finish_skip(too_long);
                return Ok(false);
            }
            // The last line has no newline.
            self.buf[end] = b'\n';
            end += 1;
        }
        if self.skipping {
            match memchr::memchr(b'\n', &self.buf[data_start..end]) {
                Some(i) => {
                    self.finish_skip(too_long);
                    if stopped(self) {
                        return Ok(false);
                    }
                    self.buf.copy_within(data_start + i + 1..end, 0);
                    end -= data_start + i + 1;
                    data_start = 0;
                }
                None => return Ok(true),
            }
        }
        let Some(last) = memchr::memrchr(b'\n', &self.buf[data_start..end]) else {
            self.carry = end;
            if self.carry > MAX_LINE_BYTES {
                self.skipping = true;
                self.carry = 0;
            }
            return Ok(true);
        };
        let complete = data_start + last + 1;
        let lines = memchr::memchr_iter(b'\n', &self.buf[..complete]).count() as u64;
        let mut next = self
            .spare
            .take()
            .unwrap_or_else(|| vec![0; MAX_LINE_BYTES + CHUNK]);
        next[..end - complete].copy_from_slice(&self.buf[complete..end]);
        let data = self.spare.share(std::mem::replace(&mut self.buf, next));
        f(Chunk {
            data,
            len: complete,
            first: self.line,
        })?;
        self.line += lines;
        self.carry = end - complete;
        if self.carry > MAX_LINE_BYTES {
            self.skipping = true;
            self.carry = 0;
        }
        Ok(true)
    }

    /// Ends a skipped line: reports it and counts its number.
    fn finish_skip(&mut self, too_long: &mut dyn FnMut(TooLong)) {
        if self.skipping {
            too_long(TooLong(LineError {
                line: self.line,
                message: format!("longer than {MAX_LINE_BYTES} bytes"),
            }));
            self.line += 1;
            self.skipping = false;
        }
    }
}

/// Streams the lines of `input` (see the module docs); `make` gives each worker its streamer.
pub fn run_lines(
    cfg: &LinesConfig,
    input: Input<'_>,
    stop: &Stop,
    make: &(dyn Fn() -> Streamer<String> + Sync),
    rec: &RecordWriter,
    out: &mut LiveOut,
) -> anyhow::Result<LinesOutcome> {
    let worker = || Worker {
        s: make(),
        rec: rec.clone(),
        malformed: 0,
        frame_rate: cfg.frame_rate,
        strict: cfg.strict,
    };
    let abort = AtomicBool::new(false);
    let mut reader = Reader::new(input, stop, &abort);
    let warned = AtomicU64::new(0);
    let mut long_lines = 0u64;
    let mut strict_error = None;
    let mut too_long = |t: TooLong| {
        if cfg.strict && strict_error.is_none() {
            strict_error = Some(t.0);
            abort.store(true, Ordering::Relaxed);
        } else {
            long_lines += 1;
            warn_malformed(&t.0, &warned);
        }
    };
    let workers: Vec<Worker> = if cfg.threads <= 1 {
        let mut w = worker();
        let mut o = Out::default();
        let mut failed = None;
        while failed.is_none() {
            let more = reader.next(&mut too_long, &mut |chunk| {
                let mut lines = split_lines(chunk.bytes()).zip(chunk.first..).peekable();
                while failed.is_none() && lines.peek().is_some() {
                    o.bytes = std::mem::take(&mut out.buf);
                    let r = w.run(lines.by_ref().take(BETWEEN_FLUSHES), &mut o, false, &warned);
                    out.buf = std::mem::take(&mut o.bytes);
                    out.maybe_flush()?;
                    failed = r.err();
                }
                out.flush()
            })?;
            if !more {
                break;
            }
        }
        if let Some(e) = failed {
            bail!("stdin {e}");
        }
        vec![w]
    } else {
        let ends = (&abort, stop);
        shard::run_sharded(
            cfg.threads,
            &mut reader,
            ends,
            &worker,
            &warned,
            &mut too_long,
            out,
        )?
    };
    if let Some(e) = strict_error {
        bail!("stdin {e}");
    }
    let mut outcome = LinesOutcome {
        counts: StreamCounts::default(),
        latency: Latency::new(),
        stats: UpdateStats::new(rec.preset_names()),
        malformed: long_lines,
    };
    for w in &workers {
        outcome.counts.add_shard(&w.s.counts());
        outcome.latency.add(w.s.latency());
        outcome.stats.add(&w.rec.stats());
        outcome.malformed += w.malformed;
    }
    Ok(outcome)
}

/// The lines of `bytes` without their `\n`.
fn split_lines(bytes: &[u8]) -> impl Iterator<Item = &[u8]> {
    let mut start = 0;
    memchr::memchr_iter(b'\n', bytes).map(move |end| {
        let line = &bytes[start..end];
        start = end + 1;
        line
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stream::StreamConfig;
    use crate::stream::sink::LiveOut;
    use spikelane_engine::EnergyPreset;
    use spikelane_models::{Normalisation, Snn, SnnConfig};
    use std::sync::{Arc, Mutex};

    /// A `Write` into shared memory.
    #[derive(Clone, Default)]
    struct Shared(Arc<Mutex<Vec<u8>>>);

    impl std::io::Write for Shared {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    fn run(input: &[u8], threads: usize) -> (String, LinesOutcome) {
        let (text, o) = run_strict(input, threads, false);
        (text, o.unwrap())
    }

    fn run_strict(
        input: &[u8],
        threads: usize,
        strict: bool,
    ) -> (String, anyhow::Result<LinesOutcome>) {
        let snn = Snn::new(SnnConfig::default(), 1);
        let cfg = StreamConfig::new(10.0, 0.1);
        let make =
            || Streamer::new(&snn.to_network().unwrap(), Normalisation::identity(), &cfg).unwrap();
        let rec = RecordWriter::new(EnergyPreset::builtins());
        let shared = Shared::default();
        let mut out = LiveOut::new(Box::new(shared.clone()));
        let mut bytes = input;
        let lines = LinesConfig {
            threads,
            frame_rate: 10.0,
            strict,
        };
        let o = run_lines(
            &lines,
            Input::plain(&mut bytes),
            &Stop::new(),
            &make,
            &rec,
            &mut out,
        );
        let text = String::from_utf8(shared.0.lock().unwrap().clone()).unwrap();
        (text, o)
    }

    #[test]
    fn long_lines_bad_bytes_and_a_last_line_without_newline() {
        let line = |v: u32, f: i64| {
            format!("{{\"frame\":{f},\"vehicle\":{v},\"features\":[0.1,30,0,0.1,0]}}\n")
        };
        let mut input = Vec::new();
        for f in 0..14 {
            for v in 0..3 {
                input.extend_from_slice(line(v, f).as_bytes());
            }
            if f == 5 {
                input.extend(std::iter::repeat_n(b'x', 3 * MAX_LINE_BYTES));
                input.extend_from_slice(b"\n{\"frame\":5,\"vehicle\":\"\xff\"}\n\n");
            }
        }
        input.extend_from_slice(line(0, 14).trim_end().as_bytes());
        let (one, o1) = run(&input, 1);
        // Frames 11..=13 of three vehicles and frame 14 of vehicle 0.
        assert_eq!(one.lines().count(), 10);
        assert_eq!((o1.malformed, o1.counts.states), (2, 43));
        let (two, o2) = run(&input, 2);
        assert_eq!(two, one);
        assert_eq!((o2.malformed, o2.counts.states), (2, 43));
        // Strict: the long line (line 19) ends the stream, nothing after it is run.
        for threads in [1, 2] {
            let (text, o) = run_strict(&input, threads, true);
            let e = o.unwrap_err().to_string();
            assert!(e.contains("line 19: longer than"), "{e}");
            assert_eq!(text, "");
        }
    }
}
