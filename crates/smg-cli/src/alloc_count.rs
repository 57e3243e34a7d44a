//! A counting global allocator (the system allocator underneath) so that
//! `smg bench fuzz` can report how much memory one hostile input made a
//! loader allocate. Two relaxed atomics per allocation: no measurable cost
//! for the other commands.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Bytes allocated now, the peak since the last reset, and what was
/// allocated at that reset.
pub struct CountingAlloc {
    current: AtomicUsize,
    peak: AtomicUsize,
    start: AtomicUsize,
}

/// The binary's allocator.
#[global_allocator]
pub static COUNTING: CountingAlloc = CountingAlloc {
    current: AtomicUsize::new(0),
    peak: AtomicUsize::new(0),
    start: AtomicUsize::new(0),
};

impl CountingAlloc {
    /// Starts a measurement: the peak restarts from what is allocated now.
    pub fn reset_peak(&self) {
        let now = self.current.load(Ordering::Relaxed);
        self.start.store(now, Ordering::Relaxed);
        self.peak.store(now, Ordering::Relaxed);
    }

    /// The highest allocation since [`CountingAlloc::reset_peak`], beyond what was allocated then.
    pub fn peak_above_start(&self) -> usize {
        self.peak
            .load(Ordering::Relaxed)
            .saturating_sub(self.start.load(Ordering::Relaxed))
    }

    fn added(&self, n: usize) {
        let now = self.current.fetch_add(n, Ordering::Relaxed) + n;
        self.peak.fetch_max(now, Ordering::Relaxed);
    }
}

// SAFETY: every call goes to `System` unchanged; only the counters are added.
unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's contract is passed on to the system allocator.
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            self.added(layout.size());
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) };
        self.current.fetch_sub(layout.size(), Ordering::Relaxed);
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: as above.
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            self.added(layout.size());
        }
        p
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: as above.
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            self.current.fetch_sub(layout.size(), Ordering::Relaxed);
            self.added(new_size);
        }
        p
    }
}
