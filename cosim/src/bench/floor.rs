//! The floors the loop is held to, measured without IPC or model.
//!
//! **cyclictest** (rt-tests), the external floor of the CPUs a loop uses:
//! one thread on each CPU (`-t N -a LIST`), all at the loop's FIFO 80, with
//! aligned start times (`--aligned=0`, so period p is the same wall slot on
//! every thread), for `-D` seconds at the loop's period; `-v` prints every
//! wake-up latency (`thread:cycle:µs`), the histogram (`--histfile`) checks
//! that none was lost. cyclictest skips the deadlines a late wake-up has
//! passed (a stall of L counts once), while the plant's pacer and
//! `timer-floor` never skip (a stall of L makes ⌊L/T⌋ slots late), so the
//! samples are laid out on the period grid: a sample of latency L at slot p
//! makes slots p..p+⌊L/T⌋−1 late and the next sample is at slot p+1+⌊L/T⌋.
//! The floor of a CPU set is then the fraction of slots in which ANY of its
//! threads woke a whole period late or more (the plant's miss, counted the
//! plant's way), and its wake-up latency per slot the largest over its
//! threads that woke for that slot.
//!
//! **timer-floor** (`cosim/src/bin/timer-floor.rs`): the plant's own pacer
//! and hygiene alone.
//!
//! Data path: cyclictest's stdout and histogram file → [`Cyclictest`] (per
//! thread, per slot) → [`Cyclictest::floor`] of a CPU set → an [`Entry`];
//! `timer-floor --json` → [`TimerFloor`] → an [`Entry`].

use super::entry::{hygiene_line, Entry, Q4};
use super::BenchError;
use serde::{Deserialize, Serialize};
use shared_types::record::hist::HistStats;
use shared_types::record::summary::Hygiene;
use std::path::Path;
use std::process::Command;

/// The loop's FIFO priority, at which cyclictest's threads run.
const PRIORITY: &str = "80";
/// cyclictest's histogram range [µs] (longer latencies are overflows).
const HIST_MAX_US: u64 = 20_000;

/// One cyclictest run: every thread's wake-ups laid out on the period grid.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Cyclictest {
    /// Rate [Hz].
    pub rate_hz: u64,
    /// Period [µs].
    pub period_us: u64,
    /// The CPU of each thread.
    pub cpus: Vec<usize>,
    /// Per thread, per slot: the wake-up latency [µs] if the thread woke
    /// for that slot (None: a stall made it skip the slot).
    pub slots: Vec<Vec<Option<u64>>>,
    /// Per thread, per slot: whether the slot's wake-up came a whole period
    /// late or more (or never, the slot skipped while a stall lasted).
    pub late: Vec<Vec<bool>>,
}

/// Run cyclictest at `rate_hz` for `seconds` with one thread on each of
/// `cpus`, its histogram into the file `hist`.
pub(crate) fn run_cyclictest(
    rate_hz: u64,
    seconds: f64,
    cpus: &[usize],
    hist: &Path,
) -> Result<Cyclictest, BenchError> {
    let period_us = 1_000_000 / rate_hz.max(1);
    let out = Command::new("cyclictest")
        .args(cyclictest_args(period_us, seconds, cpus))
        .arg(format!("--histfile={}", hist.display()))
        .output()
        .map_err(|cause| BenchError::CyclictestAbsent { cause })?;
    if !out.status.success() {
        return Err(BenchError::CyclictestFailed(
            String::from_utf8_lossy(&out.stderr).trim().to_string(),
        ));
    }
    let samples = parse_verbose(&String::from_utf8_lossy(&out.stdout), cpus.len())?;
    let text = std::fs::read_to_string(hist).map_err(|source| BenchError::Read {
        path: hist.to_path_buf(),
        source,
    })?;
    check_against_histogram(&samples, &parse_histogram(&text, cpus.len())?, rate_hz)?;
    Ok(Cyclictest::from_samples(rate_hz, cpus, &samples))
}

/// The flags (without `--histfile`): `-m -q -t N -a LIST --aligned=0 -p 80
/// -i PERIOD -D SECONDS --histogram=MAX -v`.
pub(crate) fn cyclictest_args(period_us: u64, seconds: f64, cpus: &[usize]) -> Vec<String> {
    let secs = (seconds.ceil() as u64).max(1);
    [
        "-m".to_string(),
        "-q".into(),
        "-t".into(),
        cpus.len().to_string(),
        "-a".into(),
        cpu_list(cpus),
        "--aligned=0".into(),
        "-p".into(),
        PRIORITY.into(),
        "-i".into(),
        period_us.to_string(),
        "-D".into(),
        secs.to_string(),
        format!("--histogram={HIST_MAX_US}"),
        "-v".into(),
    ]
    .into()
}

/// `0,1,3`.
pub(crate) fn cpu_list(cpus: &[usize]) -> String {
    cpus.iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join(",")
}

/// The `thread:cycle:µs` lines of `-v`: per thread, its latencies in cycle
/// order (other lines are cyclictest's header and are skipped).
fn parse_verbose(text: &str, threads: usize) -> Result<Vec<Vec<u64>>, BenchError> {
    let mut samples: Vec<Vec<u64>> = vec![Vec::new(); threads];
    for line in text.lines() {
        let f: Vec<&str> = line.split(':').map(str::trim).collect();
        let [t, c, v] = f[..] else { continue };
        let (Ok(t), Ok(c), Ok(v)) = (t.parse::<usize>(), c.parse::<usize>(), v.parse::<u64>())
        else {
            continue;
        };
        let Some(s) = samples.get_mut(t) else {
            return Err(BenchError::CyclictestOutput(format!(
                "a sample of thread {t}, but {threads} threads ran"
            )));
        };
        if c != s.len() {
            return Err(BenchError::CyclictestOutput(format!(
                "thread {t}: cycle {c} after {} samples (the verbose output lost samples)",
                s.len()
            )));
        }
        s.push(v);
    }
    if samples.iter().any(Vec::is_empty) {
        return Err(BenchError::CyclictestEmpty);
    }
    Ok(samples)
}

/// Per thread: (count per µs bucket below the range, overflows).
type Histogram = Vec<(Vec<u64>, u64)>;

/// The histogram file: `BUCKET COUNT COUNT…` lines, then `# Histogram
/// Overflows: N N…`.
fn parse_histogram(text: &str, threads: usize) -> Result<Histogram, BenchError> {
    let mut h: Histogram = vec![(vec![0; HIST_MAX_US as usize], 0); threads];
    for line in text.lines() {
        let l = line.trim();
        if let Some(rest) = l.strip_prefix("# Histogram Overflows:") {
            for (t, v) in rest.split_whitespace().enumerate().take(threads) {
                h[t].1 = v.parse().unwrap_or(0);
            }
            continue;
        }
        if l.starts_with('#') {
            continue;
        }
        let f: Vec<u64> = l
            .split_whitespace()
            .filter_map(|v| v.parse().ok())
            .collect();
        if let Some((&us, counts)) = f.split_first() {
            for (t, n) in counts.iter().enumerate().take(threads) {
                if let Some(b) = h[t].0.get_mut(us as usize) {
                    *b = *n;
                }
            }
        }
    }
    Ok(h)
}

/// The verbose samples must agree with cyclictest's own histogram: every
/// bucket at most its count there, and none missing but the last few
/// (cyclictest does not print the samples of its last 10 ms under `-q`
/// with a histogram). A sample lost in `-v`'s buffer would change the
/// floor unseen.
fn check_against_histogram(
    samples: &[Vec<u64>],
    h: &Histogram,
    rate_hz: u64,
) -> Result<(), BenchError> {
    // The samples of 100 ms, ten times what the last print can miss.
    let tail = (rate_hz / 10).max(10);
    for (t, (s, (buckets, overflows))) in samples.iter().zip(h).enumerate() {
        let mut mine = vec![0u64; buckets.len()];
        let mut over = 0u64;
        for &v in s {
            match mine.get_mut(v as usize) {
                Some(b) => *b += 1,
                None => over += 1,
            }
        }
        let theirs = buckets.iter().sum::<u64>() + overflows;
        let within = mine.iter().zip(buckets).all(|(m, b)| m <= b) && over <= *overflows;
        if !within || theirs.saturating_sub(s.len() as u64) > tail {
            return Err(BenchError::CyclictestOutput(format!(
                "thread {t}: the verbose samples do not agree with cyclictest's histogram ({} samples, {theirs} in the histogram)",
                s.len()
            )));
        }
    }
    Ok(())
}

impl Cyclictest {
    /// Lay every thread's samples (latencies [µs] in cycle order) out on
    /// the period grid, cut to the slots every thread covered.
    pub(crate) fn from_samples(rate_hz: u64, cpus: &[usize], samples: &[Vec<u64>]) -> Cyclictest {
        let period_us = 1_000_000 / rate_hz.max(1);
        let mut slots = Vec::new();
        let mut late = Vec::new();
        for s in samples {
            let (sl, lt) = grid(s, period_us);
            slots.push(sl);
            late.push(lt);
        }
        let span = slots.iter().map(Vec::len).min().unwrap_or(0);
        for v in &mut slots {
            v.truncate(span);
        }
        for v in &mut late {
            v.truncate(span);
        }
        Cyclictest {
            rate_hz,
            period_us,
            cpus: cpus.to_vec(),
            slots,
            late,
        }
    }

    /// Slots covered by every thread.
    pub(crate) fn span(&self) -> usize {
        self.late.first().map_or(0, Vec::len)
    }

    /// The floor of the CPUs `cpus` (each must have had a thread; None
    /// otherwise): the slots in which any of them was late, and the
    /// per-slot largest wake-up latency over them.
    pub(crate) fn floor(&self, cpus: &[usize]) -> Option<Entry> {
        let threads: Vec<usize> = cpus
            .iter()
            .map(|c| self.cpus.iter().position(|x| x == c))
            .collect::<Option<_>>()?;
        let span = self.span();
        if threads.is_empty() || span == 0 {
            return None;
        }
        let mut missed = 0u64;
        let mut worst: Vec<u64> = Vec::with_capacity(span);
        for p in 0..span {
            if threads.iter().any(|&t| self.late[t][p]) {
                missed += 1;
            }
            if let Some(w) = threads.iter().filter_map(|&t| self.slots[t][p]).max() {
                worst.push(w);
            }
        }
        worst.sort_unstable();
        let q = |p: f64| -> u64 {
            let rank = ((p * worst.len() as f64).ceil() as usize).max(1);
            worst.get(rank - 1).copied().unwrap_or(0) * 1000
        };
        Some(Entry {
            tick_lateness_ns: Some(Q4 {
                p50: q(0.5),
                p99: q(0.99),
                p999: q(0.999),
                max: worst.last().copied().unwrap_or(0) * 1000,
            }),
            miss_rate: Some(missed as f64 / span as f64),
            deadline_misses: Some(missed),
            steps: Some(span as u64),
            steps_per_s: Some(self.rate_hz as f64),
            hygiene: Some(format!(
                "FIFO {PRIORITY} cpu {} mlock qos (cyclictest, {} thread{})",
                cpu_list(cpus),
                cpus.len(),
                if cpus.len() == 1 { "" } else { "s" }
            )),
            cpus: Some(cpus.to_vec()),
            ..Entry::default()
        })
    }
}

/// One thread's samples on the period grid: per slot its latency (None
/// where skipped) and whether it was a whole period late.
fn grid(samples: &[u64], period_us: u64) -> (Vec<Option<u64>>, Vec<bool>) {
    let t = period_us.max(1);
    let mut slots = Vec::with_capacity(samples.len());
    let mut late = Vec::with_capacity(samples.len());
    for &l in samples {
        let lost = (l / t) as usize;
        slots.push(Some(l));
        slots.extend(std::iter::repeat_n(None, lost));
        // Slots p..p+lost−1 woke a whole period late or more; slot p+lost
        // (woken with this same wake-up, at l − lost·T < T) did not.
        late.extend(std::iter::repeat_n(true, lost));
        late.push(false);
    }
    (slots, late)
}

/// What `timer-floor --json` writes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TimerFloor {
    /// Tick rate [Hz].
    pub rate_hz: f64,
    /// Ticks run.
    pub ticks: u64,
    /// Spin before each deadline [µs].
    pub spin_us: u64,
    /// Actual − scheduled wake [ns] (coordinated-omission corrected).
    pub tick_lateness_ns: HistStats,
    /// Between consecutive wakes [ns].
    pub period_ns: HistStats,
    /// Missed slots / ticks.
    pub miss_rate: f64,
    /// Wake-ups a whole period late.
    pub missed_slots: u64,
    /// The hygiene in force (the plant's).
    pub hygiene: Hygiene,
}

impl TimerFloor {
    /// Write it as JSON.
    pub fn write(&self, p: &Path) -> std::io::Result<()> {
        let t = serde_json::to_string_pretty(self).map_err(std::io::Error::other)?;
        std::fs::write(p, t + "\n")
    }

    /// Its bench entry.
    pub(crate) fn entry(&self) -> Entry {
        Entry {
            tick_lateness_ns: Some((&self.tick_lateness_ns).into()),
            miss_rate: Some(self.miss_rate),
            deadline_misses: Some(self.missed_slots),
            steps: Some(self.ticks),
            steps_per_s: Some(self.rate_hz),
            hygiene: Some(hygiene_line(&self.hygiene)),
            cpus: Some(self.hygiene.cpus.clone()),
            ..Entry::default()
        }
    }

    /// Read it back.
    pub(crate) fn read(p: &Path) -> Result<Self, BenchError> {
        let t = std::fs::read_to_string(p).map_err(|source| BenchError::Read {
            path: p.to_path_buf(),
            source,
        })?;
        serde_json::from_str(&t).map_err(|source| BenchError::Json {
            path: p.to_path_buf(),
            source,
        })
    }
}

/// Run `timer-floor` (beside the benchmark's executables) at `rate` for
/// `seconds`, its JSON into `json`.
pub(crate) fn run_timer_floor(
    bin_dir: &Path,
    rate: u64,
    seconds: f64,
    json: &Path,
) -> Result<Entry, BenchError> {
    let st = Command::new(bin_dir.join("timer-floor"))
        .args([
            "--rate",
            &rate.to_string(),
            "--seconds",
            &seconds.to_string(),
            "--json",
        ])
        .arg(json)
        .stdout(std::process::Stdio::null())
        .status()
        .map_err(BenchError::TimerFloorSpawn)?;
    if !st.success() {
        return Err(BenchError::TimerFloorExit(st));
    }
    TimerFloor::read(json).map(|f| f.entry())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A stall is one late sample in cyclictest (it skips the deadlines
    /// the stall passed) but ⌊L/T⌋ late slots on the grid, as the plant and
    /// timer-floor count them; the floor of two CPUs counts a slot late on
    /// either once.
    #[test]
    fn stalls_count_their_slots_and_either_cpu_misses() {
        // 1 kHz: CPU 0 stalls 3.5 ms at its 2nd wake-up; CPU 1 1.2 ms at
        // its 4th.
        let s0 = vec![20, 3500, 30, 20, 20, 20, 20, 20];
        let s1 = vec![20, 20, 20, 1200, 20, 20, 20, 20, 20, 20];
        let c = Cyclictest::from_samples(1000, &[0, 1], &[s0, s1]);
        // CPU 0: slots 0, 1(3500: slots 1..=3 late, 2..=4 skipped), 5..
        assert_eq!(c.late[0][..6], [false, true, true, true, false, false]);
        assert_eq!(
            c.slots[0][..6],
            [Some(20), Some(3500), None, None, None, Some(30)]
        );
        // CPU 1: slot 3 late (1200), slot 4 skipped.
        assert_eq!(c.late[1][..6], [false, false, false, true, false, false]);
        assert_eq!(c.span(), 11);
        let f0 = c.floor(&[0]).expect("cpu 0");
        assert_eq!(f0.deadline_misses, Some(3));
        let both = c.floor(&[0, 1]).expect("both");
        assert_eq!(
            both.deadline_misses,
            Some(3),
            "slot 3 is late on both: once"
        );
        assert_eq!(both.steps, Some(11));
        assert_eq!(both.tick_lateness_ns.map(|q| q.max), Some(3_500_000));
        assert!(c.floor(&[2]).is_none(), "no thread on CPU 2");
    }

    #[test]
    fn verbose_lines_are_read_and_checked_against_the_histogram() {
        let text = "# /dev/cpu_dma_latency set to 0us\nThread 0 Interval: 1000\n       0:       0:      17\n       1:       0:      12\n       0:       1:   25000\n       1:       1:      13\n";
        let s = parse_verbose(text, 2).expect("reads");
        assert_eq!(s, vec![vec![17, 25000], vec![12, 13]]);
        let mut hist = String::from("# Histogram\n");
        for us in 0..HIST_MAX_US {
            let n0 = u64::from(us == 17);
            let n1 = u64::from(us == 12 || us == 13);
            hist += &format!("{us:06} {n0:06}\t{n1:06}\n");
        }
        hist += "# Histogram Overflows: 00001 00000\n";
        let h = parse_histogram(&hist, 2).expect("reads");
        check_against_histogram(&s, &h, 1000).expect("consistent");
        // The last samples may be missing from -v, no more.
        check_against_histogram(&[vec![17], vec![12, 13]], &h, 1000).expect("a short tail");
        let lost = parse_verbose("0:0:17\n0:2:12\n", 1).expect_err("a gap");
        assert!(lost.line().contains("lost samples"));
        let mut other = s.clone();
        other[1][0] = 14;
        assert!(check_against_histogram(&other, &h, 1000).is_err());
        let mut many = String::from("# Histogram\n");
        for us in 0..HIST_MAX_US {
            many += &format!("{us:06} {:06}\n", if us == 17 { 500 } else { 0 });
        }
        let h1 = parse_histogram(&many, 1).expect("reads");
        assert!(
            check_against_histogram(&[vec![17; 300]], &h1, 1000).is_err(),
            "200 of 500 missing is more than a tail"
        );
    }

    #[test]
    fn flags_are_those_of_the_floor() {
        assert_eq!(
            cyclictest_args(100, 2.5, &[0, 1]).join(" "),
            "-m -q -t 2 -a 0,1 --aligned=0 -p 80 -i 100 -D 3 --histogram=20000 -v"
        );
    }
}
