//! Figures drawn from what a run folder can hold: panels whose series,
//! bands and markers carry extreme values (±1e308, subnormals, −0, NaN,
//! ±∞, equal values), on linear and log axes, with a fixed y range that
//! may be empty or inverted, and titles and labels of awkward text (a
//! scenario name, an `.hgrm` file name). Drawing must succeed or fail
//! with one line.

use crate::fuzz::gen;
use cosim::plot::{color, Band, Figure, Panel, Series, Style, FIG_SIZE};
use proptest::prelude::*;
use proptest::sample::select;

fn point() -> impl Strategy<Value = (f64, f64)> {
    (gen::float(), gen::float())
}

fn series() -> impl Strategy<Value = Series> {
    (
        gen::text(),
        proptest::collection::vec(point(), 0..40),
        0..12usize,
        select(&[Style::Line, Style::Thin, Style::Dots][..]),
    )
        .prop_map(|(label, points, c, style)| Series {
            label,
            points,
            color: color(c),
            style,
        })
}

fn band() -> impl Strategy<Value = Band> {
    (
        gen::text(),
        proptest::collection::vec((gen::float(), gen::float(), gen::float()), 0..20),
    )
        .prop_map(|(label, points)| Band {
            label,
            points,
            color: color(0),
        })
}

fn panel() -> impl Strategy<Value = Panel> {
    (
        (gen::text(), gen::text(), gen::text(), gen::text()),
        proptest::collection::vec(series(), 0..3),
        proptest::collection::vec(band(), 0..2),
        proptest::collection::vec((gen::float(), gen::text()), 0..3),
        (any::<bool>(), any::<bool>(), any::<bool>(), any::<bool>()),
        prop::option::weighted(0.2, (gen::float(), gen::float())),
    )
        .prop_map(
            |(
                (caption, x_label, y_label, empty_note),
                series,
                bands,
                vlines,
                (log_x, log_y, percentile_x, legend_left),
                y_range,
            )| Panel {
                caption,
                x_label,
                y_label,
                series,
                bands,
                vlines,
                log_x,
                log_y,
                percentile_x,
                empty_note,
                y_range,
                legend_left,
                marks: Vec::new(),
            },
        )
}

/// The generator.
pub fn input() -> impl Strategy<Value = Figure> {
    (
        gen::text(),
        proptest::collection::vec(panel(), 1..4),
        select(&[FIG_SIZE, (FIG_SIZE.0, FIG_SIZE.1 * 2), (480, 270)][..]),
    )
        .prop_map(|(title, panels, size)| Figure {
            title,
            panels,
            size,
        })
}

/// Draw it.
pub fn run(fig: &Figure) {
    if let Err(e) = cosim::plot::draw(fig) {
        crate::fuzz::one_line("drawing", &format!("{e:#}"));
    }
}
