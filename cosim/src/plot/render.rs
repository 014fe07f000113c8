//! Drawing a [`Figure`] with plotters and saving it as `NAME.svg` and
//! `NAME.png` (8-bit palette when the image has at most 256 colours, best
//! compression). Text uses an embedded DejaVu Sans, so no system fonts are
//! needed. Data path: [`Figure`] → SVG and bitmap backends → files.

use super::figure::{Figure, Panel, Style};
use anyhow::{Context, Result};
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Once;

/// Family name the embedded font is registered under.
const FONT: &str = "sans-serif";

/// Register the embedded font once per process (plotters' `ab_glyph` text
/// renderer looks fonts up by family name).
fn ensure_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // DejaVu Sans is a valid TrueType font: this cannot fail, and if it
        // did the figures would fail with a clear "font unavailable" error.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
        let _ = plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold());
    });
}

/// Write `dir/name.svg` and `dir/name.png`; returns both paths.
pub fn save(fig: &Figure, dir: &Path, name: &str) -> Result<Vec<PathBuf>> {
    let svg = dir.join(format!("{name}.svg"));
    let png = dir.join(format!("{name}.png"));
    let (text, rgb) = draw(fig).with_context(|| format!("cannot draw {}", svg.display()))?;
    std::fs::write(&svg, text).with_context(|| format!("cannot write {}", svg.display()))?;
    write_png(&png, &rgb, fig.size).with_context(|| format!("cannot write {}", png.display()))?;
    Ok(vec![svg, png])
}

/// Draw `fig` in memory: the SVG text and the RGB pixels (3 bytes per
/// pixel, rows top to bottom) of the PNG that [`save`] writes.
pub fn draw(fig: &Figure) -> Result<(String, Vec<u8>)> {
    ensure_font();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, fig.size).into_drawing_area();
        render(&root, fig).context("SVG")?;
    }
    let (w, h) = fig.size;
    let mut rgb = vec![0u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, fig.size).into_drawing_area();
        render(&root, fig).context("bitmap")?;
    }
    Ok((svg, rgb))
}

/// Encode an RGB buffer as PNG with an 8-bit palette when the figure has at
/// most 256 colours (a plot almost always does after anti-aliasing is
/// counted... if not, plain RGB), best compression: figures stay small.
fn write_png(path: &Path, rgb: &[u8], (w, h): (u32, u32)) -> Result<()> {
    let file = std::fs::File::create(path)?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_compression(png::Compression::Best);
    enc.set_filter(png::FilterType::NoFilter);
    // Try a palette.
    let mut palette: Vec<[u8; 3]> = Vec::new();
    let mut lookup: std::collections::HashMap<[u8; 3], u8> = std::collections::HashMap::new();
    let mut indices = Vec::with_capacity(rgb.len() / 3);
    let mut fits = true;
    for px in rgb.chunks_exact(3) {
        let c = [px[0], px[1], px[2]];
        let i = match lookup.get(&c) {
            Some(&i) => i,
            None => {
                if palette.len() == 256 {
                    fits = false;
                    break;
                }
                let i = palette.len() as u8;
                palette.push(c);
                lookup.insert(c, i);
                i
            }
        };
        indices.push(i);
    }
    if fits {
        enc.set_color(png::ColorType::Indexed);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_palette(palette.concat());
        let mut wr = enc.write_header()?;
        wr.write_image_data(&indices)?;
        wr.finish()?;
    } else {
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_filter(png::FilterType::Paeth);
        let mut wr = enc.write_header()?;
        wr.write_image_data(rgb)?;
        wr.finish()?;
    }
    Ok(())
}

/// plotters' errors as text (their types differ per backend).
type DrawResult<T> = std::result::Result<T, String>;

fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("{e:?}")
}

fn render<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, fig: &Figure) -> anyhow::Result<()> {
    render_inner(root, fig).map_err(|e| anyhow::anyhow!("plotting failed: {e}"))
}

fn render_inner<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, fig: &Figure) -> DrawResult<()> {
    root.fill(&WHITE).map_err(err)?;
    let body = root
        .titled(&fig.title, (FONT, 20).into_font())
        .map_err(err)?;
    let n = fig.panels.len().max(1);
    let areas = body.split_evenly((n, 1));
    for (area, panel) in areas.iter().zip(&fig.panels) {
        draw_panel(area, panel)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// Largest |end| of a linear axis: its padded width stays finite.
const FAR: f64 = f64::MAX / 2.2;

/// Axis range of the finite values (positive only for a log axis), padded;
/// a fixed default when there are none, widened when degenerate.
fn axis_range(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values {
        if v.is_finite() && (!log || v > 0.0) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if log {
        if lo > hi {
            return (1.0, 10.0);
        }
        // Keep the padded hi/lo finite (plotters counts its decades, and
        // loops for ever on an infinite count): values beyond 1e±140 are
        // drawn clipped.
        let (lo, hi) = (lo.clamp(1e-140, 1e140), hi.clamp(1e-140, 1e140));
        if hi / lo < 1.0 + 1e-9 {
            return (lo / 2.0, hi * 2.0);
        }
        let pad = (hi / lo).powf(0.04);
        return (lo / pad, hi * pad);
    }
    if lo > hi {
        return (0.0, 1.0);
    }
    // Keep the padded width finite (plotters cannot place ticks on an
    // infinite one): values beyond ±FAR are drawn clipped.
    let (lo, hi) = (lo.clamp(-FAR, FAR), hi.clamp(-FAR, FAR));
    let w = hi - lo;
    if w <= 1e-12 * lo.abs().max(hi.abs()).max(1e-300) {
        let d = if lo == 0.0 { 0.5 } else { 0.1 * lo.abs() };
        return (lo - d, hi + d);
    }
    (lo - 0.04 * w, hi + 0.04 * w)
}

/// Every x (or every y: series, band edges) of a panel, for its axis range.
fn panel_values(p: &Panel, x: bool) -> Vec<f64> {
    let mut v = Vec::new();
    for s in &p.series {
        v.extend(s.points.iter().map(|q| if x { q.0 } else { q.1 }));
    }
    for b in &p.bands {
        for q in &b.points {
            if x {
                v.push(q.0);
            } else {
                v.push(q.1);
                v.push(q.2);
            }
        }
    }
    if x {
        v.extend(p.vlines.iter().map(|l| l.0));
        v.extend(p.marks.iter().map(|m| m.x));
    }
    v
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> DrawResult<()> {
    let (x0, x1) = axis_range(panel_values(p, true).into_iter(), p.log_x);
    let (y0, y1) = p
        .y_range
        .map(|(a, b)| {
            if p.log_y {
                (a.clamp(1e-140, 1e140), b.clamp(1e-140, 1e140))
            } else {
                (a.clamp(-FAR, FAR), b.clamp(-FAR, FAR))
            }
        })
        .filter(|(a, b)| a < b && (!p.log_y || *a > 0.0))
        .unwrap_or_else(|| axis_range(panel_values(p, false).into_iter(), p.log_y));
    let mut b = ChartBuilder::on(area);
    b.margin(10)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .caption(&p.caption, (FONT, 15).into_font());
    match (p.log_x, p.log_y) {
        (false, false) => {
            let mut c = b.build_cartesian_2d(x0..x1, y0..y1).map_err(err)?;
            fill_chart(&mut c, p, (y0, y1))
        }
        (true, false) => {
            let mut c = b
                .build_cartesian_2d((x0..x1).log_scale(), y0..y1)
                .map_err(err)?;
            fill_chart(&mut c, p, (y0, y1))
        }
        (false, true) => {
            let mut c = b
                .build_cartesian_2d(x0..x1, (y0..y1).log_scale())
                .map_err(err)?;
            fill_chart(&mut c, p, (y0, y1))
        }
        (true, true) => {
            let mut c = b
                .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
                .map_err(err)?;
            fill_chart(&mut c, p, (y0, y1))
        }
    }
}

/// `v` pulled into 100 widths of the axis range `(lo, hi)` around it (in
/// ln on a log axis, and within e^±700 there); NaN stays NaN.
fn near(v: f64, (lo, hi): (f64, f64), log: bool) -> f64 {
    if log {
        let (a, b) = (lo.ln(), hi.ln());
        let m = 100.0 * (b - a);
        v.ln().max(a - m).max(-700.0).min(b + m).min(700.0).exp()
    } else {
        let m = 100.0 * (hi - lo);
        v.max(lo - m).min(hi + m)
    }
}

/// Tick label of x = 1/(1−p): p in percent, with more decimals past 99 %.
fn percentile_label(x: &f64) -> String {
    // x = 1/(1−p)  →  p = 1 − 1/x
    if *x <= 1.0 {
        return "0%".into();
    }
    let p = 100.0 * (1.0 - 1.0 / x);
    let digits = ((x.log10() - 2.0).ceil().max(0.0)) as usize;
    format!("{p:.digits$}%")
}

/// What a chart's drawing functions need of its axes: which points can be
/// drawn (finite, positive on a log axis) and where far ones are pulled in.
#[derive(Debug, Clone, Copy)]
struct Axes {
    /// x axis range.
    x: (f64, f64),
    /// y axis range.
    y: (f64, f64),
    log_x: bool,
    log_y: bool,
}

impl Axes {
    fn ok_x(&self, x: f64) -> bool {
        x.is_finite() && (!self.log_x || x > 0.0)
    }

    fn ok_y(&self, y: f64) -> bool {
        y.is_finite() && (!self.log_y || y > 0.0)
    }

    /// Points far outside the axes are pulled in to 100 axis widths beyond
    /// them (still off the chart): plotters' pixel arithmetic overflows i32
    /// for a point 1e300 widths away.
    fn near_x(&self, x: f64) -> f64 {
        near(x, self.x, self.log_x)
    }

    fn near_y(&self, y: f64) -> f64 {
        near(y, self.y, self.log_y)
    }
}

/// An axis of f64 values that plotters can draw and label.
trait Axis: Ranged<ValueType = f64> + ValueFormatter<f64> {}

impl<T: Ranged<ValueType = f64> + ValueFormatter<f64>> Axis for T {}

/// A chart of the panel's coordinates.
type Chart<'a, 'b, DB, X, Y> = &'b mut ChartContext<'a, DB, Cartesian2d<X, Y>>;

/// Draw panel `p` on its chart: mesh, bands, series, vertical lines,
/// marks, the empty note, the legend (if anything has a label).
fn fill_chart<'a, DB, X, Y>(
    c: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    p: &Panel,
    (y0, y1): (f64, f64),
) -> DrawResult<()>
where
    DB: DrawingBackend + 'a,
    X: Axis,
    Y: Axis,
{
    let xr = c.x_range();
    let ax = Axes {
        x: (xr.start, xr.end),
        y: (y0, y1),
        log_x: p.log_x,
        log_y: p.log_y,
    };
    let mut d = Drawing { c, p, ax };
    d.mesh()?;
    let mut labelled = d.bands()?;
    labelled |= d.series()?;
    labelled |= d.verticals()?;
    d.empty_note()?;
    if labelled {
        d.legend()?;
    }
    Ok(())
}

/// Panel `p` being drawn on its chart `c`, whose axes are `ax`: the phases
/// of [`fill_chart`], one method each.
struct Drawing<'a, 'b, DB: DrawingBackend, X: Axis, Y: Axis> {
    c: Chart<'a, 'b, DB, X, Y>,
    p: &'b Panel,
    ax: Axes,
}

impl<'a, DB, X, Y> Drawing<'a, '_, DB, X, Y>
where
    DB: DrawingBackend + 'a,
    X: Axis,
    Y: Axis,
{
    /// The grid, the tick labels and the axis labels.
    fn mesh(&mut self) -> DrawResult<()> {
        let Drawing { c, p, .. } = self;
        let mut mesh = c.configure_mesh();
        mesh.x_desc(p.x_label.as_str())
            .y_desc(p.y_label.as_str())
            .label_style((FONT, 13).into_font())
            .axis_desc_style((FONT, 14).into_font())
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(205, 205, 205));
        if p.percentile_x {
            mesh.x_label_formatter(&percentile_label);
        }
        mesh.draw().map_err(err)
    }

    /// The shaded bands (their drawable points only); whether one has a label.
    fn bands(&mut self) -> DrawResult<bool> {
        let Drawing { c, p, ax } = self;
        let mut labelled = false;
        for band in &p.bands {
            let pts: Vec<&(f64, f64, f64)> = band
                .points
                .iter()
                .filter(|q| ax.ok_x(q.0) && ax.ok_y(q.1) && ax.ok_y(q.2))
                .collect();
            if pts.len() < 2 {
                continue;
            }
            let mut poly: Vec<(f64, f64)> = pts
                .iter()
                .map(|q| (ax.near_x(q.0), ax.near_y(q.1)))
                .collect();
            poly.extend(pts.iter().rev().map(|q| (ax.near_x(q.0), ax.near_y(q.2))));
            let color = band.color;
            let anno = c
                .draw_series(std::iter::once(Polygon::new(
                    poly,
                    color.mix(0.25).filled(),
                )))
                .map_err(err)?;
            if !band.label.is_empty() {
                labelled = true;
                anno.label(band.label.as_str()).legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 18, y + 5)], color.mix(0.25).filled())
                });
            }
        }
        Ok(labelled)
    }

    /// The series in their styles; whether one has a label.
    fn series(&mut self) -> DrawResult<bool> {
        let Drawing { c, p, ax } = self;
        let mut labelled = false;
        for s in &p.series {
            let pts: Vec<(f64, f64)> = s
                .points
                .iter()
                .copied()
                .filter(|q| ax.ok_x(q.0) && ax.ok_y(q.1))
                .map(|q| (ax.near_x(q.0), ax.near_y(q.1)))
                .collect();
            if pts.is_empty() {
                continue;
            }
            let color = s.color;
            let anno = match s.style {
                Style::Dots => c
                    .draw_series(pts.iter().map(|q| Circle::new(*q, 1, color.filled())))
                    .map_err(err)?,
                Style::Markers => c
                    .draw_series(pts.iter().map(|q| Circle::new(*q, 3, color.filled())))
                    .map_err(err)?,
                Style::LineMarkers => {
                    c.draw_series(pts.iter().map(|q| Circle::new(*q, 3, color.filled())))
                        .map_err(err)?;
                    c.draw_series(LineSeries::new(pts, color.stroke_width(2)))
                        .map_err(err)?
                }
                Style::Line | Style::Thin => {
                    // Dense (decimated) series are drawn 1 px wide: the
                    // bitmap backend leaves gaps in steep 2 px segments.
                    let w = if s.style == Style::Line && pts.len() < 1000 {
                        2
                    } else {
                        1
                    };
                    if pts.len() == 1 {
                        c.draw_series(std::iter::once(Circle::new(pts[0], 3, color.filled())))
                            .map_err(err)?
                    } else {
                        c.draw_series(LineSeries::new(pts, color.stroke_width(w)))
                            .map_err(err)?
                    }
                }
            };
            if !s.label.is_empty() {
                labelled = true;
                anno.label(s.label.as_str()).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                });
            }
        }
        Ok(labelled)
    }

    /// The vertical lines: the red ones (solid, 1 px), then the marks (dashed,
    /// 2 px, in their colours); whether one has a label.
    fn verticals(&mut self) -> DrawResult<bool> {
        let Drawing { c, p, ax } = self;
        let (y0, y1) = ax.y;
        // (where it is drawn, its x in data units, style, dashed, label)
        let red = p.vlines.iter().map(|(x, label)| {
            let style = RED.stroke_width(1);
            (ax.near_x(*x), *x, style, false, label.as_str())
        });
        let marks = p
            .marks
            .iter()
            .map(|m| (m.x, m.x, m.color.stroke_width(2), true, m.label.as_str()));
        let mut labelled = false;
        for (at, x, style, dashed, label) in red.chain(marks) {
            if !ax.ok_x(x) {
                continue;
            }
            let line = vec![(at, y0), (at, y1)];
            let anno = if dashed {
                c.draw_series(DashedLineSeries::new(line, 6, 4, style))
            } else {
                c.draw_series(LineSeries::new(line, style))
            }
            .map_err(err)?;
            if !label.is_empty() {
                labelled = true;
                anno.label(label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
            }
        }
        Ok(labelled)
    }

    /// The panel's empty note, in red in the middle, if it has no point.
    fn empty_note(&mut self) -> DrawResult<()> {
        let Drawing { c, p, .. } = self;
        let empty = p.series.iter().all(|s| s.points.is_empty())
            && p.bands.iter().all(|b| b.points.is_empty());
        if !empty || p.empty_note.is_empty() {
            return Ok(());
        }
        let area = c.plotting_area();
        let (w, h) = area.dim_in_pixel();
        let style = TextStyle::from((FONT, 16).into_font()).color(&RED).pos(
            plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Center,
                plotters::style::text_anchor::VPos::Center,
            ),
        );
        area.strip_coord_spec()
            .draw_text(&p.empty_note, &style, ((w / 2) as i32, (h / 2) as i32))
            .map_err(err)
    }

    /// The legend box, upper right (upper left if the panel asks).
    fn legend(&mut self) -> DrawResult<()> {
        let Drawing { c, p, .. } = self;
        c.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .label_font((FONT, 13).into_font())
            .position(if p.legend_left {
                SeriesLabelPosition::UpperLeft
            } else {
                SeriesLabelPosition::UpperRight
            })
            .draw()
            .map_err(err)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::figure::{color, Series};

    /// Ranges plotters can tick: finite ends, finite width, and on a log
    /// axis a finite ratio (an infinite one made plotters count decades
    /// for ever, and ±1e308 data an infinite linear width: both hung
    /// `cosim plot`; found by the fuzzing).
    #[test]
    fn axis_ranges_of_extreme_data_are_finite() {
        let cases: [(&[f64], bool); 6] = [
            (&[-f64::MAX, f64::MAX], false),
            (&[f64::MAX, f64::MAX], false),
            (&[-1e308, 0.0], false),
            (&[5e-324, 7.7e303], true),
            (&[2.2e-308, 1.7e308], true),
            (&[1e300, 1e300], true),
        ];
        for (values, log) in cases {
            let (lo, hi) = axis_range(values.iter().copied(), log);
            assert!(lo.is_finite() && hi.is_finite() && lo < hi, "{values:?}");
            assert!((hi - lo).is_finite(), "{values:?}: width");
            if log {
                assert!(lo > 0.0 && (hi / lo).is_finite(), "{values:?}: ratio");
            }
        }
        assert_eq!(axis_range([0.0, 10.0].into_iter(), false), (-0.4, 10.4));
    }

    #[test]
    fn extreme_data_draws() {
        // A fixed y range with data 1e300 widths above it overflowed
        // plotters' pixel arithmetic (found by the fuzzing).
        let mut far = Panel {
            series: vec![Series {
                label: "alive".into(),
                points: vec![(0.0, 0.5), (1.0, 1e300), (2.0, -1e300)],
                color: color(0),
                style: Style::Line,
            }],
            y_range: Some((0.0, 1.05)),
            ..Panel::default()
        };
        draw(&Figure::single("far".into(), far.clone())).expect("draws");
        far.log_y = true;
        draw(&Figure::single("far, log".into(), far)).expect("draws");
        for (points, log_x) in [
            (vec![(-f64::MAX, 0.0), (f64::MAX, 1.0)], false),
            (vec![(5e-324, 1.0), (7.7e303, 2.0)], true),
        ] {
            let fig = Figure::single(
                "extremes".into(),
                Panel {
                    series: vec![Series {
                        label: "s".into(),
                        points,
                        color: color(0),
                        style: Style::Line,
                    }],
                    log_x,
                    ..Panel::default()
                },
            );
            draw(&fig).expect("draws");
        }
    }
}
