//! Real-time support shared by the processes: a monotonic clock, an
//! absolute-deadline pacer, pre-sized latency histograms with their JSON and
//! `.hgrm` outputs, and the real-time hygiene switches (CPU pinning,
//! SCHED_FIFO, mlockall).
//!
//! Nothing here allocates after construction: histograms are created with
//! fixed bounds (no auto-resize), so recording is a counter increment.

use hdrhistogram::Histogram;
use std::io::Write;
use std::path::Path;

/// Monotonic clock (CLOCK_MONOTONIC) in ns. System-wide, so stamps taken in
/// different processes on this machine are comparable.
#[inline]
pub fn mono_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into the timespec we own; CLOCK_MONOTONIC
    // is always available on Linux.
    unsafe {
        libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts);
    }
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Sleep until the absolute monotonic time `deadline_ns` (clock_nanosleep
/// with TIMER_ABSTIME, restarted on EINTR).
#[inline]
pub fn sleep_until(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: plain syscall on a timespec we own; a null remainder is
        // allowed with TIMER_ABSTIME.
        let r = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                std::ptr::null_mut(),
            )
        };
        if r != libc::EINTR {
            break;
        }
    }
}

/// Ticks every `period_ns` against absolute deadlines t0 + k·period: sleep
/// until `spin_ns` before the deadline, then spin (yielding) the last stretch.
#[derive(Debug, Clone)]
pub struct Pacer {
    t0: u64,
    period_ns: u64,
    spin_ns: u64,
    k: u64,
}

/// One tick of a [`Pacer`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tick {
    /// Tick index k.
    pub k: u64,
    /// Scheduled wake t0 + k·period [ns, monotonic].
    pub scheduled_ns: u64,
    /// Actual wake [ns, monotonic] (≥ scheduled).
    pub actual_ns: u64,
}

impl Tick {
    /// actual − scheduled [ns].
    pub fn lateness_ns(&self) -> u64 {
        self.actual_ns.saturating_sub(self.scheduled_ns)
    }
}

impl Pacer {
    /// Tick 0 is due at `t0_ns`.
    pub fn new(t0_ns: u64, period_ns: u64, spin_ns: u64) -> Self {
        Pacer {
            t0: t0_ns,
            period_ns: period_ns.max(1),
            spin_ns,
            k: 0,
        }
    }

    /// Scheduled time of tick k.
    #[inline]
    pub fn deadline(&self, k: u64) -> u64 {
        self.t0 + k * self.period_ns
    }

    /// Index of the next tick to be returned.
    pub fn next_index(&self) -> u64 {
        self.k
    }

    /// Wait for the next tick and return it. A late tick returns at once
    /// (ticks are never skipped: the lateness shows in the histogram).
    #[inline]
    pub fn wait(&mut self) -> Tick {
        let k = self.k;
        self.k += 1;
        let due = self.deadline(k);
        let now = mono_ns();
        if now + self.spin_ns < due {
            sleep_until(due - self.spin_ns);
        }
        let mut now = mono_ns();
        let mut spins = 0u32;
        while now < due {
            spins += 1;
            if spins.is_multiple_of(64) {
                std::thread::yield_now();
            } else {
                std::hint::spin_loop();
            }
            now = mono_ns();
        }
        Tick {
            k,
            scheduled_ns: due,
            actual_ns: now,
        }
    }
}

/// Highest value a latency histogram holds: 60 s in ns (larger values saturate).
pub const HIST_MAX_NS: u64 = 60_000_000_000;

/// A latency histogram in ns, pre-sized (1 ns .. 60 s, 3 significant
/// digits), that never allocates when recording.
#[derive(Debug, Clone)]
pub struct LatencyHist {
    h: Histogram<u64>,
}

impl Default for LatencyHist {
    fn default() -> Self {
        Self::new()
    }
}

impl LatencyHist {
    /// Empty histogram (the one allocation happens here).
    pub fn new() -> Self {
        let mut h = Histogram::<u64>::new_with_bounds(1, HIST_MAX_NS, 3)
            .unwrap_or_else(|_| unreachable_hist());
        h.auto(false);
        LatencyHist { h }
    }

    /// Record one value [ns] (clamped to the bounds).
    #[inline]
    pub fn record(&mut self, ns: u64) {
        self.h.saturating_record(ns.clamp(1, HIST_MAX_NS));
    }

    /// Record one value [ns] with coordinated-omission correction for an
    /// expected interval (a value of 3.5 intervals also records 2.5, 1.5,
    /// 0.5 intervals: the samples a stalled loop failed to take).
    #[inline]
    pub fn record_correct(&mut self, ns: u64, interval_ns: u64) {
        let ns = ns.clamp(1, HIST_MAX_NS);
        self.h.saturating_record(ns);
        if interval_ns == 0 || ns <= interval_ns {
            return;
        }
        let mut missing = ns - interval_ns;
        while missing >= interval_ns {
            self.h.saturating_record(missing);
            missing -= interval_ns;
        }
    }

    /// Number of recorded values.
    pub fn count(&self) -> u64 {
        self.h.len()
    }

    /// The underlying histogram.
    pub fn inner(&self) -> &Histogram<u64> {
        &self.h
    }

    /// Value at a quantile in [0, 1] [ns] (0 if empty).
    pub fn quantile(&self, q: f64) -> u64 {
        if self.h.is_empty() {
            0
        } else {
            self.h.value_at_quantile(q)
        }
    }

    /// `{p50, p90, p99, p999, p9999, max, count, mean}` in ns.
    pub fn stats_json(&self) -> serde_json::Value {
        let empty = self.h.is_empty();
        serde_json::json!({
            "p50": self.quantile(0.5),
            "p90": self.quantile(0.9),
            "p99": self.quantile(0.99),
            "p999": self.quantile(0.999),
            "p9999": self.quantile(0.9999),
            "max": if empty { 0 } else { self.h.max() },
            "count": self.h.len(),
            "mean": if empty { 0.0 } else { self.h.mean() },
        })
    }

    /// Merge another histogram into this one.
    pub fn add(&mut self, other: &LatencyHist) {
        // Same bounds on both sides: addition cannot fail.
        let _ = self.h.add(&other.h);
    }

    /// Write the HdrHistogram percentile distribution text format (values in
    /// microseconds), as `HistogramLogProcessor`/the plotter read it.
    pub fn write_hgrm(&self, path: &Path) -> std::io::Result<()> {
        let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
        let scale = 1000.0; // ns -> µs
        writeln!(
            out,
            "{:>12} {:>14} {:>10} {:>14}\n",
            "Value", "Percentile", "TotalCount", "1/(1-Percentile)"
        )?;
        if !self.h.is_empty() {
            let mut total = 0u64;
            for v in self.h.iter_quantiles(5) {
                total += v.count_since_last_iteration();
                let q = v.quantile_iterated_to();
                let value = self.h.highest_equivalent(v.value_iterated_to()) as f64 / scale;
                if q >= 1.0 {
                    writeln!(out, "{value:>12.3} {q:>14.12} {total:>10}")?;
                } else {
                    writeln!(
                        out,
                        "{value:>12.3} {q:>14.12} {total:>10} {:>14.2}",
                        1.0 / (1.0 - q)
                    )?;
                }
            }
        }
        let (mean, sd, max) = if self.h.is_empty() {
            (0.0, 0.0, 0.0)
        } else {
            (
                self.h.mean() / scale,
                self.h.stdev() / scale,
                self.h.max() as f64 / scale,
            )
        };
        writeln!(
            out,
            "#[Mean    = {mean:>12.3}, StdDeviation   = {sd:>12.3}]\n#[Max     = {max:>12.3}, Total count    = {:>12}]\n#[Buckets = {:>12}, SubBuckets     = {:>12}]",
            self.h.len(),
            self.h.buckets(),
            self.h.distinct_values()
        )?;
        out.flush()
    }
}

#[cold]
fn unreachable_hist() -> Histogram<u64> {
    // new_with_bounds(1, 60 s, 3) only fails for invalid bounds, which are
    // constants here; fall back to an auto-resizing histogram regardless.
    let mut h = Histogram::<u64>::new(3).unwrap_or_else(|e| panic!("hdrhistogram: {e}"));
    h.auto(true);
    h
}

/// Real-time hygiene of one process. Each switch is a command-line flag;
/// [`RtConfig::apply`] also always sets the timer slack to 1 ns.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RtConfig {
    /// Pin the process to this core (core_affinity), if any.
    pub cpu: Option<usize>,
    /// SCHED_FIFO priority (1..=99), if any.
    pub fifo_priority: Option<i32>,
    /// Lock current and future pages in memory (mlockall).
    pub mlockall: bool,
}

impl RtConfig {
    /// Apply the settings; return a warning line for each one that could not
    /// be applied (the caller prints them and carries on).
    pub fn apply(&self) -> Vec<String> {
        let mut warnings = Vec::new();
        // Timer slack (default 50 µs) delays every sleep wake-up: ask for 1 ns.
        // SAFETY: prctl with integer arguments only.
        if unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong, 0, 0, 0) } != 0 {
            warnings.push(format!(
                "could not reduce timer slack ({})",
                std::io::Error::last_os_error()
            ));
        }
        if let Some(cpu) = self.cpu {
            let cores = core_affinity::get_core_ids().unwrap_or_default();
            match cores.iter().find(|c| c.id == cpu) {
                Some(core) => {
                    if !core_affinity::set_for_current(*core) {
                        warnings.push(format!("could not pin to CPU {cpu}"));
                    }
                }
                None => warnings.push(format!(
                    "CPU {cpu} does not exist (cores: {:?}); not pinned",
                    cores.iter().map(|c| c.id).collect::<Vec<_>>()
                )),
            }
        }
        if let Some(prio) = self.fifo_priority {
            let param = libc::sched_param {
                sched_priority: prio,
            };
            // SAFETY: sets the scheduling policy of this process (pid 0) with
            // a parameter we own.
            let r = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
            if r != 0 {
                warnings.push(format!(
                    "SCHED_FIFO priority {prio} not permitted ({}); running SCHED_OTHER",
                    std::io::Error::last_os_error()
                ));
            }
        }
        if self.mlockall {
            // SAFETY: plain syscall with flag constants.
            let r = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
            if r != 0 {
                warnings.push(format!(
                    "mlockall failed ({}); pages may fault",
                    std::io::Error::last_os_error()
                ));
            }
        }
        warnings
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coordinated_omission_correction_fills_gaps() {
        let mut h = LatencyHist::new();
        h.record_correct(3_500, 1_000);
        // 3500, 2500, 1500 recorded
        assert_eq!(h.count(), 3);
        let mut h = LatencyHist::new();
        h.record_correct(500, 1_000);
        assert_eq!(h.count(), 1);
    }

    #[test]
    fn stats_of_empty_and_filled() {
        let mut h = LatencyHist::new();
        assert_eq!(h.stats_json()["count"], 0);
        for v in 1..=1000u64 {
            h.record(v * 1000);
        }
        let s = h.stats_json();
        assert_eq!(s["count"], 1000);
        let p50 = s["p50"].as_u64().unwrap_or(0);
        assert!((499_000..=501_000).contains(&p50), "{p50}");
    }

    #[test]
    fn hgrm_file_has_the_standard_shape() {
        let mut h = LatencyHist::new();
        for v in 1..=100u64 {
            h.record(v * 10_000);
        }
        let dir = std::env::temp_dir().join(format!("hgrm-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("tmp");
        let p = dir.join("x.hgrm");
        h.write_hgrm(&p).expect("write");
        let text = std::fs::read_to_string(&p).expect("read");
        assert!(text.starts_with(&format!("{:>12}", "Value")));
        assert!(text.contains("#[Max     ="));
        let last_value_line = text
            .lines()
            .rfind(|l| !l.starts_with('#') && !l.trim().is_empty())
            .unwrap_or("");
        assert!(
            last_value_line.contains("1.000000000000"),
            "{last_value_line}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn pacer_ticks_are_never_early() {
        let mut p = Pacer::new(mono_ns() + 100_000, 200_000, 50_000);
        for _ in 0..5 {
            let t = p.wait();
            assert!(t.actual_ns >= t.scheduled_ns);
        }
        assert_eq!(p.next_index(), 5);
    }
}
