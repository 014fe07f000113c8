//! The figures of a run folder (`cosim plot DIR`, `cosim sim --plot`) and the
//! readers of its files.
//!
//! Reads `DIR/trace.csv` (the trace contract of `shared_types::trace`),
//! `DIR/summary.json` (scenario, seed, mode and divergence for the titles)
//! and `DIR/*.hgrm`, and writes, inside DIR, each figure as both `NAME.svg`
//! and `NAME.png`:
//!
//! | file | content |
//! | --- | --- |
//! | `y_yd` | y = x1 and the reference y_d against t |
//! | `z1` | tracking error z1 = x1 − y_d |
//! | `x1` … `xn` | each state |
//! | `theta1` … `thetan` | each adaptive parameter θhat_i (not for a controller without them) |
//! | `iota` | the Nussbaum argument ι (likewise) |
//! | `sigma` | the switching signal σ(t) |
//! | `v`, `u` | controller output v and actuator output u |
//! | `hysteresis` | the loop u against v (whole run, and t ≥ T/2) |
//! | `hgrm_<stem>` | one percentile plot per `DIR/*.hgrm` (real-time runs) |
//! | `latency` | all `.hgrm` distributions overlaid |
//!
//! Long traces are decimated for drawing ([`super::decimate`]), so the
//! envelope of a 400,000-row trace (spikes included) survives. A trace with
//! one row or none (a run that diverged at once) still gives valid figures,
//! with a note saying why they are empty. A Monte Carlo folder is not a run
//! folder: `cosim plot` sends it to `mc::replot` instead.

use super::decimate::{decimate_curve, decimate_minmax, MAX_POINTS};
use super::figure::{color, Figure, Panel, Series, Style, FIG_SIZE};
use super::render::save;
use anyhow::{bail, Context, Result};
use shared_types::record::Brief;
use std::path::{Path, PathBuf};

/// A trace, column by column.
#[derive(Debug, Clone)]
pub struct Trace {
    /// Plant order n (from the header).
    pub n: usize,
    /// Column names, in file order.
    pub names: Vec<String>,
    /// `cols[j][k]`: column j at row k.
    pub cols: Vec<Vec<f64>>,
}

impl Trace {
    /// Rows (the length of the first column; 0 without columns).
    pub(crate) fn rows(&self) -> usize {
        self.cols.first().map_or(0, Vec::len)
    }

    /// A column by name (empty slice if absent).
    pub(crate) fn col(&self, name: &str) -> &[f64] {
        self.names
            .iter()
            .position(|c| c == name)
            .map_or(&[][..], |j| &self.cols[j][..])
    }
}

/// Read `trace.csv` (through the contract's reader) into columns; a field
/// that is empty (a sample that never reached the plant) reads as NaN,
/// which the figures skip.
pub fn read_trace(path: &Path) -> Result<Trace> {
    let tr = shared_types::record::trace::read_trace(path)?;
    let n = tr.n;
    let names: Vec<String> = shared_types::record::trace::header(n)
        .split(',')
        .map(str::to_string)
        .collect();
    let mut cols: Vec<Vec<f64>> = vec![Vec::with_capacity(tr.rows.len()); names.len()];
    for r in &tr.rows {
        let mut v = vec![r.k as f64, r.t, f64::from(r.sigma)];
        v.extend_from_slice(&r.x[..n]);
        match &r.ctrl {
            Some(c) => {
                v.push(c.yd);
                v.extend_from_slice(&c.z[..n]);
                v.extend_from_slice(&c.theta[..n]);
                v.extend([c.iota, c.vbar, c.v]);
            }
            None => v.extend(std::iter::repeat_n(f64::NAN, 2 * n + 4)),
        }
        match &r.act {
            Some(a) => v.extend([a.varsigma, a.u]),
            None => v.extend([f64::NAN, f64::NAN]),
        }
        v.push(r.dw);
        for (c, x) in cols.iter_mut().zip(v) {
            c.push(x);
        }
    }
    Ok(Trace { n, names, cols })
}

/// What the titles need from `summary.json`.
#[derive(Debug, Clone)]
pub struct RunInfo {
    /// From `scenario`, or the folder name when summary.json is missing.
    pub scenario: String,
    /// Seed, if known.
    pub seed: Option<u64>,
    /// "in-process", "lockstep", "realtime", … ("?" if unknown).
    pub mode: String,
    /// Divergence time and signal, if the run diverged.
    pub diverged: Option<(f64, String)>,
    /// Rows the summary reports, if present.
    pub steps: Option<u64>,
    /// Real time: simulated per wall time (arrival times are in simulated ns).
    pub rate_scale: Option<f64>,
}

impl RunInfo {
    /// "example2 · seed 1 · in-process".
    pub(crate) fn title(&self) -> String {
        let seed = self.seed.map_or("?".to_string(), |s| s.to_string());
        format!("{} · seed {} · {}", self.scenario, seed, self.mode)
    }
}

/// Read `summary.json` through its type (a missing file is not an error:
/// the folder name stands in for the scenario; a malformed one is).
pub fn read_run_info(dir: &Path) -> Result<RunInfo> {
    if !dir.join("summary.json").exists() {
        eprintln!(
            "cosim: note: {} not found; titles use the folder name",
            dir.join("summary.json").display()
        );
        return Ok(RunInfo {
            scenario: dir
                .file_name()
                .map_or("run".to_string(), |s| s.to_string_lossy().into_owned()),
            seed: None,
            mode: "?".into(),
            diverged: None,
            steps: None,
            rate_scale: None,
        });
    }
    let s = shared_types::record::Summary::read(dir).map_err(anyhow::Error::msg)?;
    Ok(RunInfo {
        diverged: match (s.diverged_at, s.diverged_signal) {
            (Some(t), Some(sig)) => Some((t, sig.to_string())),
            _ => None,
        },
        scenario: s.scenario,
        seed: Some(s.seed),
        mode: s.mode.to_string(),
        steps: Some(s.steps),
        rate_scale: s.realtime.map(|r| r.rate_scale),
    })
}

/// One `.hgrm` file: its name, the unit of its values, the distribution.
#[derive(Debug, Clone)]
pub struct Hgrm {
    /// File stem, e.g. `loop_latency`.
    pub name: String,
    /// Unit of the values: from a `_ns`/`_us`/`_ms`/`_s` stem suffix,
    /// otherwise µs (the HdrHistogram convention the plant follows: ns
    /// recorded, written in µs).
    pub unit: &'static str,
    /// The distribution, read by the contract's reader.
    pub dist: shared_types::record::hist::Hgrm,
}

/// Read an `.hgrm` file (one-line errors naming the line).
pub fn read_hgrm(path: &Path) -> Result<Hgrm> {
    let dist = shared_types::record::hist::Hgrm::read(path).map_err(anyhow::Error::msg)?;
    let name = path
        .file_stem()
        .map_or("hgrm".to_string(), |s| s.to_string_lossy().into_owned());
    let unit = if name.ends_with("_ns") {
        "ns"
    } else if name.ends_with("_ms") {
        "ms"
    } else if name.ends_with("_s") {
        "s"
    } else {
        "µs"
    };
    Ok(Hgrm { name, unit, dist })
}

/// Write every figure of the run folder `dir`; returns the files written.
/// A folder without `trace.csv` is an error (a Monte Carlo folder is named
/// as such: `cosim plot` redraws those through `mc::replot`).
pub fn plot_dir(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    for (name, fig) in run_figures(dir)? {
        written.extend(save(&fig, dir, &name)?);
    }
    Ok(written)
}

/// Every figure of the run folder `dir`, as (file stem, figure), read and
/// built but not drawn: all that [`plot_dir`] reads and checks.
pub fn run_figures(dir: &Path) -> Result<Vec<(String, Figure)>> {
    if !dir.is_dir() {
        bail!("{} is not a folder", dir.display());
    }
    let trace_path = dir.join("trace.csv");
    if !trace_path.is_file() {
        if dir.join("mc_timecourse.csv").is_file() {
            bail!(
                "{} not found: {} is a Monte Carlo folder (`cosim plot` redraws its figure)",
                trace_path.display(),
                dir.display()
            );
        }
        bail!("{} not found", trace_path.display());
    }
    let info = read_run_info(dir)?;
    let trace = read_trace(&trace_path)?;
    let mut figs = trace_figures(&trace, &info);
    let mut hgrms = Vec::new();
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("cannot list {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "hgrm"))
        .collect();
    entries.sort();
    for p in entries {
        hgrms.push(read_hgrm(&p)?);
    }
    if !hgrms.is_empty() {
        for h in &hgrms {
            let fig = Figure::single(
                format!("{} — {} percentiles", info.title(), h.name),
                hgrm_panel(std::slice::from_ref(h)),
            );
            figs.push((format!("hgrm_{}", h.name), fig));
        }
        figs.push(("latency".to_string(), latency_figure(&hgrms, &info)));
    }
    if let Some(fig) = latency_over_time(dir, &trace, &info)? {
        figs.push(("latency_time".to_string(), fig));
    }
    Ok(figs)
}

/// The loop: latency, its coordinated-omission-corrected twin and the tick
/// lateness; the per-hop breakdown in a panel of its own.
fn latency_figure(hgrms: &[Hgrm], info: &RunInfo) -> Figure {
    let pick = |names: &[&str]| -> Vec<Hgrm> {
        names
            .iter()
            .filter_map(|n| hgrms.iter().find(|h| h.name == *n).cloned())
            .collect()
    };
    let mut top = hgrm_panel(&pick(&["loop_latency", "loop_latency_co", "tick_lateness"]));
    top.caption = "the loop: x_k published → u_k received; from the scheduled tick (coordinated omission corrected); tick lateness".into();
    let mut hops = hgrm_panel(&pick(&[
        "plant_to_ctrl",
        "ctrl_compute",
        "ctrl_to_act",
        "act_compute",
        "act_to_plant",
        "plant_compute",
    ]));
    hops.caption = "per hop and per step of each process".into();
    Figure {
        title: format!("{} — latency percentiles", info.title()),
        panels: vec![top, hops],
        size: (FIG_SIZE.0, FIG_SIZE.1 * 2),
    }
}

/// The loop latency of each step over time (arrival of u_k − t_k, in wall
/// µs), from `timing.csv`, with the mode switches marked.
fn latency_over_time(dir: &Path, tr: &Trace, info: &RunInfo) -> Result<Option<Figure>> {
    let Some(rate) = info.rate_scale else {
        return Ok(None);
    };
    let p = dir.join("timing.csv");
    if !p.exists() {
        return Ok(None);
    }
    let rows = shared_types::record::timing::read(&p).map_err(anyhow::Error::msg)?;
    let (t, sigma) = (tr.col("t"), tr.col("sigma"));
    let dt = if t.len() > 1 { t[1] - t[0] } else { 1e-3 };
    let dt_ns = (dt * 1e9).round() as u64;
    let (mut tt, mut lat) = (Vec::new(), Vec::new());
    for r in &rows {
        if let Some(a) = r.arrival_ns {
            tt.push(r.j as f64 * dt);
            // Saturating: a damaged trace can make dt huge (dt_ns = u64::MAX).
            lat.push((a.saturating_sub(r.j.saturating_mul(dt_ns))) as f64 / rate / 1000.0);
        }
    }
    let mut vlines = Vec::new();
    for k in 1..sigma.len() {
        if sigma[k] != sigma[k - 1] {
            vlines.push((t[k], String::new()));
        }
    }
    if let Some(first) = vlines.first_mut() {
        first.1 = "mode switch".into();
    }
    let period_us = dt / rate * 1e6;
    let panel = Panel {
        caption: format!(
            "u_k arrived − t_k (wall µs; one period is {period_us:.0} µs: above it, a deadline miss)"
        ),
        x_label: "t [s]".into(),
        y_label: "loop latency from the tick [µs] (log)".into(),
        series: vec![
            Series {
                label: "per step".into(),
                points: decimate_minmax(&tt, &lat, MAX_POINTS),
                color: color(0),
                style: Style::Dots,
            },
            Series {
                label: "one period".into(),
                points: vec![
                    (t.first().copied().unwrap_or(0.0), period_us),
                    (t.last().copied().unwrap_or(0.0), period_us),
                ],
                color: color(7),
                style: Style::Thin,
            },
        ],
        vlines,
        log_y: true,
        empty_note: "no actuator sample arrived".into(),
        ..Panel::default()
    };
    Ok(Some(Figure::single(
        format!("{} — loop latency over time", info.title()),
        panel,
    )))
}

fn hgrm_panel(hs: &[Hgrm]) -> Panel {
    let units: Vec<&str> = hs.iter().map(|h| h.unit).collect();
    let unit = if units.windows(2).all(|w| w[0] == w[1]) {
        units.first().copied().unwrap_or("µs")
    } else {
        "mixed units: see legend"
    };
    let series = hs
        .iter()
        .enumerate()
        .map(|(i, h)| {
            let label = format!("{} (max {} {})", h.name, h.dist.max, h.unit);
            Series {
                label,
                // p = 1 has no finite 1/(1−p): it is the max, in the legend.
                points: h
                    .dist
                    .rows
                    .iter()
                    .filter(|r| r.percentile < 1.0)
                    .map(|r| (1.0 / (1.0 - r.percentile), r.value))
                    .collect(),
                color: color(i),
                style: Style::Line,
            }
        })
        .collect();
    Panel {
        x_label: "percentile (log scale of 1/(1−p))".into(),
        y_label: format!("value [{unit}]"),
        series,
        log_x: true,
        log_y: true,
        percentile_x: true,
        empty_note: "empty histogram".into(),
        legend_left: true,
        ..Panel::default()
    }
}

/// The trace figures of a run: (file stem, figure).
pub fn trace_figures(tr: &Trace, info: &RunInfo) -> Vec<(String, Figure)> {
    let t = tr.col("t");
    let title = info.title();
    let mut vlines = Vec::new();
    let mut suffix = String::new();
    if let Some((td, sig)) = &info.diverged {
        vlines.push((*td, format!("diverged ({sig})")));
        suffix = format!("  [DIVERGED at t = {} s: {sig}]", Brief(*td));
    }
    let empty_note = match (&info.diverged, tr.rows()) {
        (Some((td, sig)), 0) => {
            format!("no rows: the run diverged at t = {} s ({sig})", Brief(*td))
        }
        (None, 0) => "no rows in trace.csv".to_string(),
        _ => String::new(),
    };
    let line = |label: &str, col: &str, i: usize| Series {
        label: label.to_string(),
        points: decimate_minmax(t, tr.col(col), MAX_POINTS),
        color: color(i),
        style: Style::Line,
    };
    let panel = |y_label: &str, series: Vec<Series>| Panel {
        x_label: "t [s]".into(),
        y_label: y_label.into(),
        series,
        vlines: vlines.clone(),
        empty_note: empty_note.clone(),
        ..Panel::default()
    };
    let fig = |what: &str, p: Panel| Figure::single(format!("{title} — {what}{suffix}"), p);
    let mut figs = Vec::new();
    let mut yd = line("y_d (reference)", "yd", 1);
    yd.style = Style::Thin;
    figs.push((
        "y_yd".to_string(),
        fig(
            "output y = x1 and reference y_d",
            panel("y, y_d [–]", vec![line("y = x1", "x1", 0), yd]),
        ),
    ));
    // The figure of trace column `col` (the figure's name too), its line
    // labelled `label` in colour `c`.
    let column = |col: &str, what: &str, y_label: &str, label: &str, c: usize| {
        let p = panel(y_label, vec![line(label, col, c)]);
        (col.to_string(), fig(what, p))
    };
    figs.push(column(
        "z1",
        "tracking error z1 = y − y_d",
        "z1 [–]",
        "z1",
        0,
    ));
    for i in 1..=tr.n {
        let x = format!("x{i}");
        figs.push(column(
            &x,
            &format!("state {x}"),
            &format!("{x} [–]"),
            &x,
            0,
        ));
    }
    // A column a controller does not have (a PID's θ̂ and ι: all empty in a
    // trace with rows) gets no figure.
    let absent = |col: &str| tr.rows() > 0 && tr.col(col).iter().all(|v| v.is_nan());
    for i in (1..=tr.n).filter(|i| !absent(&format!("theta{i}"))) {
        let th = format!("θhat{i}");
        let what = format!("adaptive parameter {th}");
        figs.push(column(
            &format!("theta{i}"),
            &what,
            &format!("{th} [–]"),
            &th,
            2,
        ));
    }
    if !absent("iota") {
        let what = "Nussbaum argument ι (gain N(ι) = ι² cos ι)";
        figs.push(column("iota", what, "ι [rad]", "ι", 4));
    }
    figs.push(column(
        "sigma",
        "switching signal σ(t)",
        "σ (mode) [–]",
        "σ",
        3,
    ));
    figs.push(column(
        "v",
        "controller output v = N(ι)·vbar + v0",
        "v [–]",
        "v",
        0,
    ));
    let what = "actuator output u = μ1 v + μ2 ς (Bouc–Wen)";
    figs.push(column("u", what, "u [–]", "u", 1));
    // Hysteresis loop: the whole run, and the second half (past the
    // Nussbaum transients that set the scale of the first panel).
    let (v, u, vs) = (tr.col("v"), tr.col("u"), tr.col("varsigma"));
    let half = t
        .last()
        .map_or(0, |&tl| t.partition_point(|&x| x < tl / 2.0));
    let loop_panel = |caption: &str, y: &[f64], y_label: &str, from: usize| Panel {
        caption: caption.into(),
        x_label: "v (actuator input) [–]".into(),
        y_label: y_label.into(),
        series: vec![Series {
            label: String::new(),
            points: decimate_curve(
                &v[from.min(v.len())..],
                &y[from.min(y.len())..],
                MAX_POINTS * 2,
            ),
            color: color(0),
            style: Style::Thin,
        }],
        empty_note: empty_note.clone(),
        ..Panel::default()
    };
    let t_half = t.get(half).copied().unwrap_or(0.0);
    figs.push((
        "hysteresis".to_string(),
        Figure {
            title: format!("{title} — Bouc–Wen hysteresis: u and ς against v{suffix}"),
            panels: vec![
                loop_panel("u against v, whole run", u, "u (actuator output) [–]", 0),
                loop_panel(
                    &format!("u against v, t ≥ {t_half:.3} s (second half)"),
                    u,
                    "u (actuator output) [–]",
                    half,
                ),
                loop_panel(
                    &format!("hysteretic state ς against v, t ≥ {t_half:.3} s (u = μ1 v + μ2 ς)"),
                    vs,
                    "ς [–]",
                    half,
                ),
            ],
            size: (FIG_SIZE.0, FIG_SIZE.1 * 2),
        },
    ));
    figs
}
