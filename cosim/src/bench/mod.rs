//! `cosim bench`: the latency benchmark (figures, not a test), side by
//! side in one run under random switching (mean dwell 50 ms): the three
//! processes in real time over iceoryx2 and Unix sockets at 1 and 10 kHz
//! with the defaults, the old defaults, the pinned polling variant, the
//! timer-only floor with the loop's own hygiene, cyclictest (rt-tests) as
//! the external floor, lockstep and in-process throughput. It reads every
//! run's typed `summary.json`, writes `bench.json` ([`Bench`]) and
//! `BENCHMARKS.md` (the table, each row's hygiene, the targets as ratios).
//! `--lockstep-study` instead times lockstep configurations side by side
//! ([`lockstep_study`]).

mod error;
pub mod lockstep_study;

pub use error::BenchError;

use crate::launch::{Bins, ProcessFlags};
use serde::{Deserialize, Serialize};
use shared_types::record::hist::HistStats;
use shared_types::record::summary::{Hygiene, HygieneReport, SchedPolicy, Summary};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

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

    /// Read it back.
    pub fn read(p: &Path) -> Result<Self, BenchError> {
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

/// p50, p99, p99.9 and max of a distribution [ns].
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Q4 {
    /// Median.
    pub p50: u64,
    /// 99th percentile.
    pub p99: u64,
    /// 99.9th percentile.
    pub p999: u64,
    /// Largest.
    pub max: u64,
}

impl From<&HistStats> for Q4 {
    fn from(h: &HistStats) -> Self {
        Q4 {
            p50: h.p50,
            p99: h.p99,
            p999: h.p999,
            max: h.max,
        }
    }
}

/// One configuration of the benchmark.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    /// x_k published → u_k received [ns].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loop_latency_ns: Option<Q4>,
    /// From the scheduled tick [ns].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loop_latency_co_ns: Option<Q4>,
    /// Actual − scheduled tick (or cyclictest's wake-up latency) [ns].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tick_lateness_ns: Option<Q4>,
    /// Lockstep round trip [ns].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub round_trip_ns: Option<Q4>,
    /// Deadline misses / steps (missed slots / ticks for the floors).
    pub miss_rate: Option<f64>,
    /// Deadline misses.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub deadline_misses: Option<u64>,
    /// Steps run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steps: Option<u64>,
    /// Steps per second of the run's own loop.
    pub steps_per_s: Option<f64>,
    /// Simulated per wall time.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub real_time_factor: Option<f64>,
    /// How the run ended.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ended_by: Option<String>,
    /// The hygiene in force, one line.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hygiene: Option<String>,
}

/// `bench.json`: entries by configuration key.
pub type Bench = BTreeMap<String, Entry>;

/// One line for a process's hygiene.
pub fn hygiene_line(h: &Hygiene) -> String {
    let mut s = if h.policy == SchedPolicy::Fifo {
        format!("FIFO {}", h.priority)
    } else {
        "OTHER".to_string()
    };
    s += &format!(
        " cpu {}",
        h.cpus
            .iter()
            .map(|c| c.to_string())
            .collect::<Vec<_>>()
            .join(",")
    );
    if h.mlockall {
        s += " mlock";
    }
    if h.pm_qos {
        s += " qos";
    }
    if h.timer_slack_ns <= 1 {
        s += " slack1";
    }
    s
}

/// The three processes' hygiene, one line.
pub fn hygiene_report_line(r: &HygieneReport) -> String {
    format!(
        "plant {} / ctrl {} / act {}",
        hygiene_line(&r.plant),
        hygiene_line(&r.ctrl),
        hygiene_line(&r.act)
    )
}

impl Entry {
    /// The entry of a run's summary.
    pub fn of_summary(s: &Summary) -> Entry {
        let steps_per_s = (s.wall_s > 0.0).then(|| s.steps as f64 / s.wall_s);
        let mut e = Entry {
            miss_rate: Some(s.timing.miss_rate),
            deadline_misses: Some(s.timing.deadline_misses),
            steps: Some(s.steps),
            steps_per_s,
            ended_by: Some(format!("{:?}", s.ended_by).to_lowercase()),
            ..Entry::default()
        };
        if let Some(rt) = &s.realtime {
            e.loop_latency_ns = Some((&rt.latency.loop_latency_ns).into());
            e.loop_latency_co_ns = Some((&rt.latency.loop_latency_co_ns).into());
            e.tick_lateness_ns = Some((&rt.latency.tick_lateness_ns).into());
            e.real_time_factor = Some(rt.real_time_factor);
            e.hygiene = Some(hygiene_report_line(&rt.rt));
        }
        if let Some(l) = &s.lockstep {
            e.round_trip_ns = Some((&l.round_trip_ns).into());
            e.miss_rate = None;
            e.deadline_misses = None;
        }
        e
    }

    /// The entry of a timer floor.
    pub fn of_floor(f: &TimerFloor) -> Entry {
        Entry {
            tick_lateness_ns: Some((&f.tick_lateness_ns).into()),
            miss_rate: Some(f.miss_rate),
            steps_per_s: Some(f.rate_hz),
            hygiene: Some(hygiene_line(&f.hygiene)),
            ..Entry::default()
        }
    }
}

/// How the benchmark runs.
#[derive(Debug, Clone)]
pub struct BenchConfig {
    /// Seconds per real-time run.
    pub seconds: f64,
    /// Output folder.
    pub out: PathBuf,
    /// Where the executables are (plant-proc, ..., cosim, timer-floor).
    pub bin_dir: PathBuf,
    /// The command line, for the report.
    pub command: String,
    /// Write BENCHMARKS.md here (None: do not).
    pub markdown: Option<PathBuf>,
}

fn launch(bins: &Bins, out: &Path, args: &[String]) -> Result<Summary, BenchError> {
    launch_with(bins, out, args, &Placement::default())
}

/// Where the supervisor puts the three and at which priorities (None:
/// the mode's defaults).
#[derive(Debug, Clone, Default)]
pub struct Placement {
    /// CPUs of plant, controller, actuator.
    pub pin: Option<[Vec<usize>; 3]>,
    /// SCHED_FIFO priorities of plant, controller, actuator.
    pub prio: Option<[i32; 3]>,
}

impl Placement {
    /// As `cosim launch` flags (`--pin P:C:A --prio P:C:A`; empty for the defaults).
    pub fn flags(&self) -> String {
        let mut f = Vec::new();
        if let Some(pin) = &self.pin {
            let cpus = pin.each_ref().map(|v| {
                v.iter()
                    .map(ToString::to_string)
                    .collect::<Vec<_>>()
                    .join(",")
            });
            f.push(format!("--pin {}", cpus.join(":")));
        }
        if let Some([p, c, a]) = self.prio {
            f.push(format!("--prio {p}:{c}:{a}"));
        }
        f.join(" ")
    }

    /// Pinned to one CPU each (plant, controller, actuator).
    pub fn pinned([p, c, a]: [usize; 3]) -> Self {
        Placement {
            pin: Some([vec![p], vec![c], vec![a]]),
            prio: None,
        }
    }
}

/// One launch with the supervisor's placement.
fn launch_with(
    bins: &Bins,
    out: &Path,
    args: &[String],
    place: &Placement,
) -> Result<Summary, BenchError> {
    let mut v = args.to_vec();
    v.extend(["--domain".into(), crate::launch::unique_domain()]);
    v.extend(["--out".into(), out.display().to_string()]);
    let mut spec = ProcessFlags::from_args(&v)?.into_spec();
    spec.pin = place.pin.clone();
    spec.prio = place.prio;
    let o = spec.spawn(bins)?.wait();
    if let Some(f) = &o.fault {
        eprintln!("cosim bench: {f}");
    }
    Summary::read(out).map_err(BenchError::Summary)
}

/// The benchmark's workload: example2 under random switching (rate 0.05 /s).
const WORKLOAD: [&str; 4] = ["--scenario", "example2", "--switching", "random:0.05"];

/// The launch flags of the workload in `mode` for `duration_s` simulated seconds.
fn workload(mode: &str, duration_s: f64) -> Vec<String> {
    let mut a = strings(&WORKLOAD);
    a.extend(["--mode", mode, "--duration"].map(String::from));
    a.push(duration_s.to_string());
    a
}

fn strings(a: &[&str]) -> Vec<String> {
    a.iter().map(|s| s.to_string()).collect()
}

/// cyclictest's wake-up latency, if rt-tests is installed: (entry, note).
fn cyclictest(rate_hz: u64, seconds: f64) -> Result<Entry, BenchError> {
    let interval_us = 1_000_000 / rate_hz;
    let loops = (seconds * rate_hz as f64).round() as u64;
    let out = Command::new("cyclictest")
        .args([
            "-m",
            "-p",
            "80",
            "-a",
            "0",
            "-i",
            &interval_us.to_string(),
            "-l",
            &loops.to_string(),
            "-q",
            "-h",
            "20000",
        ])
        .output()
        .map_err(|cause| BenchError::CyclictestAbsent { cause })?;
    if !out.status.success() {
        return Err(BenchError::CyclictestFailed(
            String::from_utf8_lossy(&out.stderr).trim().to_string(),
        ));
    }
    // The histogram: one line per µs bucket, "<us> <count>".
    let text = String::from_utf8_lossy(&out.stdout);
    let mut buckets: Vec<(u64, u64)> = Vec::new();
    let mut max_us = 0u64;
    let mut overflows = 0u64;
    for line in text.lines() {
        let l = line.trim();
        if let Some(rest) = l.strip_prefix("# Max Latencies:") {
            max_us = rest
                .split_whitespace()
                .filter_map(|v| v.parse().ok())
                .max()
                .unwrap_or(0);
        } else if let Some(rest) = l.strip_prefix("# Histogram Overflows:") {
            overflows = rest
                .split_whitespace()
                .filter_map(|v| v.parse::<u64>().ok())
                .sum();
        } else if !l.starts_with('#') {
            let f: Vec<u64> = l
                .split_whitespace()
                .filter_map(|v| v.parse().ok())
                .collect();
            if f.len() >= 2 {
                buckets.push((f[0], f[1]));
            }
        }
    }
    let total: u64 = buckets.iter().map(|b| b.1).sum::<u64>() + overflows;
    if total == 0 {
        return Err(BenchError::CyclictestEmpty);
    }
    let q = |p: f64| -> u64 {
        let rank = ((p * total as f64).ceil() as u64).max(1);
        let mut c = 0;
        for (us, n) in &buckets {
            c += n;
            if c >= rank {
                return us * 1000;
            }
        }
        max_us * 1000
    };
    // A wake-up a whole period late has missed its slot.
    let late: u64 = buckets
        .iter()
        .filter(|(us, _)| *us >= interval_us)
        .map(|b| b.1)
        .sum::<u64>()
        + overflows;
    Ok(Entry {
        tick_lateness_ns: Some(Q4 {
            p50: q(0.5),
            p99: q(0.99),
            p999: q(0.999),
            max: max_us * 1000,
        }),
        miss_rate: Some(late as f64 / total as f64),
        steps_per_s: Some(rate_hz as f64),
        hygiene: Some("FIFO 80 cpu 0 mlock qos (cyclictest -m -p 80 -a 0)".into()),
        ..Entry::default()
    })
}

fn timer_floor(cfg: &BenchConfig, rate: u64, extra: &[&str]) -> Result<Entry, BenchError> {
    let json = cfg.out.join(format!("timer-{rate}.json"));
    let st = Command::new(cfg.bin_dir.join("timer-floor"))
        .args([
            "--rate",
            &rate.to_string(),
            "--seconds",
            &cfg.seconds.to_string(),
            "--json",
        ])
        .arg(&json)
        .args(extra)
        .status()
        .map_err(BenchError::TimerFloorSpawn)?;
    if !st.success() {
        return Err(BenchError::TimerFloorExit(st));
    }
    TimerFloor::read(&json).map(|f| Entry::of_floor(&f))
}

/// One real-time configuration.
struct RtRun {
    /// Key in bench.json.
    key: &'static str,
    /// Launch flags after the workload's.
    flags: Vec<&'static str>,
    /// Simulated seconds per wall second of `--seconds` (the rate scale).
    factor: f64,
    /// The supervisor's placement.
    place: Placement,
}

/// The configurations: the defaults at 1 and 10 kHz over both transports,
/// the old defaults, the priority layouts and CPU placements the defaults
/// were chosen from, and polling peers.
fn realtime_runs() -> Vec<RtRun> {
    let run = |key, flags: &[&'static str], factor, place| RtRun {
        key,
        flags: flags.to_vec(),
        factor,
        place,
    };
    let old = [
        "--no-fifo",
        "--no-pm-qos",
        "--no-pin",
        "--no-timer-slack",
        "--wait",
        "block",
    ];
    // Polling peers: SCHED_OTHER (a FIFO poller would starve its CPU), the
    // plant alone on CPU 0, the peers yielding on CPU 1.
    let polling = ["--no-fifo", "--spin-us", "100000", "--wait", "yield"];
    let polling_10k = [&polling[..], &["--rate-scale", "10"]].concat();
    let polling_10k_uds = [&polling_10k[..], &["--transport", "uds"]].concat();
    let prio = |p| Placement {
        pin: None,
        prio: Some(p),
    };
    let d = Placement::default;
    vec![
        run("iceoryx2-1khz", &[], 1.0, d()),
        run("uds-1khz", &["--transport", "uds"], 1.0, d()),
        run("iceoryx2-1khz-old-defaults", &old, 1.0, d()),
        run("iceoryx2-1khz-plant-above", &[], 1.0, prio([81, 80, 80])),
        run("iceoryx2-1khz-plant-below", &[], 1.0, prio([79, 80, 80])),
        run(
            "iceoryx2-1khz-pin-0:0:0",
            &[],
            1.0,
            Placement::pinned([0, 0, 0]),
        ),
        run(
            "iceoryx2-1khz-pin-0:0:1",
            &[],
            1.0,
            Placement::pinned([0, 0, 1]),
        ),
        run("iceoryx2-10khz", &["--rate-scale", "10"], 10.0, d()),
        run(
            "uds-10khz",
            &["--rate-scale", "10", "--transport", "uds"],
            10.0,
            d(),
        ),
        run(
            "iceoryx2-10khz-pin-0:0:0",
            &["--rate-scale", "10"],
            10.0,
            Placement::pinned([0, 0, 0]),
        ),
        run(
            "iceoryx2-10khz-pinned",
            &polling_10k,
            10.0,
            Placement::pinned([0, 1, 1]),
        ),
        run(
            "uds-10khz-pinned",
            &polling_10k_uds,
            10.0,
            Placement::pinned([0, 1, 1]),
        ),
    ]
}

/// Run the benchmark; returns the figures.
pub fn run(cfg: &BenchConfig) -> Result<Bench, BenchError> {
    std::fs::create_dir_all(&cfg.out).map_err(|source| BenchError::CreateDir {
        path: cfg.out.clone(),
        source,
    })?;
    let bins = Bins::in_dir(&cfg.bin_dir);
    let mut b = Bench::new();
    let secs = cfg.seconds;
    for r in realtime_runs() {
        let key = r.key;
        eprintln!("cosim bench: {key}");
        let mut a = workload("realtime", secs * r.factor);
        a.extend(strings(&r.flags));
        let s = launch_with(&bins, &cfg.out.join(key), &a, &r.place);
        match s {
            Ok(s) => {
                b.insert(key.to_string(), Entry::of_summary(&s));
            }
            Err(e) => eprintln!("cosim bench: {key}: {}", e.line()),
        }
    }
    for (key, rate) in [("timer-1khz", 1000), ("timer-10khz", 10_000)] {
        eprintln!("cosim bench: {key}");
        match timer_floor(cfg, rate, &[]) {
            Ok(e) => {
                b.insert(key.into(), e);
            }
            Err(e) => eprintln!("cosim bench: {key}: {}", e.line()),
        }
    }
    for (key, rate) in [("cyclictest-1khz", 1000), ("cyclictest-10khz", 10_000)] {
        eprintln!("cosim bench: {key}");
        match cyclictest(rate, secs) {
            Ok(e) => {
                b.insert(key.into(), e);
            }
            Err(e) => eprintln!("cosim bench: {key}: {}", e.line()),
        }
    }
    for (key, extra) in [
        ("lockstep-iceoryx2", vec![]),
        ("lockstep-uds", vec!["--transport", "uds"]),
    ] {
        eprintln!("cosim bench: {key}");
        let mut a = workload("lockstep", 100.0);
        a.extend(strings(&extra));
        match launch(&bins, &cfg.out.join(key), &a) {
            Ok(s) => {
                b.insert(key.into(), Entry::of_summary(&s));
            }
            Err(e) => eprintln!("cosim bench: {key}: {}", e.line()),
        }
    }
    eprintln!("cosim bench: in-process");
    let st = Command::new(cfg.bin_dir.join("cosim"))
        .args([
            "sim",
            WORKLOAD[0],
            WORKLOAD[1],
            WORKLOAD[2],
            WORKLOAD[3],
            "--duration",
            "200",
            "--out",
        ])
        .arg(cfg.out.join("in-process"))
        .stdout(std::process::Stdio::null())
        .status();
    if st.is_ok_and(|s| s.success()) {
        if let Ok(s) = Summary::read(&cfg.out.join("in-process")) {
            b.insert("in-process".into(), Entry::of_summary(&s));
        }
    }
    let text = serde_json::to_string_pretty(&b).map_err(|source| BenchError::Serialise {
        what: "bench.json",
        source,
    })? + "\n";
    let path = cfg.out.join("bench.json");
    std::fs::write(&path, text).map_err(|source| BenchError::Write { path, source })?;
    Ok(b)
}

fn us(v: Option<u64>) -> String {
    v.map_or(String::new(), |v| format!("{:.1}", v as f64 / 1000.0))
}

/// The table of the figures.
pub fn table(b: &Bench) -> String {
    let mut t = String::from(
        "| configuration | loop p50 | loop p99 | loop p99.9 | loop max | tick p50 | tick p99 | tick max | miss rate | steps/s | hygiene |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|\n",
    );
    let order = [
        "iceoryx2-1khz",
        "uds-1khz",
        "iceoryx2-1khz-old-defaults",
        "timer-1khz",
        "cyclictest-1khz",
        "iceoryx2-10khz",
        "uds-10khz",
        "iceoryx2-10khz-pinned",
        "uds-10khz-pinned",
        "timer-10khz",
        "cyclictest-10khz",
        "lockstep-iceoryx2",
        "lockstep-uds",
        "in-process",
    ];
    for k in order {
        let Some(e) = b.get(k) else { continue };
        let l = e.loop_latency_ns;
        let tk = e.tick_lateness_ns;
        t += &format!(
            "| {k} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            us(l.map(|q| q.p50)),
            us(l.map(|q| q.p99)),
            us(l.map(|q| q.p999)),
            us(l.map(|q| q.max)),
            us(tk.map(|q| q.p50)),
            us(tk.map(|q| q.p99)),
            us(tk.map(|q| q.max)),
            e.miss_rate.map_or("-".to_string(), |m| format!("{m:.6}")),
            e.steps_per_s.map_or(String::new(), |s| format!("{s:.0}")),
            e.hygiene.clone().unwrap_or_default()
        );
    }
    t
}

fn ratio(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(a), Some(b)) if b > 0.0 => Some(a / b),
        _ => None,
    }
}

/// The targets as ratios from this run.
pub fn targets(b: &Bench) -> String {
    let g = |k: &str| b.get(k);
    let p50 = |k: &str| g(k).and_then(|e| e.loop_latency_ns).map(|q| q.p50 as f64);
    let miss = |k: &str| g(k).and_then(|e| e.miss_rate);
    let cyc = g("cyclictest-1khz")
        .and_then(|e| e.tick_lateness_ns)
        .map(|q| q.p50 as f64);
    let rows = [
        (
            "1 kHz, defaults: miss rate ≤ 1.5 × the timer floor's missed-slot rate",
            ratio(miss("iceoryx2-1khz"), miss("timer-1khz")),
            1.5,
        ),
        (
            "1 kHz, defaults: loop latency p50 ≤ 1.5 × cyclictest's p50",
            ratio(p50("iceoryx2-1khz"), cyc),
            1.5,
        ),
        (
            "10 kHz, defaults: miss rate ≤ 3 × the timer floor's",
            ratio(miss("iceoryx2-10khz"), miss("timer-10khz")),
            3.0,
        ),
        (
            "polling peers (pinned): iceoryx2 loop p50 ≤ 0.6 × the Unix-socket loop p50",
            ratio(p50("iceoryx2-10khz-pinned"), p50("uds-10khz-pinned")),
            0.6,
        ),
    ];
    let mut t = String::from("| target | measured | verdict |\n|---|---:|---|\n");
    for (name, r, limit) in rows {
        let (m, v) = match r {
            None => ("n/a".to_string(), "n/a".to_string()),
            Some(r) if r.is_infinite() || r.is_nan() => (format!("{r}"), "n/a (floor 0)".into()),
            Some(r) if r <= limit => (format!("{r:.2} ×"), "met".into()),
            Some(r) => (
                format!("{r:.2} ×"),
                format!("MISSED ({:.2}× the limit)", r / limit),
            ),
        };
        t += &format!("| {name} | {m} | {v} |\n");
    }
    t
}

/// Write `BENCHMARKS.md`: the header, the table, the targets, and the
/// hand-written notes kept below the marker of the existing file.
pub fn write_markdown(
    path: &Path,
    b: &Bench,
    cfg: &BenchConfig,
    load: (&str, &str),
) -> Result<(), BenchError> {
    const MARKER: &str = "<!-- notes: kept by cosim bench -->";
    let old = std::fs::read_to_string(path).unwrap_or_default();
    let notes = old
        .split_once(MARKER)
        .map(|(_, n)| n.to_string())
        .unwrap_or_default();
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|c| {
            c.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let ncpu = crate::launch::cpu_count();
    let date = Command::new("date")
        .args(["-u", "+%Y-%m-%d %H:%M UTC"])
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    let md = format!(
        "# Benchmarks\n\nReal-time loop latency and jitter of the three-process co-simulation under random switching (mean dwell 50 ms), with the Unix-socket baseline, the timer-only floor (the plant's loop without IPC, with the loop's own hygiene), cyclictest as the external floor, and the lockstep and in-process rates.\n\n- Command: `{}` ({} s per real-time run)\n- Date: {date}\n- Machine: {ncpu} CPUs, {cpu}\n- Load average before / after: {} / {}\n- Raw figures: `bench.json` and every run's `summary.json` and `*.hgrm` in `{}`\n\nLoop latency = x_k published → u_k received by the plant; tick = actual − scheduled wake of the plant's tick (cyclictest: its wake-up latency); µs. A miss is a u_k that did not arrive by tick k+1; for the floors, a wake-up a whole period late. Hygiene per process: FIFO prio / OTHER, CPUs, mlock = mlockall, qos = a PM QoS request holding /dev/cpu_dma_latency at 0, slack1 = 1 ns timer slack.\n\n{}\n## Targets (ratios from this run)\n\n{}\n{MARKER}{notes}",
        cfg.command,
        cfg.seconds,
        load.0,
        load.1,
        cfg.out.display(),
        table(b),
        targets(b),
    );
    std::fs::write(path, md).map_err(|source| BenchError::Write {
        path: path.to_path_buf(),
        source,
    })
}
