//! The trace contract: `trace.csv` and `summary.json`, written the same way
//! by every recorder (the in-process reference run and the plant process).
//!
//! `trace.csv` has a header, then one row per step k = 0..K−1:
//! `k,t,sigma,x1..xn,yd,z1..zn,theta1..thetan,iota,vbar,v,varsigma,u,dw`.
//! sigma is the 1-based mode; θ̂ and ι are the values used at step k; dw is
//! the ΔW_k that steps x_k to x_{k+1}. Floats use Rust's `{}` for f64
//! (shortest round trip), so equal trajectories give equal files.

use crate::scenario::MAX_ORDER;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Everything recorded at step k (one trace row).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepRecord {
    /// Step index k.
    pub k: u64,
    /// t_k = k·dt [s].
    pub t: f64,
    /// σ_k, 1-based.
    pub sigma: u32,
    /// x_k (first n entries used).
    pub x: [f64; MAX_ORDER],
    /// y_d(t_k).
    pub yd: f64,
    /// z_{i,k}.
    pub z: [f64; MAX_ORDER],
    /// θ̂_{i,k} (the value used at step k).
    pub theta: [f64; MAX_ORDER],
    /// ι_k.
    pub iota: f64,
    /// v̄_k.
    pub vbar: f64,
    /// v_k = N(ι_k) v̄_k + v₀ (controller output).
    pub v: f64,
    /// ς_k (Bouc–Wen state after the increment v_k − v_{k−1}).
    pub varsigma: f64,
    /// u_k = μ1 v_k + μ2 ς_k (actuator output).
    pub u: f64,
    /// ΔW_k (unscaled Brownian increment, N(0, dt)).
    pub dw: f64,
}

impl Default for StepRecord {
    fn default() -> Self {
        StepRecord {
            k: 0,
            t: 0.0,
            sigma: 1,
            x: [0.0; MAX_ORDER],
            yd: 0.0,
            z: [0.0; MAX_ORDER],
            theta: [0.0; MAX_ORDER],
            iota: 0.0,
            vbar: 0.0,
            v: 0.0,
            varsigma: 0.0,
            u: 0.0,
            dw: 0.0,
        }
    }
}

/// The header line of `trace.csv` for order n (no newline).
pub fn header(n: usize) -> String {
    let mut cols: Vec<String> = vec!["k".into(), "t".into(), "sigma".into()];
    cols.extend((1..=n).map(|i| format!("x{i}")));
    cols.push("yd".into());
    cols.extend((1..=n).map(|i| format!("z{i}")));
    cols.extend((1..=n).map(|i| format!("theta{i}")));
    for c in ["iota", "vbar", "v", "varsigma", "u", "dw"] {
        cols.push(c.into());
    }
    cols.join(",")
}

/// Writes `trace.csv` row by row (buffered), so a run that stops early keeps
/// every row written so far.
#[derive(Debug)]
pub struct TraceWriter {
    out: BufWriter<File>,
    n: usize,
    rows: u64,
    path: PathBuf,
}

impl TraceWriter {
    /// Create `dir/trace.csv` (and `dir`) and write the header.
    pub fn create(dir: &Path, n: usize) -> std::io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        let path = dir.join("trace.csv");
        let mut out = BufWriter::with_capacity(1 << 20, File::create(&path)?);
        writeln!(out, "{}", header(n))?;
        Ok(TraceWriter {
            out,
            n,
            rows: 0,
            path,
        })
    }

    /// Append one row.
    pub fn write(&mut self, r: &StepRecord) -> std::io::Result<()> {
        let o = &mut self.out;
        let n = self.n;
        write!(o, "{},{},{}", r.k, r.t, r.sigma)?;
        for x in &r.x[..n] {
            write!(o, ",{x}")?;
        }
        write!(o, ",{}", r.yd)?;
        for z in &r.z[..n] {
            write!(o, ",{z}")?;
        }
        for th in &r.theta[..n] {
            write!(o, ",{th}")?;
        }
        writeln!(
            o,
            ",{},{},{},{},{},{}",
            r.iota, r.vbar, r.v, r.varsigma, r.u, r.dw
        )?;
        self.rows += 1;
        Ok(())
    }

    /// Rows written so far.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Path of the file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Flush to disk.
    pub fn finish(mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

/// Running statistics of a trace, for `summary.json`.
#[derive(Debug, Clone)]
pub struct TraceStats {
    half_t: f64,
    z1_sq: f64,
    z1_count: u64,
    z1_max_abs: f64,
    max_abs_u: f64,
    max_abs_v: f64,
    steps: u64,
}

impl TraceStats {
    /// `duration` is the planned run length: z1 statistics cover t ≥ duration/2.
    pub fn new(duration: f64) -> Self {
        TraceStats {
            half_t: duration / 2.0,
            z1_sq: 0.0,
            z1_count: 0,
            z1_max_abs: 0.0,
            max_abs_u: 0.0,
            max_abs_v: 0.0,
            steps: 0,
        }
    }

    /// Account for one row.
    #[inline]
    pub fn add(&mut self, r: &StepRecord) {
        self.steps += 1;
        if r.t >= self.half_t {
            let z1 = r.z[0];
            self.z1_sq += z1 * z1;
            self.z1_count += 1;
            self.z1_max_abs = self.z1_max_abs.max(z1.abs());
        }
        self.max_abs_u = self.max_abs_u.max(r.u.abs());
        self.max_abs_v = self.max_abs_v.max(r.v.abs());
    }

    /// Steps accounted for.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// RMS of z1 over the second half (None if the run never got there).
    pub fn z1_rms(&self) -> Option<f64> {
        (self.z1_count > 0).then(|| (self.z1_sq / self.z1_count as f64).sqrt())
    }

    /// Build the summary.
    pub fn summary(
        &self,
        scenario: &str,
        seed: u64,
        mode: &str,
        diverged: Option<&Divergence>,
        wall_s: f64,
    ) -> Summary {
        Summary {
            scenario: scenario.to_string(),
            seed,
            mode: mode.to_string(),
            steps: self.steps,
            diverged: diverged.is_some(),
            diverged_at: diverged.map(|d| d.t),
            diverged_signal: diverged.map(|d| d.signal.clone()),
            z1_rms: self.z1_rms(),
            z1_max_abs: (self.z1_count > 0).then_some(self.z1_max_abs),
            max_abs_u: self.max_abs_u,
            max_abs_v: self.max_abs_v,
            wall_s,
            extra: BTreeMap::new(),
        }
    }
}

/// Why and when a run stopped as diverged.
#[derive(Debug, Clone, PartialEq)]
pub struct Divergence {
    /// Step at which the signal was found non-finite or runaway (no row k
    /// is written; rows 0..k−1 are).
    pub k: u64,
    /// t_k [s].
    pub t: f64,
    /// Which signal, e.g. `x2` or `v`.
    pub signal: String,
    /// Its value.
    pub value: f64,
}

impl std::fmt::Display for Divergence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "diverged at t = {} s (step {}): {} = {}",
            self.t, self.k, self.signal, self.value
        )
    }
}

/// Checks a signal against the divergence limit of the scenario.
#[inline]
pub fn check_signal(
    k: u64,
    t: f64,
    name: &'static str,
    index: Option<usize>,
    value: f64,
    limit: f64,
) -> Result<(), Divergence> {
    if value.is_finite() && value.abs() <= limit {
        Ok(())
    } else {
        Err(Divergence {
            k,
            t,
            signal: match index {
                Some(i) => format!("{name}{}", i + 1),
                None => name.to_string(),
            },
            value,
        })
    }
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Seed of the run.
    pub seed: u64,
    /// "in-process", "lockstep" or "realtime".
    pub mode: String,
    /// Rows in trace.csv.
    pub steps: u64,
    /// Whether the run stopped on a non-finite or runaway signal.
    pub diverged: bool,
    /// t at which it did, or null.
    pub diverged_at: Option<f64>,
    /// Which signal, or null.
    pub diverged_signal: Option<String>,
    /// RMS of z1 over the second half of the run.
    pub z1_rms: Option<f64>,
    /// max |z1| over the second half of the run.
    pub z1_max_abs: Option<f64>,
    /// max |u| over the run.
    pub max_abs_u: f64,
    /// max |v| over the run.
    pub max_abs_v: f64,
    /// Wall-clock time of the run [s].
    pub wall_s: f64,
    /// Mode-specific fields (latency histograms, deadline misses, ...).
    #[serde(flatten)]
    pub extra: BTreeMap<String, serde_json::Value>,
}

impl Summary {
    /// Write `dir/summary.json`.
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
        let text = serde_json::to_string_pretty(self).map_err(std::io::Error::other)?;
        std::fs::write(dir.join("summary.json"), text + "\n")
    }

    /// A few human lines.
    pub fn human(&self) -> String {
        let opt = |v: Option<f64>| v.map_or("n/a".to_string(), |v| format!("{v:.4}"));
        let mut s = format!(
            "scenario {} seed {} ({}): {} steps in {:.3} s wall\n",
            self.scenario, self.seed, self.mode, self.steps, self.wall_s
        );
        if let (Some(t), Some(sig)) = (self.diverged_at, &self.diverged_signal) {
            s += &format!("DIVERGED at t = {t} s ({sig})\n");
        }
        s += &format!(
            "z1 rms (2nd half) {}   max|z1| (2nd half) {}   max|u| {:.4}   max|v| {:.4}",
            opt(self.z1_rms),
            opt(self.z1_max_abs),
            self.max_abs_u,
            self.max_abs_v
        );
        s
    }
}

/// Checks x_k before the controller runs (the first check of a step).
#[inline]
pub fn check_state(k: u64, t: f64, x: &[f64], limit: f64) -> Result<(), Divergence> {
    for (i, xi) in x.iter().enumerate() {
        check_signal(k, t, "x", Some(i), *xi, limit)?;
    }
    Ok(())
}

/// Checks v_k before the actuator runs (the second check of a step).
#[inline]
pub fn check_control(k: u64, t: f64, v: f64, limit: f64) -> Result<(), Divergence> {
    check_signal(k, t, "v", None, v, limit)
}

/// Checks u_k before the row is recorded (the third check of a step).
#[inline]
pub fn check_actuator(k: u64, t: f64, u: f64, limit: f64) -> Result<(), Divergence> {
    check_signal(k, t, "u", None, u, limit)
}

/// The recorder every run uses: `trace.csv` row by row, running statistics,
/// and `summary.json` at the end.
#[derive(Debug)]
pub struct Recorder {
    writer: TraceWriter,
    stats: TraceStats,
    dir: PathBuf,
}

impl Recorder {
    /// Create `dir/trace.csv` for a run of `scenario` (validated).
    pub fn create(dir: &Path, scenario: &crate::Scenario) -> std::io::Result<Self> {
        Ok(Recorder {
            writer: TraceWriter::create(dir, scenario.order())?,
            stats: TraceStats::new(scenario.sim.duration),
            dir: dir.to_path_buf(),
        })
    }

    /// Append row k.
    #[inline]
    pub fn record(&mut self, r: &StepRecord) -> std::io::Result<()> {
        self.stats.add(r);
        self.writer.write(r)
    }

    /// Rows recorded.
    pub fn rows(&self) -> u64 {
        self.writer.rows()
    }

    /// Output folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The statistics so far.
    pub fn stats(&self) -> &TraceStats {
        &self.stats
    }

    /// Flush the trace and write `summary.json` with `extra` fields merged in.
    pub fn finish(
        self,
        scenario: &crate::Scenario,
        mode: &str,
        divergence: Option<&Divergence>,
        wall_s: f64,
        extra: BTreeMap<String, serde_json::Value>,
    ) -> std::io::Result<Summary> {
        let mut summary =
            self.stats
                .summary(&scenario.name, scenario.sim.seed, mode, divergence, wall_s);
        summary.extra = extra;
        self.writer.finish()?;
        summary.write(&self.dir)?;
        Ok(summary)
    }
}
