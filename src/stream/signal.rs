//! SIGINT and SIGTERM as a stop request (`signal-hook`): the first one is recorded and wakes
//! whoever waits on [`Stop::wait_readable`] or [`Stop::sleep`]; the stream then writes what it has
//! computed, prints its summary and exits with `128 + signal` (130, 143). A second signal of
//! either kind ends the process at once.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

/// A stop request, set by a signal or by hand.
#[derive(Debug, Clone)]
pub struct Stop {
    signal: Arc<AtomicUsize>,
    /// Read and write ends of the self-pipe the signal handler writes to (Unix).
    #[cfg(unix)]
    pipe: Option<Arc<(UnixStream, UnixStream)>>,
}

#[cfg(unix)]
use std::os::unix::net::UnixStream;

impl Default for Stop {
    fn default() -> Self {
        Stop::new()
    }
}

impl Stop {
    /// A stop that only [`Stop::set`] triggers.
    pub fn new() -> Stop {
        Stop {
            signal: Arc::new(AtomicUsize::new(0)),
            #[cfg(unix)]
            pipe: None,
        }
    }

    /// A stop triggered by SIGINT or SIGTERM (a second one terminates the process).
    pub fn on_signals() -> std::io::Result<Stop> {
        let mut stop = Stop::new();
        #[cfg(unix)]
        {
            use signal_hook::consts::{SIGINT, SIGTERM};
            let (read, write) = UnixStream::pair()?;
            read.set_nonblocking(true)?;
            let flag = Arc::new(std::sync::atomic::AtomicBool::new(false));
            for sig in [SIGINT, SIGTERM] {
                signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, flag.clone())?;
                signal_hook::flag::register(sig, flag.clone())?;
                signal_hook::flag::register_usize(sig, stop.signal.clone(), sig as usize)?;
                signal_hook::low_level::pipe::register(sig, write.try_clone()?)?;
            }
            stop.pipe = Some(Arc::new((read, write)));
        }
        Ok(stop)
    }

    /// Wakes whoever waits in [`Stop::wait_readable`] or [`Stop::sleep`] (to look at its own
    /// reasons to stop), without requesting a stop.
    pub fn wake(&self) {
        #[cfg(unix)]
        if let Some(pipe) = &self.pipe {
            use std::io::Write;
            let _ = (&pipe.1).write(&[0]);
        }
    }

    /// Requests a stop as if by `signal`.
    pub fn set(&self, signal: i32) {
        self.signal.store(signal as usize, Ordering::SeqCst);
    }

    /// The signal that requested the stop, if any.
    #[inline]
    pub fn signal(&self) -> Option<i32> {
        match self.signal.load(Ordering::Relaxed) {
            0 => None,
            s => Some(s as i32),
        }
    }

    /// The exit status for a stop by `signal`: 128 + its number.
    pub fn exit_code(signal: i32) -> i32 {
        128 + signal
    }

    /// The signal's name (`SIGINT`, `SIGTERM`).
    pub fn name(signal: i32) -> String {
        #[cfg(unix)]
        {
            if signal == signal_hook::consts::SIGINT {
                return "SIGINT".into();
            }
            if signal == signal_hook::consts::SIGTERM {
                return "SIGTERM".into();
            }
        }
        format!("signal {signal}")
    }

    /// Sleeps `d` unless a stop comes first.
    pub fn sleep(&self, d: Duration) {
        #[cfg(unix)]
        if self.pipe.is_some() {
            self.poll(None, Some(d));
            return;
        }
        std::thread::sleep(d);
    }

    /// Waits until `fd` is readable (or closed) or a stop is requested.
    #[cfg(unix)]
    pub fn wait_readable(&self, fd: std::os::fd::RawFd) {
        self.poll(Some(fd), None);
    }

    /// `poll(2)` on `fd` and the self-pipe, for at most `timeout`.
    #[cfg(unix)]
    fn poll(&self, fd: Option<std::os::fd::RawFd>, timeout: Option<Duration>) {
        use std::os::fd::AsRawFd;
        if self.signal().is_some() {
            return;
        }
        let mut fds = Vec::with_capacity(2);
        if let Some(fd) = fd {
            fds.push(libc::pollfd {
                fd,
                events: libc::POLLIN,
                revents: 0,
            });
        }
        if let Some(pipe) = &self.pipe {
            fds.push(libc::pollfd {
                fd: pipe.0.as_raw_fd(),
                events: libc::POLLIN,
                revents: 0,
            });
        }
        let ms = timeout.map_or(-1, |d| {
            d.as_micros().div_ceil(1000).min(i32::MAX as u128) as i32
        });
        // SAFETY: `fds` is a valid array of `fds.len()` pollfd structs for the whole call.
        unsafe { libc::poll(fds.as_mut_ptr(), fds.len() as libc::nfds_t, ms) };
    }
}
