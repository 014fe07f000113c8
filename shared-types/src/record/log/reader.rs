//! Reading `record.bin` back: [`LogView`], of a finished run, a crashed
//! one, or one being written by another process (the supervisor's live
//! status), and [`LogInfo`], what its header says.
//!
//! Data path: [`LogView::open`] maps the file read-only and checks the
//! header (magic, version, order, size; the file holds the slots that
//! were allocated, a crashed run's as it left them); a writer's own
//! renderer and its grower share
//! the writer's mapping ([`LogView::from_mapping`]). [`LogView::row`]
//! loads slot j's words (atomic loads, so a concurrent writer is read
//! soundly) into a trace row and a timing row, keeping only the samples
//! that arrived before the end of the last committed step.

use super::layout::{flag, slot_words, Header, LogMeta, Slot, HEADER_BYTES, LOG_FILE, VERSION};
use super::mapping::Mapping;
use super::RecordError;
use crate::record::timing::{Skipped, TimingRow};
use crate::record::trace::{ActuatorRecord, ControlRecord, StepRecord};
use crate::scenario::MAX_ORDER;
use std::fs::File;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// A read view of a log: of a finished run, a crashed one, or one being
/// written by another process (live status).
pub struct LogView {
    pub(super) m: Arc<Mapping>,
    pub(super) n: usize,
    words: usize,
}

impl std::fmt::Debug for LogView {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LogView")
            .field("path", &self.m.path)
            .finish()
    }
}

/// What a log says about its run.
#[derive(Debug, Clone, PartialEq)]
pub struct LogInfo {
    /// What it was created for (the scenario name as kept: 64 bytes).
    pub meta: LogMeta,
    /// Committed steps.
    pub committed: u64,
    /// Whether the writer finished.
    pub finished: bool,
    /// Monotonic time of tick 0 [ns] (0 if not real time or not started).
    pub t0_mono_ns: u64,
}

impl LogView {
    /// Open `dir/record.bin` read-only.
    pub fn open(dir: &Path) -> Result<LogView, RecordError> {
        let path = dir.join(LOG_FILE);
        let p = crate::text::path(&path);
        let file = File::open(&path).map_err(|e| RecordError::Log {
            what: "open",
            path: p.clone(),
            reason: e.to_string(),
        })?;
        let len = file
            .metadata()
            .map_err(|e| RecordError::Log {
                what: "open",
                path: p.clone(),
                reason: e.to_string(),
            })?
            .len();
        let bad = |reason: String| RecordError::Format {
            path: p.clone(),
            reason,
        };
        if len < HEADER_BYTES as u64 {
            return Err(bad(format!("{len} bytes, shorter than its header")));
        }
        let map = memmap2::MmapOptions::new()
            .len(len as usize)
            .map_raw_read_only(&file)
            .map_err(|e| RecordError::Log {
                what: "map",
                path: p.clone(),
                reason: e.to_string(),
            })?;
        // SAFETY: the mapping is at least HEADER_BYTES long (checked).
        let h = unsafe { &*(map.as_ptr() as *const Header) };
        if h.magic != super::layout::MAGIC {
            return Err(bad("no COSIMLOG magic".into()));
        }
        if h.version != VERSION {
            return Err(bad(format!(
                "version {} (this build reads {VERSION})",
                h.version
            )));
        }
        let n = h.n as usize;
        if n == 0 || n > MAX_ORDER || h.slot_words as usize != slot_words(n) {
            return Err(bad(format!("order {n} / slot width {}", h.slot_words)));
        }
        let slot_bytes = (slot_words(n) * 8) as u64;
        if h.dt_ns == 0 {
            return Err(bad("dt of 0 ns".into()));
        }
        // The file holds the slots allocated when it was opened (a live
        // writer grows it later; a crashed one left it so).
        let capacity = h.capacity.min((len - HEADER_BYTES as u64) / slot_bytes);
        let m = Arc::new(Mapping::new(map, file, path, slot_bytes, capacity, 0));
        Ok(LogView {
            m,
            n,
            words: slot_words(n),
        })
    }

    /// A view of the writer's own mapping (its renderer).
    pub(super) fn from_mapping(m: Arc<Mapping>) -> Result<LogView, RecordError> {
        let n = m.header().n as usize;
        Ok(LogView {
            m,
            n,
            words: slot_words(n),
        })
    }

    /// The header's facts.
    pub fn info(&self) -> LogInfo {
        let h = self.m.header();
        LogInfo {
            meta: h.meta(),
            committed: self.committed(),
            finished: h.finished.load(Ordering::Acquire) == 1,
            t0_mono_ns: h.t0_mono_ns.load(Ordering::Acquire),
        }
    }

    /// Steps committed (clamped to the slots this view maps).
    pub fn committed(&self) -> u64 {
        self.m
            .header()
            .committed
            .load(Ordering::Acquire)
            .min(self.m.capacity)
    }

    #[inline]
    fn word(&self, j: u64, i: usize) -> u64 {
        // SAFETY: j < capacity and i < words (callers), inside the mapping;
        // an atomic load so a concurrent writer is read soundly.
        unsafe {
            let p = self.m.slots().add(j as usize * self.words + i) as *const AtomicU64;
            (*p).load(Ordering::Acquire)
        }
    }

    /// Arrival of ActuatorSample j [ns] and its loop latency [ns], if present.
    pub fn actuator_arrival(&self, j: u64) -> Option<(u64, u64)> {
        let s = Slot::new(self.n);
        let a = self.word(j, s.act());
        (a > 0).then(|| (a - 1, self.word(j, s.latency())))
    }

    /// Row j as recorded, with arrivals before `end_ns` only, and its timing.
    pub(crate) fn row(&self, j: u64, dt: f64, end_ns: u64) -> (StepRecord, TimingRow) {
        let n = self.n;
        let s = Slot::new(n);
        let f = |i: usize| f64::from_bits(self.word(j, i));
        let mut x = [0.0; MAX_ORDER];
        for (i, xi) in x[..n].iter_mut().enumerate() {
            *xi = f(s.x(i));
        }
        let ca = self.word(j, s.ctrl());
        let ctrl_arrival = (ca > 0).then(|| ca - 1).filter(|a| *a < end_ns);
        let ctrl = ctrl_arrival.map(|_| {
            let mut c = ControlRecord {
                yd: f(s.yd()),
                z: [0.0; MAX_ORDER],
                theta: [0.0; MAX_ORDER],
                iota: f(s.iota()),
                vbar: f(s.vbar()),
                v: f(s.v()),
            };
            for i in 0..n {
                c.z[i] = f(s.z(i));
                c.theta[i] = f(s.theta(i));
            }
            c
        });
        let aa = self.word(j, s.act());
        let act_arrival = (aa > 0).then(|| aa - 1).filter(|a| *a < end_ns);
        let act = act_arrival.map(|_| ActuatorRecord {
            varsigma: f(s.varsigma()),
            u: f(s.u()),
        });
        let fl = self.word(j, s.flags());
        let skipped = if fl & flag::CTRL_SKIPPED != 0 {
            Some(Skipped::Ctrl)
        } else if fl & flag::ACT_SKIPPED != 0 {
            Some(Skipped::Act)
        } else if fl & flag::UNKNOWN != 0 {
            Some(Skipped::Unknown)
        } else {
            None
        };
        (
            StepRecord {
                k: j,
                t: j as f64 * dt,
                sigma: self.word(j, Slot::SIGMA) as u32,
                x,
                dw: f(s.dw()),
                ctrl,
                act,
            },
            TimingRow {
                j,
                arrival_ns: act_arrival,
                control_arrival_ns: ctrl_arrival,
                skipped,
            },
        )
    }

    /// The trace.csv rows [from, to) as bytes.
    pub(super) fn format_rows(&self, from: u64, to: u64, end_ns: u64) -> Vec<u8> {
        let dt = f64::from_bits(self.m.header().dt_bits);
        let mut b = Vec::with_capacity(((to - from) as usize).saturating_mul(64 * self.n + 128));
        for j in from..to {
            crate::record::trace::push_row(&mut b, &self.row(j, dt, end_ns).0, self.n);
        }
        b
    }

    /// Bytes of `trace.csv` and `timing.csv` for rows [from, to), with
    /// every arrival kept.
    pub(super) fn rendered_len(&self, from: u64, to: u64) -> usize {
        let dt = f64::from_bits(self.m.header().dt_bits);
        let mut b = Vec::with_capacity(4096);
        let mut len = 0;
        for j in from..to {
            let (row, timing) = self.row(j, dt, u64::MAX);
            crate::record::trace::push_row(&mut b, &row, self.n);
            crate::record::timing::push_row(&mut b, &timing);
            len += b.len();
            b.clear();
        }
        len
    }
}
