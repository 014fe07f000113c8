//! The crash-safe record: `record.bin`, a memory-mapped binary log with
//! one fixed-size slot per step, allocated as the run goes, and a
//! committed-step counter advanced after each whole step.
//!
//! Data path: the step loop writes record events ([`Sink`](super::Sink))
//! straight into the mapped pages through the [`Recorder`] (`writer.rs`) —
//! no system call, no allocation; a sample's presence word is stored last,
//! the committed counter after the step's words, so a SIGKILL of the
//! writer loses at most the slot being written (the pages belong to the
//! kernel's page cache, not to the process). A grower thread (`grower.rs`)
//! keeps the file allocated (`fallocate`) and pre-faulted well ahead of
//! the loop, and drops the pages behind it from the process, so that
//! neither the disk the record takes nor the memory it keeps resident is
//! fixed by the run's planned length (a run may have none:
//! [`LogMeta::UNTIL_STOPPED`]). A disk that cannot hold the next chunk and
//! the rendering of the rows so far stops the run with the path, the
//! reason and the step, and the first chunks are allocated before tick 0.
//! At the end (or after a crash, by `cosim recover` and the supervisor) a
//! [`LogView`] (`reader.rs`) reads the slots back and [`render`]
//! (`render.rs`) writes `trace.csv` and `timing.csv` from them;
//! the log is removed once both are written, and kept if rendering fails.
//!
//! The bytes of the file are laid out in `layout.rs`; the one mapping that
//! the writer, the grower and an in-process reader share is `mapping.rs`.

mod grower;
mod layout;
mod mapping;
mod reader;
mod render;
#[cfg(test)]
mod tests;
mod writer;

pub use layout::{LogMeta, LOG_FILE, MAX_LOG_BYTES};
pub use mapping::resident_kb;
pub use reader::{LogInfo, LogView};
pub use render::{render, Rendered, TimingCounts, MISSED_LIST};
pub use writer::Recorder;
// Where the record's callers have always found it.
pub use super::RecordError;
