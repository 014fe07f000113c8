//! Rendering a log into `trace.csv` and `timing.csv`, with the statistics
//! and the timing counts (deadline misses, late and lost samples, skips)
//! that the summary is made of.
//!
//! Data path: a [`LogView`] gives rows in order ([`LogView::row`]); the
//! [`Renderer`] writes each trace row, adds it to the [`TraceStats`],
//! writes its timing row and counts its fate ([`TimingCounts`]): all at
//! once at the end, or, following a writer, rows far enough behind the
//! committed steps that no sample can still arrive for them; the pages of
//! the rows rendered leave the process as it goes. The result
//! is a [`Rendered`], from which [`Rendered::summary`] builds the
//! `summary.json`.

use super::layout::LogMeta;
use super::mapping::NOT_FOLLOWED;
use super::reader::{LogInfo, LogView};
use super::RecordError;
use crate::record::summary::{RunFacts, RunId, Summary, TimingSummary, TraceStats};
use crate::record::timing::Skipped;
use crate::record::trace::RowWriter;
use crate::record::Divergence;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;

/// Slot indices of the first missed steps listed in the summary.
pub const MISSED_LIST: usize = 10_000;

/// Rows left at the end from which the formatting runs on two threads.
const PARALLEL_TAIL: u64 = 20_000;

/// Rows formatted by each of the two threads at a time.
const HALF_BLOCK: u64 = 32_768;

/// Rows between two drops of the rendered pages.
const RELEASE_EVERY: u64 = 4096;

impl LogView {
    /// Write `dir/trace.csv` and `dir/timing.csv` from the committed steps.
    pub fn render(self, dir: &Path) -> Result<Rendered, RecordError> {
        let mut r = Renderer::new(self, dir)?;
        r.finish()
    }
}

/// Renders a log into `trace.csv` and `timing.csv`, row by row: all at
/// once at the end, or (following a writer) rows far enough behind the
/// committed steps that no sample can still arrive for them.
pub(crate) struct Renderer {
    view: LogView,
    trace: RowWriter<File>,
    timing: std::io::BufWriter<File>,
    trace_path: PathBuf,
    timing_path: PathBuf,
    stats: TraceStats,
    counts: TimingCounts,
    next: u64,
    /// Rows whose pages this renderer has dropped.
    released: u64,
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
    pub(crate) fn new(view: LogView, dir: &Path) -> Result<Renderer, RecordError> {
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
        writeln!(timing, "{}", crate::record::timing::HEADER).map_err(|e| rerr(&timing_path, e))?;
        let info = view.info();
        // z1 statistics cover the second half of the planned run; of a run
        // without a planned length, the second half of what it committed
        // so far.
        let steps = match info.meta.steps {
            LogMeta::UNTIL_STOPPED => info.committed,
            k => k,
        };
        Ok(Renderer {
            stats: TraceStats::new(steps as f64 * info.meta.dt),
            counts: TimingCounts::default(),
            next: 0,
            released: 0,
            tb: Vec::with_capacity((1 << 20) + 256),
            trace,
            timing,
            trace_path,
            timing_path,
            view,
        })
    }

    /// The first row not rendered yet.
    pub(crate) fn next(&self) -> u64 {
        self.next
    }

    fn err(&self, path: &Path, e: std::io::Error) -> RecordError {
        RecordError::Render {
            path: crate::text::path(path),
            reason: e.to_string(),
            log: crate::text::path(&self.view.m.path),
        }
    }

    /// Render rows up to `upto` (excluded), with the arrivals before `end_ns`.
    pub(crate) fn advance(&mut self, upto: u64, end_ns: u64) -> Result<(), RecordError> {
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
            crate::record::timing::push_row(&mut self.tb, &timing);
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
            if self.next.is_multiple_of(RELEASE_EVERY) {
                self.done_upto(self.next);
            }
        }
        Ok(())
    }

    /// Rows before `j` are rendered: say so to the grower, and drop their
    /// pages.
    fn done_upto(&mut self, j: u64) {
        let m = &self.view.m;
        if m.rendered.load(Ordering::Relaxed) != NOT_FOLLOWED {
            m.rendered.store(j, Ordering::Release);
        }
        // Its own range: pages the writer's side dropped fault back in
        // when they are read.
        m.release(self.released, j);
        self.released = j;
    }

    /// Render the rest of the committed steps and close both files.
    pub(crate) fn finish(&mut self) -> Result<Rendered, RecordError> {
        use std::io::Write;
        let info = self.view.info();
        let end_ns = info.committed.saturating_mul(info.meta.dt_ns);
        let left = info.committed.saturating_sub(self.next);
        if left >= PARALLEL_TAIL {
            // The formatting of a long rest on both CPUs, a block at a
            // time (so the memory it takes does not grow with the rest);
            // the accounting (sums in row order) stays on this thread.
            let tp = self.trace_path.clone();
            while self.next < info.committed {
                let from = self.next;
                let to = (from + 2 * HALF_BLOCK).min(info.committed);
                let mid = from + (to - from) / 2;
                let view = &self.view;
                let (a, b) = std::thread::scope(|sc| {
                    let h = sc.spawn(|| view.format_rows(from, mid, end_ns));
                    let b = view.format_rows(mid, to, end_ns);
                    (h.join(), b)
                });
                let a = a.unwrap_or_else(|_| view.format_rows(from, mid, end_ns));
                for buf in [a, b] {
                    if let Err(e) = self.trace.write_raw(&buf) {
                        return Err(self.err(&tp, e));
                    }
                }
                self.account(to, end_ns)?;
                self.done_upto(to);
            }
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
    /// The summary of this record of a run of scenario `s`.
    pub fn summary(
        &self,
        s: &crate::Scenario,
        divergence: Option<&Divergence>,
        f: RunFacts<'_>,
    ) -> Summary {
        self.summary_of(&RunId::of(s), divergence, f)
    }

    /// The summary of this record of run `id` (a record whose scenario is
    /// known only by its header, after a crash).
    pub fn summary_of(
        &self,
        id: &RunId,
        divergence: Option<&Divergence>,
        f: RunFacts<'_>,
    ) -> Summary {
        let timing = self.timing.summary(self.committed, f.actuation, f.latency);
        Summary::assemble(id, &self.stats, timing, divergence, f)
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
    pub(crate) fn summary(
        &self,
        steps: u64,
        actuation: crate::latency::Actuation,
        latency: &str,
    ) -> TimingSummary {
        TimingSummary {
            actuation,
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
