//! Keeps `record.bin` allocated ahead of the writer and its pages dropped
//! behind it: `fallocate` (so a full disk is found here, not by a write
//! into the mapping), a free-space check (so that the record, once
//! stopped, can still be rendered on the same disk), pre-faulting (so the
//! loop's first write to a page is not a fault), and [`Mapping::release_upto`]
//! of what the writer and the renderer are done with (so the resident
//! memory does not grow with the run).
//!
//! Data path: the grower thread ([`grow`]) reads the committed counter
//! from the header, drops the pages more than [`KEEP_BEHIND`] behind it
//! (and behind a following renderer), allocates ([`Mapping::allocate`])
//! the next chunks and publishes how far the file is allocated
//! (`Header::allocated`); the writer reads that and, if the grower fell
//! behind, allocates itself (a cold path). A failure is kept in
//! `Mapping::grow_error` for the writer to report when it runs out of
//! allocated slots; the file grows with what is allocated, so disk use
//! follows the run.

use super::layout::HEADER_BYTES;
use super::mapping::{Mapping, NOT_FOLLOWED};
use super::reader::LogView;
use std::sync::atomic::Ordering;
use std::sync::Arc;

/// Bytes of the record kept resident behind the committed step: samples
/// arriving that late still find their slot's page mapped.
const KEEP_BEHIND: u64 = 4 << 20;

/// Bytes a following renderer may lag the writer before its pages are
/// dropped anyway (it then faults them back in from the page cache).
const RENDER_WINDOW: u64 = 64 << 20;

/// Disk kept free beyond the rendered rows, for `summary.json`, the
/// histograms and the figures [bytes].
const RENDER_MARGIN: u64 = 4 << 20;

/// Committed rows formatted to estimate the rendered bytes per row.
const SAMPLE_ROWS: u64 = 64;

impl Mapping {
    /// Allocate and pre-fault slots [from, to), after checking that the
    /// disk holds them and the rendering of slots [0, to).
    pub(super) fn allocate(&self, from: u64, to: u64) -> Result<(), String> {
        use std::os::fd::AsRawFd;
        let _held = self.grow_lock.lock().unwrap_or_else(|p| p.into_inner());
        // What the other side allocated meanwhile is not allocated (nor
        // faulted in: it may be behind the dropped pages by now) again.
        let from = from.max(self.header().allocated.load(Ordering::Acquire));
        if to <= from {
            return Ok(());
        }
        let off = HEADER_BYTES as u64 + from * self.slot_bytes;
        let len = (to - from) * self.slot_bytes;
        self.check_space(len, to)?;
        // SAFETY: fallocate on our own file descriptor with a range inside
        // the mapping; mode 0 extends the file's size to the range's end.
        let r = unsafe {
            libc::fallocate(
                self.file.as_raw_fd(),
                0,
                off as libc::off_t,
                len as libc::off_t,
            )
        };
        if r != 0 {
            let e = std::io::Error::last_os_error();
            // File systems without fallocate still work, without early
            // detection of a full disk: the file is only extended.
            if e.raw_os_error() != Some(libc::EOPNOTSUPP) {
                return Err(e.to_string());
            }
            let size = self.file.metadata().map_err(|e| e.to_string())?.len();
            if size < off + len {
                self.file.set_len(off + len).map_err(|e| e.to_string())?;
            }
        }
        let start = (off / super::mapping::PAGE) * super::mapping::PAGE;
        let end = (off + len).div_ceil(super::mapping::PAGE) * super::mapping::PAGE;
        let end = end.min(self.map.len() as u64);
        // SAFETY: madvise on a page-aligned range inside our mapping and
        // inside the file; only faults the pages in (MADV_POPULATE_WRITE
        // writes nothing). An old kernel answers EINVAL: then the pages
        // fault in on first write.
        unsafe {
            libc::madvise(
                self.map.as_mut_ptr().add(start as usize) as *mut libc::c_void,
                (end - start) as usize,
                libc::MADV_POPULATE_WRITE,
            );
        }
        self.header().allocated.fetch_max(to, Ordering::Release);
        Ok(())
    }

    /// Whether the disk holds `record` more bytes of the record and, after
    /// them, `trace.csv` and `timing.csv` for the rows up to `to` that are
    /// not rendered yet (with [`RENDER_MARGIN`]).
    fn check_space(&self, record: u64, to: u64) -> Result<(), String> {
        use std::os::fd::AsRawFd;
        // SAFETY: fstatvfs fills the zeroed struct we own, from our own fd.
        let free = unsafe {
            let mut s: libc::statvfs = std::mem::zeroed();
            if libc::fstatvfs(self.file.as_raw_fd(), &mut s) != 0 {
                // Cannot tell: fallocate still finds a full disk.
                return Ok(());
            }
            (s.f_bavail as u64).saturating_mul(s.f_frsize as u64)
        };
        let rendered = match self.rendered.load(Ordering::Acquire) {
            NOT_FOLLOWED => 0,
            r => r,
        };
        let rows = to.saturating_sub(rendered);
        let render = rows
            .saturating_mul(self.row_bytes.load(Ordering::Relaxed))
            .saturating_add(RENDER_MARGIN);
        let need = record.saturating_add(render);
        if free >= need {
            return Ok(());
        }
        let mib = |b: u64| b as f64 / f64::from(1u32 << 20);
        Err(format!(
            "the disk has {:.1} MiB free, less than the {:.1} MiB that the next {:.1} MiB \
             of the record and the rendering of its {to} steps need",
            mib(free),
            mib(need),
            mib(record),
        ))
    }

    /// Re-estimate the rendered bytes per row from the last committed rows
    /// (the largest estimate so far stays, with a quarter to spare).
    fn estimate_row_bytes(self: &Arc<Self>, committed: u64) {
        let from = committed.saturating_sub(SAMPLE_ROWS);
        if committed == from {
            return;
        }
        let Ok(view) = LogView::from_mapping(Arc::clone(self)) else {
            return;
        };
        let bytes = view.rendered_len(from, committed);
        let per_row = (bytes as u64).div_ceil(committed - from);
        self.row_bytes
            .fetch_max(per_row + per_row / 4, Ordering::Relaxed);
    }

    /// Drop the pages more than [`KEEP_BEHIND`] behind the committed step
    /// and behind a following renderer (which may lag at most
    /// [`RENDER_WINDOW`]).
    pub(super) fn release_behind(&self, committed: u64) {
        let keep = (KEEP_BEHIND / self.slot_bytes).max(self.chunk);
        let mut upto = committed.saturating_sub(keep);
        let rendered = self.rendered.load(Ordering::Acquire);
        if rendered != NOT_FOLLOWED {
            let window = RENDER_WINDOW / self.slot_bytes;
            upto = upto.min(rendered).max(committed.saturating_sub(window));
        }
        self.release_upto(upto);
    }
}

/// The rendered bytes per row assumed before any row is committed: every
/// float of the row 24 characters, and a long timing row.
pub(super) fn first_row_bytes(n: usize) -> u64 {
    (3 * n as u64 + 10) * 25 + 80
}

/// Keep the file allocated ahead of the committed steps and the pages
/// behind them dropped (the grower thread's body; returns when the writer
/// stops).
pub(super) fn grow(m: &Arc<Mapping>) {
    // The grower must never compete with a real-time loop.
    // SAFETY: sets the calling thread's own policy; the param is ours.
    unsafe {
        let p = libc::sched_param { sched_priority: 0 };
        libc::sched_setscheduler(0, libc::SCHED_OTHER, &p);
    }
    let h = m.header();
    while !m.stop.load(Ordering::Acquire) {
        let done = h.committed.load(Ordering::Acquire);
        let have = h.allocated.load(Ordering::Acquire);
        m.release_behind(done);
        if have < m.capacity && have < done + 2 * m.chunk {
            m.estimate_row_bytes(done);
            let to = (have + 2 * m.chunk).min(m.capacity);
            let result = m.allocate(have, to);
            let failed = result.is_err();
            if let Ok(mut g) = m.grow_error.lock() {
                *g = result.err();
            }
            if !failed {
                continue;
            }
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
}
