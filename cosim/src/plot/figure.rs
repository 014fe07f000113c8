//! The figure model: what a figure shows (panels, series, bands, vertical
//! lines and marks), with no drawing in it. Builders such as [`super::run`],
//! the Monte Carlo and the sweep figures fill a [`Figure`];
//! [`super::render::save`] draws it.

pub use plotters::style::RGBColor;

/// Default figure size: pixels for PNG, user units for SVG.
pub const FIG_SIZE: (u32, u32) = (960, 540);

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// 2 px solid line (1 px beyond 1,000 points, where 2 px leaves gaps).
    Line,
    /// 1 px line, for a secondary series.
    Thin,
    /// 1 px dots, unconnected.
    Dots,
    /// 3 px filled circles, unconnected (a few measured points).
    Markers,
    /// 2 px solid line through 3 px filled circles (a few points joined).
    LineMarkers,
}

/// One curve of a panel.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text (empty: no legend entry).
    pub label: String,
    /// (x, y) in data units, already decimated; non-finite points (and
    /// non-positive ones on a log axis) are skipped when drawn.
    pub points: Vec<(f64, f64)>,
    pub color: RGBColor,
    pub style: Style,
}

/// A shaded band between a low and a high curve on a common x grid.
#[derive(Debug, Clone)]
pub struct Band {
    /// Legend text (empty: no legend entry).
    pub label: String,
    /// (x, low, high) in data units.
    pub points: Vec<(f64, f64, f64)>,
    /// Drawn at 25 % opacity.
    pub color: RGBColor,
}

/// A dashed vertical line at `x` in its own colour, with its legend text
/// (a value measured elsewhere, drawn against the panel's curves).
#[derive(Debug, Clone)]
pub struct Mark {
    /// Position in x data units.
    pub x: f64,
    /// Legend text (empty: no legend entry).
    pub label: String,
    pub color: RGBColor,
}

/// One chart: axes, bands, then series, then vertical lines and marks.
#[derive(Debug, Clone, Default)]
pub struct Panel {
    /// Text above the chart (may be empty).
    pub caption: String,
    /// Axis label, unit included ("t [s]").
    pub x_label: String,
    /// Axis label, unit included.
    pub y_label: String,
    /// Drawn in order, over the bands.
    pub series: Vec<Series>,
    pub bands: Vec<Band>,
    /// Vertical red lines at x, with their legend text.
    pub vlines: Vec<(f64, String)>,
    /// Dashed vertical lines in their own colours.
    pub marks: Vec<Mark>,
    pub log_x: bool,
    /// Non-positive values are not drawn.
    pub log_y: bool,
    /// Label the ticks of a log x axis of 1/(1−p) as percentiles p.
    pub percentile_x: bool,
    /// Shown, in red, when no series or band has a point.
    pub empty_note: String,
    /// (low, high) instead of the padded data range.
    pub y_range: Option<(f64, f64)>,
    /// Put the legend in the upper left corner (where a rising curve,
    /// such as a percentile distribution, leaves room).
    pub legend_left: bool,
}

/// A title over panels stacked vertically, each of equal height.
#[derive(Debug, Clone)]
pub struct Figure {
    pub title: String,
    pub panels: Vec<Panel>,
    /// (width, height) in pixels.
    pub size: (u32, u32),
}

impl Figure {
    /// One panel at [`FIG_SIZE`].
    pub(crate) fn single(title: String, panel: Panel) -> Self {
        Figure {
            title,
            panels: vec![panel],
            size: FIG_SIZE,
        }
    }
}

/// Palette entry i (ten distinct colours, then cycled).
pub fn color(i: usize) -> RGBColor {
    const C: [RGBColor; 10] = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(255, 127, 14),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
    ];
    C[i % C.len()]
}
