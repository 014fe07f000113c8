//! The files of a Monte Carlo folder, each written and read through one
//! type:
//!
//! | file | type | content |
//! | --- | --- | --- |
//! | `mc.json` | [`McJson`] | the run and its summary statistics |
//! | `mc_timecourse.csv` | [`GridRow`] rows | E[Σ z_j⁴] and z1 mean, std, 5/50/95 % per grid time |
//! | `mc_paths.csv` | text rows | one per path: seed, trace hash, summary numbers, final θ̂ and ι |
//! | `mc_timing.json` | [`McTiming`], [`MergedTiming`] | wall-clock figures (never in `mc.json`) |
//! | `mc_partial.json` | [`PartialFile`] | a shard's mergeable statistics (`cosim mc --shard`) |
//!
//! Data path: [`RunKey`] + `Stats` + rows → `build` → [`McReport`] →
//! `write_data` (the figure is drawn by `mc::write`); a shard's [`ShardReport`] → [`ShardReport::write`] →
//! `read_partial` in a merge; [`read_mc_json`] and `read_timecourse`
//! read a folder back for its figure.

use super::stats::{distribution, Distribution, ExactSum, GridRow, Stats, StatsPartial};
use super::stats::{HIST_DELTA, HIST_EPS, MAX_GRID_POINTS};
use super::{PathResult, Shard};
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use shared_types::{Scenario, MAX_ORDER};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// What identifies a Monte Carlo run, and what `mc.json` says of it beyond
/// the statistics: every shard of one run carries the same.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunKey {
    pub scenario: String,
    /// 16 hex digits of `Scenario::fingerprint` (seed and overrides
    /// included; stable for one build).
    pub scenario_fingerprint: String,
    /// S: path i (0-based) uses seed S + i.
    pub seed_base: u64,
    /// N, over all shards.
    pub paths: u64,
    /// Plant order n, 1..=MAX_ORDER.
    pub order: usize,
    /// [s]
    pub dt: f64,
    /// Of one path [s].
    pub duration: f64,
    /// Trace rows of a path that does not diverge.
    pub steps_per_path: u64,
    pub noise_scale: f64,
    /// Grid spacing in trace rows (≥ 1).
    pub grid_steps: u64,
    /// ⌈steps_per_path / grid_steps⌉, at most MAX_GRID_POINTS.
    pub grid_points: usize,
}

impl RunKey {
    /// The key of `paths` paths of `s` on a grid of `grid_steps` rows.
    pub(crate) fn new(s: &Scenario, paths: u64, grid_steps: u64) -> Self {
        let steps = s.steps();
        RunKey {
            scenario: s.name.clone(),
            scenario_fingerprint: format!("{:016x}", s.fingerprint()),
            seed_base: s.sim.seed,
            paths,
            order: s.order(),
            dt: s.sim.dt,
            duration: s.sim.duration,
            steps_per_path: steps,
            noise_scale: s.sim.noise_scale,
            grid_steps,
            grid_points: (steps.saturating_sub(1) / grid_steps.max(1) + 1) as usize,
        }
    }

    /// Grid times [s]: grid point j is trace row j·grid_steps.
    pub(crate) fn grid_t(&self) -> Vec<f64> {
        (0..self.grid_points as u64)
            .map(|j| (j * self.grid_steps) as f64 * self.dt)
            .collect()
    }

    /// S + N − 1.
    pub(crate) fn seed_last(&self) -> u64 {
        self.seed_base.saturating_add(self.paths.saturating_sub(1))
    }

    /// The checks `cosim mc` makes before it runs, for a key read from a file.
    fn check(&self) -> Result<()> {
        if self.paths == 0 || u32::try_from(self.paths).is_err() {
            bail!("run.paths {} is not in 1..={}", self.paths, u32::MAX);
        }
        if self.seed_base.checked_add(self.paths - 1).is_none() {
            bail!("run.seed_base + run.paths − 1 overflows u64");
        }
        if self.order == 0 || self.order > MAX_ORDER {
            bail!("run.order {} is not in 1..={MAX_ORDER}", self.order);
        }
        if !(self.dt > 0.0 && self.dt.is_finite() && self.duration.is_finite()) {
            bail!("run.dt and run.duration must be finite, dt > 0");
        }
        if self.grid_steps == 0 || self.steps_per_path == 0 {
            bail!("run.grid_steps and run.steps_per_path must be at least 1");
        }
        let g = (self.steps_per_path - 1) / self.grid_steps + 1;
        if self.grid_points as u64 != g || self.grid_points > MAX_GRID_POINTS {
            bail!(
                "run.grid_points {} does not fit {} steps every {} rows (at most {MAX_GRID_POINTS})",
                self.grid_points,
                self.steps_per_path,
                self.grid_steps
            );
        }
        Ok(())
    }
}

/// `mc.json`. Fields are in the file's key order (alphabetical).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct McJson {
    pub diverged: Diverged,
    /// [s]
    pub dt: f64,
    /// Of one path [s].
    pub duration: f64,
    #[serde(rename = "final")]
    pub finals: Finals,
    pub grid_points: usize,
    /// [s]
    pub grid_s: f64,
    pub methods: Methods,
    pub noise_scale: f64,
    pub paths: u64,
    /// `mc_paths.csv`.
    pub paths_file: String,
    pub scenario: String,
    /// 16 hex digits, as [`RunKey::scenario_fingerprint`].
    pub scenario_fingerprint: String,
    /// S.
    pub seed_base: u64,
    /// S (path 0).
    pub seed_first: u64,
    /// S + N − 1.
    pub seed_last: u64,
    /// How a path is reproduced with `cosim sim`.
    pub seed_rule: String,
    pub steps_per_path: u64,
    /// Paths that did not diverge.
    pub survivors: u64,
    pub timecourse: TimecourseSummary,
}

/// `mc.json` → `diverged`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Diverged {
    /// Diverged paths per signal (`x1`, `v`, …).
    pub by_signal: BTreeMap<String, u64>,
    pub count: u64,
    /// count / paths, in [0, 1].
    pub fraction: f64,
    pub histogram: DivergenceHistogram,
    /// Divergence times [s].
    pub time: Distribution,
}

/// 20 equal bins of divergence time over [0, duration].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DivergenceHistogram {
    /// duration / 20 [s].
    pub bin_width_s: f64,
    pub counts: Vec<u64>,
}

/// `mc.json` → `final`: values of the last trace row of the paths that did
/// not diverge.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Finals {
    /// ι.
    pub iota: Distribution,
    /// Which paths and rows.
    pub over: String,
    /// `theta1` … `thetan`: θ̂_i.
    #[serde(flatten)]
    pub theta: BTreeMap<String, Distribution>,
    /// RMS of z1 over t ≥ duration/2.
    pub z1_rms_second_half: Distribution,
}

/// `mc.json` → `methods`: how the numbers were formed, in words.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Methods {
    pub final_quantiles: String,
    pub order: String,
    pub std: String,
    pub z1_quantiles: String,
}

/// `mc.json` → `timecourse`: pointers to `mc_timecourse.csv` and a summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TimecourseSummary {
    /// Largest E[Σ_j z_j⁴] over the grid.
    pub e_sum_z4_max: Option<f64>,
    /// Mean of E[Σ_j z_j⁴] over the grid times t ≥ duration/2.
    pub e_sum_z4_mean_second_half: Option<f64>,
    /// `mc_timecourse.csv`.
    pub file: String,
    /// The last grid row (None without grid points).
    pub last: Option<LastRow>,
    /// Which paths each row is over.
    pub over: String,
}

/// The last row of the time course, as in `mc_timecourse.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LastRow {
    pub alive: u64,
    pub e_sum_z4: Option<f64>,
    /// [s]
    pub t: f64,
    pub z1_q05: Option<f64>,
    pub z1_q50: Option<f64>,
    pub z1_q95: Option<f64>,
}

/// `mc_timing.json` of a run or of a shard.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct McTiming {
    pub paths: u64,
    pub paths_per_s: f64,
    /// "I/N" for a shard.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<String>,
    pub steps_per_s: f64,
    /// Trace rows over all paths.
    pub steps_total: u64,
    pub threads: usize,
    /// [s]
    pub wall_s: f64,
}

impl McTiming {
    /// The timing of `paths` paths of `steps_total` rows in `wall_s` seconds.
    pub(crate) fn new(paths: u64, steps_total: u64, threads: usize, wall_s: f64) -> Self {
        McTiming {
            paths,
            paths_per_s: paths as f64 / wall_s.max(1e-9),
            shard: None,
            steps_per_s: steps_total as f64 / wall_s.max(1e-9),
            steps_total,
            threads,
            wall_s,
        }
    }
}

/// `mc_timing.json` of a merged folder.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MergedTiming {
    pub paths: u64,
    /// Each shard folder's `mc_timing.json`, in shard order (null where
    /// absent or unreadable).
    pub shards: Vec<Option<McTiming>>,
    /// Trace rows over all paths.
    pub steps_total: u64,
}

/// Wall-clock figures of a report.
#[derive(Debug, Clone, PartialEq)]
pub enum Timing {
    /// One `cosim mc` over all paths.
    Run(McTiming),
    /// `cosim mc-merge` of shards.
    Merged(MergedTiming),
}

/// What a Monte Carlo run (or a merge of shards) produced.
#[derive(Debug, Clone)]
pub struct McReport {
    /// The content of `mc.json`.
    pub json: McJson,
    /// The content of `mc_timecourse.csv`.
    pub timecourse: Vec<GridRow>,
    /// The content of `mc_paths.csv` (one row per path, in path order).
    pub paths_csv: String,
    pub timing: Timing,
}

/// Header of `mc_timecourse.csv`.
pub(crate) const TIMECOURSE_HEADER: &str = "t,alive,e_sum_z4,z1_mean,z1_std,z1_q05,z1_q50,z1_q95";

/// Header of `mc_paths.csv` for plant order n.
pub(crate) fn paths_csv_header(n: usize) -> String {
    let mut s = String::from(
        "path,seed,steps,diverged,diverged_at,diverged_signal,trace_hash,z1_rms,z1_max_abs,max_abs_u,max_abs_v",
    );
    for i in 1..=n {
        s += &format!(",theta{i}_final");
    }
    s + ",iota_final"
}

/// The `mc_paths.csv` row of a path (no newline); numbers as `cosim sim`'s
/// summary.json has them, empty where it has null.
pub(crate) fn paths_csv_row(p: &PathResult, n: usize) -> String {
    use std::fmt::Write as _;
    let opt = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v}"));
    let st = &p.stats;
    let d = p.divergence.as_ref();
    let mut row = format!(
        "{},{},{},{},{},{},{:016x},{},{},{},{}",
        p.index,
        p.seed,
        st.steps(),
        d.is_some(),
        opt(d.map(|d| d.t)),
        d.map_or(String::new(), |d| d.signal.to_string()),
        p.hash,
        opt(st.z1_rms()),
        opt(st.z1_max_abs()),
        st.max_abs_u(),
        st.max_abs_v()
    );
    let c = p.last.and_then(|r| r.ctrl);
    for i in 0..n {
        let _ = write!(row, ",{}", opt(c.map(|c| c.theta[i])));
    }
    let _ = write!(row, ",{}", opt(c.map(|c| c.iota)));
    row
}

/// The report of the paths of `run` whose statistics are `stats` and whose
/// `mc_paths.csv` is `paths_csv` (header, then rows in path order): the one
/// function both a single run and a merge go through, so both give the same
/// bytes.
pub(crate) fn build(run: &RunKey, stats: &Stats, paths_csv: String, timing: Timing) -> McReport {
    let n = run.order;
    let timecourse = stats.timecourse(&run.grid_t());
    let diverged = stats.div_times().len() as u64;
    let nbins = 20usize;
    let width = run.duration / nbins as f64;
    let mut div_hist = vec![0u64; nbins];
    for &t in stats.div_times() {
        let b = ((t / width).floor().max(0.0) as usize).min(nbins - 1);
        div_hist[b] += 1;
    }
    let theta = (0..n)
        .map(|i| (format!("theta{}", i + 1), distribution(stats.finals(i))))
        .collect();
    let e4_max = timecourse
        .iter()
        .filter_map(|r| r.e_sum_z4)
        .fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.max(v))));
    let mut half_sum = ExactSum::default();
    let mut half_count = 0usize;
    for v in timecourse
        .iter()
        .filter(|r| r.t >= run.duration / 2.0)
        .filter_map(|r| r.e_sum_z4)
    {
        half_sum.add(v);
        half_count += 1;
    }
    let e4_half_mean = (half_count > 0).then(|| half_sum.value() / half_count as f64);
    let json = McJson {
        diverged: Diverged {
            by_signal: stats.div_signals().clone(),
            count: diverged,
            fraction: diverged as f64 / run.paths as f64,
            histogram: DivergenceHistogram {
                bin_width_s: width,
                counts: div_hist,
            },
            time: distribution(stats.div_times()),
        },
        dt: run.dt,
        duration: run.duration,
        finals: Finals {
            iota: distribution(stats.finals(n)),
            over: "paths that did not diverge; values of the last trace row (t = duration − dt)"
                .into(),
            theta,
            z1_rms_second_half: distribution(stats.z1_rms()),
        },
        grid_points: run.grid_points,
        grid_s: run.grid_steps as f64 * run.dt,
        methods: Methods {
            final_quantiles: "exact, linear interpolation between order statistics (numpy default)"
                .into(),
            order: "every sum over paths is exact, rounded once (fsum): independent of the thread count, of the path order and of sharding (--shard, mc-merge)".into(),
            std: "sample standard deviation (n − 1)".into(),
            z1_quantiles: format!("exact-count histogram per grid time, bins of width {HIST_DELTA} in asinh(z1/{HIST_EPS}) (relative resolution ±0.5 %); quantile = centre of the bin holding the ceil(q·count)-th smallest value"),
        },
        noise_scale: run.noise_scale,
        paths: run.paths,
        paths_file: "mc_paths.csv".into(),
        scenario: run.scenario.clone(),
        scenario_fingerprint: run.scenario_fingerprint.clone(),
        seed_base: run.seed_base,
        seed_first: run.seed_base,
        seed_last: run.seed_last(),
        seed_rule: "path i (0-based) uses seed S + i; `cosim sim --seed S+i` (same other overrides) reproduces it".into(),
        steps_per_path: run.steps_per_path,
        survivors: run.paths.saturating_sub(diverged),
        timecourse: TimecourseSummary {
            e_sum_z4_max: e4_max,
            e_sum_z4_mean_second_half: e4_half_mean,
            file: "mc_timecourse.csv".into(),
            last: timecourse.last().map(|r| LastRow {
                alive: r.alive,
                e_sum_z4: r.e_sum_z4,
                t: r.t,
                z1_q05: r.z1_q05,
                z1_q50: r.z1_q50,
                z1_q95: r.z1_q95,
            }),
            over: "paths alive at each grid time (surviving paths)".into(),
        },
    };
    McReport {
        json,
        timecourse,
        paths_csv,
        timing,
    }
}

/// `v` to `digits` decimals ("1.2346"); "n/a" for none or a NaN (a value
/// the controller does not have: a PID's θ̂, ι and z2..zn).
fn num(v: Option<f64>, digits: usize) -> String {
    v.filter(|x| !x.is_nan())
        .map_or("n/a".into(), |x| format!("{x:.digits$}"))
}

/// `v` in scientific notation, 4 decimals ("1.2346e-3"); "n/a" for none or
/// a NaN (an E[Σ z_j⁴] over a controller without z2..zn).
pub(crate) fn sci(v: Option<f64>) -> String {
    v.filter(|x| !x.is_nan())
        .map_or("n/a".into(), |x| format!("{x:.4e}"))
}

impl McReport {
    /// A few lines for the terminal.
    pub fn human(&self) -> String {
        let j = &self.json;
        let how = match &self.timing {
            Timing::Run(t) => format!(
                "{} threads: {:.1} s wall, {:.2} paths/s",
                t.threads, t.wall_s, t.paths_per_s
            ),
            Timing::Merged(m) => match m.shards.len() {
                1 => "merged from 1 shard".to_string(),
                k => format!("merged from {k} shards"),
            },
        };
        let mut s = format!(
            "Monte Carlo {} · {} paths (seeds {}..={}) · {:?} s each · {how}\n",
            j.scenario, j.paths, j.seed_first, j.seed_last, j.duration
        );
        let d = &j.diverged;
        s += &format!(
            "diverged: {} of {} ({:.1} %)",
            d.count,
            j.paths,
            100.0 * d.fraction
        );
        if let Some(t) = &d.time.summary {
            s += &format!(
                "; divergence time min {:.4} / median {:.4} / max {:.4} s",
                t.min, t.q50, t.max
            );
        }
        s += "\n";
        if let Some(last) = self.timecourse.last() {
            s += &format!(
                "at t = {} s over {} surviving paths: E[Σ z_j^4] = {}, z1 5/50/95 % = {} / {} / {}\n",
                last.t,
                last.alive,
                sci(last.e_sum_z4),
                num(last.z1_q05, 4),
                num(last.z1_q50, 4),
                num(last.z1_q95, 4),
            );
        }
        let f = &j.finals;
        let named = std::iter::once(("iota", &f.iota))
            .chain(f.theta.iter().map(|(k, v)| (k.as_str(), v)))
            .chain(std::iter::once((
                "z1_rms_second_half",
                &f.z1_rms_second_half,
            )));
        let parts: Vec<String> = named
            .filter_map(|(k, v)| {
                let m = v.summary.as_ref().filter(|m| !m.mean.is_nan())?;
                Some(format!("{k} {} ± {}", num(Some(m.mean), 4), num(m.std, 4)))
            })
            .collect();
        if !parts.is_empty() {
            s += &format!(
                "final (surviving paths, mean ± std): {}\n",
                parts.join(", ")
            );
        }
        s.trim_end().to_string()
    }
}

/// Write `text` to `path`, naming the path on failure.
fn write_file(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))
}

/// Pretty JSON with a final newline.
fn pretty<T: Serialize>(v: &T) -> Result<String> {
    Ok(serde_json::to_string_pretty(v).context("cannot serialise JSON")? + "\n")
}

/// Write `mc.json`, `mc_timecourse.csv`, `mc_paths.csv` and
/// `mc_timing.json` into `dir`; returns the files written.
pub(crate) fn write_data(report: &McReport, dir: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut files = Vec::new();
    let p = dir.join("mc.json");
    write_file(&p, &pretty(&report.json)?)?;
    files.push(p);
    let p = dir.join("mc_timecourse.csv");
    write_timecourse(&p, &report.timecourse)?;
    files.push(p);
    let p = dir.join("mc_paths.csv");
    write_file(&p, &report.paths_csv)?;
    files.push(p);
    let p = dir.join("mc_timing.json");
    let timing = match &report.timing {
        Timing::Run(t) => pretty(t)?,
        Timing::Merged(m) => pretty(m)?,
    };
    write_file(&p, &timing)?;
    files.push(p);
    Ok(files)
}

/// Write the time course as `mc_timecourse.csv` (empty fields for None).
pub(crate) fn write_timecourse(path: &Path, rows: &[GridRow]) -> Result<()> {
    let file =
        std::fs::File::create(path).with_context(|| format!("cannot write {}", path.display()))?;
    let mut out = std::io::BufWriter::new(file);
    let opt = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v}"));
    let mut body = || -> std::io::Result<()> {
        writeln!(out, "{TIMECOURSE_HEADER}")?;
        for r in rows {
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
    };
    body().with_context(|| format!("cannot write {}", path.display()))
}

/// Read `mc_timecourse.csv` back (header checked, rows of 8 fields).
pub(crate) fn read_timecourse(path: &Path) -> Result<Vec<GridRow>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut lines = text.lines();
    if lines.next().map(str::trim_end) != Some(TIMECOURSE_HEADER) {
        bail!("{}: header is not \"{TIMECOURSE_HEADER}\"", path.display());
    }
    let mut rows = Vec::new();
    for (i, line) in lines.enumerate() {
        let f: Vec<&str> = line.trim_end().split(',').collect();
        let bad = || anyhow::anyhow!("{} line {}: malformed row", path.display(), i + 2);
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
        rows.push(GridRow {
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
    Ok(rows)
}

/// Read `DIR/mc.json`.
pub fn read_mc_json(dir: &Path) -> Result<McJson> {
    let p = dir.join("mc.json");
    let text =
        std::fs::read_to_string(&p).with_context(|| format!("cannot read {}", p.display()))?;
    serde_json::from_str(&text).map_err(|e| {
        // serde quotes unknown keys and variants as written: one line.
        anyhow::anyhow!(
            "{}: not a Monte Carlo mc.json: {}",
            p.display(),
            shared_types::text::one_line(&e.to_string())
        )
    })
}

/// Format tag of `mc_partial.json`.
pub(crate) const PARTIAL_FORMAT: &str = "cosim-mc-partial/1";

/// `mc_partial.json`: the mergeable statistics of one shard.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PartialFile {
    /// `PARTIAL_FORMAT`.
    pub format: String,
    pub run: RunKey,
    pub shard: ShardSpan,
    pub stats: StatsPartial,
    /// The `mc_paths.csv` rows of the shard's paths, in path order, each
    /// ending in a newline (no header).
    pub paths_csv: String,
}

/// Which shard, and its paths.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShardSpan {
    /// I, 1..=count.
    pub index: u64,
    /// N, the number of shards of the run.
    pub count: u64,
    /// Paths first_path..end_path (0-based, end excluded).
    pub first_path: u64,
    pub end_path: u64,
}

/// What `cosim mc --shard I/N` produced.
#[derive(Debug, Clone)]
pub struct ShardReport {
    pub partial: PartialFile,
    pub timing: McTiming,
}

impl ShardReport {
    /// Write `mc_partial.json` (compact) and `mc_timing.json` into `dir`.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>> {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let p = dir.join("mc_partial.json");
        let text = serde_json::to_string(&self.partial).context("cannot serialise JSON")?;
        write_file(&p, &(text + "\n"))?;
        let t = dir.join("mc_timing.json");
        write_file(&t, &pretty(&self.timing)?)?;
        Ok(vec![p, t])
    }

    /// A few lines for the terminal.
    pub fn human(&self) -> String {
        let (p, t) = (&self.partial, &self.timing);
        let s = &p.shard;
        let which = if s.end_path > s.first_path {
            format!(
                "paths {}..={} of {} (seeds {}..={})",
                s.first_path,
                s.end_path - 1,
                p.run.paths,
                p.run.seed_base + s.first_path,
                p.run.seed_base + s.end_path - 1
            )
        } else {
            format!("no paths (more shards than the {} paths)", p.run.paths)
        };
        format!(
            "Monte Carlo {} · shard {}/{}: {which} · {} threads: {:.1} s wall; diverged: {} of {}",
            p.run.scenario,
            s.index,
            s.count,
            t.threads,
            t.wall_s,
            p.stats.div_times.len(),
            p.stats.paths
        )
    }
}

/// Read and check `DIR/mc_partial.json`; errors are one line naming the file.
pub(crate) fn read_partial(dir: &Path) -> Result<PartialFile> {
    let path = dir.join("mc_partial.json");
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => bail!(
            "{} not found ({} is not the --out folder of `cosim mc --shard`)",
            path.display(),
            dir.display()
        ),
        Err(e) => bail!("cannot read {}: {e}", path.display()),
    };
    let p: PartialFile = serde_json::from_str(&text)
        .map_err(|e| anyhow::anyhow!("{}: malformed partial file: {e}", path.display()))?;
    check_partial(&p).map_err(|e| anyhow::anyhow!("{}: {e:#}", path.display()))?;
    Ok(p)
}

/// The checks of [`read_partial`] after parsing.
fn check_partial(p: &PartialFile) -> Result<()> {
    if p.format != PARTIAL_FORMAT {
        bail!("format \"{}\", expected \"{PARTIAL_FORMAT}\"", p.format);
    }
    p.run.check()?;
    let s = &p.shard;
    let shard = Shard::new(s.index, s.count)?;
    let (first, end) = shard.range(p.run.paths);
    if (s.first_path, s.end_path) != (first, end) {
        bail!(
            "shard {shard} of {} paths covers paths {first}..{end}, the file says {}..{}",
            p.run.paths,
            s.first_path,
            s.end_path
        );
    }
    let rows = p.paths_csv.split_terminator('\n').count() as u64;
    if p.stats.paths != end - first || rows != end - first {
        bail!(
            "shard {shard} has {} paths, the file has statistics of {} and {rows} mc_paths.csv rows",
            end - first,
            p.stats.paths
        );
    }
    if !(p.paths_csv.is_empty() || p.paths_csv.ends_with('\n')) {
        bail!("paths_csv does not end with a newline");
    }
    for (i, row) in (first..end).zip(p.paths_csv.split_terminator('\n')) {
        let want = format!("{i},{},", p.run.seed_base + i);
        if !row.starts_with(&want) {
            bail!("mc_paths.csv row of path {i} does not start with \"{want}\"");
        }
    }
    p.stats.check(p.run.order, p.run.grid_points)
}

/// Read `DIR/mc_timing.json` of a shard: None if absent; a malformed file
/// is noted on stderr and read as None (timings are not merged data).
pub(crate) fn read_timing(dir: &Path) -> Option<McTiming> {
    let p = dir.join("mc_timing.json");
    let text = std::fs::read_to_string(&p).ok()?;
    match serde_json::from_str(&text) {
        Ok(t) => Some(t),
        Err(e) => {
            eprintln!("cosim: note: {} ignored: {e}", p.display());
            None
        }
    }
}
