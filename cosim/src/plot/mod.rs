//! Figures: a small drawing toolkit and the figures of a run folder.
//!
//! The toolkit is `figure` (the model: figures, panels, series, bands,
//! colours), [`render`] (plotters, SVG and PNG files) and `decimate`
//! (bounded point counts for long series); it depends on nothing else in
//! this crate, so any figure builder can use it. `run` builds the figures
//! of a run folder from its files and holds their readers. Data path:
//! files of a run → `run` → [`Figure`] → [`save`] → `NAME.svg`/`NAME.png`.

pub(crate) mod decimate;
pub(crate) mod figure;
pub mod render;
pub(crate) mod run;

pub use decimate::{decimate_curve, decimate_minmax, MAX_POINTS};
pub use figure::{color, Band, Figure, Mark, Panel, RGBColor, Series, Style, FIG_SIZE};
pub use render::{draw, save};
pub use run::{
    plot_dir, read_hgrm, read_run_info, read_trace, run_figures, trace_figures, Hgrm, RunInfo,
    Trace,
};
