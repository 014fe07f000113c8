//! Figures of a run folder (`cosim plot DIR`, `cosim sim --plot`) and the
//! small figure toolkit the Monte Carlo plot shares.
//!
//! Reads `DIR/trace.csv` (the trace contract of `shared_types::trace`) and
//! `DIR/summary.json` (scenario, seed, mode and divergence for the titles) and
//! writes, inside DIR, each figure as both `NAME.svg` and `NAME.png`:
//!
//! | file | content |
//! | --- | --- |
//! | `y_yd` | y = x1 and the reference y_d against t |
//! | `z1` | tracking error z1 = x1 − y_d |
//! | `x1` … `xn` | each state |
//! | `theta1` … `thetan` | each adaptive parameter θhat_i |
//! | `iota` | the Nussbaum argument ι |
//! | `sigma` | the switching signal σ(t) |
//! | `v`, `u` | controller output v and actuator output u |
//! | `hysteresis` | the loop u against v (whole run, and t ≥ T/2) |
//! | `hgrm_<stem>` | one percentile plot per `DIR/*.hgrm` (real-time runs) |
//! | `latency` | all `.hgrm` distributions overlaid |
//!
//! Long traces are decimated for drawing: min/max per bucket, at most
//! [`MAX_POINTS`] points per series, so the envelope of a 400,000-row trace
//! (spikes included) survives. Text is rendered with an embedded DejaVu Sans
//! (no system fonts needed). A trace with one row or none (a run that
//! diverged at once) still gives valid figures, with a note saying why they
//! are empty.

use anyhow::{bail, Context, Result};
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::sync::Once;

/// Most points drawn per series (min/max decimation beyond that).
pub const MAX_POINTS: usize = 4000;

/// Figure size in pixels (PNG) and in SVG user units.
pub const FIG_SIZE: (u32, u32) = (960, 540);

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

// ---------------------------------------------------------------------------
// Reading a run folder
// ---------------------------------------------------------------------------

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
    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.cols.first().map_or(0, Vec::len)
    }

    /// A column by name (empty slice if absent).
    pub fn col(&self, name: &str) -> &[f64] {
        self.names
            .iter()
            .position(|c| c == name)
            .map_or(&[][..], |j| &self.cols[j][..])
    }
}

/// Read `trace.csv`: the header must be the contract's header for some n;
/// every row must have that many numeric fields.
pub fn read_trace(path: &Path) -> Result<Trace> {
    let file =
        std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let mut lines = std::io::BufReader::with_capacity(1 << 20, file).lines();
    let header = match lines.next() {
        Some(h) => h.with_context(|| format!("cannot read {}", path.display()))?,
        None => bail!("{}: empty file (no header line)", path.display()),
    };
    let header = header.trim_end();
    let names: Vec<String> = header.split(',').map(str::to_string).collect();
    let n = names
        .iter()
        .filter(|c| c.len() > 1 && c.starts_with('x') && c[1..].bytes().all(|b| b.is_ascii_digit()))
        .count();
    if n == 0 || header != shared_types::trace::header(n) {
        bail!(
            "{}: header is not a trace header (expected k,t,sigma,x1..xn,yd,z1..zn,theta1..thetan,iota,vbar,v,varsigma,u,dw; found \"{}\")",
            path.display(),
            truncate(header, 120)
        );
    }
    let m = names.len();
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); m];
    for (i, line) in lines.enumerate() {
        let line = line.with_context(|| format!("cannot read {}", path.display()))?;
        let line = line.trim_end();
        if line.is_empty() {
            continue;
        }
        let lineno = i + 2;
        let mut count = 0;
        for (j, field) in line.split(',').enumerate() {
            if j >= m {
                count = j + 1;
                break;
            }
            let v: f64 = field.trim().parse().map_err(|_| {
                anyhow::anyhow!(
                    "{} line {lineno}: column {} is not a number: \"{}\"",
                    path.display(),
                    names[j],
                    truncate(field, 40)
                )
            })?;
            cols[j].push(v);
            count = j + 1;
        }
        if count != m {
            bail!(
                "{} line {lineno}: expected {m} fields, found {}",
                path.display(),
                if count > m {
                    line.split(',').count()
                } else {
                    count
                }
            );
        }
    }
    Ok(Trace { n, names, cols })
}

fn truncate(s: &str, max: usize) -> String {
    if s.chars().count() <= max {
        s.to_string()
    } else {
        s.chars().take(max).collect::<String>() + "…"
    }
}

/// What the titles need from `summary.json`.
#[derive(Debug, Clone)]
pub struct RunInfo {
    /// Scenario name.
    pub scenario: String,
    /// Seed, if known.
    pub seed: Option<u64>,
    /// "in-process", "lockstep", "realtime", … ("?" if unknown).
    pub mode: String,
    /// Divergence time and signal, if the run diverged.
    pub diverged: Option<(f64, String)>,
    /// Rows the summary reports, if present.
    pub steps: Option<u64>,
}

impl RunInfo {
    /// "example2 · seed 1 · in-process".
    pub fn title(&self) -> String {
        let seed = self.seed.map_or("?".to_string(), |s| s.to_string());
        format!("{} · seed {} · {}", self.scenario, seed, self.mode)
    }
}

/// Read `summary.json` (a missing file is not an error: the folder name
/// stands in for the scenario; a malformed one is).
pub fn read_run_info(dir: &Path) -> Result<RunInfo> {
    let path = dir.join("summary.json");
    let fallback = || RunInfo {
        scenario: dir
            .file_name()
            .map_or("run".to_string(), |s| s.to_string_lossy().into_owned()),
        seed: None,
        mode: "?".into(),
        diverged: None,
        steps: None,
    };
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            eprintln!(
                "cosim: note: {} not found; titles use the folder name",
                path.display()
            );
            return Ok(fallback());
        }
        Err(e) => return Err(e).with_context(|| format!("cannot read {}", path.display())),
    };
    let v: serde_json::Value = serde_json::from_str(&text)
        .with_context(|| format!("{} is not valid JSON", path.display()))?;
    if !v.is_object() {
        bail!("{}: expected a JSON object", path.display());
    }
    let fb = fallback();
    let diverged = match (v["diverged"].as_bool(), v["diverged_at"].as_f64()) {
        (Some(true), Some(t)) => {
            Some((t, v["diverged_signal"].as_str().unwrap_or("?").to_string()))
        }
        _ => None,
    };
    Ok(RunInfo {
        scenario: v["scenario"].as_str().map_or(fb.scenario, str::to_string),
        seed: v["seed"].as_u64(),
        mode: v["mode"].as_str().unwrap_or("?").to_string(),
        diverged,
        steps: v["steps"].as_u64(),
    })
}

/// One `.hgrm` percentile distribution (HdrHistogram text output:
/// `Value Percentile TotalCount 1/(1-Percentile)` rows, `#[...]` footer).
#[derive(Debug, Clone)]
pub struct Hgrm {
    /// File stem.
    pub name: String,
    /// (value, percentile in [0, 1], total count) rows.
    pub rows: Vec<(f64, f64, u64)>,
    /// `#[Max = …]` if present.
    pub max: Option<f64>,
    /// `#[Mean = …]` if present.
    pub mean: Option<f64>,
    /// Unit of the values: from a `_ns`/`_us`/`_ms`/`_s` stem suffix,
    /// otherwise µs (the HdrHistogram convention `shared_types::rt` follows:
    /// ns recorded, written in µs).
    pub unit: &'static str,
}

/// Parse an `.hgrm` file.
pub fn read_hgrm(path: &Path) -> Result<Hgrm> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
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
    let mut rows = Vec::new();
    let (mut max, mut mean) = (None, None);
    for (i, line) in text.lines().enumerate() {
        let l = line.trim();
        if l.is_empty() {
            continue;
        }
        if let Some(footer) = l.strip_prefix("#[") {
            for part in footer.trim_end_matches(']').split(',') {
                let mut kv = part.splitn(2, '=');
                let (k, v) = (
                    kv.next().unwrap_or("").trim(),
                    kv.next().unwrap_or("").trim(),
                );
                match k {
                    "Max" => max = v.parse().ok(),
                    "Mean" => mean = v.parse().ok(),
                    _ => {}
                }
            }
            continue;
        }
        if l.starts_with('#') || l.starts_with("Value") {
            continue;
        }
        let f: Vec<&str> = l.split_whitespace().collect();
        let bad = || {
            anyhow::anyhow!(
                "{} line {}: not an hgrm row: \"{}\"",
                path.display(),
                i + 1,
                truncate(l, 60)
            )
        };
        if f.len() < 3 {
            return Err(bad());
        }
        let value: f64 = f[0].parse().map_err(|_| bad())?;
        let p: f64 = f[1].parse().map_err(|_| bad())?;
        let count: u64 = f[2].parse().map_err(|_| bad())?;
        if !(0.0..=1.0).contains(&p) || !value.is_finite() {
            return Err(bad());
        }
        rows.push((value, p, count));
    }
    Ok(Hgrm {
        name,
        rows,
        max,
        mean,
        unit,
    })
}

// ---------------------------------------------------------------------------
// Decimation
// ---------------------------------------------------------------------------

/// Min/max decimation: at most `max_points` points (≥ 2), keeping per bucket
/// of consecutive rows the lowest and highest value in time order, so spikes
/// survive. Non-finite points are dropped.
pub fn decimate_minmax(t: &[f64], y: &[f64], max_points: usize) -> Vec<(f64, f64)> {
    let len = t.len().min(y.len());
    let finite = |i: usize| t[i].is_finite() && y[i].is_finite();
    if len <= max_points {
        return (0..len)
            .filter(|&i| finite(i))
            .map(|i| (t[i], y[i]))
            .collect();
    }
    let buckets = (max_points / 2).max(1);
    let size = len.div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets);
    let mut start = 0;
    while start < len {
        let end = (start + size).min(len);
        let (mut lo, mut hi): (Option<usize>, Option<usize>) = (None, None);
        for i in start..end {
            if !finite(i) {
                continue;
            }
            if lo.is_none_or(|j| y[i] < y[j]) {
                lo = Some(i);
            }
            if hi.is_none_or(|j| y[i] > y[j]) {
                hi = Some(i);
            }
        }
        match (lo, hi) {
            (Some(a), Some(b)) if a == b => out.push((t[a], y[a])),
            (Some(a), Some(b)) => {
                let (first, second) = if a < b { (a, b) } else { (b, a) };
                out.push((t[first], y[first]));
                out.push((t[second], y[second]));
            }
            _ => {}
        }
        start = end;
    }
    out
}

/// Decimation of a parametric curve (x(k), y(k)), e.g. the hysteresis loop:
/// keep a point once it is `tol` (a fraction of the data range) away from
/// the last kept one; then stride down to `max_points`.
pub fn decimate_curve(x: &[f64], y: &[f64], max_points: usize) -> Vec<(f64, f64)> {
    let pts: Vec<(f64, f64)> = x
        .iter()
        .zip(y)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(a, b)| (*a, *b))
        .collect();
    if pts.len() <= max_points {
        return pts;
    }
    let (xr, yr) = (span(pts.iter().map(|p| p.0)), span(pts.iter().map(|p| p.1)));
    let (tx, ty) = (xr / 800.0, yr / 800.0);
    let mut kept = Vec::new();
    let mut last = pts[0];
    kept.push(last);
    for &p in &pts[1..] {
        if (p.0 - last.0).abs() > tx || (p.1 - last.1).abs() > ty {
            kept.push(p);
            last = p;
        }
    }
    if let Some(&end) = pts.last() {
        if kept.last() != Some(&end) {
            kept.push(end);
        }
    }
    if kept.len() > max_points {
        let stride = kept.len().div_ceil(max_points);
        kept = kept.into_iter().step_by(stride).collect();
    }
    kept
}

fn span(it: impl Iterator<Item = f64>) -> f64 {
    let (lo, hi) = it.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if hi >= lo {
        hi - lo
    } else {
        0.0
    }
}

// ---------------------------------------------------------------------------
// The figure toolkit
// ---------------------------------------------------------------------------

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// Solid line.
    Line,
    /// Thin line (a secondary series).
    Thin,
    /// Small dots.
    Dots,
}

/// One series of a panel.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text (empty: no legend entry).
    pub label: String,
    /// Points (already decimated).
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub color: RGBColor,
    /// Drawing style.
    pub style: Style,
}

/// A shaded band between two curves on a common x grid.
#[derive(Debug, Clone)]
pub struct Band {
    /// Legend text.
    pub label: String,
    /// (x, low, high).
    pub points: Vec<(f64, f64, f64)>,
    /// Colour (drawn translucent).
    pub color: RGBColor,
}

/// One chart.
#[derive(Debug, Clone, Default)]
pub struct Panel {
    /// Panel caption (may be empty).
    pub caption: String,
    /// x axis label, with unit.
    pub x_label: String,
    /// y axis label, with unit.
    pub y_label: String,
    /// Series, drawn in order after the bands.
    pub series: Vec<Series>,
    /// Shaded bands.
    pub bands: Vec<Band>,
    /// Vertical marker lines (x, legend text), drawn in red.
    pub vlines: Vec<(f64, String)>,
    /// Logarithmic x axis.
    pub log_x: bool,
    /// Logarithmic y axis (non-positive values are not drawn).
    pub log_y: bool,
    /// Label x ticks of a log axis 1/(1−p) as percentiles.
    pub percentile_x: bool,
    /// Text shown in the plot area when there is nothing to draw.
    pub empty_note: String,
    /// Fixed y range (instead of the data range).
    pub y_range: Option<(f64, f64)>,
}

/// A figure: a title over panels stacked vertically.
#[derive(Debug, Clone)]
pub struct Figure {
    /// Title (names scenario, seed and mode).
    pub title: String,
    /// The panels.
    pub panels: Vec<Panel>,
    /// Size in pixels.
    pub size: (u32, u32),
}

impl Figure {
    /// A one-panel figure of the default size.
    pub fn single(title: String, panel: Panel) -> Self {
        Figure {
            title,
            panels: vec![panel],
            size: FIG_SIZE,
        }
    }
}

/// Write `dir/name.svg` and `dir/name.png`; returns both paths.
pub fn save(fig: &Figure, dir: &Path, name: &str) -> Result<Vec<PathBuf>> {
    ensure_font();
    let svg = dir.join(format!("{name}.svg"));
    let png = dir.join(format!("{name}.png"));
    {
        let root = SVGBackend::new(&svg, fig.size).into_drawing_area();
        render(&root, fig).with_context(|| format!("cannot draw {}", svg.display()))?;
    }
    let (w, h) = fig.size;
    let mut rgb = vec![0u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, fig.size).into_drawing_area();
        render(&root, fig).with_context(|| format!("cannot draw {}", png.display()))?;
    }
    write_png(&png, &rgb, fig.size).with_context(|| format!("cannot write {}", png.display()))?;
    Ok(vec![svg, png])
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
        if hi / lo < 1.0 + 1e-9 {
            return (lo / 2.0, hi * 2.0);
        }
        let pad = (hi / lo).powf(0.04);
        return (lo / pad, hi * pad);
    }
    if lo > hi {
        return (0.0, 1.0);
    }
    let w = hi - lo;
    if w <= 1e-12 * lo.abs().max(hi.abs()).max(1e-300) {
        let d = if lo == 0.0 { 0.5 } else { 0.1 * lo.abs() };
        return (lo - d, hi + d);
    }
    (lo - 0.04 * w, hi + 0.04 * w)
}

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
    }
    v
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> DrawResult<()> {
    let (x0, x1) = axis_range(panel_values(p, true).into_iter(), p.log_x);
    let (y0, y1) = p
        .y_range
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

fn percentile_label(x: &f64) -> String {
    // x = 1/(1−p)  →  p = 1 − 1/x
    if *x <= 1.0 {
        return "0%".into();
    }
    let p = 100.0 * (1.0 - 1.0 / x);
    let digits = ((x.log10() - 2.0).ceil().max(0.0)) as usize;
    format!("{p:.digits$}%")
}

fn fill_chart<'a, DB, X, Y>(
    c: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    p: &Panel,
    (y0, y1): (f64, f64),
) -> DrawResult<()>
where
    DB: DrawingBackend + 'a,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    {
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
        mesh.draw().map_err(err)?;
    }
    let ok_y = |y: f64| y.is_finite() && (!p.log_y || y > 0.0);
    let ok_x = |x: f64| x.is_finite() && (!p.log_x || x > 0.0);
    let mut labelled = false;
    for band in &p.bands {
        let pts: Vec<&(f64, f64, f64)> = band
            .points
            .iter()
            .filter(|q| ok_x(q.0) && ok_y(q.1) && ok_y(q.2))
            .collect();
        if pts.len() < 2 {
            continue;
        }
        let mut poly: Vec<(f64, f64)> = pts.iter().map(|q| (q.0, q.1)).collect();
        poly.extend(pts.iter().rev().map(|q| (q.0, q.2)));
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
    for s in &p.series {
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|q| ok_x(q.0) && ok_y(q.1))
            .collect();
        if pts.is_empty() {
            continue;
        }
        let color = s.color;
        let anno = match s.style {
            Style::Dots => c
                .draw_series(pts.iter().map(|q| Circle::new(*q, 1, color.filled())))
                .map_err(err)?,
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
    for (x, label) in &p.vlines {
        if !ok_x(*x) {
            continue;
        }
        let anno = c
            .draw_series(LineSeries::new(
                vec![(*x, y0), (*x, y1)],
                RED.stroke_width(1),
            ))
            .map_err(err)?;
        if !label.is_empty() {
            labelled = true;
            anno.label(label.as_str())
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], RED.stroke_width(1)));
        }
    }
    let empty =
        p.series.iter().all(|s| s.points.is_empty()) && p.bands.iter().all(|b| b.points.is_empty());
    if empty && !p.empty_note.is_empty() {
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
            .map_err(err)?;
    }
    if labelled {
        c.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .label_font((FONT, 13).into_font())
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(err)?;
    }
    Ok(())
}

/// Palette for series i.
pub fn color(i: usize) -> RGBColor {
    const C: [RGBColor; 6] = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(255, 127, 14),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
    ];
    C[i % C.len()]
}

// ---------------------------------------------------------------------------
// `cosim plot DIR`
// ---------------------------------------------------------------------------

/// Write every figure of the run folder `dir`; returns the files written.
/// A Monte Carlo folder (`mc_timecourse.csv`, no trace) gets its `mc`
/// figure redrawn.
pub fn plot_dir(dir: &Path) -> Result<Vec<PathBuf>> {
    if !dir.is_dir() {
        bail!("{} is not a folder", dir.display());
    }
    let trace_path = dir.join("trace.csv");
    if !trace_path.is_file() {
        if dir.join("mc_timecourse.csv").is_file() {
            return crate::mc::replot(dir);
        }
        bail!("{} not found", trace_path.display());
    }
    let info = read_run_info(dir)?;
    let trace = read_trace(&trace_path)?;
    let mut written = Vec::new();
    for (name, fig) in trace_figures(&trace, &info) {
        written.extend(save(&fig, dir, &name)?);
    }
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
            written.extend(save(&fig, dir, &format!("hgrm_{}", h.name))?);
        }
        let fig = Figure::single(
            format!("{} — latency and tick-lateness percentiles", info.title()),
            hgrm_panel(&hgrms),
        );
        written.extend(save(&fig, dir, "latency")?);
    }
    Ok(written)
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
            let mut label = h.name.clone();
            if let Some(m) = h.max {
                label += &format!(" (max {m} {})", h.unit);
            }
            Series {
                label,
                // p = 1 has no finite 1/(1−p): it is the max, in the legend.
                points: h
                    .rows
                    .iter()
                    .filter(|r| r.1 < 1.0)
                    .map(|r| (1.0 / (1.0 - r.1), r.0))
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
        suffix = format!("  [DIVERGED at t = {td} s: {sig}]");
    }
    let empty_note = match (&info.diverged, tr.rows()) {
        (Some((td, sig)), 0) => format!("no rows: the run diverged at t = {td} s ({sig})"),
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
    figs.push((
        "z1".to_string(),
        fig(
            "tracking error z1 = y − y_d",
            panel("z1 [–]", vec![line("z1", "z1", 0)]),
        ),
    ));
    for i in 1..=tr.n {
        figs.push((
            format!("x{i}"),
            fig(
                &format!("state x{i}"),
                panel(
                    &format!("x{i} [–]"),
                    vec![line(&format!("x{i}"), &format!("x{i}"), 0)],
                ),
            ),
        ));
    }
    for i in 1..=tr.n {
        figs.push((
            format!("theta{i}"),
            fig(
                &format!("adaptive parameter θhat{i}"),
                panel(
                    &format!("θhat{i} [–]"),
                    vec![line(&format!("θhat{i}"), &format!("theta{i}"), 2)],
                ),
            ),
        ));
    }
    figs.push((
        "iota".to_string(),
        fig(
            "Nussbaum argument ι (gain N(ι) = ι² cos ι)",
            panel("ι [rad]", vec![line("ι", "iota", 4)]),
        ),
    ));
    figs.push((
        "sigma".to_string(),
        fig(
            "switching signal σ(t)",
            panel("σ (mode) [–]", vec![line("σ", "sigma", 3)]),
        ),
    ));
    figs.push((
        "v".to_string(),
        fig(
            "controller output v = N(ι)·vbar + v0",
            panel("v [–]", vec![line("v", "v", 0)]),
        ),
    ));
    figs.push((
        "u".to_string(),
        fig(
            "actuator output u = μ1 v + μ2 ς (Bouc–Wen)",
            panel("u [–]", vec![line("u", "u", 1)]),
        ),
    ));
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
