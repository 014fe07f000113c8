//! `cosim mc` and `cosim mc-merge`: N independent sample paths of a
//! scenario, in-process and in parallel, with streamed statistics, on one
//! machine or split into shards run anywhere and merged.
//!
//! This file holds the configuration, the paths and their seeds, the
//! parallel driver (`plan`, `drive`) and the commands over it ([`run`],
//! [`run_shard`], [`merge`]); [`stats`] the statistics, [`report`] the
//! files, `figure` the figure. Data path: [`McConfig`] → paths run in
//! parallel ([`run_path`]) → a [`PathFold`] (path order; here
//! `stats::Stats` and the `mc_paths.csv` rows) → `report::build` →
//! [`McReport`] → [`write()`]; or, for a shard, → `mc_partial.json`, and
//! [`merge`] → `stats::Stats` → the same `report::build`. `cosim sweep`
//! drives the same paths into its own fold.
//!
//! **Seeds.** Path i (0-based, i = 0..N−1) is the scenario with `sim.seed =
//! S + i`, S the scenario's seed after overrides (`--seed`). It is exactly
//! `cosim sim --scenario NAME --seed S+i` with the same other overrides: the
//! same [`Simulation`] loop runs it, and `mc_paths.csv` records each path's
//! trace hash ([`TraceHasher`]) and summary numbers so that this can be
//! checked.
//!
//! **Shards.** `--shard I/N` runs the consecutive paths
//! ⌊(I−1)·P/N⌋..⌊I·P/N⌋ of P (none when N > P) and writes their
//! statistics, not a report; `mc-merge` refuses shards of different runs,
//! duplicates and gaps, and gives the same `mc.json`, `mc_timecourse.csv`
//! and `mc_paths.csv`, byte for byte, as one run over all paths.
//!
//! **Reproducibility.** Paths run in parallel in waves; each path's result
//! is folded into the statistics in path-index order on one thread, and
//! every sum over paths is exact ([`stats`]), so the files do not depend on
//! the thread count or the sharding. Wall-clock figures go to the separate
//! `mc_timing.json`.

pub(crate) mod figure;
pub mod report;
pub mod stats;

pub(crate) use report::{McReport, ShardReport};
pub use stats::{
    distribution, hist_bin, hist_quantile, hist_value, sorted_quantile, Distribution, GridRow,
    HIST_BINS, HIST_DELTA, HIST_EPS, HIST_HALF, MAX_GRID_POINTS,
};

use crate::sim::{Next, Simulation};
use anyhow::{bail, Context, Result};
use plant_proc::{WorldConfig, WorldError};
use rayon::prelude::*;
use report::{McTiming, MergedTiming, PartialFile, RunKey, ShardSpan, Timing};
use shared_types::{Divergence, Scenario, StepRecord, TraceStats, Valid};
use stats::Stats;
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The ensemble of one Monte Carlo run, or of each point of a sweep: how
/// many paths, how their time course is sampled, and on how many workers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ensemble {
    /// N: paths i = 0..N−1, path i with seed S + i (over all shards).
    pub paths: u64,
    /// Grid spacing of the E[Σ z_j⁴] time course [s], a multiple of dt
    /// (None: 0.1 s rounded to dt).
    pub grid: Option<f64>,
    /// Worker threads (None: all cores). Results do not depend on it.
    pub threads: Option<usize>,
}

/// What to run.
#[derive(Debug, Clone)]
pub struct McConfig {
    /// The scenario with overrides applied; its seed is the base seed S.
    pub scenario: Valid,
    /// Actuation rule and latency model of every path.
    pub world: WorldConfig,
    /// The paths, the grid, the workers.
    pub ensemble: Ensemble,
    /// Draw a progress bar on stderr (only on a terminal; else a line per
    /// tenth of the run).
    pub progress: bool,
}

/// Shard I of N (`--shard I/N`, 1 ≤ I ≤ N).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    index: u64,
    count: u64,
}

impl Shard {
    /// Shard `index` of `count`.
    pub fn new(index: u64, count: u64) -> Result<Self> {
        if count == 0 || index == 0 || index > count {
            bail!("shard {index}/{count}: need 1 ≤ I ≤ N in I/N");
        }
        Ok(Shard { index, count })
    }

    /// I.
    pub fn index(&self) -> u64 {
        self.index
    }

    /// N.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The paths of this shard among `paths`: (first, end), end excluded,
    /// ⌊(I−1)·paths/N⌋..⌊I·paths/N⌋; empty when the shards outnumber the
    /// paths and this one gets none.
    pub fn range(&self, paths: u64) -> (u64, u64) {
        let at = |i: u64| (u128::from(i) * u128::from(paths) / u128::from(self.count)) as u64;
        (at(self.index - 1), at(self.index))
    }
}

impl std::str::FromStr for Shard {
    type Err = anyhow::Error;

    /// "I/N".
    fn from_str(s: &str) -> Result<Self> {
        let (i, n) = s
            .split_once('/')
            .with_context(|| format!("shard \"{s}\" is not I/N (e.g. 3/8)"))?;
        let parse = |x: &str| {
            x.trim()
                .parse::<u64>()
                .with_context(|| format!("shard \"{s}\" is not I/N (e.g. 3/8)"))
        };
        Shard::new(parse(i)?, parse(n)?)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// The scenario of path i: seed S + i.
pub(crate) fn path_scenario(base: &Valid, i: u64) -> Result<Valid> {
    let seed = base
        .sim
        .seed
        .checked_add(i)
        .with_context(|| format!("seed {} + path {i} overflows u64", base.sim.seed))?;
    let s = base.with_seed(seed);
    Ok(s)
}

pub use shared_types::record::trace::{hash_trace_csv, TraceHasher};

/// One finished path.
#[derive(Debug, Clone)]
pub struct PathResult {
    /// i, 0-based.
    pub index: u64,
    /// S + i.
    pub seed: u64,
    /// Summary statistics, exactly as `summary.json` of `cosim sim`.
    pub stats: TraceStats,
    /// Why it stopped early, if it did.
    pub divergence: Option<Divergence>,
    /// The last row written, if any.
    pub last: Option<StepRecord>,
    /// [`TraceHasher`] of its rows.
    pub hash: u64,
    /// z1 at the grid rows reached.
    pub z1: Vec<f64>,
    /// Σ_j z_j⁴ at the grid rows reached.
    pub sum_z4: Vec<f64>,
    /// Deadline misses: rows k whose u_k had not arrived by t_{k+1}
    /// (0..=rows; 0 without a latency model).
    pub misses: u64,
}

/// Run one path of `s`, sampling the grid every `grid_steps` rows.
pub fn run_path(
    s: &Valid,
    world: &WorldConfig,
    index: u64,
    grid_steps: u64,
) -> Result<PathResult, WorldError> {
    let n = s.order();
    let mut sim = Simulation::with_config(s, world)?;
    let mut stats = TraceStats::new(s.sim.duration);
    let mut hasher = TraceHasher::default();
    let cap = (s.steps() / grid_steps.max(1) + 1) as usize;
    let (mut z1, mut sum_z4) = (Vec::with_capacity(cap), Vec::with_capacity(cap));
    let divergence = loop {
        match sim.next_row() {
            Next::Row(r) => {
                stats.add(r);
                hasher.add(r, n);
                if r.k % grid_steps == 0 {
                    // Outside a replay the controller's record is always there.
                    let z = r.ctrl.map_or([f64::NAN; shared_types::MAX_ORDER], |c| c.z);
                    z1.push(z[0]);
                    sum_z4.push(z[..n].iter().map(|z| (z * z) * (z * z)).sum());
                }
            }
            Next::End(d) => break d,
        }
    };
    let last = sim.last_row().copied();
    Ok(PathResult {
        index,
        seed: s.sim.seed,
        stats,
        divergence,
        last,
        hash: hasher.finish(),
        z1,
        sum_z4,
        misses: sim.world().deadline_misses(),
    })
}

/// Grid spacing in trace rows for `grid` seconds (None: 0.1 s rounded to
/// dt).
pub(crate) fn grid_steps(s: &Scenario, grid: Option<f64>) -> Result<u64> {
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

/// What `drive` folds each finished path into: one path at a time, in
/// path order, on one thread, so that what it accumulates does not depend
/// on the thread count.
pub trait PathFold {
    /// Fold in the next path.
    fn fold(&mut self, p: &PathResult);
}

/// The fold of `cosim mc`: the statistics and the `mc_paths.csv` rows.
struct McFold {
    stats: Stats,
    csv: String,
    order: usize,
}

impl PathFold for McFold {
    fn fold(&mut self, p: &PathResult) {
        self.stats.add(p);
        self.csv += &report::paths_csv_row(p, self.order);
        self.csv.push('\n');
    }
}

/// The checked configuration: the run's key and the worker count.
pub(crate) fn plan(cfg: &McConfig) -> Result<(RunKey, usize)> {
    let base = &cfg.scenario;
    base.validate()?;
    if cfg.ensemble.paths == 0 {
        bail!("--paths must be at least 1");
    }
    if u32::try_from(cfg.ensemble.paths).is_err() {
        bail!("--paths must be at most {}", u32::MAX);
    }
    path_scenario(base, cfg.ensemble.paths - 1)?; // seed range check up front
    let gs = grid_steps(base, cfg.ensemble.grid)?;
    if base.steps() == 0 {
        bail!("the scenario has no steps (duration {})", base.sim.duration);
    }
    let run = RunKey::new(base, cfg.ensemble.paths, gs);
    if run.grid_points > MAX_GRID_POINTS {
        bail!(
            "grid too fine: {} grid points (at most {MAX_GRID_POINTS}); pass a larger --grid",
            run.grid_points
        );
    }
    let threads = cfg
        .ensemble
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1);
    Ok((run, threads))
}

/// Run paths first..end of `cfg` (planned by [`plan`]) on `threads`
/// workers, in waves, folding each into `fold` in path order; returns the
/// wall time [s]. At most one wave of [`PathResult`]s is held at a time.
pub(crate) fn drive<F: PathFold>(
    cfg: &McConfig,
    run: &RunKey,
    threads: usize,
    (first, end): (u64, u64),
    fold: &mut F,
) -> Result<f64> {
    let base = &cfg.scenario;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start the worker threads")?;
    let total = end - first;
    let bar = progress_bar(total, cfg.progress);
    let wave = (32 * threads).max(64) as u64;
    let start = Instant::now();
    let mut at = first;
    while at < end {
        let stop = (at + wave).min(end);
        let indices: Vec<u64> = (at..stop).collect();
        let results: Vec<Result<PathResult>> = pool.install(|| {
            indices
                .par_iter()
                .with_max_len(1)
                .map(|&i| {
                    let s = path_scenario(base, i)?;
                    let r = run_path(&s, &cfg.world, i, run.grid_steps)
                        .with_context(|| format!("path {i}"))?;
                    bar.inc(1);
                    Ok(r)
                })
                .collect()
        });
        for r in results {
            fold.fold(&r?);
        }
        let (done, before) = (stop - first, at - first);
        if cfg.progress && bar.is_hidden() && done * 10 / total > before * 10 / total {
            eprintln!(
                "cosim mc: {done}/{total} paths ({:.0} s)",
                start.elapsed().as_secs_f64()
            );
        }
        at = stop;
    }
    bar.finish_and_clear();
    Ok(start.elapsed().as_secs_f64())
}

/// Paths first..end into the statistics of `cosim mc`, `csv` with their
/// `mc_paths.csv` rows appended, and the wall time [s].
fn simulate(
    cfg: &McConfig,
    run: &RunKey,
    threads: usize,
    span: (u64, u64),
    csv: String,
) -> Result<(Stats, String, f64)> {
    let mut fold = McFold {
        stats: Stats::new(run.order, run.grid_points),
        csv,
        order: run.order,
    };
    let wall_s = drive(cfg, run, threads, span, &mut fold)?;
    Ok((fold.stats, fold.csv, wall_s))
}

/// Run all paths and return the report (nothing written).
pub fn run(cfg: &McConfig) -> Result<McReport> {
    let (run, threads) = plan(cfg)?;
    let header = report::paths_csv_header(run.order) + "\n";
    let (stats, csv, wall_s) = simulate(cfg, &run, threads, (0, cfg.ensemble.paths), header)?;
    let timing = McTiming::new(cfg.ensemble.paths, stats.steps_total(), threads, wall_s);
    Ok(report::build(&run, &stats, csv, Timing::Run(timing)))
}

/// Run the paths of one shard and return its partial statistics (nothing
/// written).
pub fn run_shard(cfg: &McConfig, shard: Shard) -> Result<ShardReport> {
    let (run, threads) = plan(cfg)?;
    let (first, end) = shard.range(cfg.ensemble.paths);
    let (stats, rows, wall_s) = simulate(cfg, &run, threads, (first, end), String::new())?;
    let mut timing = McTiming::new(end - first, stats.steps_total(), threads, wall_s);
    timing.shard = Some(shard.to_string());
    Ok(ShardReport {
        partial: PartialFile {
            format: report::PARTIAL_FORMAT.into(),
            run,
            shard: ShardSpan {
                index: shard.index,
                count: shard.count,
                first_path: first,
                end_path: end,
            },
            stats: stats.to_partial(),
            paths_csv: rows,
        },
        timing,
    })
}

/// Why two partial files are not of the same run (None if they are).
fn different_run(a: &PartialFile, b: &PartialFile) -> Option<String> {
    let (x, y) = (&a.run, &b.run);
    Some(if x.seed_base != y.seed_base {
        format!(
            "different seeds (seed base {} and {})",
            x.seed_base, y.seed_base
        )
    } else if x.scenario_fingerprint != y.scenario_fingerprint || x.scenario != y.scenario {
        format!(
            "different scenarios or overrides ({} {} and {} {})",
            x.scenario, x.scenario_fingerprint, y.scenario, y.scenario_fingerprint
        )
    } else if x.paths != y.paths {
        format!("different path counts ({} and {})", x.paths, y.paths)
    } else if (x.grid_steps, x.grid_points) != (y.grid_steps, y.grid_points) {
        format!(
            "different grids ({} and {} rows)",
            x.grid_steps, y.grid_steps
        )
    } else if a.shard.count != b.shard.count {
        format!(
            "different shard counts (shard {}/{} and {}/{})",
            a.shard.index, a.shard.count, b.shard.index, b.shard.count
        )
    } else if x != y {
        "different runs".to_string()
    } else {
        return None;
    })
}

/// Merge the shard folders `dirs` (each the `--out` of `cosim mc --shard
/// I/N`, in any order) into the report of the whole run. Every file is
/// checked before any is merged; errors are one line.
pub fn merge(dirs: &[PathBuf]) -> Result<McReport> {
    if dirs.is_empty() {
        bail!("no shard folders given");
    }
    // Pass 1: every file is well formed and of the same run, each shard
    // once. Only the first file is kept whole, to compare the others with.
    let mut first: Option<(PathBuf, PartialFile)> = None;
    let mut by_index: BTreeMap<u64, PathBuf> = BTreeMap::new();
    for dir in dirs {
        let p = report::read_partial(dir)?;
        let index = p.shard.index;
        match &first {
            None => first = Some((dir.clone(), p)),
            Some((d0, p0)) => {
                if let Some(why) = different_run(p0, &p) {
                    bail!(
                        "{} and {} are shards of different runs: {why}",
                        d0.display(),
                        dir.display()
                    );
                }
            }
        }
        if let Some(prev) = by_index.insert(index, dir.clone()) {
            bail!(
                "shard {index} given twice: {} and {}",
                prev.display(),
                dir.display()
            );
        }
    }
    let Some((_, head)) = first else {
        bail!("no shard folders given");
    };
    let count = head.shard.count;
    let missing: Vec<String> = (1..=count)
        .filter(|i| !by_index.contains_key(i))
        .map(|i| i.to_string())
        .collect();
    if !missing.is_empty() {
        let shown = missing
            .iter()
            .take(20)
            .cloned()
            .collect::<Vec<_>>()
            .join(", ");
        let more = if missing.len() > 20 { ", …" } else { "" };
        bail!(
            "missing {} of {count} shards: {shown}{more} (got {})",
            missing.len(),
            by_index.len()
        );
    }
    // Pass 2: in shard order, so per-path values and rows are in path order.
    let run = head.run;
    drop(head.stats);
    let mut stats = Stats::new(run.order, run.grid_points);
    let mut csv = report::paths_csv_header(run.order) + "\n";
    let mut timings = Vec::new();
    for (&index, dir) in &by_index {
        let p = report::read_partial(dir)?;
        if p.run != run || p.shard.index != index {
            bail!("{}: changed while merging", dir.display());
        }
        stats
            .absorb(&p.stats)
            .with_context(|| format!("{}", dir.join("mc_partial.json").display()))?;
        csv += &p.paths_csv;
        timings.push(report::read_timing(dir));
    }
    let timing = MergedTiming {
        paths: run.paths,
        shards: timings,
        steps_total: stats.steps_total(),
    };
    Ok(report::build(&run, &stats, csv, Timing::Merged(timing)))
}

/// A Monte Carlo folder: `mc_timecourse.csv` and no `trace.csv`.
pub fn is_mc_folder(dir: &Path) -> bool {
    !dir.join("trace.csv").is_file() && dir.join("mc_timecourse.csv").is_file()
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

/// Write a Monte Carlo folder: the files of `report::write_data` and the
/// figure `mc.svg`/`mc.png`; returns the files written.
pub fn write(report: &McReport, dir: &Path) -> Result<Vec<PathBuf>> {
    let mut files = report::write_data(report, dir)?;
    let fig = figure::figure(&report.json, &report.timecourse);
    files.extend(crate::plot::save(&fig, dir, "mc")?);
    Ok(files)
}

/// Redraw `mc.svg`/`mc.png` of a Monte Carlo folder from its `mc.json` and
/// `mc_timecourse.csv` (what `cosim plot DIR` does for such a folder).
pub fn replot(dir: &Path) -> Result<Vec<PathBuf>> {
    crate::plot::save(&mc_figure(dir)?, dir, "mc")
}

/// The figure of a Monte Carlo folder, read and built but not drawn (what
/// [`replot`] draws).
pub fn mc_figure(dir: &Path) -> Result<crate::plot::Figure> {
    let json = report::read_mc_json(dir)?;
    let timecourse = report::read_timecourse(&dir.join("mc_timecourse.csv"))?;
    Ok(figure::figure(&json, &timecourse))
}
