//! The sweep figure `sweep.svg`/`sweep.png`, built with the plot toolkit:
//! control performance — the second-half RMS of z1 (mean, median, 5–95 %
//! band over surviving paths) and P(diverge) (with its 95 % interval) —
//! against the mean latency in sample periods (the points without loss),
//! then against the simulated miss rate (every point); the measured
//! real-time runs are dashed lines: loop-latency p50 and p99 in periods of
//! their loop, and their miss rates. Data path: [`SweepJson`] (from a run
//! or read back) → [`Figure`] → `plot::save`.

use super::report::{SweepJson, SweepPoint};
use crate::plot::figure::{color, Band, Figure, Mark, Panel, Series, Style, FIG_SIZE};

/// `x` with at most 3 decimals, trailing zeros dropped.
pub(crate) fn short(x: f64) -> String {
    let s = format!("{x:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// The points sorted by `x`, as (x, point).
pub(crate) fn by<'a>(
    ps: &[&'a SweepPoint],
    x: impl Fn(&SweepPoint) -> f64,
) -> Vec<(f64, &'a SweepPoint)> {
    let mut v: Vec<(f64, &SweepPoint)> = ps.iter().map(|p| (x(p), *p)).collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v
}

/// The z1-RMS panel's series and band over `pts` (x, point).
pub(crate) fn z1_curves(
    pts: &[(f64, &SweepPoint)],
    label: &str,
    c: usize,
) -> (Vec<Series>, Vec<Band>) {
    let mean = pts
        .iter()
        .filter_map(|(x, p)| Some((*x, p.z1_rms_second_half.summary.as_ref()?.mean)))
        .collect();
    let median = pts
        .iter()
        .filter_map(|(x, p)| Some((*x, p.z1_rms_second_half.summary.as_ref()?.q50)))
        .collect();
    let band = pts
        .iter()
        .filter_map(|(x, p)| {
            let d = p.z1_rms_second_half.summary.as_ref()?;
            Some((*x, d.q05, d.q95))
        })
        .collect();
    (
        vec![
            Series {
                label: format!("{label}mean"),
                points: mean,
                color: color(c),
                style: Style::LineMarkers,
            },
            Series {
                label: format!("{label}median"),
                points: median,
                color: color(c),
                style: Style::Thin,
            },
        ],
        vec![Band {
            label: format!("{label}5–95 %"),
            points: band,
            color: color(c),
        }],
    )
}

/// P(diverge) over `pts` with its interval.
pub(crate) fn div_curves(pts: &[(f64, &SweepPoint)], label: &str, c: usize) -> (Series, Band) {
    (
        Series {
            label: format!("{label}P(diverge)"),
            points: pts.iter().map(|(x, p)| (*x, p.diverged.fraction)).collect(),
            color: color(c),
            style: Style::LineMarkers,
        },
        Band {
            label: format!("{label}95 % interval"),
            points: pts
                .iter()
                .map(|(x, p)| (*x, p.diverged.ci95[0], p.diverged.ci95[1]))
                .collect(),
            color: color(c),
        },
    )
}

/// A y range over the panel's curves with room above them for the legend,
/// so that the legend (in an upper corner) covers no data: the curves take
/// the lower part of the axis, the legend's rows (about 8 % of the axis
/// each) the upper. `floor`, if given, is included in the range (0 and 1
/// for a probability). None when the panel has no finite value.
pub(crate) fn legend_headroom(p: &Panel, floor: Option<(f64, f64)>) -> Option<(f64, f64)> {
    let ys = p
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|q| q.1))
        .chain(
            p.bands
                .iter()
                .flat_map(|b| b.points.iter().flat_map(|q| [q.1, q.2])),
        )
        .chain(floor.into_iter().flat_map(|(a, b)| [a, b]))
        .filter(|y| y.is_finite());
    let (lo, hi) = ys.fold(None, |r: Option<(f64, f64)>, y| {
        Some(r.map_or((y, y), |(a, b)| (a.min(y), b.max(y))))
    })?;
    let span = (hi - lo).max(1e-3 * hi.abs()).max(1e-9);
    let rows = p.series.iter().filter(|s| !s.label.is_empty()).count()
        + p.bands.iter().filter(|b| !b.label.is_empty()).count()
        + p.marks.iter().filter(|m| !m.label.is_empty()).count();
    let legend = (0.05 + 0.08 * rows as f64).min(0.7);
    let pad = 0.04 * span;
    Some((
        lo - pad,
        hi + pad + (span + 2.0 * pad) * legend / (1.0 - legend),
    ))
}

/// The sweep figure of `j` (four panels, twice and a half the default
/// height): against the mean latency, then against the miss rate.
pub(crate) fn figure(j: &SweepJson) -> Figure {
    let [z1_lat, div_lat] = latency_panels(j);
    let [z1_miss, div_miss] = miss_panels(j);
    let mut panels = vec![z1_lat, div_lat, z1_miss, div_miss];
    for (i, p) in panels.iter_mut().enumerate() {
        let probability = (i % 2 == 1).then_some((0.0, 1.0));
        p.y_range = legend_headroom(p, probability);
    }
    Figure {
        title: format!(
            "{} · latency sweep: {} paths per point (seeds {}..={}) × {:?} s · {} actuation",
            j.scenario,
            j.paths,
            j.seed_base,
            j.seed_base.saturating_add(j.paths.saturating_sub(1)),
            j.duration,
            j.actuation
        ),
        panels,
        size: (FIG_SIZE.0, FIG_SIZE.1 * 5 / 2),
    }
}

/// The measured runs' loop latency p50 and p99 [dt], as marks.
fn latency_marks(j: &SweepJson) -> Vec<Mark> {
    j.measured
        .iter()
        .enumerate()
        .flat_map(|(i, m)| {
            let who = format!("{} {}", m.scenario, m.rate_label());
            [
                Mark {
                    x: m.loop_latency_p50_periods,
                    label: format!("{who} p50 {} dt", short(m.loop_latency_p50_periods)),
                    color: color(4 + 2 * i),
                },
                Mark {
                    x: m.loop_latency_p99_periods,
                    label: format!("{who} p99 {} dt", short(m.loop_latency_p99_periods)),
                    color: color(5 + 2 * i),
                },
            ]
        })
        .collect()
}

/// The measured runs' miss rates, as marks.
fn miss_marks(j: &SweepJson) -> Vec<Mark> {
    j.measured
        .iter()
        .enumerate()
        .map(|(i, m)| Mark {
            x: m.miss_rate,
            label: format!(
                "{} {} miss rate {}",
                m.scenario,
                m.rate_label(),
                short(m.miss_rate)
            ),
            color: color(4 + 2 * i),
        })
        .collect()
}

/// z1 RMS and P(diverge) against the mean latency in sample periods, over
/// the points without loss, with the measured latencies marked.
fn latency_panels(j: &SweepJson) -> [Panel; 2] {
    let dt = if j.dt >= 1e-3 {
        format!("{} ms", short(j.dt * 1e3))
    } else {
        format!("{} µs", short(j.dt * 1e6))
    };
    let lat_x = format!("mean latency [dt] (dt = {dt})");
    let marks = latency_marks(j);
    let no_loss: Vec<&SweepPoint> = j.points.iter().filter(|p| p.loss == 0.0).collect();
    let lat = by(&no_loss, |p| p.delay_mean_dt);
    let (z1_series, z1_bands) = z1_curves(&lat, "", 0);
    let z1_lat = Panel {
        caption: "z1 RMS over t ≥ T/2 (surviving paths), points without loss".into(),
        x_label: lat_x.clone(),
        y_label: "z1 RMS [–]".into(),
        series: z1_series,
        bands: z1_bands,
        marks: marks.clone(),
        empty_note: "no point without loss, or no surviving path".into(),
        ..Panel::default()
    };
    let (s, b) = div_curves(&lat, "", 1);
    let div_lat = Panel {
        caption: "P(diverge), points without loss".into(),
        x_label: lat_x,
        y_label: "P(diverge) [–]".into(),
        series: vec![s],
        bands: vec![b],
        marks,
        empty_note: "no point without loss".into(),
        ..Panel::default()
    };
    [z1_lat, div_lat]
}

/// The points grouped by mean delay, in order of first appearance: the
/// families (a delay at several losses) and the points alone in theirs.
fn loss_families(j: &SweepJson) -> (Vec<Vec<&SweepPoint>>, Vec<&SweepPoint>) {
    let mut groups: Vec<(u64, Vec<&SweepPoint>)> = Vec::new();
    for p in &j.points {
        let key = p.delay_mean_ns.to_bits();
        match groups.iter_mut().find(|g| g.0 == key) {
            Some(g) => g.1.push(p),
            None => groups.push((key, vec![p])),
        }
    }
    let singles = groups
        .iter()
        .filter(|g| g.1.len() == 1)
        .map(|g| g.1[0])
        .collect();
    let families = groups
        .into_iter()
        .filter(|g| g.1.len() > 1)
        .map(|g| g.1)
        .collect();
    (families, singles)
}

/// z1 RMS and P(diverge) against the simulated miss rate: the points of
/// one mean delay (a loss family) joined, the points alone in their delay
/// as markers, the measured miss rates marked.
fn miss_panels(j: &SweepJson) -> [Panel; 2] {
    let marks = miss_marks(j);
    let (families, singles) = loss_families(j);
    let family_label = |ps: &[&SweepPoint]| {
        let lo = ps.iter().map(|p| p.loss).fold(f64::INFINITY, f64::min);
        let hi = ps.iter().map(|p| p.loss).fold(f64::NEG_INFINITY, f64::max);
        format!(
            "latency {} dt, loss {}–{} %: ",
            short(ps[0].delay_mean_dt),
            short(100.0 * lo),
            short(100.0 * hi)
        )
    };
    let mut z1_miss = Panel {
        caption: "z1 RMS over t ≥ T/2 (surviving paths) against the simulated miss rate".into(),
        x_label: "deadline miss rate [–]".into(),
        y_label: "z1 RMS [–]".into(),
        marks: marks.clone(),
        empty_note: "no surviving path".into(),
        ..Panel::default()
    };
    let mut div_miss = Panel {
        caption: "P(diverge) against the simulated miss rate".into(),
        x_label: "deadline miss rate [–]".into(),
        y_label: "P(diverge) [–]".into(),
        marks,
        ..Panel::default()
    };
    for (g, ps) in families.iter().enumerate() {
        let pts = by(ps, |p| p.misses.rate);
        let label = family_label(ps);
        let (s, b) = z1_curves(&pts, &label, g);
        z1_miss.series.push(s[0].clone());
        z1_miss.bands.extend(b);
        let (s, b) = div_curves(&pts, &label, g);
        div_miss.series.push(s);
        div_miss.bands.push(b);
    }
    if !singles.is_empty() {
        let pts = by(&singles, |p| p.misses.rate);
        let c = families.len();
        z1_miss.series.push(Series {
            label: "latency alone: mean".into(),
            points: pts
                .iter()
                .filter_map(|(x, p)| Some((*x, p.z1_rms_second_half.summary.as_ref()?.mean)))
                .collect(),
            color: color(c),
            style: Style::Markers,
        });
        div_miss.series.push(Series {
            label: "latency alone: P(diverge)".into(),
            points: pts.iter().map(|(x, p)| (*x, p.diverged.fraction)).collect(),
            color: color(c),
            style: Style::Markers,
        });
    }
    [z1_miss, div_miss]
}
