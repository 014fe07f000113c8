//! `cosim sweep --compare OTHER`: the same sweep (latencies, paths, seeds,
//! overrides, actuation) of a second scenario, typically the same plant
//! under another controller, and one figure with both. Data path: the two
//! [`SweepConfig`]s → [`super::run`] each → `DIR/` (the first scenario's
//! sweep folder, as without `--compare`), `DIR/compare/` (the second's) →
//! `figure` of the two [`SweepJson`]s → `DIR/compare.svg`/`.png`.

use super::figure::{by, div_curves, short, z1_curves};
use super::report::{read_sweep_json, SweepJson, SweepPoint};
use super::{SweepConfig, SweepReport};
use crate::plot::figure::{Figure, Panel, FIG_SIZE};
use anyhow::{bail, Result};
use shared_types::Valid;
use std::path::{Path, PathBuf};

/// The sub-folder of a sweep folder that holds the compared scenario's sweep.
pub(crate) const COMPARE_DIR: &str = "compare";
/// The stem of the comparison figure in the sweep folder.
pub(crate) const COMPARE_FIGURE: &str = "compare";

/// The sweep of `cfg` and the same sweep of `other`; refused (before
/// anything runs) if the two scenarios do not share dt, the unit of the
/// latency axis.
pub fn run(cfg: &SweepConfig, other: &Valid) -> Result<(SweepReport, SweepReport)> {
    if other.sim.dt != cfg.scenario.sim.dt {
        bail!(
            "--compare {}: dt = {} s differs from {}'s dt = {} s (the latency axis is in periods of one dt)",
            other.name,
            other.sim.dt,
            cfg.scenario.name,
            cfg.scenario.sim.dt
        );
    }
    let second = SweepConfig {
        scenario: other.clone(),
        ..cfg.clone()
    };
    let a = super::run(cfg)?;
    let b = super::run(&second)?;
    Ok((a, b))
}

/// Write both sweep folders and the comparison figure; returns the files.
pub fn write(a: &SweepReport, b: &SweepReport, dir: &Path) -> Result<Vec<PathBuf>> {
    let mut files = super::write(a, dir)?;
    files.extend(super::write(b, &dir.join(COMPARE_DIR))?);
    files.extend(crate::plot::save(
        &figure(&a.json, &b.json),
        dir,
        COMPARE_FIGURE,
    )?);
    Ok(files)
}

/// Redraw `compare.svg`/`.png` of a sweep folder that has a `compare/`
/// sweep (nothing otherwise).
pub(crate) fn replot(dir: &Path) -> Result<Vec<PathBuf>> {
    let other = dir.join(COMPARE_DIR);
    if !super::is_sweep_folder(&other) {
        return Ok(Vec::new());
    }
    let a = read_sweep_json(dir)?;
    let b = read_sweep_json(&other)?;
    crate::plot::save(&figure(&a, &b), dir, COMPARE_FIGURE)
}

/// The comparison figure: z1 RMS and P(diverge) of both scenarios against
/// the mean latency (the points without loss), then against the loss
/// probability (the points without delay).
pub(crate) fn figure(a: &SweepJson, b: &SweepJson) -> Figure {
    let dt = if a.dt >= 1e-3 {
        format!("{} ms", short(a.dt * 1e3))
    } else {
        format!("{} µs", short(a.dt * 1e6))
    };
    let lat_x = format!("mean latency [dt] (dt = {dt})");
    let loss_x = "loss probability (no delay) [–]".to_string();
    let mut panels = [
        panel(
            "z1 RMS over t ≥ T/2 (surviving paths), points without loss",
            &lat_x,
            "z1 RMS [–]",
        ),
        panel("P(diverge), points without loss", &lat_x, "P(diverge) [–]"),
        panel(
            "z1 RMS over t ≥ T/2 (surviving paths), points without delay",
            &loss_x,
            "z1 RMS [–]",
        ),
        panel(
            "P(diverge), points without delay",
            &loss_x,
            "P(diverge) [–]",
        ),
    ];
    for (c, j) in [a, b].into_iter().enumerate() {
        let label = format!("{}: ", j.scenario);
        let no_loss: Vec<&SweepPoint> = j.points.iter().filter(|p| p.loss == 0.0).collect();
        let no_delay: Vec<&SweepPoint> =
            j.points.iter().filter(|p| p.delay_mean_ns == 0.0).collect();
        for (row, pts) in [by(&no_loss, |p| p.delay_mean_dt), by(&no_delay, |p| p.loss)]
            .iter()
            .enumerate()
        {
            let (z1, bands) = z1_curves(pts, &label, c);
            panels[2 * row].series.push(z1[0].clone());
            panels[2 * row].bands.extend(bands);
            let (s, band) = div_curves(pts, &label, c);
            panels[2 * row + 1].series.push(s);
            panels[2 * row + 1].bands.push(band);
        }
    }
    for (i, p) in panels.iter_mut().enumerate() {
        let probability = (i % 2 == 1).then_some((0.0, 1.0));
        p.y_range = super::figure::legend_headroom(p, probability);
    }
    Figure {
        title: format!(
            "{} vs {} · latency sweep: {} paths per point (seeds {}..={}) × {:?} s · {} actuation",
            a.scenario,
            b.scenario,
            a.paths,
            a.seed_base,
            a.seed_base.saturating_add(a.paths.saturating_sub(1)),
            a.duration,
            a.actuation
        ),
        panels: panels.into(),
        size: (FIG_SIZE.0, FIG_SIZE.1 * 5 / 2),
    }
}

fn panel(caption: &str, x: &str, y: &str) -> Panel {
    Panel {
        caption: caption.into(),
        x_label: x.into(),
        y_label: y.into(),
        empty_note: "no such point, or no surviving path".into(),
        ..Panel::default()
    }
}
