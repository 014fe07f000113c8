//! The one mapping of a `record.bin`, shared (behind an `Arc`) by the
//! writer, its grower thread and the readers of the same process, and the
//! dropping of the pages that all of them are done with.
//!
//! Data path: the writer stores through [`Mapping::slots`], the grower
//! extends what is allocated ([`super::grower`]), readers load through the
//! same pointer; all of them see the [`Header`] through
//! [`Mapping::header`]. Pages behind the writer ([`Mapping::release_upto`])
//! and behind the renderer ([`Mapping::release`]) leave the process: the
//! mapping spans the whole capacity, but only a window of it is resident
//! ([`resident_kb`] reads how much, from a process's `smaps`).

use super::layout::{Header, HEADER_BYTES};
use std::fs::File;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Mutex;

/// Bytes of a page of the mapping.
pub(super) const PAGE: u64 = 4096;

/// `rendered` when no renderer follows the writer.
pub(super) const NOT_FOLLOWED: u64 = u64::MAX;

/// A mapped log.
pub(super) struct Mapping {
    pub map: memmap2::MmapRaw,
    pub file: File,
    pub path: PathBuf,
    /// Bytes of one slot.
    pub slot_bytes: u64,
    /// Slots the mapping holds (a reader: the slots the file held when it
    /// was opened).
    pub capacity: u64,
    /// Slots allocated at a time by the grower (0 for a reader).
    pub chunk: u64,
    /// Set when the writer stops: the grower ends.
    pub stop: AtomicBool,
    /// Set by the grower when the file cannot grow (cleared when it can
    /// again).
    pub grow_error: Mutex<Option<String>>,
    /// Held while the file is extended (by the grower, or by the writer
    /// when the grower fell behind).
    pub grow_lock: Mutex<()>,
    /// Rows rendered by a renderer that follows the writer
    /// ([`NOT_FOLLOWED`] if none does).
    pub rendered: AtomicU64,
    /// Estimated bytes of `trace.csv` and `timing.csv` per row (what the
    /// disk must keep free to render the record).
    pub row_bytes: AtomicU64,
    /// Slots before which the writer's side has dropped the pages.
    released: AtomicU64,
}

impl Mapping {
    pub(super) fn new(
        map: memmap2::MmapRaw,
        file: File,
        path: PathBuf,
        slot_bytes: u64,
        capacity: u64,
        chunk: u64,
    ) -> Mapping {
        Mapping {
            map,
            file,
            path,
            slot_bytes,
            capacity,
            chunk,
            stop: AtomicBool::new(chunk == 0),
            grow_error: Mutex::new(None),
            grow_lock: Mutex::new(()),
            rendered: AtomicU64::new(NOT_FOLLOWED),
            row_bytes: AtomicU64::new(0),
            released: AtomicU64::new(0),
        }
    }

    pub(super) fn header(&self) -> &Header {
        // SAFETY: the mapping is at least HEADER_BYTES long, page-aligned,
        // and Header (repr(C), atomics and plain data) fits in it; the
        // mapping lives as long as self.
        unsafe { &*(self.map.as_ptr() as *const Header) }
    }

    pub(super) fn slots(&self) -> *mut u64 {
        // SAFETY: HEADER_BYTES is inside the mapping (checked at creation).
        unsafe { self.map.as_mut_ptr().add(HEADER_BYTES) as *mut u64 }
    }

    /// Drop from the process the whole pages of slots [from, to): the
    /// data stays in the file (and the page cache); a later access faults
    /// it back in. A page shared with slot `from - 1` goes, one shared with
    /// slot `to` stays (so consecutive ranges drop every page once); never
    /// the header page.
    ///
    /// `MADV_DONTNEED` on a shared file mapping only unmaps the pages
    /// (their dirty state goes to the page cache), so nothing written is
    /// lost, and a SIGKILL afterwards finds every word in the file. Pages
    /// locked by `mlockall` (the real-time hygiene) are unlocked first:
    /// `MADV_DONTNEED` refuses locked pages.
    pub(super) fn release(&self, from: u64, to: u64) {
        let page =
            |j: u64| (HEADER_BYTES as u64 + j.min(self.capacity) * self.slot_bytes) / PAGE * PAGE;
        let (start, end) = (page(from), page(to));
        if end <= start {
            return;
        }
        let len = (end - start) as usize;
        // SAFETY: [start, end) is page-aligned and inside the mapping
        // (end ≤ the offset of slot `capacity`); munlock and madvise only
        // change residency, not contents, of a shared file mapping.
        unsafe {
            let p = self.map.as_mut_ptr().add(start as usize) as *mut libc::c_void;
            libc::munlock(p, len);
            libc::madvise(p, len, libc::MADV_DONTNEED);
        }
    }

    /// Drop the pages of the slots before `upto` that the writer's side
    /// (the grower, or the writer when the grower fell behind) has not
    /// dropped yet.
    pub(super) fn release_upto(&self, upto: u64) {
        let before = self.released.fetch_max(upto, Ordering::AcqRel);
        if upto > before {
            self.release(before, upto);
        }
    }
}

/// The resident KiB of the mappings of a `record.bin` in the text of a
/// `/proc/PID/smaps` (the sum of their `Rss:` lines): how much of the
/// record a process keeps in memory.
pub fn resident_kb(smaps: &str) -> u64 {
    let suffix = format!("/{}", super::layout::LOG_FILE);
    let mut inside = false;
    let mut kb = 0;
    for l in smaps.lines() {
        let first = l.split_whitespace().next().unwrap_or("");
        // A mapping's header line starts with its address range.
        if first.contains('-') && first.chars().all(|c| c.is_ascii_hexdigit() || c == '-') {
            inside = l.trim_end().ends_with(&suffix);
        } else if inside {
            if let Some(v) = l.strip_prefix("Rss:") {
                kb += v
                    .split_whitespace()
                    .next()
                    .and_then(|v| v.parse::<u64>().ok())
                    .unwrap_or(0);
            }
        }
    }
    kb
}

#[cfg(test)]
mod tests {
    /// Only the `Rss:` lines of `record.bin`'s mappings are summed.
    #[test]
    fn resident_kb_sums_the_records_mappings_only() {
        let smaps = "\
7f00-7f10 rw-s 00000000 fd:01 12 /run/a/record.bin
Size:                 64 kB
Rss:                  12 kB
7f10-7f20 r--p 00000000 fd:01 13 /usr/lib/libc.so.6
Rss:                 100 kB
7f20-7f30 rw-s 00001000 fd:01 12 /run/a/record.bin
Rss:                   8 kB
";
        assert_eq!(super::resident_kb(smaps), 20);
        assert_eq!(super::resident_kb(""), 0);
    }
}
