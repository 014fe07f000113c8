//! A counting global allocator, so a process can show that its real-time
//! loop allocates nothing after warm-up.
//!
//! Each binary installs it with
//! `#[global_allocator] static A: CountingAlloc = CountingAlloc;`. Every
//! allocation is counted; allocations made inside [`ipc_scope`] (calls into
//! iceoryx2: loan, send, receive) are counted apart, so iceoryx2's own
//! per-loan allocation (0.10 allocates an `Arc` per loan) is measured
//! separately from ours. Counts are per thread; [`AllocSnapshot::since`]
//! gives the counts of a section of code on the calling thread, e.g. the
//! loop after warm-up.

use std::alloc::{GlobalAlloc, Layout, System};

/// Steps (or samples) after which a loop counts as warmed up: its
/// allocations are counted from here.
pub const WARMUP: u64 = 1000;
use std::cell::Cell;

thread_local! {
    static IN_IPC: Cell<bool> = const { Cell::new(false) };
    static OURS: Cell<u64> = const { Cell::new(0) };
    static IPC: Cell<u64> = const { Cell::new(0) };
}

/// What the transport's own allocation count means, for the report lines.
pub fn transport_note(transport: &str) -> &'static str {
    match transport {
        "iceoryx2" => "one per loan, by design in 0.10",
        "zenoh" => "zenoh's own, per put",
        _ => "the transport's own",
    }
}

/// The system allocator, counting allocations (and reallocations).
#[derive(Debug, Clone, Copy, Default)]
pub struct CountingAlloc;

#[inline]
fn count() {
    let in_ipc = IN_IPC.try_with(Cell::get).unwrap_or(false);
    let counter = if in_ipc { &IPC } else { &OURS };
    // try_with: a thread being torn down has no counters left; skip it.
    let _ = counter.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: forwards every call to `System` unchanged; only counts.
unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Run `f` with its allocations attributed to the IPC library.
#[inline]
pub fn ipc_scope<R>(f: impl FnOnce() -> R) -> R {
    let prev = IN_IPC.with(|c| c.replace(true));
    let r = f();
    IN_IPC.with(|c| c.set(prev));
    r
}

/// Allocation counts of the calling thread at one moment (the real-time
/// loop runs on one thread; other threads do not disturb its count).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct AllocSnapshot {
    /// Allocations outside [`ipc_scope`]: ours.
    pub ours: u64,
    /// Allocations inside [`ipc_scope`]: the IPC library's.
    pub ipc: u64,
}

impl AllocSnapshot {
    /// The counts now (zero unless [`CountingAlloc`] is the global allocator).
    pub fn now() -> Self {
        AllocSnapshot {
            ours: OURS.try_with(Cell::get).unwrap_or(0),
            ipc: IPC.try_with(Cell::get).unwrap_or(0),
        }
    }

    /// Allocations between `earlier` and now.
    pub fn since(earlier: AllocSnapshot) -> Self {
        let now = Self::now();
        AllocSnapshot {
            ours: now.ours - earlier.ours,
            ipc: now.ipc - earlier.ipc,
        }
    }
}
