//! Where update lines go: a stream, written through as they are computed, never an artifact.
//!
//! - stdout: written unbuffered (each batch is one `write`);
//! - `--out PATH`: a regular file (or a new one) is appended to; a FIFO, a character device
//!   (`/dev/null`) or a symlink to any of them is opened for writing and written through, never
//!   replaced or truncated.
//!
//! [`LiveOut`] batches lines and writes them when the batch is 64 KiB or 1 ms old, or when the
//! caller is about to wait for input ([`LiveOut::flush`]).

use anyhow::Context;
use std::fs::{File, OpenOptions};
use std::io::{IoSlice, Write};
use std::path::Path;
use std::time::{Duration, Instant};

/// Longest time a written line waits in a batch.
pub const FLUSH_EVERY: Duration = Duration::from_millis(1);
/// Batch size that is written at once.
const FLUSH_BYTES: usize = 64 * 1024;

/// The destination of update lines.
pub type Dest = Box<dyn Write + Send>;

/// Standard output, unbuffered.
pub fn stdout() -> anyhow::Result<Dest> {
    #[cfg(unix)]
    {
        use std::os::fd::AsFd;
        let fd = std::io::stdout()
            .as_fd()
            .try_clone_to_owned()
            .context("duplicating stdout")?;
        Ok(Box::new(File::from(fd)))
    }
    #[cfg(not(unix))]
    Ok(Box::new(std::io::stdout()))
}

/// `path` opened as a stream (see the module docs).
pub fn open_out(path: &Path) -> anyhow::Result<Dest> {
    let file = match std::fs::metadata(path) {
        Ok(m) if !m.is_file() && !m.is_dir() => OpenOptions::new().write(true).open(path),
        _ => OpenOptions::new().append(true).create(true).open(path),
    }
    .with_context(|| format!("opening --out {}", path.display()))?;
    Ok(Box::new(file))
}

/// A batch of lines on its way to a [`Dest`] (see the module docs).
pub struct LiveOut {
    dest: Dest,
    pub buf: Vec<u8>,
    since: Instant,
}

impl LiveOut {
    pub fn new(dest: Dest) -> LiveOut {
        LiveOut {
            dest,
            buf: Vec::with_capacity(FLUSH_BYTES * 2),
            since: Instant::now(),
        }
    }

    /// Writes the batch if it is large or 1 ms old.
    #[inline]
    pub fn maybe_flush(&mut self) -> anyhow::Result<()> {
        if self.buf.is_empty() {
            self.since = Instant::now();
            return Ok(());
        }
        if self.buf.len() >= FLUSH_BYTES || self.since.elapsed() >= FLUSH_EVERY {
            self.flush()?;
        }
        Ok(())
    }

    /// Writes the batch now.
    pub fn flush(&mut self) -> anyhow::Result<()> {
        if !self.buf.is_empty() {
            self.dest
                .write_all(&self.buf)
                .and_then(|()| self.dest.flush())
                .context("writing the updates")?;
            self.buf.clear();
        }
        self.since = Instant::now();
        Ok(())
    }

    /// Writes the batch, then `bufs` through at once (vectored; `bufs` is used up).
    pub fn write_slices(&mut self, mut bufs: &mut [IoSlice<'_>]) -> anyhow::Result<()> {
        self.flush()?;
        while !bufs.is_empty() {
            match self.dest.write_vectored(bufs) {
                Ok(0) => {
                    return Err(std::io::Error::from(std::io::ErrorKind::WriteZero))
                        .context("writing the updates");
                }
                Ok(n) => IoSlice::advance_slices(&mut bufs, n),
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e).context("writing the updates"),
            }
        }
        self.dest.flush().context("writing the updates")
    }

    /// Writes `bytes` through at once.
    pub fn write_now(&mut self, bytes: &[u8]) -> anyhow::Result<()> {
        self.flush()?;
        self.dest
            .write_all(bytes)
            .and_then(|()| self.dest.flush())
            .context("writing the updates")
    }
}
