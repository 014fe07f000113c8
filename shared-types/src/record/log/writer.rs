//! The writer of `record.bin`: [`Recorder`], the one [`Sink`] every run
//! writes its record through.
//!
//! Data path: [`Recorder::create`] makes the file (the header only), maps
//! the whole capacity (the planned steps, or what [`MAX_LOG_BYTES`] holds
//! for a run until stopped), fills the header and allocates the first
//! chunks before tick 0, then starts the grower thread; each record event
//! stores its words into the slot (a sample's presence word last, with
//! release ordering), and [`Sink::step`] advances the committed counter
//! after the step's words. A slot past what is allocated (the grower fell
//! behind) is allocated here, on a cold path; one that cannot be stops
//! the record ([`Recorder::error`]). [`Recorder::finish`] stops the
//! grower, marks the log finished and renders it ([`super::render`]);
//! [`Recorder::follow`] renders on a thread of its own while the run goes.
//! A test-only hook (`tear`, compiled into this crate's unit tests alone)
//! stops the writer between two words of a slot.

use super::grower::grow;
use super::layout::{flag, Header, LogMeta, Slot, HEADER_BYTES, LOG_FILE, MAX_LOG_BYTES};
use super::mapping::Mapping;
use super::reader::LogView;
use super::render::{Rendered, Renderer};
use super::RecordError;
use crate::record::trace::{ActuatorRecord, ControlRecord};
use crate::record::{Missing, Sink};
use crate::scenario::MAX_ORDER;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;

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
    /// Create `dir/record.bin` (and `dir`), for `meta.steps` steps (or,
    /// with [`LogMeta::UNTIL_STOPPED`], as many as [`MAX_LOG_BYTES`]
    /// holds), with its first chunks allocated; starts the grower thread.
    pub fn create(dir: &Path, meta: &LogMeta) -> Result<Recorder, RecordError> {
        let path = dir.join(LOG_FILE);
        let err = |what: &'static str, e: &dyn std::fmt::Display| RecordError::Log {
            what,
            path: crate::text::path(&path),
            reason: e.to_string(),
        };
        // `--out` naming a file is the folder's fault, not the record's.
        let not_folder = dir.ancestors().find(|a| a.exists()).filter(|a| !a.is_dir());
        if let Some(a) = not_folder {
            return Err(RecordError::Folder {
                dir: crate::text::path(dir),
                reason: if a == dir {
                    "it is a file".into()
                } else {
                    format!("{} is a file", crate::text::path(a))
                },
            });
        }
        std::fs::create_dir_all(dir).map_err(|e| err("create", &e))?;
        let n = meta.n.clamp(1, MAX_ORDER);
        let words = super::layout::slot_words(n);
        let slot_bytes = (words * 8) as u64;
        let most = (MAX_LOG_BYTES - HEADER_BYTES as u64) / slot_bytes;
        let capacity = if meta.steps == LogMeta::UNTIL_STOPPED {
            most
        } else if meta.steps <= most {
            meta.steps.max(1)
        } else {
            return Err(err(
                "create",
                &format!(
                    "a run of {} steps needs more than the largest supported record ({} GiB)",
                    meta.steps,
                    MAX_LOG_BYTES >> 30
                ),
            ));
        };
        let len = HEADER_BYTES as u64 + capacity * slot_bytes;
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(true)
            .open(&path)
            .map_err(|e| err("create", &e))?;
        // The header now; the slots as they are allocated. The mapping
        // spans them all, the file only what is allocated.
        file.set_len(HEADER_BYTES as u64)
            .map_err(|e| err("create", &e))?;
        let map = memmap2::MmapOptions::new()
            .len(len as usize)
            .map_raw(&file)
            .map_err(|e| err("map", &e))?;
        // One MiB or 4096 slots per chunk, whichever is more.
        let chunk = ((1u64 << 20) / slot_bytes).max(4096);
        let m = Arc::new(Mapping::new(
            map,
            file,
            path.clone(),
            slot_bytes,
            capacity,
            chunk,
        ));
        m.row_bytes
            .store(super::grower::first_row_bytes(n), Ordering::Relaxed);
        {
            // SAFETY: the header area is ours alone until the log is returned.
            let h = unsafe { &mut *(m.map.as_mut_ptr() as *mut Header) };
            h.fill(meta, n, capacity);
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
            let reason = if self.m.header().steps == LogMeta::UNTIL_STOPPED {
                format!(
                    "it reached the largest supported record ({} GiB, {} steps)",
                    MAX_LOG_BYTES >> 30,
                    self.m.capacity
                )
            } else {
                "beyond the planned steps".into()
            };
            self.fail_grow(j, reason);
            return None;
        }
        let from = self.allocated;
        let to = (j + 1 + self.m.chunk).min(self.m.capacity);
        if let Err(e) = self.m.allocate(from, to) {
            self.fail_grow(j, e);
            return None;
        }
        // The grower fell behind: what it would have dropped, too.
        self.m.release_behind(j);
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
        // From now on the grower keeps the unrendered rows mapped and
        // counts them in the disk the rendering needs.
        self.m.rendered.store(0, Ordering::Release);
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
                    let upto = c.saturating_sub(lag).min(renderer.next() + SLICE);
                    if upto > renderer.next() {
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

#[cfg(test)]
impl Recorder {
    /// The mapping (tests: to drop pages at once, to find a slot).
    pub(super) fn mapping(&self) -> &Arc<Mapping> {
        &self.m
    }

    /// The address of slot j (tests: to arm [`tear`]).
    pub(super) fn slot_ptr(&self, j: u64) -> *mut u64 {
        self.base.wrapping_add(j as usize * self.words)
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

#[inline]
fn put(p: *mut u64, i: usize, v: u64) {
    // SAFETY: callers pass a slot pointer and i < slot_words.
    unsafe { p.add(i).write(v) }
    #[cfg(test)]
    tear::after_put(p, i);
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
        let s = Slot::new(n);
        let Some(p) = self.slot(j) else { return };
        put(p, s.yd(), c.yd.to_bits());
        for i in 0..n {
            put(p, s.z(i), c.z[i].to_bits());
            put(p, s.theta(i), c.theta[i].to_bits());
        }
        put(p, s.iota(), c.iota.to_bits());
        put(p, s.vbar(), c.vbar.to_bits());
        put(p, s.v(), c.v.to_bits());
        publish(p, s.ctrl(), arrival_ns + 1);
    }

    #[inline]
    fn actuator(&mut self, j: u64, arrival_ns: u64, a: &ActuatorRecord, latency_ns: u64) {
        let s = Slot::new(self.n);
        let Some(p) = self.slot(j) else { return };
        put(p, s.varsigma(), a.varsigma.to_bits());
        put(p, s.u(), a.u.to_bits());
        put(p, s.latency(), latency_ns);
        publish(p, s.act(), arrival_ns + 1);
    }

    #[inline]
    fn missing(&mut self, j: u64, what: Missing) {
        let bit = match what {
            Missing::CtrlSkipped => flag::CTRL_SKIPPED,
            Missing::ActSkipped => flag::ACT_SKIPPED,
            Missing::Unknown => flag::UNKNOWN,
            Missing::Control | Missing::Actuator => return,
        };
        let w = Slot::new(self.n).flags();
        let Some(p) = self.slot(j) else { return };
        // SAFETY: slot pointer, index inside the slot.
        let old = unsafe { p.add(w).read() };
        publish(p, w, old | bit);
    }

    #[inline]
    fn step(&mut self, k: u64, sigma: u32, x: &[f64], dw: f64) {
        let n = self.n;
        let s = Slot::new(n);
        let Some(p) = self.slot(k) else { return };
        put(p, Slot::SIGMA, u64::from(sigma));
        for (i, xi) in x.iter().take(n).enumerate() {
            put(p, s.x(i), xi.to_bits());
        }
        put(p, s.dw(), dw.to_bits());
        self.m.header().committed.store(k + 1, Ordering::Release);
    }
}

/// A test-only stop between the words of one slot (the crash tests of
/// `super::tests`); not compiled into the product.
#[cfg(test)]
pub(super) mod tear {
    use std::cell::Cell;

    /// The word's address and what to do there.
    type Armed = Option<(usize, fn())>;

    thread_local! {
        static AT: Cell<Armed> = const { Cell::new(None) };
    }

    /// Call `then` right after word `i` of the slot at `slot` is written
    /// (by this thread).
    pub(in super::super) fn arm(slot: *mut u64, i: usize, then: fn()) {
        AT.set(Some((slot.wrapping_add(i) as usize, then)));
    }

    pub(super) fn after_put(p: *mut u64, i: usize) {
        if let Some((at, then)) = AT.get() {
            if p.wrapping_add(i) as usize == at {
                AT.set(None);
                then();
            }
        }
    }
}
