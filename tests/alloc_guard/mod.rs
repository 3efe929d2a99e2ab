//! An allocation guard for tests: a counting global allocator and
//! [`allocations`], which runs a closure and returns how many allocator calls it
//! made on the calling thread, [`allocations_elsewhere`], which counts those of
//! every other thread meanwhile, and [`peak_bytes`], which returns the most memory
//! that was allocated at once while it ran. Include it with `mod alloc_guard;` in a
//! test binary that must prove a path never allocates or stays within a budget.
// Each test binary that includes this uses one of the two measurements.
#![allow(dead_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

struct Counting;

thread_local! {
    static WATCHING: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
    /// The thread that watches the others (see [`allocations_elsewhere`]).
    static WATCHER: Cell<bool> = const { Cell::new(false) };
}

/// Whether every thread but the watcher is being counted, and their count.
static ELSEWHERE: AtomicBool = AtomicBool::new(false);
static ELSEWHERE_COUNT: AtomicUsize = AtomicUsize::new(0);

fn note() {
    // `try_with` so that allocations during thread teardown are ignored.
    let _ = WATCHING.try_with(|w| {
        if w.get() {
            let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        }
    });
    if ELSEWHERE.load(Ordering::Relaxed) && !WATCHER.try_with(Cell::get).unwrap_or(false) {
        ELSEWHERE_COUNT.fetch_add(1, Ordering::Relaxed);
    }
}

/// Bytes allocated and not yet freed, by every thread of the process.
static LIVE: AtomicUsize = AtomicUsize::new(0);
/// The largest `LIVE` has been since [`peak_bytes`] last reset it.
static PEAK: AtomicUsize = AtomicUsize::new(0);

fn grow(bytes: usize) {
    let live = LIVE.fetch_add(bytes, Ordering::Relaxed) + bytes;
    PEAK.fetch_max(live, Ordering::Relaxed);
}

fn shrink(bytes: usize) {
    LIVE.fetch_sub(bytes, Ordering::Relaxed);
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            grow(layout.size());
        }
        p
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        note();
        unsafe { System.dealloc(ptr, layout) };
        shrink(layout.size());
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            // Counted as the new block arriving before the old one leaves, which is
            // what a moving realloc holds at its peak.
            grow(new_size);
            shrink(layout.size());
        }
        p
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// Run `f` and return how many allocator calls (alloc, dealloc, realloc) it made on
/// this thread.
pub fn allocations(f: impl FnOnce()) -> usize {
    COUNT.with(|c| c.set(0));
    WATCHING.with(|w| w.set(true));
    f();
    WATCHING.with(|w| w.set(false));
    COUNT.with(Cell::get)
}

/// Run `f` and return how many allocator calls every *other* thread of the
/// process made meanwhile: for threads a test does not run code on, such as an
/// audio device's callback thread. Process-wide: run it where no other test can
/// run at the same time (a child process of its own).
pub fn allocations_elsewhere(f: impl FnOnce()) -> usize {
    WATCHER.with(|w| w.set(true));
    ELSEWHERE_COUNT.store(0, Ordering::Relaxed);
    ELSEWHERE.store(true, Ordering::SeqCst);
    f();
    ELSEWHERE.store(false, Ordering::SeqCst);
    WATCHER.with(|w| w.set(false));
    ELSEWHERE_COUNT.load(Ordering::Relaxed)
}

/// Run `f` and return its result with the most heap it held at once, in bytes
/// above what was already allocated when it started. The count is process-wide:
/// run it in a test binary whose other tests cannot run at the same time.
pub fn peak_bytes<R>(f: impl FnOnce() -> R) -> (R, usize) {
    let base = LIVE.load(Ordering::Relaxed);
    PEAK.store(base, Ordering::Relaxed);
    let r = f();
    (r, PEAK.load(Ordering::Relaxed).saturating_sub(base))
}
