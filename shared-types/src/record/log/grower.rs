//! Keeps `record.bin` allocated ahead of the writer: `fallocate` (so a
//! full disk is found here, not by a write into the mapping) and
//! pre-faulting (so the loop's first write to a page is not a fault).
//!
//! Data path: the grower thread ([`grow`]) reads the committed counter
//! from the header, allocates [`Mapping::allocate`] the next chunks and
//! publishes how far the file is allocated (`Header::allocated`); the
//! writer reads that and, if the grower fell behind, allocates itself (a
//! cold path). A failure is kept in `Mapping::grow_error` for the writer
//! to report.

use super::layout::HEADER_BYTES;
use super::mapping::Mapping;
use std::sync::atomic::Ordering;

impl Mapping {
    /// Allocate and pre-fault slots [from, to).
    pub(super) fn allocate(&self, from: u64, to: u64) -> Result<(), String> {
        use std::os::fd::AsRawFd;
        if to <= from {
            return Ok(());
        }
        let off = HEADER_BYTES as u64 + from * self.slot_bytes;
        let len = (to - from) * self.slot_bytes;
        // SAFETY: fallocate on our own file descriptor with a range inside
        // the file's (sparse) size.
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
            // detection of a full disk.
            if e.raw_os_error() != Some(libc::EOPNOTSUPP) {
                return Err(e.to_string());
            }
        }
        let page = 4096u64;
        let start = (off / page) * page;
        let end = (off + len).div_ceil(page) * page;
        let end = end.min(self.map.len() as u64);
        // SAFETY: madvise on a page-aligned range inside our mapping; only
        // faults the pages in (MADV_POPULATE_WRITE writes nothing). An old
        // kernel answers EINVAL: then the pages fault in on first write.
        unsafe {
            libc::madvise(
                self.map.as_mut_ptr().add(start as usize) as *mut libc::c_void,
                (end - start) as usize,
                libc::MADV_POPULATE_WRITE,
            );
        }
        self.header().allocated.store(to, Ordering::Release);
        Ok(())
    }
}

/// Keep the file allocated ahead of the committed steps (the grower
/// thread's body; returns when the writer stops or the file cannot grow).
pub(super) fn grow(m: &Mapping) {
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
        if have >= m.capacity {
            return;
        }
        if have < done + 2 * m.chunk {
            let to = (have + 2 * m.chunk).min(m.capacity);
            if let Err(e) = m.allocate(have, to) {
                if let Ok(mut g) = m.grow_error.lock() {
                    *g = Some(e);
                }
                return;
            }
            continue;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
}
