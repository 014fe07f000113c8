//! `cosim mc`: N independent sample paths of a scenario, in-process and in
//! parallel, with streamed statistics (memory does not grow with the trace
//! length, and only by a few numbers per path with N).
//!
//! **Seeds.** Path i (0-based, i = 0..N−1) is the scenario with `sim.seed =
//! S + i`, S the scenario's seed after overrides (`--seed`). It is exactly
//! `cosim sim --scenario NAME --seed S+i` with the same other overrides: the
//! same [`Simulation`] loop runs it, and `mc_paths.csv` records each path's
//! trace hash ([`TraceHasher`]) and summary numbers so that this can be
//! checked.
//!
//! **Reproducibility.** Paths run in parallel in waves; each path's result is
//! then folded into the statistics strictly in path-index order on one
//! thread, so every floating-point sum is formed in the same order whatever
//! the thread count, and `mc.json`, `mc_timecourse.csv` and `mc_paths.csv`
//! are identical for 1 or many threads. Wall-clock figures go to the
//! separate `mc_timing.json`.
//!
//! **Statistics.** On a time grid (every `grid` seconds, default 0.1 s, a
//! multiple of dt; grid point g is trace row k = g·grid/dt), over the paths
//! still alive at that row ("surviving paths"): the mean of Σ_j z_j⁴ (the
//! quantity Theorem 1 bounds), the mean and standard deviation of z1, and
//! z1's 5/50/95 % quantiles from an exact-count histogram with bins of width
//! [`HIST_DELTA`] in asinh(z1/[`HIST_EPS`]) (relative resolution ±0.5 % for
//! |z1| ≫ 1e-6; a quantile is the centre of the bin holding the
//! ⌈q·count⌉-th smallest value). Final θ̂_i, ι and the second-half RMS of z1
//! of the paths that did not diverge are kept one number per path, and their
//! quantiles are exact (linear interpolation between order statistics, as
//! numpy's default). Divergence times are kept one per diverged path.

use crate::plot::{self, Band, Figure, Panel, Series, Style};
use crate::sim::{BuildError, Simulation, StepEnd};
use anyhow::{bail, Context, Result};
use rayon::prelude::*;
use serde_json::{json, Value};
use shared_types::{Divergence, Scenario, StepRecord, TraceStats};
use std::collections::BTreeMap;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Histogram scale: bins are uniform in asinh(z / HIST_EPS).
pub const HIST_EPS: f64 = 1e-6;
/// Histogram bin width in asinh units.
pub const HIST_DELTA: f64 = 0.01;
/// Histogram half-range in asinh units (|z| up to HIST_EPS·sinh(30) ≈ 5.3e6;
/// larger values fall into the end bins).
pub const HIST_HALF: f64 = 30.0;
/// Bins per grid point.
pub const HIST_BINS: usize = (2.0 * HIST_HALF / HIST_DELTA) as usize;
/// Most grid points allowed (bounds the histogram memory: 4001 × 6000 × 4 B).
pub const MAX_GRID_POINTS: usize = 4001;

/// What to run.
#[derive(Debug, Clone)]
pub struct McConfig {
    /// The scenario with overrides applied; its seed is the base seed S.
    pub scenario: Scenario,
    /// Number of paths N.
    pub paths: u64,
    /// Grid spacing [s] (None: 0.1 s, rounded to a multiple of dt).
    pub grid: Option<f64>,
    /// Worker threads (None: all cores).
    pub threads: Option<usize>,
    /// Show a progress bar on stderr (only drawn on a terminal).
    pub progress: bool,
}

/// The scenario of path i: seed S + i.
pub fn path_scenario(base: &Scenario, i: u64) -> Result<Scenario> {
    let mut s = base.clone();
    s.sim.seed = base
        .sim
        .seed
        .checked_add(i)
        .with_context(|| format!("seed {} + path {i} overflows u64", base.sim.seed))?;
    Ok(s)
}

/// A 64-bit hash of a trace, row by row, over the exact bits of every field
/// in the trace.csv column order (k and σ as integers, floats by
/// `f64::to_bits`). Equal traces give equal hashes; `trace.csv` files can be
/// hashed with [`hash_trace_csv`] since their floats round-trip exactly.
#[derive(Debug, Clone, Copy)]
pub struct TraceHasher(u64);

impl Default for TraceHasher {
    fn default() -> Self {
        TraceHasher(0xcbf2_9ce4_8422_2325)
    }
}

impl TraceHasher {
    #[inline]
    fn word(&mut self, w: u64) {
        self.0 = (self.0 ^ w)
            .wrapping_mul(0x0000_0100_0000_01b3)
            .rotate_left(29);
    }

    /// Add one row of order n.
    #[inline]
    pub fn add_record(&mut self, r: &StepRecord, n: usize) {
        self.word(r.k);
        self.word(r.t.to_bits());
        self.word(u64::from(r.sigma));
        for x in &r.x[..n] {
            self.word(x.to_bits());
        }
        self.word(r.yd.to_bits());
        for z in &r.z[..n] {
            self.word(z.to_bits());
        }
        for th in &r.theta[..n] {
            self.word(th.to_bits());
        }
        for v in [r.iota, r.vbar, r.v, r.varsigma, r.u, r.dw] {
            self.word(v.to_bits());
        }
    }

    /// Add one row given as the trace.csv fields (k and σ are integers).
    pub fn add_fields(&mut self, fields: &[f64]) {
        for (j, f) in fields.iter().enumerate() {
            if j == 0 || j == 2 {
                self.word(*f as u64);
            } else {
                self.word(f.to_bits());
            }
        }
    }

    /// The hash.
    pub fn finish(&self) -> u64 {
        self.0
    }
}

/// Hash a `trace.csv` file as [`TraceHasher`] hashes the rows of a run.
pub fn hash_trace_csv(path: &Path) -> Result<u64> {
    let tr = plot::read_trace(path)?;
    let mut h = TraceHasher::default();
    let mut row = vec![0.0; tr.cols.len()];
    for k in 0..tr.rows() {
        for (j, c) in tr.cols.iter().enumerate() {
            row[j] = c[k];
        }
        h.add_fields(&row);
    }
    Ok(h.finish())
}

/// One finished path.
#[derive(Debug, Clone)]
pub struct PathResult {
    /// Path index i.
    pub index: u64,
    /// Its seed S + i.
    pub seed: u64,
    /// Summary statistics, exactly as `summary.json` of `cosim sim`.
    pub stats: TraceStats,
    /// Why it stopped early, if it did.
    pub divergence: Option<Divergence>,
    /// The last row, if any.
    pub last: Option<StepRecord>,
    /// Trace hash ([`TraceHasher`]).
    pub hash: u64,
    /// z1 at the grid rows reached.
    pub z1: Vec<f64>,
    /// Σ_j z_j⁴ at the grid rows reached.
    pub sum_z4: Vec<f64>,
}

/// Run one path of `s`, sampling the grid every `grid_steps` rows.
pub fn run_path(s: &Scenario, index: u64, grid_steps: u64) -> Result<PathResult, BuildError> {
    let n = s.order();
    let mut sim = Simulation::new(s)?;
    let mut stats = TraceStats::new(s.sim.duration);
    let mut hasher = TraceHasher::default();
    let cap = (s.steps() / grid_steps.max(1) + 1) as usize;
    let (mut z1, mut sum_z4) = (Vec::with_capacity(cap), Vec::with_capacity(cap));
    let mut last = None;
    let divergence = loop {
        match sim.step() {
            StepEnd::Row(r) => {
                stats.add(&r);
                hasher.add_record(&r, n);
                if r.k % grid_steps == 0 {
                    z1.push(r.z[0]);
                    sum_z4.push(r.z[..n].iter().map(|z| (z * z) * (z * z)).sum());
                }
                last = Some(r);
            }
            StepEnd::Done => break None,
            StepEnd::Diverged(d) => break Some(d),
        }
    };
    Ok(PathResult {
        index,
        seed: s.sim.seed,
        stats,
        divergence,
        last,
        hash: hasher.finish(),
        z1,
        sum_z4,
    })
}

/// Histogram bin of a value.
#[inline]
pub fn hist_bin(z: f64) -> usize {
    let a = (z / HIST_EPS).asinh();
    let b = ((a + HIST_HALF) / HIST_DELTA).floor();
    if b.is_nan() || b < 0.0 {
        0
    } else {
        (b as usize).min(HIST_BINS - 1)
    }
}

/// Representative value (centre in asinh space) of a bin.
pub fn hist_value(b: usize) -> f64 {
    HIST_EPS * (-HIST_HALF + (b as f64 + 0.5) * HIST_DELTA).sinh()
}

/// Quantile q of a histogram with `count` values: the centre of the bin
/// holding the ⌈q·count⌉-th smallest (at least the first).
pub fn hist_quantile(h: &[u32], count: u64, q: f64) -> Option<f64> {
    if count == 0 {
        return None;
    }
    let rank = ((q * count as f64).ceil() as u64).clamp(1, count);
    let mut cum = 0u64;
    for (b, &c) in h.iter().enumerate() {
        cum += u64::from(c);
        if cum >= rank {
            return Some(hist_value(b));
        }
    }
    None
}

/// Exact quantile by linear interpolation between order statistics of a
/// sorted slice (numpy's default, "type 7").
pub fn sorted_quantile(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let h = q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    Some(sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo]))
}

/// mean, std (n − 1), min, 5/25/50/75/95 %, max of values (in path order).
pub fn distribution(values: &[f64]) -> Value {
    if values.is_empty() {
        return json!({"count": 0});
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let std = if values.len() > 1 {
        Some((values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0)).sqrt())
    } else {
        None
    };
    let mut s = values.to_vec();
    s.sort_by(f64::total_cmp);
    let q = |p| sorted_quantile(&s, p);
    json!({
        "count": values.len(),
        "mean": mean,
        "std": std,
        "min": s[0],
        "q05": q(0.05), "q25": q(0.25), "q50": q(0.5), "q75": q(0.75), "q95": q(0.95),
        "max": s[s.len() - 1],
    })
}

/// The streamed statistics, folded in path-index order.
#[derive(Debug)]
struct Acc {
    n: usize,
    grid_t: Vec<f64>,
    alive: Vec<u64>,
    sum_z4: Vec<f64>,
    sum_z1: Vec<f64>,
    sum_z1sq: Vec<f64>,
    hist: Vec<u32>,
    div_times: Vec<f64>,
    div_signals: BTreeMap<String, u64>,
    finals: Vec<Vec<f64>>, // theta1..thetan, iota
    z1_rms: Vec<f64>,
    paths: u64,
    next: u64,
    steps_total: u64,
}

impl Acc {
    fn new(n: usize, grid_t: Vec<f64>) -> Self {
        let g = grid_t.len();
        Acc {
            n,
            alive: vec![0; g],
            sum_z4: vec![0.0; g],
            sum_z1: vec![0.0; g],
            sum_z1sq: vec![0.0; g],
            hist: vec![0; g * HIST_BINS],
            grid_t,
            div_times: Vec::new(),
            div_signals: BTreeMap::new(),
            finals: vec![Vec::new(); n + 1],
            z1_rms: Vec::new(),
            paths: 0,
            next: 0,
            steps_total: 0,
        }
    }

    fn add(&mut self, p: &PathResult) {
        debug_assert_eq!(p.index, self.next);
        self.next += 1;
        self.paths += 1;
        let g = self.grid_t.len();
        for (j, (&z1, &s4)) in p.z1.iter().zip(&p.sum_z4).enumerate().take(g) {
            self.alive[j] += 1;
            self.sum_z4[j] += s4;
            self.sum_z1[j] += z1;
            self.sum_z1sq[j] += z1 * z1;
            self.hist[j * HIST_BINS + hist_bin(z1)] += 1;
        }
        match &p.divergence {
            Some(d) => {
                self.div_times.push(d.t);
                *self.div_signals.entry(d.signal.clone()).or_insert(0) += 1;
            }
            None => {
                if let Some(r) = &p.last {
                    for i in 0..self.n {
                        self.finals[i].push(r.theta[i]);
                    }
                    self.finals[self.n].push(r.iota);
                }
                if let Some(rms) = p.stats.z1_rms() {
                    self.z1_rms.push(rms);
                }
            }
        }
    }
}

/// One row of the time course.
#[derive(Debug, Clone, PartialEq)]
pub struct GridRow {
    /// t [s].
    pub t: f64,
    /// Paths alive at t.
    pub alive: u64,
    /// E[Σ_j z_j⁴] over them.
    pub e_sum_z4: Option<f64>,
    /// Mean of z1.
    pub z1_mean: Option<f64>,
    /// Std of z1 (n − 1).
    pub z1_std: Option<f64>,
    /// 5 % quantile of z1.
    pub z1_q05: Option<f64>,
    /// Median of z1.
    pub z1_q50: Option<f64>,
    /// 95 % quantile of z1.
    pub z1_q95: Option<f64>,
}

/// What a Monte Carlo run produced.
#[derive(Debug, Clone)]
pub struct McReport {
    /// The content of `mc.json`.
    pub json: Value,
    /// The content of `mc_paths.csv` (one row per path, in path order).
    pub paths_csv: String,
    /// The time course.
    pub timecourse: Vec<GridRow>,
    /// Wall time [s].
    pub wall_s: f64,
    /// Threads used.
    pub threads: usize,
    /// Paths run.
    pub paths: u64,
    /// Paths that diverged.
    pub diverged: u64,
    /// Steps run over all paths (rows written, as `cosim sim` would).
    pub steps_total: u64,
}

impl McReport {
    /// A few human lines.
    pub fn human(&self) -> String {
        let j = &self.json;
        let f = |v: &Value| v.as_f64().map_or("n/a".to_string(), |x| format!("{x:.4}"));
        let mut s = format!(
            "Monte Carlo {} · {} paths (seeds {}..={}) · {} s each · {} threads: {:.1} s wall, {:.2} paths/s\n",
            j["scenario"].as_str().unwrap_or("?"),
            self.paths,
            j["seed_first"],
            j["seed_last"],
            j["duration"],
            self.threads,
            self.wall_s,
            self.paths as f64 / self.wall_s.max(1e-9)
        );
        let d = &j["diverged"];
        s += &format!(
            "diverged: {} of {} ({:.1} %)",
            self.diverged,
            self.paths,
            100.0 * d["fraction"].as_f64().unwrap_or(0.0)
        );
        if self.diverged > 0 {
            let tq = &d["time"];
            s += &format!(
                "; divergence time min {} / median {} / max {} s",
                f(&tq["min"]),
                f(&tq["q50"]),
                f(&tq["max"])
            );
        }
        s += "\n";
        if let Some(last) = self.timecourse.last() {
            s += &format!(
                "at t = {} s over {} surviving paths: E[Σ z_j^4] = {}, z1 5/50/95 % = {} / {} / {}\n",
                last.t,
                last.alive,
                last.e_sum_z4.map_or("n/a".into(), |v| format!("{v:.4e}")),
                last.z1_q05.map_or("n/a".into(), |v| format!("{v:.4}")),
                last.z1_q50.map_or("n/a".into(), |v| format!("{v:.4}")),
                last.z1_q95.map_or("n/a".into(), |v| format!("{v:.4}")),
            );
        }
        let fin = &j["final"];
        if let Some(obj) = fin.as_object() {
            let mut parts = Vec::new();
            for (k, v) in obj {
                if v.get("mean").is_some() {
                    parts.push(format!("{k} {} ± {}", f(&v["mean"]), f(&v["std"])));
                }
            }
            if !parts.is_empty() {
                s += &format!(
                    "final (surviving paths, mean ± std): {}\n",
                    parts.join(", ")
                );
            }
        }
        s.trim_end().to_string()
    }
}

/// Grid spacing in steps for `grid` seconds (None: 0.1 s rounded to dt).
pub fn grid_steps(s: &Scenario, grid: Option<f64>) -> Result<u64> {
    let dt = s.sim.dt;
    match grid {
        None => Ok(((0.1 / dt).round() as u64).max(1)),
        Some(g) => {
            if !(g.is_finite() && g > 0.0) {
                bail!("--grid must be a positive number of seconds, got {g}");
            }
            let k = (g / dt).round();
            if k < 1.0 || (k * dt - g).abs() > 1e-9 * g.max(dt) {
                bail!("--grid {g} is not a multiple of dt = {dt}");
            }
            Ok(k as u64)
        }
    }
}

/// Run the Monte Carlo and return the report (nothing written).
pub fn run(cfg: &McConfig) -> Result<McReport> {
    let base = &cfg.scenario;
    base.validate()?;
    if cfg.paths == 0 {
        bail!("--paths must be at least 1");
    }
    if u32::try_from(cfg.paths).is_err() {
        bail!("--paths must be at most {}", u32::MAX);
    }
    path_scenario(base, cfg.paths - 1)?; // seed range check up front
    let gs = grid_steps(base, cfg.grid)?;
    let steps = base.steps();
    if steps == 0 {
        bail!("the scenario has no steps (duration {})", base.sim.duration);
    }
    let g = ((steps - 1) / gs + 1) as usize;
    if g > MAX_GRID_POINTS {
        bail!("grid too fine: {g} grid points (at most {MAX_GRID_POINTS}); pass a larger --grid");
    }
    let dt = base.sim.dt;
    let grid_t: Vec<f64> = (0..g as u64).map(|j| (j * gs) as f64 * dt).collect();
    let threads = cfg
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start the worker threads")?;
    let bar = progress_bar(cfg.paths, cfg.progress);
    let mut acc = Acc::new(base.order(), grid_t);
    let mut paths_csv = PathsCsv::new(base.order());
    let wave = (32 * threads).max(64) as u64;
    let start = Instant::now();
    let mut first = 0u64;
    while first < cfg.paths {
        let end = (first + wave).min(cfg.paths);
        let indices: Vec<u64> = (first..end).collect();
        let results: Vec<Result<PathResult>> = pool.install(|| {
            indices
                .par_iter()
                .with_max_len(1)
                .map(|&i| {
                    let s = path_scenario(base, i)?;
                    let r = run_path(&s, i, gs).with_context(|| format!("path {i}"))?;
                    bar.inc(1);
                    Ok(r)
                })
                .collect()
        });
        for r in results {
            let r = r?;
            acc.add(&r);
            acc.steps_total += r.stats.steps();
            paths_csv.add(&r);
        }
        // Without a terminal, a line per tenth of the run instead of a bar.
        if cfg.progress && bar.is_hidden() && end * 10 / cfg.paths > first * 10 / cfg.paths {
            eprintln!(
                "cosim mc: {end}/{} paths ({:.0} s)",
                cfg.paths,
                start.elapsed().as_secs_f64()
            );
        }
        first = end;
    }
    bar.finish_and_clear();
    let wall_s = start.elapsed().as_secs_f64();
    Ok(report(cfg, &acc, paths_csv, gs, threads, wall_s))
}

fn progress_bar(n: u64, show: bool) -> indicatif::ProgressBar {
    if !show || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar =
        indicatif::ProgressBar::with_draw_target(Some(n), indicatif::ProgressDrawTarget::stderr());
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} paths ({per_sec}, ETA {eta})",
    ) {
        bar.set_style(style);
    }
    bar
}

/// `mc_paths.csv`, built in path order.
#[derive(Debug)]
struct PathsCsv {
    n: usize,
    text: String,
}

impl PathsCsv {
    fn new(n: usize) -> Self {
        let mut text = String::from(
            "path,seed,steps,diverged,diverged_at,diverged_signal,trace_hash,z1_rms,z1_max_abs,max_abs_u,max_abs_v",
        );
        for i in 1..=n {
            text += &format!(",theta{i}_final");
        }
        text += ",iota_final\n";
        PathsCsv { n, text }
    }

    fn add(&mut self, p: &PathResult) {
        use std::fmt::Write as _;
        let opt = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v}"));
        let sm = p.stats.summary("", p.seed, "", p.divergence.as_ref(), 0.0);
        let _ = write!(
            self.text,
            "{},{},{},{},{},{},{:016x},{},{},{},{}",
            p.index,
            p.seed,
            sm.steps,
            sm.diverged,
            opt(sm.diverged_at),
            sm.diverged_signal.unwrap_or_default(),
            p.hash,
            opt(sm.z1_rms),
            opt(sm.z1_max_abs),
            sm.max_abs_u,
            sm.max_abs_v
        );
        for i in 0..self.n {
            let _ = write!(self.text, ",{}", opt(p.last.map(|r| r.theta[i])));
        }
        let _ = writeln!(self.text, ",{}", opt(p.last.map(|r| r.iota)));
    }
}

fn report(
    cfg: &McConfig,
    acc: &Acc,
    paths_csv: PathsCsv,
    gs: u64,
    threads: usize,
    wall_s: f64,
) -> McReport {
    let s = &cfg.scenario;
    let n = s.order();
    let mut timecourse = Vec::with_capacity(acc.grid_t.len());
    for (j, &t) in acc.grid_t.iter().enumerate() {
        let c = acc.alive[j];
        let cf = c as f64;
        let mean = (c > 0).then(|| acc.sum_z1[j] / cf);
        let std = (c > 1).then(|| {
            let m = acc.sum_z1[j] / cf;
            ((acc.sum_z1sq[j] - cf * m * m).max(0.0) / (cf - 1.0)).sqrt()
        });
        let h = &acc.hist[j * HIST_BINS..(j + 1) * HIST_BINS];
        timecourse.push(GridRow {
            t,
            alive: c,
            e_sum_z4: (c > 0).then(|| acc.sum_z4[j] / cf),
            z1_mean: mean,
            z1_std: std,
            z1_q05: hist_quantile(h, c, 0.05),
            z1_q50: hist_quantile(h, c, 0.5),
            z1_q95: hist_quantile(h, c, 0.95),
        });
    }
    let diverged = acc.div_times.len() as u64;
    let nbins = 20usize;
    let width = s.sim.duration / nbins as f64;
    let mut div_hist = vec![0u64; nbins];
    for &t in &acc.div_times {
        let b = ((t / width).floor().max(0.0) as usize).min(nbins - 1);
        div_hist[b] += 1;
    }
    let mut finals = serde_json::Map::new();
    finals.insert(
        "over".into(),
        json!("paths that did not diverge; values of the last trace row (t = duration − dt)"),
    );
    for i in 0..n {
        finals.insert(
            format!("theta{i_1}", i_1 = i + 1),
            distribution(&acc.finals[i]),
        );
    }
    finals.insert("iota".into(), distribution(&acc.finals[n]));
    finals.insert("z1_rms_second_half".into(), distribution(&acc.z1_rms));
    let e4: Vec<f64> = timecourse.iter().filter_map(|r| r.e_sum_z4).collect();
    let e4_max = e4
        .iter()
        .copied()
        .fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.max(v))));
    let second_half: Vec<f64> = timecourse
        .iter()
        .filter(|r| r.t >= s.sim.duration / 2.0)
        .filter_map(|r| r.e_sum_z4)
        .collect();
    let e4_half_mean = (!second_half.is_empty())
        .then(|| second_half.iter().sum::<f64>() / second_half.len() as f64);
    let last = timecourse.last();
    let json = json!({
        "scenario": s.name,
        "scenario_fingerprint": format!("{:016x}", s.fingerprint()),
        "paths": cfg.paths,
        "seed_base": s.sim.seed,
        "seed_first": s.sim.seed,
        "seed_last": s.sim.seed + (cfg.paths - 1),
        "seed_rule": "path i (0-based) uses seed S + i; `cosim sim --seed S+i` (same other overrides) reproduces it",
        "dt": s.sim.dt,
        "duration": s.sim.duration,
        "steps_per_path": s.steps(),
        "noise_scale": s.sim.noise_scale,
        "grid_s": gs as f64 * s.sim.dt,
        "grid_points": acc.grid_t.len(),
        "paths_file": "mc_paths.csv",
        "diverged": {
            "count": diverged,
            "fraction": diverged as f64 / cfg.paths as f64,
            "time": distribution(&acc.div_times),
            "histogram": {"bin_width_s": width, "counts": div_hist},
            "by_signal": acc.div_signals,
        },
        "survivors": cfg.paths - diverged,
        "final": Value::Object(finals),
        "timecourse": {
            "file": "mc_timecourse.csv",
            "over": "paths alive at each grid time (surviving paths)",
            "e_sum_z4_max": e4_max,
            "e_sum_z4_mean_second_half": e4_half_mean,
            "last": last.map(|r| json!({
                "t": r.t, "alive": r.alive, "e_sum_z4": r.e_sum_z4,
                "z1_q05": r.z1_q05, "z1_q50": r.z1_q50, "z1_q95": r.z1_q95,
            })),
        },
        "methods": {
            "z1_quantiles": format!("exact-count histogram per grid time, bins of width {HIST_DELTA} in asinh(z1/{HIST_EPS}) (relative resolution ±0.5 %); quantile = centre of the bin holding the ceil(q·count)-th smallest value"),
            "final_quantiles": "exact, linear interpolation between order statistics (numpy default)",
            "std": "sample standard deviation (n − 1)",
            "order": "results folded in path-index order: independent of the thread count",
        },
    });
    McReport {
        json,
        paths_csv: paths_csv.text,
        timecourse,
        wall_s,
        threads,
        paths: cfg.paths,
        diverged,
        steps_total: acc.steps_total,
    }
}

/// Write `mc.json`, `mc_timecourse.csv`, `mc_paths.csv`, `mc_timing.json`
/// and the plot `mc.svg`/`mc.png` into `dir`; returns the files written.
pub fn write(report: &McReport, dir: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let json = &report.json;
    let mut files = Vec::new();
    let p = dir.join("mc.json");
    let text = serde_json::to_string_pretty(json).context("cannot serialise mc.json")?;
    std::fs::write(&p, text + "\n").with_context(|| format!("cannot write {}", p.display()))?;
    files.push(p);

    let p = dir.join("mc_timecourse.csv");
    let mut out = std::io::BufWriter::new(
        std::fs::File::create(&p).with_context(|| format!("cannot write {}", p.display()))?,
    );
    let opt = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v}"));
    writeln!(out, "t,alive,e_sum_z4,z1_mean,z1_std,z1_q05,z1_q50,z1_q95")?;
    for r in &report.timecourse {
        writeln!(
            out,
            "{},{},{},{},{},{},{},{}",
            r.t,
            r.alive,
            opt(r.e_sum_z4),
            opt(r.z1_mean),
            opt(r.z1_std),
            opt(r.z1_q05),
            opt(r.z1_q50),
            opt(r.z1_q95)
        )?;
    }
    out.flush()
        .with_context(|| format!("cannot write {}", p.display()))?;
    files.push(p);

    let p = dir.join("mc_paths.csv");
    std::fs::write(&p, &report.paths_csv)
        .with_context(|| format!("cannot write {}", p.display()))?;
    files.push(p);

    let p = dir.join("mc_timing.json");
    let timing = json!({
        "wall_s": report.wall_s,
        "threads": report.threads,
        "paths": report.paths,
        "paths_per_s": report.paths as f64 / report.wall_s.max(1e-9),
        "steps_total": report.steps_total,
        "steps_per_s": report.steps_total as f64 / report.wall_s.max(1e-9),
    });
    std::fs::write(&p, serde_json::to_string_pretty(&timing)? + "\n")
        .with_context(|| format!("cannot write {}", p.display()))?;
    files.push(p);

    files.extend(plot::save(&figure(report, json), dir, "mc")?);
    Ok(files)
}

/// Redraw `mc.svg`/`mc.png` of a Monte Carlo folder from its `mc.json` and
/// `mc_timecourse.csv` (what `cosim plot DIR` does for such a folder).
pub fn replot(dir: &Path) -> Result<Vec<PathBuf>> {
    let jp = dir.join("mc.json");
    let json: Value = serde_json::from_str(
        &std::fs::read_to_string(&jp).with_context(|| format!("cannot read {}", jp.display()))?,
    )
    .with_context(|| format!("{} is not valid JSON", jp.display()))?;
    let cp = dir.join("mc_timecourse.csv");
    let text =
        std::fs::read_to_string(&cp).with_context(|| format!("cannot read {}", cp.display()))?;
    let mut lines = text.lines();
    let header = "t,alive,e_sum_z4,z1_mean,z1_std,z1_q05,z1_q50,z1_q95";
    if lines.next().map(str::trim_end) != Some(header) {
        bail!("{}: header is not \"{header}\"", cp.display());
    }
    let mut timecourse = Vec::new();
    for (i, line) in lines.enumerate() {
        let f: Vec<&str> = line.trim_end().split(',').collect();
        let bad = || anyhow::anyhow!("{} line {}: malformed row", cp.display(), i + 2);
        if f.len() != 8 {
            return Err(bad());
        }
        let opt = |s: &str| -> Result<Option<f64>> {
            if s.is_empty() {
                Ok(None)
            } else {
                s.parse().map(Some).map_err(|_| bad())
            }
        };
        timecourse.push(GridRow {
            t: f[0].parse().map_err(|_| bad())?,
            alive: f[1].parse().map_err(|_| bad())?,
            e_sum_z4: opt(f[2])?,
            z1_mean: opt(f[3])?,
            z1_std: opt(f[4])?,
            z1_q05: opt(f[5])?,
            z1_q50: opt(f[6])?,
            z1_q95: opt(f[7])?,
        });
    }
    let report = McReport {
        paths: json["paths"].as_u64().unwrap_or(0),
        diverged: json["diverged"]["count"].as_u64().unwrap_or(0),
        json,
        paths_csv: String::new(),
        timecourse,
        steps_total: 0,
        wall_s: 0.0,
        threads: 0,
    };
    plot::save(&figure(&report, &report.json), dir, "mc")
}

/// The Monte Carlo figure: z1 quantile band, E[Σ z_j⁴], surviving fraction.
fn figure(report: &McReport, json: &Value) -> Figure {
    let tc = &report.timecourse;
    let band = Band {
        label: "z1 5–95 % quantile band".into(),
        points: tc
            .iter()
            .filter_map(|r| Some((r.t, r.z1_q05?, r.z1_q95?)))
            .collect(),
        color: plot::color(0),
    };
    let series =
        |label: &str, f: &dyn Fn(&GridRow) -> Option<f64>, c: usize, style: Style| Series {
            label: label.into(),
            points: tc.iter().filter_map(|r| Some((r.t, f(r)?))).collect(),
            color: plot::color(c),
            style,
        };
    let note = "no surviving path".to_string();
    let z1 = Panel {
        caption: "tracking error z1 over surviving paths".into(),
        x_label: "t [s]".into(),
        y_label: "z1 [–]".into(),
        bands: vec![band],
        series: vec![
            series("median", &|r| r.z1_q50, 0, Style::Line),
            series("mean", &|r| r.z1_mean, 1, Style::Thin),
        ],
        empty_note: note.clone(),
        ..Panel::default()
    };
    let e4 = Panel {
        caption: "E[Σ_j z_j⁴] over surviving paths (Theorem 1's bounded quantity)".into(),
        x_label: "t [s]".into(),
        y_label: "E[Σ z_j⁴] [–] (log)".into(),
        series: vec![series("E[Σ z_j⁴]", &|r| r.e_sum_z4, 2, Style::Line)],
        log_y: true,
        empty_note: note,
        ..Panel::default()
    };
    let n = report.paths as f64;
    let alive = Panel {
        caption: format!(
            "paths alive ({} of {} diverged)",
            report.diverged, report.paths
        ),
        x_label: "t [s]".into(),
        y_label: "fraction alive [–]".into(),
        series: vec![series(
            "alive",
            &|r| Some(r.alive as f64 / n),
            3,
            Style::Line,
        )],
        y_range: Some((0.0, 1.05)),
        ..Panel::default()
    };
    Figure {
        title: format!(
            "{} · Monte Carlo, {} paths, seeds {}..={} · noise scale {}",
            json["scenario"].as_str().unwrap_or("?"),
            report.paths,
            json["seed_first"],
            json["seed_last"],
            json["noise_scale"]
        ),
        panels: vec![z1, e4, alive],
        size: (plot::FIG_SIZE.0, plot::FIG_SIZE.1 * 2),
    }
}
