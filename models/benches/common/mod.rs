//! Thread CPU time for benchmarks on a shared machine: wall time there includes the time other
//! processes hold the core, CPU time does not. Read from `/proc/thread-self/schedstat` (Linux;
//! its first field is the nanoseconds this thread has run), after a `yield_now` so that the
//! kernel brings the figure up to date. Elsewhere it falls back to wall time.

use std::time::{Duration, Instant};

fn thread_cpu_ns() -> Option<u64> {
    std::thread::yield_now();
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    text.split_whitespace().next()?.parse().ok()
}

/// Runs `work` `iters` times and returns the CPU time this thread spent (wall time when the
/// CPU clock is unavailable). For criterion's `iter_custom`.
pub fn cpu_time(iters: u64, mut work: impl FnMut()) -> Duration {
    let wall = Instant::now();
    let start = thread_cpu_ns();
    for _ in 0..iters {
        work();
    }
    match (start, thread_cpu_ns()) {
        (Some(a), Some(b)) => Duration::from_nanos(b.saturating_sub(a)),
        _ => wall.elapsed(),
    }
}
