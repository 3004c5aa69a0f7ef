//! A counting global allocator: the bytes live now and the peak since the last reset, so the
//! harness can bound the memory of each case. Past a hard limit it prints which case went over
//! and aborts (an allocation cannot fail gracefully).
//!
//! A binary or test that wants memory figures installs it:
//! `#[global_allocator] static A: spikelane_fuzz::alloc::Counting = spikelane_fuzz::alloc::Counting;`

use std::alloc::{GlobalAlloc, Layout, System};
use std::io::Write;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};

static CURRENT: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);
static LIMIT: AtomicUsize = AtomicUsize::new(usize::MAX);
static CASE: AtomicU64 = AtomicU64::new(u64::MAX);
static INSTALLED: AtomicBool = AtomicBool::new(false);

/// The counting allocator (see the module docs).
pub struct Counting;

// SAFETY: every call is forwarded unchanged to the system allocator; the counters are atomics.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        INSTALLED.store(true, Ordering::Relaxed);
        let now = CURRENT.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
        PEAK.fetch_max(now, Ordering::Relaxed);
        if now > LIMIT.load(Ordering::Relaxed) {
            over_limit(now);
        }
        // SAFETY: same layout, forwarded.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        CURRENT.fetch_sub(layout.size(), Ordering::Relaxed);
        // SAFETY: `ptr` was allocated by `System` with `layout`.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size >= layout.size() {
            let grow = new_size - layout.size();
            let now = CURRENT.fetch_add(grow, Ordering::Relaxed) + grow;
            PEAK.fetch_max(now, Ordering::Relaxed);
            if now > LIMIT.load(Ordering::Relaxed) {
                over_limit(now);
            }
        } else {
            CURRENT.fetch_sub(layout.size() - new_size, Ordering::Relaxed);
        }
        // SAFETY: `ptr` was allocated by `System` with `layout`.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Writes a fixed message (no allocation) and aborts.
fn over_limit(now: usize) -> ! {
    let mut buf = [0u8; 160];
    let mut w = &mut buf[..];
    let case = CASE.load(Ordering::Relaxed);
    let _ = writeln!(
        w,
        "spikelane-fuzz: case {case} went over the memory limit ({} MiB live); rerun it with \
         --first-case {case} --cases 1",
        now >> 20
    );
    let used = 160 - w.len();
    let _ = std::io::stderr().write_all(&buf[..used]);
    std::process::abort()
}

/// True once the counting allocator has served an allocation (it is installed).
pub fn installed() -> bool {
    INSTALLED.load(Ordering::Relaxed)
}

/// Bytes live now.
pub fn current() -> usize {
    CURRENT.load(Ordering::Relaxed)
}

/// The peak of live bytes since the last [`reset_peak`].
pub fn peak() -> usize {
    PEAK.load(Ordering::Relaxed)
}

/// Starts a new peak from the bytes live now.
pub fn reset_peak() {
    PEAK.store(CURRENT.load(Ordering::Relaxed), Ordering::Relaxed);
}

/// The hard limit of live bytes (abort past it).
pub fn set_limit(bytes: usize) {
    LIMIT.store(bytes, Ordering::Relaxed);
}

/// The case being run, for the over-limit message.
pub fn set_case(case: u64) {
    CASE.store(case, Ordering::Relaxed);
}
