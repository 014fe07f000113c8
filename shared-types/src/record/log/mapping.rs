//! The one mapping of a `record.bin`, shared (behind an `Arc`) by the
//! writer, its grower thread and the readers of the same process.
//!
//! Data path: the writer stores through [`Mapping::slots`], the grower
//! extends what is allocated ([`super::grower`]), readers load through the
//! same pointer; all of them see the [`Header`] through
//! [`Mapping::header`].

use super::layout::{Header, HEADER_BYTES};
use std::fs::File;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

/// A mapped log.
pub(super) struct Mapping {
    pub map: memmap2::MmapRaw,
    pub file: File,
    pub path: PathBuf,
    /// Bytes of one slot.
    pub slot_bytes: u64,
    /// Slots the mapping holds.
    pub capacity: u64,
    /// Slots allocated at a time by the grower (0 for a reader).
    pub chunk: u64,
    /// Set when the writer stops: the grower ends.
    pub stop: AtomicBool,
    /// Set by the grower when the file cannot grow.
    pub grow_error: std::sync::Mutex<Option<String>>,
}

impl Mapping {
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
}
