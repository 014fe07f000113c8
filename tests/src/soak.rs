//! The soak: one long real-time run of the three processes under the
//! supervisor, sampled every few seconds for resident memory and open file
//! descriptors, judged for growth.
//!
//! Data path: [`run`] starts the run ([`cosim::launch`]), waits for tick 0,
//! then every [`SoakConfig::every`] reads `/proc/PID/status` (VmRSS,
//! RssAnon, RssFile, RssShmem), `/proc/PID/smaps` (the resident part of the
//! plant's mapped record, `record.bin`) and `/proc/PID/fd` of each process
//! (`probe`), appends the samples to `DIR/soak.csv`, and stops sampling
//! when the step loop is done or a process ended. `judge` turns the
//! samples into one [`Verdict`] per process.
//!
//! Growth, defined so that it is robust to single-sample noise and to what
//! the run plans to hold:
//!
//! - the memory judged is VmRSS less the resident pages of the plant's
//!   record mapping (the record is the run's output; its pages are mapped
//!   and locked by design, one slot a step);
//! - "after warm-up" is the median of the first [`MEDIAN_OF`] samples at or
//!   after the warm-up, "end" the median of the last [`MEDIAN_OF`] samples;
//!   growth = end − after warm-up;
//! - memory growth is allowed up to `SLACK_KB` + `SLACK_FRACTION` of the
//!   after-warm-up value, for every process alike (the plant's skip chains
//!   are a fixed window, allocated before the loop);
//! - descriptor growth is allowed up to `FD_SLACK`.

use cosim::launch::{Bins, LaunchOutcome};
use shared_types::services::Role;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Samples whose median is one figure (after warm-up, end).
pub const MEDIAN_OF: usize = 3;
/// Memory growth allowed whatever the size [KiB].
pub(crate) const SLACK_KB: i64 = 2048;
/// Memory growth allowed as a fraction of the after-warm-up value.
pub(crate) const SLACK_FRACTION: f64 = 0.01;
/// Descriptor growth allowed.
pub(crate) const FD_SLACK: i64 = 2;

/// What to soak.
#[derive(Debug, Clone)]
pub struct SoakConfig {
    /// Length of the run [min] (> 0).
    pub minutes: f64,
    /// Sampling period.
    pub every: Duration,
    /// Samples before this time after tick 0 are warm-up.
    pub warmup: Duration,
    /// Run folder (samples in `soak.csv` there).
    pub out: PathBuf,
    /// Built-in scenario name or path.
    pub scenario: String,
    /// Wall rate over the scenario's (`--rate-scale`: 10 runs example2's
    /// 1 kHz at 10 kHz).
    pub rate_scale: f64,
}

impl SoakConfig {
    /// `minutes` of real time in `out`, sampled every 10 s, warm-up
    /// min(60 s, a quarter of the run).
    pub fn new(minutes: f64, rate_scale: f64, out: PathBuf) -> Result<SoakConfig, String> {
        if !(minutes.is_finite() && minutes > 0.0 && minutes <= 10_000.0) {
            return Err(format!(
                "--minutes {minutes}: expected a number of minutes in (0, 10000]"
            ));
        }
        if !(rate_scale.is_finite() && rate_scale > 0.0 && rate_scale <= 100.0) {
            return Err(format!(
                "--rate-scale {rate_scale}: expected a number in (0, 100]"
            ));
        }
        Ok(SoakConfig {
            minutes,
            every: Duration::from_secs(10),
            warmup: Duration::from_secs_f64((minutes * 60.0 / 4.0).min(60.0)),
            out,
            scenario: "example2".into(),
            rate_scale,
        })
    }
}

/// What one process held at one moment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Probe {
    /// VmRSS [KiB].
    pub vm_rss_kb: u64,
    /// RssAnon [KiB].
    pub rss_anon_kb: u64,
    /// RssFile [KiB].
    pub rss_file_kb: u64,
    /// RssShmem [KiB].
    pub rss_shmem_kb: u64,
    /// Resident part of the mapping of `record.bin` [KiB] (0 if none).
    pub record_kb: u64,
    /// Open file descriptors.
    pub fds: u64,
}

impl Probe {
    /// The memory judged for growth: VmRSS less the record [KiB].
    pub(crate) fn judged_kb(&self) -> i64 {
        self.vm_rss_kb as i64 - self.record_kb as i64
    }
}

/// One sample of one process.
#[derive(Debug, Clone, Copy)]
pub struct Sample {
    /// Time since tick 0 was seen [s].
    pub t_s: f64,
    /// Steps committed by the plant then.
    pub step: u64,
    /// Which process.
    pub role: Role,
    /// Its pid.
    pub pid: u32,
    /// What it held.
    pub probe: Probe,
}

/// Read what process `pid` holds; an ended process is an error.
pub(crate) fn probe(pid: u32) -> Result<Probe, String> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status"))
        .map_err(|e| format!("/proc/{pid}/status: {e}"))?;
    let field = |name: &str| -> u64 {
        status
            .lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|rest| rest.split_whitespace().next())
            .and_then(|v| v.parse().ok())
            .unwrap_or(0)
    };
    let fds = std::fs::read_dir(format!("/proc/{pid}/fd"))
        .map_err(|e| format!("/proc/{pid}/fd: {e}"))?
        .count() as u64;
    Ok(Probe {
        vm_rss_kb: field("VmRSS:"),
        rss_anon_kb: field("RssAnon:"),
        rss_file_kb: field("RssFile:"),
        rss_shmem_kb: field("RssShmem:"),
        record_kb: record_rss_kb(pid),
        fds,
    })
}

/// The resident KiB of the mappings of a `record.bin` in `/proc/PID/smaps`.
fn record_rss_kb(pid: u32) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/smaps"))
        .map_or(0, |smaps| shared_types::record::log::resident_kb(&smaps))
}

/// The header of `soak.csv`.
pub(crate) const CSV_HEADER: &str =
    "t_s,step,process,pid,vm_rss_kb,rss_anon_kb,rss_file_kb,rss_shmem_kb,record_rss_kb,fds";

impl Sample {
    /// One row of `soak.csv`.
    pub(crate) fn csv(&self) -> String {
        let p = &self.probe;
        format!(
            "{:.1},{},{},{},{},{},{},{},{},{}",
            self.t_s,
            self.step,
            self.role.process_name(),
            self.pid,
            p.vm_rss_kb,
            p.rss_anon_kb,
            p.rss_file_kb,
            p.rss_shmem_kb,
            p.record_kb,
            p.fds
        )
    }
}

/// The figures of one process and whether it grew.
#[derive(Debug, Clone)]
pub struct Verdict {
    /// Which process.
    pub role: Role,
    /// The first sample after tick 0.
    pub start: Probe,
    /// Median after warm-up (per field).
    pub warm: Probe,
    /// Median of the last samples (per field).
    pub end: Probe,
    /// Judged memory growth, end − after warm-up [KiB].
    pub growth_kb: i64,
    /// Largest judged memory of any sample after warm-up, less after warm-up [KiB].
    pub max_growth_kb: i64,
    /// Judged memory growth allowed [KiB].
    pub allowed_kb: i64,
    /// Descriptor growth, end − after warm-up.
    pub fd_growth: i64,
    /// Samples after warm-up.
    pub samples: usize,
}

impl Verdict {
    /// Whether neither memory nor descriptors grew past their slack.
    pub(crate) fn passed(&self) -> bool {
        self.growth_kb <= self.allowed_kb && self.fd_growth <= FD_SLACK
    }
}

fn median(mut v: Vec<u64>) -> u64 {
    v.sort_unstable();
    v.get(v.len() / 2).copied().unwrap_or(0)
}

fn median_probe(s: &[&Sample]) -> Probe {
    let m = |f: fn(&Probe) -> u64| median(s.iter().map(|x| f(&x.probe)).collect());
    Probe {
        vm_rss_kb: m(|p| p.vm_rss_kb),
        rss_anon_kb: m(|p| p.rss_anon_kb),
        rss_file_kb: m(|p| p.rss_file_kb),
        rss_shmem_kb: m(|p| p.rss_shmem_kb),
        record_kb: m(|p| p.record_kb),
        fds: m(|p| p.fds),
    }
}

/// Judge the samples of each process (module doc); an error for a process
/// with fewer than 2 × [`MEDIAN_OF`] samples after warm-up.
pub(crate) fn judge(samples: &[Sample], warmup: Duration) -> Vec<Result<Verdict, String>> {
    Role::ALL
        .iter()
        .map(|&role| {
            let all: Vec<&Sample> = samples.iter().filter(|s| s.role == role).collect();
            let after: Vec<&Sample> = all
                .iter()
                .copied()
                .filter(|s| s.t_s >= warmup.as_secs_f64())
                .collect();
            if after.len() < 2 * MEDIAN_OF {
                return Err(format!(
                    "{}: {} samples after the warm-up of {:?}; need {} (run longer)",
                    role.process_name(),
                    after.len(),
                    warmup,
                    2 * MEDIAN_OF
                ));
            }
            let head = &after[..MEDIAN_OF];
            let tail = &after[after.len() - MEDIAN_OF..];
            let warm = median_probe(head);
            let end = median_probe(tail);
            let judged = |s: &[&Sample]| {
                let v: Vec<u64> = s
                    .iter()
                    .map(|x| x.probe.judged_kb().max(0) as u64)
                    .collect();
                median(v) as i64
            };
            let (jw, je) = (judged(head), judged(tail));
            Ok(Verdict {
                role,
                start: all[0].probe,
                warm,
                end,
                growth_kb: je - jw,
                max_growth_kb: after
                    .iter()
                    .map(|s| s.probe.judged_kb() - jw)
                    .max()
                    .unwrap_or(0),
                allowed_kb: SLACK_KB + (SLACK_FRACTION * jw as f64) as i64,
                fd_growth: end.fds as i64 - warm.fds as i64,
                samples: after.len(),
            })
        })
        .collect()
}

/// What a soak produced.
#[derive(Debug)]
pub struct SoakReport {
    /// The run's end.
    pub outcome: LaunchOutcome,
    /// Every sample, in time order.
    pub samples: Vec<Sample>,
    /// One per process, in [`Role::ALL`] order.
    pub verdicts: Vec<Result<Verdict, String>>,
}

/// What a soak concludes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Conclusion {
    /// The run completed and no process grew.
    Flat,
    /// A process grew past its allowance.
    Grew,
    /// The run did not complete (non-zero exit).
    RunFailed,
    /// The run completed, too short to judge (too few samples after the
    /// warm-up): neither a pass nor a failure.
    NotJudged,
}

impl SoakReport {
    /// The conclusion: a failed run first, then growth, then too few samples.
    pub fn conclusion(&self) -> Conclusion {
        if self.outcome.exit != 0 {
            Conclusion::RunFailed
        } else if self
            .verdicts
            .iter()
            .any(|v| v.as_ref().is_ok_and(|v| !v.passed()))
        {
            Conclusion::Grew
        } else if self.verdicts.iter().any(|v| v.is_err()) {
            Conclusion::NotJudged
        } else {
            Conclusion::Flat
        }
    }
}

/// Start the run of `cfg` with the executables of `bins`, sample it until
/// its loop is done, and judge the samples.
pub fn run(bins: &Bins, cfg: &SoakConfig) -> Result<SoakReport, String> {
    // Simulated seconds: the wall minutes at the wall rate.
    let secs = cfg.minutes * 60.0 * cfg.rate_scale;
    let args: Vec<String> = [
        "--scenario",
        &cfg.scenario,
        "--duration",
        &format!("{secs}"),
        "--rate-scale",
        &format!("{}", cfg.rate_scale),
        "--mode",
        "realtime",
        "--out",
        &cfg.out.display().to_string(),
        "--domain",
        &cosim::launch::unique_domain(),
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let f = crate::Flags::parse_args(&args)?;
    let steps = f.common.scenario.load().map_err(|e| e.to_string())?.steps();
    let spec = f.into_spec();
    std::fs::create_dir_all(&cfg.out)
        .map_err(|e| format!("cannot create {}: {e}", cfg.out.display()))?;
    let csv_path = cfg.out.join("soak.csv");
    let mut csv = std::fs::File::create(&csv_path)
        .map_err(|e| format!("cannot create {}: {e}", csv_path.display()))?;
    let write_err = |e: std::io::Error| format!("cannot write {}: {e}", csv_path.display());
    writeln!(csv, "{CSV_HEADER}").map_err(write_err)?;
    let running = spec.start(bins)?;
    let pids: Vec<(Role, u32)> = Role::ALL.iter().map(|r| (*r, running.pid(*r))).collect();
    let out = running.out().to_path_buf();
    let waiter = std::thread::spawn(move || running.wait());
    let samples = sample_loop(&out, &pids, steps, cfg, &mut csv, &write_err);
    let outcome = waiter
        .join()
        .map_err(|_| "the supervisor thread panicked".to_string())?;
    let samples = samples?;
    let verdicts = judge(&samples, cfg.warmup);
    Ok(SoakReport {
        outcome,
        samples,
        verdicts,
    })
}

fn sample_loop(
    out: &Path,
    pids: &[(Role, u32)],
    steps: u64,
    cfg: &SoakConfig,
    csv: &mut std::fs::File,
    write_err: &dyn Fn(std::io::Error) -> String,
) -> Result<Vec<Sample>, String> {
    let committed = || shared_types::record::log::LogView::open(out).map_or(0, |v| v.committed());
    let alive = || {
        pids.iter()
            .all(|(_, pid)| shared_types::runtime::signals::process_alive(*pid))
    };
    // Tick 0: the first committed step.
    while committed() == 0 {
        if !alive() {
            return Ok(Vec::new());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let t0 = Instant::now();
    let mut next = t0;
    let mut samples = Vec::new();
    loop {
        let step = committed();
        if step >= steps || !alive() {
            break;
        }
        let t_s = t0.elapsed().as_secs_f64();
        let mut row = Vec::with_capacity(pids.len());
        for &(role, pid) in pids {
            match probe(pid) {
                Ok(probe) => row.push(Sample {
                    t_s,
                    step,
                    role,
                    pid,
                    probe,
                }),
                // It ended between the check and the read: the run is over.
                Err(_) => return Ok(samples),
            }
        }
        for s in &row {
            writeln!(csv, "{}", s.csv()).map_err(write_err)?;
        }
        csv.flush().map_err(write_err)?;
        samples.extend(row);
        next += cfg.every;
        // Wake often enough to notice the end of the run.
        while Instant::now() < next {
            if committed() >= steps || !alive() {
                return Ok(samples);
            }
            std::thread::sleep((next - Instant::now()).min(Duration::from_millis(200)));
        }
    }
    Ok(samples)
}

fn mib(kb: u64) -> String {
    format!("{:.1}", kb as f64 / 1024.0)
}

/// The figures as a Markdown table (MiB, descriptors), and a line per
/// process that could not be judged.
pub fn table(r: &SoakReport) -> String {
    let mut s = String::from(
        "| process | RSS start | after warm-up | end | of which record (end) | judged growth | max growth | allowed | fds start / warm-up / end | verdict |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|---:|---|\n",
    );
    let mut notes = String::new();
    for v in &r.verdicts {
        match v {
            Ok(v) => {
                s += &format!(
                    "| {} | {} | {} | {} | {} | {} KiB | {} KiB | {} KiB | {} / {} / {} | {} |\n",
                    v.role.process_name(),
                    mib(v.start.vm_rss_kb),
                    mib(v.warm.vm_rss_kb),
                    mib(v.end.vm_rss_kb),
                    mib(v.end.record_kb),
                    v.growth_kb,
                    v.max_growth_kb,
                    v.allowed_kb,
                    v.start.fds,
                    v.warm.fds,
                    v.end.fds,
                    if v.passed() { "flat" } else { "GREW" }
                );
            }
            Err(e) => notes += &format!("not judged: {e}\n"),
        }
    }
    s + &notes
}
