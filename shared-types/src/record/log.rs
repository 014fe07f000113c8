//! The crash-safe record: `record.bin`, a memory-mapped, pre-allocated
//! binary log with one fixed-size slot per step, and a committed-step
//! counter advanced after each whole step.
//!
//! Data path: the step loop writes record events ([`Sink`]) straight into
//! the mapped pages — no system call, no allocation; a sample's presence
//! word is stored last, the committed counter after the step's words, so a
//! SIGKILL of the writer loses at most the slot being written (the pages
//! belong to the kernel's page cache, not to the process). A grower thread
//! keeps the file allocated (`fallocate`) and pre-faulted well ahead of the
//! loop; a disk that cannot hold the next chunk stops the run with the
//! path and the reason, and the first chunks are allocated before tick 0.
//! At the end (or after a crash, by `cosim recover` and the supervisor)
//! [`render`] writes `trace.csv` and `timing.csv` from the log; the log is
//! removed once both are written, and kept if rendering fails.
//!
//! Layout: a 4 KiB [`Header`], then slot j at `4096 + j·8·W` with
//! W = 3n + 12 words of 8 bytes: σ_j, x_j[n], ΔW_j; the ControlSample part
//! (presence = arrival + 1, y_d, z[n], θ̂[n], ι, v̄, v); the ActuatorSample
//! part (presence = arrival + 1, ς, u, loop latency [ns]); skip flags.
//! Everything is native-endian: a log is read on the machine that wrote it.

use super::summary::{RunFacts, RunMode, Summary, TimingSummary, TraceStats};
use super::timing::{Skipped, TimingRow};
use super::trace::{ActuatorRecord, ControlRecord, RowWriter, StepRecord};
use super::{Divergence, Missing, Sink};
use crate::scenario::MAX_ORDER;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;

/// File name of the log in a run folder.
pub const LOG_FILE: &str = "record.bin";
const MAGIC: [u8; 8] = *b"COSIMLOG";
const VERSION: u32 = 1;
const HEADER_BYTES: usize = 4096;
/// Largest log the recorder maps [bytes of virtual address space].
pub const MAX_LOG_BYTES: u64 = 1 << 42;
/// Slot indices of the first missed steps listed in the summary.
pub const MISSED_LIST: usize = 10_000;

/// Bits of a slot's flag word.
mod flag {
    pub const CTRL_SKIPPED: u64 = 1;
    pub const ACT_SKIPPED: u64 = 2;
    pub const UNKNOWN: u64 = 4;
}

/// The log's header, at the start of the file.
#[repr(C)]
struct Header {
    magic: [u8; 8],
    version: u32,
    n: u32,
    slot_words: u32,
    mode: u32,
    steps: u64,
    dt_bits: u64,
    dt_ns: u64,
    seed: u64,
    fingerprint: u64,
    rate_scale_bits: u64,
    period_ns: u64,
    capacity: u64,
    /// Steps committed (rows 0..committed are whole).
    committed: AtomicU64,
    /// Slots backed by allocated, pre-faulted pages.
    allocated: AtomicU64,
    /// 1 once the run ended and the writer finished normally.
    finished: AtomicU64,
    /// Monotonic clock at tick 0 [ns] (real time; 0 otherwise).
    t0_mono_ns: AtomicU64,
    name_len: u32,
    _pad: u32,
    name: [u8; 64],
}

const _: () = assert!(std::mem::size_of::<Header>() <= HEADER_BYTES);

/// What a new log is for.
#[derive(Debug, Clone, PartialEq)]
pub struct LogMeta {
    /// Plant order n.
    pub n: usize,
    /// Planned steps K.
    pub steps: u64,
    /// dt [s].
    pub dt: f64,
    /// dt [ns] (the arrival grid).
    pub dt_ns: u64,
    /// Seed of the run.
    pub seed: u64,
    /// Scenario fingerprint.
    pub fingerprint: u64,
    /// Scenario name (first 64 bytes kept).
    pub scenario: String,
    /// How the run is driven.
    pub mode: RunMode,
    /// Simulated time per wall time (1 outside real time).
    pub rate_scale: f64,
    /// Wall period of a step [ns] (0 outside real time).
    pub period_ns: u64,
}

/// Why the record could not be created, grown, read or rendered.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RecordError {
    /// Creating or growing the log failed.
    #[error("cannot {what} the record {path}: {reason}")]
    Log {
        /// "create", "grow", "map".
        what: &'static str,
        /// The file.
        path: String,
        /// The OS error.
        reason: String,
    },
    /// A log file that is not one, or of another version or machine.
    #[error("{path} is not a record of this version: {reason}")]
    Format {
        /// The file.
        path: String,
        /// What is wrong.
        reason: String,
    },
    /// Writing the CSV files failed; the log is kept.
    #[error("cannot write {path}: {reason} (the binary log {log} is kept; `cosim recover` renders it again)")]
    Render {
        /// The file being written.
        path: String,
        /// The OS error.
        reason: String,
        /// The kept log.
        log: String,
    },
}

fn slot_words(n: usize) -> usize {
    3 * n + 12
}

/// The mapping shared by the writer, the grower thread and readers.
struct Mapping {
    map: memmap2::MmapRaw,
    file: File,
    path: PathBuf,
    slot_bytes: u64,
    capacity: u64,
    chunk: u64,
    stop: AtomicBool,
    /// Set by the grower when the file cannot grow.
    grow_error: std::sync::Mutex<Option<String>>,
}

impl Mapping {
    fn header(&self) -> &Header {
        // SAFETY: the mapping is at least HEADER_BYTES long, page-aligned,
        // and Header (repr(C), atomics and plain data) fits in it; the
        // mapping lives as long as self.
        unsafe { &*(self.map.as_ptr() as *const Header) }
    }

    fn slots(&self) -> *mut u64 {
        // SAFETY: HEADER_BYTES is inside the mapping (checked at creation).
        unsafe { self.map.as_mut_ptr().add(HEADER_BYTES) as *mut u64 }
    }

    /// Allocate and pre-fault slots [from, to).
    fn allocate(&self, from: u64, to: u64) -> Result<(), String> {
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

/// The recorder: the one sink every run writes its record through.
pub struct Recorder {
    m: Arc<Mapping>,
    dir: PathBuf,
    base: *mut u64,
    words: usize,
    n: usize,
    allocated: u64,
    failed: Option<RecordError>,
    grower: Option<std::thread::JoinHandle<()>>,
    follower: Option<Follower>,
    keep_log: bool,
}

/// The thread that renders while the run goes.
struct Follower {
    stop: Arc<AtomicBool>,
    thread: std::thread::JoinHandle<Result<Renderer, RecordError>>,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("path", &self.m.path)
            .field("n", &self.n)
            .finish()
    }
}

// SAFETY: the raw slot pointer points into the mapping owned by the Arc;
// only the owning Recorder writes through it.
unsafe impl Send for Recorder {}

impl Recorder {
    /// Create `dir/record.bin` (and `dir`), sized for `meta.steps` steps,
    /// with its first chunks allocated; starts the grower thread.
    pub fn create(dir: &Path, meta: &LogMeta) -> Result<Recorder, RecordError> {
        let path = dir.join(LOG_FILE);
        let err = |what: &'static str, e: &dyn std::fmt::Display| RecordError::Log {
            what,
            path: crate::text::path(&path),
            reason: e.to_string(),
        };
        std::fs::create_dir_all(dir).map_err(|e| err("create", &e))?;
        let n = meta.n.clamp(1, MAX_ORDER);
        let words = slot_words(n);
        let slot_bytes = (words * 8) as u64;
        let capacity = meta.steps.max(1);
        let len = (HEADER_BYTES as u64)
            .checked_add(capacity.saturating_mul(slot_bytes))
            .filter(|l| *l <= MAX_LOG_BYTES)
            .ok_or_else(|| {
                err(
                    "create",
                    &format!(
                        "a run of {} steps needs more than the largest supported record ({} GiB)",
                        meta.steps,
                        MAX_LOG_BYTES >> 30
                    ),
                )
            })?;
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(true)
            .open(&path)
            .map_err(|e| err("create", &e))?;
        file.set_len(len).map_err(|e| err("create", &e))?;
        let map = memmap2::MmapOptions::new()
            .len(len as usize)
            .map_raw(&file)
            .map_err(|e| err("map", &e))?;
        // One MiB or 4096 slots per chunk, whichever is more.
        let chunk = ((1u64 << 20) / slot_bytes).max(4096);
        let m = Arc::new(Mapping {
            map,
            file,
            path: path.clone(),
            slot_bytes,
            capacity,
            chunk,
            stop: AtomicBool::new(false),
            grow_error: std::sync::Mutex::new(None),
        });
        {
            // SAFETY: the header area is ours alone until the log is returned.
            let h = unsafe { &mut *(m.map.as_mut_ptr() as *mut Header) };
            h.magic = MAGIC;
            h.version = VERSION;
            h.n = n as u32;
            h.slot_words = words as u32;
            h.mode = meta.mode as u32;
            h.steps = meta.steps;
            h.dt_bits = meta.dt.to_bits();
            h.dt_ns = meta.dt_ns.max(1);
            h.seed = meta.seed;
            h.fingerprint = meta.fingerprint;
            h.rate_scale_bits = meta.rate_scale.to_bits();
            h.period_ns = meta.period_ns;
            h.capacity = capacity;
            let name = meta.scenario.as_bytes();
            let l = name.len().min(64);
            h.name[..l].copy_from_slice(&name[..l]);
            h.name_len = l as u32;
        }
        // The first chunks before tick 0: a full disk is found here.
        let first = capacity.min(4 * chunk);
        m.allocate(0, first).map_err(|e| err("grow", &e))?;
        let grower = {
            let m = Arc::clone(&m);
            std::thread::Builder::new()
                .name("record-grower".into())
                .spawn(move || grow(&m))
                .map_err(|e| err("create", &e))?
        };
        Ok(Recorder {
            base: m.slots(),
            m,
            dir: dir.to_path_buf(),
            words,
            n,
            allocated: first,
            failed: None,
            grower: Some(grower),
            follower: None,
            keep_log: false,
        })
    }

    /// Keep `record.bin` after rendering (it is removed by default).
    pub fn keep_log(&mut self, keep: bool) {
        self.keep_log = keep;
    }

    /// The run folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Steps committed so far.
    pub fn committed(&self) -> u64 {
        self.m.header().committed.load(Ordering::Relaxed)
    }

    /// Note the monotonic time of tick 0 (real time), for live readers.
    pub fn set_t0(&self, mono_ns: u64) {
        self.m.header().t0_mono_ns.store(mono_ns, Ordering::Release);
    }

    /// The first failure to grow, if any (the loop stops on it).
    pub fn error(&self) -> Option<&RecordError> {
        self.failed.as_ref()
    }

    #[inline]
    fn slot(&mut self, j: u64) -> Option<*mut u64> {
        if j >= self.allocated {
            self.allocated = self.m.header().allocated.load(Ordering::Acquire);
            if j >= self.allocated {
                self.grow_now(j)?;
            }
        }
        // SAFETY: j < allocated <= capacity, so the slot is inside the mapping.
        Some(unsafe { self.base.add(j as usize * self.words) })
    }

    #[cold]
    fn grow_now(&mut self, j: u64) -> Option<()> {
        if self.failed.is_some() || j >= self.m.capacity {
            self.fail_grow(j, "beyond the planned steps".into());
            return None;
        }
        let from = self.allocated;
        let to = (j + 1 + self.m.chunk).min(self.m.capacity);
        if let Err(e) = self.m.allocate(from, to) {
            self.fail_grow(j, e);
            return None;
        }
        self.allocated = to;
        Some(())
    }

    fn fail_grow(&mut self, j: u64, reason: String) {
        if self.failed.is_none() {
            let reason = self
                .m
                .grow_error
                .lock()
                .ok()
                .and_then(|g| g.clone())
                .unwrap_or(reason);
            self.failed = Some(RecordError::Log {
                what: "grow",
                path: crate::text::path(&self.m.path),
                reason: format!("{reason} (at step {j})"),
            });
        }
    }

    /// Stop writing, render `trace.csv` and `timing.csv`, and remove the
    /// log (kept if rendering fails).
    pub fn finish(mut self) -> Result<Rendered, RecordError> {
        self.m.stop.store(true, Ordering::Release);
        if let Some(g) = self.grower.take() {
            let _ = g.join();
        }
        self.m.header().finished.store(1, Ordering::Release);
        let mut renderer = match self.follower.take() {
            Some(f) => {
                f.stop.store(true, Ordering::Release);
                match f.thread.join() {
                    Ok(r) => r?,
                    Err(_) => {
                        Renderer::new(LogView::from_mapping(Arc::clone(&self.m))?, &self.dir)?
                    }
                }
            }
            None => Renderer::new(LogView::from_mapping(Arc::clone(&self.m))?, &self.dir)?,
        };
        let r = renderer.finish()?;
        if !self.keep_log {
            let _ = std::fs::remove_file(&self.m.path);
        }
        Ok(r)
    }

    /// Render while the run goes (a thread of its own): rows more than
    /// `lag` steps behind the committed ones, whose samples have all
    /// arrived. For runs with a second CPU to spare (not the real-time loop).
    pub fn follow(&mut self, lag: u64) -> Result<(), RecordError> {
        let view = LogView::from_mapping(Arc::clone(&self.m))?;
        let mut renderer = Renderer::new(view, &self.dir)?;
        let stop = Arc::new(AtomicBool::new(false));
        let m = Arc::clone(&self.m);
        let s = Arc::clone(&stop);
        let thread = std::thread::Builder::new()
            .name("record-renderer".into())
            .spawn(move || {
                let h = m.header();
                let dt_ns = h.dt_ns;
                // In slices, so that at the end the rest goes to both CPUs.
                const SLICE: u64 = 4096;
                loop {
                    if s.load(Ordering::Acquire) {
                        return Ok(renderer);
                    }
                    let c = h.committed.load(Ordering::Acquire);
                    let upto = c.saturating_sub(lag).min(renderer.next + SLICE);
                    if upto > renderer.next {
                        renderer.advance(upto, c.saturating_mul(dt_ns))?;
                    } else {
                        std::thread::sleep(std::time::Duration::from_micros(500));
                    }
                }
            })
            .map_err(|e| RecordError::Log {
                what: "create",
                path: crate::text::path(&self.m.path),
                reason: e.to_string(),
            })?;
        self.follower = Some(Follower { stop, thread });
        Ok(())
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        self.m.stop.store(true, Ordering::Release);
        if let Some(g) = self.grower.take() {
            let _ = g.join();
        }
    }
}

/// Keep the file allocated ahead of the committed steps.
fn grow(m: &Mapping) {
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

#[inline]
fn put(p: *mut u64, i: usize, v: u64) {
    // SAFETY: callers pass a slot pointer and i < slot_words.
    unsafe { p.add(i).write(v) }
}

#[inline]
fn publish(p: *mut u64, i: usize, v: u64) {
    // SAFETY: as `put`; the word is 8-byte aligned (slots are 8-byte words
    // after a 4096-byte header in a page-aligned mapping).
    unsafe { (*(p.add(i) as *const AtomicU64)).store(v, Ordering::Release) }
}

impl Sink for Recorder {
    #[inline]
    fn error(&self) -> Option<&RecordError> {
        self.failed.as_ref()
    }

    #[inline]
    fn control(&mut self, j: u64, arrival_ns: u64, c: &ControlRecord) {
        let n = self.n;
        let Some(p) = self.slot(j) else { return };
        let o = n + 2;
        put(p, o + 1, c.yd.to_bits());
        for i in 0..n {
            put(p, o + 2 + i, c.z[i].to_bits());
            put(p, o + 2 + n + i, c.theta[i].to_bits());
        }
        put(p, o + 2 + 2 * n, c.iota.to_bits());
        put(p, o + 3 + 2 * n, c.vbar.to_bits());
        put(p, o + 4 + 2 * n, c.v.to_bits());
        publish(p, o, arrival_ns + 1);
    }

    #[inline]
    fn actuator(&mut self, j: u64, arrival_ns: u64, a: &ActuatorRecord, latency_ns: u64) {
        let n = self.n;
        let Some(p) = self.slot(j) else { return };
        let o = 3 * n + 7;
        put(p, o + 1, a.varsigma.to_bits());
        put(p, o + 2, a.u.to_bits());
        put(p, o + 3, latency_ns);
        publish(p, o, arrival_ns + 1);
    }

    #[inline]
    fn missing(&mut self, j: u64, what: Missing) {
        let bit = match what {
            Missing::CtrlSkipped => flag::CTRL_SKIPPED,
            Missing::ActSkipped => flag::ACT_SKIPPED,
            Missing::Unknown => flag::UNKNOWN,
            Missing::Control | Missing::Actuator => return,
        };
        let w = slot_words(self.n) - 1;
        let Some(p) = self.slot(j) else { return };
        // SAFETY: slot pointer, index inside the slot.
        let old = unsafe { p.add(w).read() };
        publish(p, w, old | bit);
    }

    #[inline]
    fn step(&mut self, k: u64, sigma: u32, x: &[f64], dw: f64) {
        let n = self.n;
        let Some(p) = self.slot(k) else { return };
        put(p, 0, u64::from(sigma));
        for (i, xi) in x.iter().take(n).enumerate() {
            put(p, 1 + i, xi.to_bits());
        }
        put(p, n + 1, dw.to_bits());
        self.m.header().committed.store(k + 1, Ordering::Release);
    }
}

/// What rendering produced.
#[derive(Debug, Clone)]
pub struct Rendered {
    /// The statistics of the rows.
    pub stats: TraceStats,
    /// The timing counts.
    pub timing: TimingCounts,
    /// Steps committed.
    pub committed: u64,
    /// Whether the writer finished normally (false: it died).
    pub finished: bool,
}

impl Rendered {
    /// The summary of this record of scenario `s`.
    pub fn summary(
        &self,
        s: &crate::Scenario,
        divergence: Option<&Divergence>,
        f: RunFacts<'_>,
    ) -> Summary {
        let timing = self.timing.summary(self.committed, f.actuation, f.latency);
        Summary::assemble(s, &self.stats, timing, divergence, f)
    }
}

/// Actuation-timing counts of a record.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TimingCounts {
    /// Steps whose u_k had not arrived by t_{k+1}.
    pub deadline_misses: u64,
    /// The first missed steps.
    pub missed_steps: Vec<u64>,
    /// Actuator samples that arrived after their own step.
    pub late_samples: u64,
    /// Actuator samples that never arrived.
    pub never_arrived: u64,
    /// Samples skipped by the controller.
    pub ctrl_skipped: u64,
    /// Samples skipped by the actuator.
    pub act_skipped: u64,
    /// Samples of unknown fate.
    pub unknown_fate: u64,
}

impl TimingCounts {
    /// The summary section, with the actuation and latency names.
    pub fn summary(&self, steps: u64, actuation: &str, latency: &str) -> TimingSummary {
        TimingSummary {
            actuation: actuation.to_string(),
            latency: latency.to_string(),
            deadline_misses: self.deadline_misses,
            miss_rate: if steps > 0 {
                self.deadline_misses as f64 / steps as f64
            } else {
                0.0
            },
            missed_steps: self.missed_steps.clone(),
            missed_steps_truncated: self.deadline_misses > self.missed_steps.len() as u64,
            late_samples: self.late_samples,
            never_arrived: self.never_arrived,
            ctrl_skipped: self.ctrl_skipped,
            act_skipped: self.act_skipped,
            unknown_fate: self.unknown_fate,
        }
    }
}

/// A read view of a log: of a finished run, a crashed one, or one being
/// written by another process (live status).
pub struct LogView {
    m: Arc<Mapping>,
    n: usize,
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
        if h.magic != MAGIC {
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
        let capacity = h.capacity;
        let need = (HEADER_BYTES as u64).saturating_add(capacity.saturating_mul(slot_bytes));
        if need > len || h.dt_ns == 0 {
            return Err(bad(format!(
                "{len} bytes cannot hold {capacity} slots of {slot_bytes} bytes"
            )));
        }
        let m = Arc::new(Mapping {
            map,
            file,
            path,
            slot_bytes,
            capacity,
            chunk: 0,
            stop: AtomicBool::new(true),
            grow_error: std::sync::Mutex::new(None),
        });
        Ok(LogView {
            m,
            n,
            words: slot_words(n),
        })
    }

    fn from_mapping(m: Arc<Mapping>) -> Result<LogView, RecordError> {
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
        let len = (h.name_len as usize).min(64);
        LogInfo {
            meta: LogMeta {
                n: self.n,
                steps: h.steps,
                dt: f64::from_bits(h.dt_bits),
                dt_ns: h.dt_ns,
                seed: h.seed,
                fingerprint: h.fingerprint,
                scenario: String::from_utf8_lossy(&h.name[..len]).into_owned(),
                mode: match h.mode {
                    0 => RunMode::InProcess,
                    1 => RunMode::Lockstep,
                    _ => RunMode::Realtime,
                },
                rate_scale: f64::from_bits(h.rate_scale_bits),
                period_ns: h.period_ns,
            },
            committed: self.committed(),
            finished: h.finished.load(Ordering::Acquire) == 1,
            t0_mono_ns: h.t0_mono_ns.load(Ordering::Acquire),
        }
    }

    /// Steps committed (clamped to the capacity).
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
        let o = 3 * self.n + 7;
        let a = self.word(j, o);
        (a > 0).then(|| (a - 1, self.word(j, o + 3)))
    }

    /// Row j as recorded, with arrivals before `end_ns` only, and its timing.
    pub fn row(&self, j: u64, dt: f64, end_ns: u64) -> (StepRecord, TimingRow) {
        let n = self.n;
        let f = |i: usize| f64::from_bits(self.word(j, i));
        let mut x = [0.0; MAX_ORDER];
        for (i, xi) in x[..n].iter_mut().enumerate() {
            *xi = f(1 + i);
        }
        let oc = n + 2;
        let ca = self.word(j, oc);
        let ctrl_arrival = (ca > 0).then(|| ca - 1).filter(|a| *a < end_ns);
        let ctrl = ctrl_arrival.map(|_| {
            let mut c = ControlRecord {
                yd: f(oc + 1),
                z: [0.0; MAX_ORDER],
                theta: [0.0; MAX_ORDER],
                iota: f(oc + 2 + 2 * n),
                vbar: f(oc + 3 + 2 * n),
                v: f(oc + 4 + 2 * n),
            };
            for i in 0..n {
                c.z[i] = f(oc + 2 + i);
                c.theta[i] = f(oc + 2 + n + i);
            }
            c
        });
        let oa = 3 * n + 7;
        let aa = self.word(j, oa);
        let act_arrival = (aa > 0).then(|| aa - 1).filter(|a| *a < end_ns);
        let act = act_arrival.map(|_| ActuatorRecord {
            varsigma: f(oa + 1),
            u: f(oa + 2),
        });
        let fl = self.word(j, self.words - 1);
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
                sigma: self.word(j, 0) as u32,
                x,
                dw: f(n + 1),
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
    fn format_rows(&self, from: u64, to: u64, end_ns: u64) -> Vec<u8> {
        let dt = f64::from_bits(self.m.header().dt_bits);
        let mut b = Vec::with_capacity(((to - from) as usize).saturating_mul(64 * self.n + 128));
        for j in from..to {
            super::trace::push_row(&mut b, &self.row(j, dt, end_ns).0, self.n);
        }
        b
    }

    /// Write `dir/trace.csv` and `dir/timing.csv` from the committed steps.
    pub fn render(self, dir: &Path) -> Result<Rendered, RecordError> {
        let mut r = Renderer::new(self, dir)?;
        r.finish()
    }
}

/// Rows left at the end from which the formatting runs on two threads.
const PARALLEL_TAIL: u64 = 20_000;

/// Renders a log into `trace.csv` and `timing.csv`, row by row: all at
/// once at the end, or (following a writer) rows far enough behind the
/// committed steps that no sample can still arrive for them.
pub struct Renderer {
    view: LogView,
    trace: RowWriter<File>,
    timing: std::io::BufWriter<File>,
    trace_path: PathBuf,
    timing_path: PathBuf,
    stats: TraceStats,
    counts: TimingCounts,
    next: u64,
    tb: Vec<u8>,
}

impl std::fmt::Debug for Renderer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Renderer")
            .field("next", &self.next)
            .finish()
    }
}

impl Renderer {
    /// Create the two files of `dir` for the log `view`.
    pub fn new(view: LogView, dir: &Path) -> Result<Renderer, RecordError> {
        let trace_path = dir.join("trace.csv");
        let timing_path = dir.join("timing.csv");
        let log = crate::text::path(&view.m.path);
        let rerr = |path: &Path, e: std::io::Error| RecordError::Render {
            path: crate::text::path(path),
            reason: e.to_string(),
            log: log.clone(),
        };
        let f = File::create(&trace_path).map_err(|e| rerr(&trace_path, e))?;
        let trace = RowWriter::new(f, view.n).map_err(|e| rerr(&trace_path, e))?;
        let tf = File::create(&timing_path).map_err(|e| rerr(&timing_path, e))?;
        let mut timing = std::io::BufWriter::with_capacity(1 << 20, tf);
        use std::io::Write;
        writeln!(timing, "{}", super::timing::HEADER).map_err(|e| rerr(&timing_path, e))?;
        let info = view.info();
        Ok(Renderer {
            stats: TraceStats::new(info.meta.steps as f64 * info.meta.dt),
            counts: TimingCounts::default(),
            next: 0,
            tb: Vec::with_capacity((1 << 20) + 256),
            trace,
            timing,
            trace_path,
            timing_path,
            view,
        })
    }

    fn err(&self, path: &Path, e: std::io::Error) -> RecordError {
        RecordError::Render {
            path: crate::text::path(path),
            reason: e.to_string(),
            log: crate::text::path(&self.view.m.path),
        }
    }

    /// Render rows up to `upto` (excluded), with the arrivals before `end_ns`.
    pub fn advance(&mut self, upto: u64, end_ns: u64) -> Result<(), RecordError> {
        self.rows(upto, end_ns, true)
    }

    /// The statistics, counts and timing of rows up to `upto` whose trace
    /// rows are already written.
    fn account(&mut self, upto: u64, end_ns: u64) -> Result<(), RecordError> {
        self.rows(upto, end_ns, false)
    }

    fn rows(&mut self, upto: u64, end_ns: u64, write: bool) -> Result<(), RecordError> {
        use std::io::Write;
        let (dt, dt_ns) = {
            let h = self.view.m.header();
            (f64::from_bits(h.dt_bits), h.dt_ns)
        };
        while self.next < upto {
            let j = self.next;
            let (row, timing) = self.view.row(j, dt, end_ns);
            if write {
                if let Err(e) = self.trace.write(&row) {
                    return Err(self.err(&self.trace_path.clone(), e));
                }
            }
            self.stats.add(&row);
            super::timing::push_row(&mut self.tb, &timing);
            if self.tb.len() >= 1 << 20 {
                if let Err(e) = self.timing.write_all(&self.tb) {
                    return Err(self.err(&self.timing_path.clone(), e));
                }
                self.tb.clear();
            }
            let step_end = (j + 1).saturating_mul(dt_ns);
            match timing.arrival_ns {
                Some(a) if a < step_end => {}
                Some(_) => {
                    self.counts.late_samples += 1;
                    self.counts.miss(j);
                }
                None => {
                    self.counts.never_arrived += 1;
                    self.counts.miss(j);
                }
            }
            match timing.skipped {
                Some(Skipped::Ctrl) => self.counts.ctrl_skipped += 1,
                Some(Skipped::Act) => self.counts.act_skipped += 1,
                Some(Skipped::Unknown) => self.counts.unknown_fate += 1,
                None => {}
            }
            self.next += 1;
        }
        Ok(())
    }

    /// Render the rest of the committed steps and close both files.
    pub fn finish(&mut self) -> Result<Rendered, RecordError> {
        use std::io::Write;
        let info = self.view.info();
        let end_ns = info.committed.saturating_mul(info.meta.dt_ns);
        let left = info.committed.saturating_sub(self.next);
        if left >= PARALLEL_TAIL {
            // The formatting of a long rest on both CPUs; the accounting
            // (sums in row order) stays on this thread.
            let (from, mid, to) = (self.next, self.next + left / 2, info.committed);
            let view = &self.view;
            let (a, b) = std::thread::scope(|sc| {
                let h = sc.spawn(|| view.format_rows(from, mid, end_ns));
                let b = view.format_rows(mid, to, end_ns);
                (h.join(), b)
            });
            let a = a.unwrap_or_else(|_| view.format_rows(from, mid, end_ns));
            let tp = self.trace_path.clone();
            for buf in [a, b] {
                if let Err(e) = self.trace.write_raw(&buf) {
                    return Err(self.err(&tp, e));
                }
            }
            self.account(to, end_ns)?;
        }
        self.advance(info.committed, end_ns)?;
        let tp = self.trace_path.clone();
        if let Err(e) = self.trace.flush() {
            return Err(self.err(&tp, e));
        }
        let tm = self.timing_path.clone();
        if let Err(e) = self.timing.write_all(&self.tb) {
            return Err(self.err(&tm, e));
        }
        self.tb.clear();
        self.timing.flush().map_err(|e| self.err(&tm, e))?;
        Ok(Rendered {
            stats: self.stats.clone(),
            timing: self.counts.clone(),
            committed: info.committed,
            finished: info.finished,
        })
    }
}

impl TimingCounts {
    fn miss(&mut self, j: u64) {
        self.deadline_misses += 1;
        if self.missed_steps.len() < MISSED_LIST {
            self.missed_steps.push(j);
        }
    }
}

/// Render the log of `dir` (e.g. after the writer died).
pub fn render(dir: &Path) -> Result<(LogInfo, Rendered), RecordError> {
    let v = LogView::open(dir)?;
    let info = v.info();
    let r = v.render(dir)?;
    Ok((info, r))
}
