//! The Monte Carlo figure `mc.svg`/`mc.png`, built with the plot toolkit:
//! z1's 5–95 % band with median and mean, E[Σ_j z_j⁴] (log scale), and the
//! fraction of paths alive, against t. Data path: [`McJson`] and the time
//! course ([`GridRow`]s, from a run, a merge or `mc_timecourse.csv`) →
//! [`Figure`] → `plot::save`.

use super::report::McJson;
use super::stats::GridRow;
use crate::plot::figure::{color, Band, Figure, Panel, Series, Style, FIG_SIZE};

/// The figure of a Monte Carlo folder (twice the default height).
pub(crate) fn figure(json: &McJson, tc: &[GridRow]) -> Figure {
    let band = Band {
        label: "z1 5–95 % quantile band".into(),
        points: tc
            .iter()
            .filter_map(|r| Some((r.t, r.z1_q05?, r.z1_q95?)))
            .collect(),
        color: color(0),
    };
    let series =
        |label: &str, f: &dyn Fn(&GridRow) -> Option<f64>, c: usize, style: Style| Series {
            label: label.into(),
            points: tc.iter().filter_map(|r| Some((r.t, f(r)?))).collect(),
            color: color(c),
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
    let n = json.paths as f64;
    let alive = Panel {
        caption: format!(
            "paths alive ({} of {} diverged)",
            json.diverged.count, json.paths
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
            "{} · Monte Carlo, {} paths, seeds {}..={} · noise scale {:?}",
            json.scenario, json.paths, json.seed_first, json.seed_last, json.noise_scale
        ),
        panels: vec![z1, e4, alive],
        size: (FIG_SIZE.0, FIG_SIZE.1 * 2),
    }
}
