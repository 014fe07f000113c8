//! The files of a sweep folder, each written and read through one type:
//!
//! | file | type | content |
//! | --- | --- | --- |
//! | `sweep.json` | [`SweepJson`] | the run, each latency point's statistics, the measured points |
//! | `sweep_timing.json` | [`SweepTiming`] | wall-clock figures (never in `sweep.json`) |
//! | `sweep.svg`, `sweep.png` | | the figure (`super::figure`, drawn by `sweep::write`) |
//!
//! Data path: [`PointStats`] of each point → [`point`] → [`SweepPoint`];
//! with the run's [`RunKey`] and the [`MeasuredPoint`]s → [`SweepJson`] →
//! [`write`]; [`read_sweep_json`] reads it back (for [`replot`] and the
//! tests).

use super::measured::MeasuredPoint;
use super::stats::PointStats;
use crate::mc::report::RunKey;
use crate::mc::stats::Distribution;
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Format tag of `sweep.json`.
pub(crate) const SWEEP_FORMAT: &str = "cosim-sweep/1";

/// `sweep.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepJson {
    /// `SWEEP_FORMAT`.
    pub format: String,
    pub scenario: String,
    /// 16 hex digits of the scenario's fingerprint (seed and overrides
    /// included), as in `mc.json`.
    pub scenario_fingerprint: String,
    /// S: path i (0-based) of every point uses seed S + i.
    pub seed_base: u64,
    /// N, paths per point.
    pub paths: u64,
    /// [s]
    pub dt: f64,
    /// Of one path [s].
    pub duration: f64,
    /// Trace rows of a path that does not diverge.
    pub steps_per_path: u64,
    pub noise_scale: f64,
    /// When u acts.
    pub actuation: shared_types::latency::Actuation,
    /// Grid spacing of the E[Σ z_j⁴] time course [s].
    pub grid_s: f64,
    pub methods: SweepMethods,
    /// One per `--latency`, in the order given.
    pub points: Vec<SweepPoint>,
    /// One per `--measured`, in the order given.
    pub measured: Vec<MeasuredPoint>,
}

/// How the numbers were formed, in words.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepMethods {
    pub diverged: String,
    pub e_sum_z4: String,
    pub misses: String,
    pub order: String,
    pub quantiles: String,
    pub seeds: String,
}

/// One latency model's Monte Carlo.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepPoint {
    /// The `--latency` spec as given.
    pub latency: String,
    /// Mean delay of an arriving sample [ns] (loss aside).
    pub delay_mean_ns: f64,
    /// The same in sample periods: delay_mean_ns / dt.
    pub delay_mean_dt: f64,
    /// Probability that a sample never arrives, in [0, 1].
    pub loss: f64,
    pub diverged: PointDiverged,
    /// RMS of z1 over t ≥ duration/2, over the paths that did not diverge.
    pub z1_rms_second_half: Distribution,
    /// E[Σ_j z_j⁴] over the paths alive at each grid time.
    pub e_sum_z4: E4Json,
    pub misses: PointMisses,
    /// Trace rows over all paths.
    pub steps_total: u64,
}

/// Divergence at one point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointDiverged {
    pub count: u64,
    /// P(diverge) estimate: count / paths, in [0, 1].
    pub fraction: f64,
    /// Wilson score 95 % interval of P(diverge): [low, high] ⊂ [0, 1].
    pub ci95: [f64; 2],
    /// Divergence times [s].
    pub time: Distribution,
}

/// `e_sum_z4` of a point (None where no path is alive).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct E4Json {
    /// At the last grid time.
    pub last: Option<f64>,
    /// Largest over the grid.
    pub max: Option<f64>,
    /// Mean over the grid times t ≥ duration/2.
    pub mean_second_half: Option<f64>,
}

/// Deadline misses at one point: rows k whose u_k had not arrived by
/// t_{k+1} (late or lost).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointMisses {
    /// Over all paths.
    pub total: u64,
    /// total / steps_total, in [0, 1].
    pub rate: f64,
    /// Paths with at least one miss.
    pub paths_with_misses: u64,
    /// Misses per path, over all paths.
    pub per_path: Distribution,
}

/// `sweep_timing.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepTiming {
    pub threads: usize,
    /// Over all points [s].
    pub wall_s: f64,
    pub points: Vec<PointTiming>,
}

/// Wall-clock figures of one point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointTiming {
    /// The `--latency` spec.
    pub latency: String,
    pub paths_per_s: f64,
    pub steps_per_s: f64,
    /// [s]
    pub wall_s: f64,
}

/// A finished sweep.
#[derive(Debug, Clone)]
pub struct SweepReport {
    pub json: SweepJson,
    pub timing: SweepTiming,
}

/// Wilson score interval at 95 % of k successes in n trials.
pub(crate) fn wilson95(k: u64, n: u64) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let (z, n) = (1.959_963_984_540_054_f64, n as f64);
    let p = k as f64 / n;
    let d = 1.0 + z * z / n;
    let c = (p + z * z / (2.0 * n)) / d;
    let h = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / d;
    // Exactly 0 and 1 at the ends (c − h there is 0 or 1 up to rounding).
    let lo = if k == 0 { 0.0 } else { (c - h).max(0.0) };
    let hi = if k as f64 >= n { 1.0 } else { (c + h).min(1.0) };
    [lo, hi]
}

/// The point of latency spec `latency` (mean delay `delay_mean_ns`, loss
/// `loss`) from its statistics, on the grid of `run`.
pub(crate) fn point(
    run: &RunKey,
    latency: &str,
    delay_mean_ns: f64,
    loss: f64,
    st: &PointStats,
) -> SweepPoint {
    let paths = st.paths();
    let diverged = st.div_time().count();
    let e4 = st.e_sum_z4(&run.grid_t(), run.duration);
    SweepPoint {
        latency: latency.to_string(),
        delay_mean_ns,
        delay_mean_dt: delay_mean_ns / (run.dt * 1e9),
        loss,
        diverged: PointDiverged {
            count: diverged,
            fraction: if paths > 0 {
                diverged as f64 / paths as f64
            } else {
                0.0
            },
            ci95: wilson95(diverged, paths),
            time: st.div_time().summary(),
        },
        z1_rms_second_half: st.z1_rms().summary(),
        e_sum_z4: E4Json {
            last: e4.last,
            max: e4.max,
            mean_second_half: e4.mean_second_half,
        },
        misses: PointMisses {
            total: st.misses_total(),
            rate: if st.steps_total() > 0 {
                st.misses_total() as f64 / st.steps_total() as f64
            } else {
                0.0
            },
            paths_with_misses: st.paths_with_misses(),
            per_path: st.misses().summary(),
        },
        steps_total: st.steps_total(),
    }
}

/// The methods of every sweep.
pub(crate) fn methods() -> SweepMethods {
    SweepMethods {
        diverged: "fraction of paths that diverged within the duration; ci95 is the Wilson score interval".into(),
        e_sum_z4: "E[Σ_j z_j⁴] at each grid time over the paths alive there (as mc.json's timecourse); max over the grid, mean over t ≥ duration/2, value at the last grid time".into(),
        misses: "rows k whose u_k had not arrived by t_{k+1} (late or lost), as summary.json's deadline_misses; rate = total / steps_total".into(),
        order: "each path folded in path order; every sum over paths exact (fsum); no per-path value kept: independent of the thread count".into(),
        quantiles: "count, exact mean, sample std (n − 1), exact min/max; quantiles from an exact-count histogram, bins of 0.01 in asinh(v/1e-6) (±0.5 % relative), bin centre clamped to [min, max], rounded for miss counts".into(),
        seeds: "path i (0-based) of every point uses seed S + i: the points share their noise and switching paths".into(),
    }
}

impl SweepReport {
    /// One line per point for the terminal.
    pub fn human(&self) -> String {
        let j = &self.json;
        let mut s = format!(
            "sweep {} · {} paths per point (seeds {}..={}) · {:?} s each · {} actuation · {} threads, {:.1} s wall\n",
            j.scenario,
            j.paths,
            j.seed_base,
            j.seed_base.saturating_add(j.paths.saturating_sub(1)),
            j.duration,
            j.actuation,
            self.timing.threads,
            self.timing.wall_s
        );
        s += &format!(
            "{:<28} {:>8} {:>9} {:>10} {:>12} {:>16}\n",
            "latency", "delay/dt", "miss rate", "P(div)", "z1 rms mean", "E[Σz⁴] 2nd half"
        );
        for p in &j.points {
            let z1 = p
                .z1_rms_second_half
                .summary
                .as_ref()
                .map_or("n/a".to_string(), |d| format!("{:.4}", d.mean));
            let e4 = crate::mc::report::sci(p.e_sum_z4.mean_second_half);
            s += &format!(
                "{:<28} {:>8.3} {:>9.4} {:>10.4} {:>12} {:>16}\n",
                p.latency, p.delay_mean_dt, p.misses.rate, p.diverged.fraction, z1, e4
            );
        }
        for m in &j.measured {
            s += &format!(
                "measured {} ({}, {}): loop latency p50 {:.3} / p99 {:.3} periods, miss rate {:.4}\n",
                m.rate_label(),
                m.scenario,
                m.run,
                m.loop_latency_p50_periods,
                m.loop_latency_p99_periods,
                m.miss_rate
            );
        }
        s.trim_end().to_string()
    }
}

/// Pretty JSON with a final newline.
fn pretty<T: Serialize>(v: &T) -> Result<String> {
    Ok(serde_json::to_string_pretty(v).context("cannot serialise JSON")? + "\n")
}

/// Write `sweep.json` and `sweep_timing.json` into `dir`; returns the
/// files written.
pub(crate) fn write_data(report: &SweepReport, dir: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut files = Vec::new();
    for (name, text) in [
        ("sweep.json", pretty(&report.json)?),
        ("sweep_timing.json", pretty(&report.timing)?),
    ] {
        let p = dir.join(name);
        std::fs::write(&p, text).with_context(|| format!("cannot write {}", p.display()))?;
        files.push(p);
    }
    Ok(files)
}

/// Read `DIR/sweep.json` (one-line errors).
pub fn read_sweep_json(dir: &Path) -> Result<SweepJson> {
    let p = dir.join("sweep.json");
    let text =
        std::fs::read_to_string(&p).with_context(|| format!("cannot read {}", p.display()))?;
    let j: SweepJson = serde_json::from_str(&text).map_err(|e| {
        anyhow::anyhow!(
            "{}: not a sweep.json: {}",
            p.display(),
            e.to_string().replace('\n', " ")
        )
    })?;
    if j.format != SWEEP_FORMAT {
        bail!(
            "{}: format \"{}\", expected \"{SWEEP_FORMAT}\"",
            p.display(),
            j.format
        );
    }
    Ok(j)
}

/// A sweep folder: it holds `sweep.json`.
pub fn is_sweep_folder(dir: &Path) -> bool {
    dir.join("sweep.json").is_file()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_interval() {
        let [lo, hi] = wilson95(0, 100);
        assert_eq!(lo, 0.0);
        assert!((hi - 0.0370).abs() < 1e-3, "{hi}");
        let [lo, hi] = wilson95(50, 100);
        assert!((lo - 0.4038).abs() < 1e-3 && (hi - 0.5962).abs() < 1e-3);
        let [lo, hi] = wilson95(100, 100);
        assert!((lo - 0.9630).abs() < 1e-3 && hi == 1.0);
    }
}
