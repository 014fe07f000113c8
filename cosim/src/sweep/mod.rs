//! `cosim sweep`: the Monte Carlo of one scenario at each of several
//! latency models, and what the loop did at each — P(diverge), the
//! second-half RMS of z1, E[Σ_j z_j⁴], deadline misses per path — beside
//! the latencies and miss rates measured on this machine.
//!
//! The paths are the Monte Carlo's: for every point, path i uses seed
//! S + i, runs through `mc::run_path` and is driven by `mc::drive` (the
//! same waves, the same path-order fold). Only the fold differs: a
//! [`stats::PointStats`] that keeps no per-path value. Data path:
//! [`SweepConfig`] → checks (every spec's model is built once, every
//! `--measured` folder read, before any path runs) → per point, `mc::plan`
//! and `mc::drive` → [`stats::PointStats`] → `report::point` →
//! [`report::SweepJson`] → `report::write_data` (`sweep.json`,
//! `sweep_timing.json`, the figure). With `--compare OTHER`, [`compare`]
//! runs the same sweep of a second scenario and draws both on one figure.

pub mod compare;
pub mod figure;
pub(crate) mod measured;
pub(crate) mod report;
pub mod stats;

pub use report::{is_sweep_folder, read_sweep_json, SweepJson, SweepPoint, SweepReport};

use crate::mc::{self, Ensemble, McConfig};
use anyhow::{bail, Result};
use plant_proc::{LatencyModel, WorldConfig};
use report::{PointTiming, SweepTiming};
use shared_types::latency::{Actuation, Delay, LatencySpec};
use shared_types::Valid;
use stats::PointStats;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What to sweep.
#[derive(Debug, Clone)]
pub struct SweepConfig {
    /// The scenario with overrides applied; its seed is the base seed S.
    pub scenario: Valid,
    /// When u acts at every point.
    pub actuation: Actuation,
    /// The points, in order (no replay: a replay is one run).
    pub latencies: Vec<LatencySpec>,
    /// Each point's paths, grid and workers.
    pub ensemble: Ensemble,
    /// Real-time run folders to mark on the figure.
    pub measured: Vec<PathBuf>,
    /// One line per finished point on stderr.
    pub progress: bool,
}

/// Mean delay [ns] and loss of each point, checked before anything runs:
/// a spec whose model cannot be built (an unreadable `.hgrm`) fails here.
fn check_points(cfg: &SweepConfig) -> Result<Vec<(f64, f64)>> {
    if cfg.latencies.is_empty() {
        bail!("give at least one --latency");
    }
    let mut out = Vec::with_capacity(cfg.latencies.len());
    for spec in &cfg.latencies {
        if matches!(spec.delay, Delay::Replay(_)) {
            bail!(
                "--latency `{spec}`: a replay is one recorded run, not a model of many paths; replay it with `cosim sim --scenario S --seed N --latency {spec}` (the actuation comes from the run folder)"
            );
        }
        let model = LatencyModel::new(spec, &cfg.scenario).map_err(anyhow::Error::msg)?;
        let Some(mean) = model.mean_delay_ns() else {
            bail!("--latency `{spec}`: no mean delay");
        };
        out.push((mean, spec.loss));
    }
    Ok(out)
}

/// Run every point and return the report (nothing written).
pub fn run(cfg: &SweepConfig) -> Result<SweepReport> {
    let delays = check_points(cfg)?;
    let measured = cfg
        .measured
        .iter()
        .map(|d| measured::read(d))
        .collect::<Result<Vec<_>>>()?;
    let mc_of = |latency: &LatencySpec| McConfig {
        scenario: cfg.scenario.clone(),
        world: WorldConfig {
            actuation: Some(cfg.actuation),
            latency: latency.clone(),
        },
        ensemble: cfg.ensemble,
        progress: false,
    };
    let (run, threads) = mc::plan(&mc_of(&cfg.latencies[0]))?;
    let start = Instant::now();
    let mut points = Vec::with_capacity(cfg.latencies.len());
    let mut timing = Vec::with_capacity(cfg.latencies.len());
    for (i, (spec, &(delay, loss))) in cfg.latencies.iter().zip(&delays).enumerate() {
        let mut st = PointStats::new(run.grid_points);
        let wall_s = mc::drive(
            &mc_of(spec),
            &run,
            threads,
            (0, cfg.ensemble.paths),
            &mut st,
        )?;
        let p = report::point(&run, spec.text(), delay, loss, &st);
        if cfg.progress {
            eprintln!(
                "cosim sweep: point {}/{} `{spec}`: P(diverge) {:.4}, miss rate {:.4} ({wall_s:.1} s)",
                i + 1,
                cfg.latencies.len(),
                p.diverged.fraction,
                p.misses.rate
            );
        }
        timing.push(PointTiming {
            latency: spec.text().to_string(),
            paths_per_s: cfg.ensemble.paths as f64 / wall_s.max(1e-9),
            steps_per_s: st.steps_total() as f64 / wall_s.max(1e-9),
            wall_s,
        });
        points.push(p);
    }
    let json = SweepJson {
        format: report::SWEEP_FORMAT.into(),
        scenario: run.scenario.clone(),
        scenario_fingerprint: run.scenario_fingerprint.clone(),
        seed_base: run.seed_base,
        paths: run.paths,
        dt: run.dt,
        duration: run.duration,
        steps_per_path: run.steps_per_path,
        noise_scale: run.noise_scale,
        actuation: cfg.actuation,
        grid_s: run.grid_steps as f64 * run.dt,
        methods: report::methods(),
        points,
        measured,
    };
    Ok(SweepReport {
        json,
        timing: SweepTiming {
            threads,
            wall_s: start.elapsed().as_secs_f64(),
            points: timing,
        },
    })
}

/// Write a sweep folder: the files of `report::write_data` and the figure
/// `sweep.svg`/`sweep.png`; returns the files written.
pub fn write(report: &SweepReport, dir: &Path) -> Result<Vec<PathBuf>> {
    let mut files = report::write_data(report, dir)?;
    files.extend(crate::plot::save(
        &figure::figure(&report.json),
        dir,
        "sweep",
    )?);
    Ok(files)
}

/// Redraw `sweep.svg`/`sweep.png` from `sweep.json` (what `cosim plot DIR`
/// does for a sweep folder), and `compare.svg`/`.png` if it has a
/// `compare/` sweep.
pub fn replot(dir: &Path) -> Result<Vec<PathBuf>> {
    let j = report::read_sweep_json(dir)?;
    let mut files = crate::plot::save(&figure::figure(&j), dir, "sweep")?;
    files.extend(compare::replot(dir)?);
    Ok(files)
}
