//! The folders `cosim plot` reads: a recorded run's trace.csv,
//! summary.json (in-process or real-time), timing.csv and `.hgrm` files,
//! or a Monte Carlo folder's mc.json and mc_timecourse.csv, each absent,
//! as recorded, mutated by cell, value or byte, or random. The figures
//! are read and built exactly as `cosim plot` does (a refusal is one
//! line), and now and then one of them is drawn.

use super::latency::{file, json, File, Json};
use crate::fuzz::material;
use proptest::prelude::*;
use proptest::sample::select;

/// One folder.
#[derive(Debug, Clone)]
pub enum Input {
    /// A run folder; `draw` picks a figure to draw.
    Run {
        /// `trace.csv` (absent if None).
        trace: Option<File>,
        /// `summary.json`: real-time (true) or in-process, mutated.
        summary: Option<(bool, Json)>,
        /// `timing.csv`.
        timing: Option<File>,
        /// `NAME.hgrm` files.
        hgrms: Vec<(&'static str, File)>,
        /// Which figure to draw, if any.
        draw: Option<u16>,
    },
    /// A Monte Carlo folder.
    Mc {
        /// `mc.json`.
        json: Option<Json>,
        /// `mc_timecourse.csv`.
        timecourse: File,
        /// Draw its figure.
        draw: bool,
    },
}

/// The generator.
pub fn input() -> impl Strategy<Value = Input> {
    let names = select(
        &[
            "loop_latency",
            "loop_latency_co",
            "tick_lateness",
            "plant_to_ctrl",
            "x_ns",
            "y_ms",
            "z_s",
            "a b",
            "é",
        ][..],
    );
    let run = (
        prop::option::weighted(0.95, file()),
        prop::option::weighted(0.9, (any::<bool>(), json())),
        prop::option::weighted(0.8, file()),
        proptest::collection::vec((names, file()), 0..3),
        prop::option::weighted(0.03, any::<u16>()),
    )
        .prop_map(|(trace, summary, timing, hgrms, draw)| Input::Run {
            trace,
            summary,
            timing,
            hgrms,
            draw,
        });
    let mc = (
        prop::option::weighted(0.95, json()),
        file(),
        prop::bool::weighted(0.03),
    )
        .prop_map(|(json, timecourse, draw)| Input::Mc {
            json,
            timecourse,
            draw,
        });
    prop_oneof![4 => run, 1 => mc]
}

/// Write the folder, read and build its figures, maybe draw one.
pub fn run(input: &Input) {
    let dir = crate::fuzz::case_dir("plot_folders");
    let put =
        |name: &str, bytes: Vec<u8>| std::fs::write(dir.path().join(name), bytes).expect("write");
    let figures = match input {
        Input::Run {
            trace,
            summary,
            timing,
            hgrms,
            draw,
        } => {
            let f = material::run_files();
            if let Some(t) = trace {
                put("trace.csv", t.bytes(&f.trace, ','));
            }
            if let Some((rt, j)) = summary {
                put(
                    "summary.json",
                    j.bytes(if *rt { &f.summary_rt } else { &f.summary }),
                );
            }
            if let Some(t) = timing {
                put("timing.csv", t.bytes(&f.timing, ','));
            }
            for (name, h) in hgrms {
                put(&format!("{name}.hgrm"), h.bytes(&f.hgrm, ' '));
            }
            cosim::plot::run_figures(dir.path())
                .map(|figs| draw.map(|i| figs[usize::from(i) % figs.len()].1.clone()))
        }
        Input::Mc {
            json,
            timecourse,
            draw,
        } => {
            let f = material::mc_files();
            if let Some(j) = json {
                put("mc.json", j.bytes(&f.json));
            }
            put("mc_timecourse.csv", timecourse.bytes(&f.timecourse, ','));
            assert!(cosim::mc::is_mc_folder(dir.path()));
            cosim::mc::mc_figure(dir.path()).map(|fig| draw.then_some(fig))
        }
    };
    match figures {
        Err(e) => crate::fuzz::one_line("cosim plot", &format!("{e:#}")),
        Ok(Some(fig)) => {
            if let Err(e) = cosim::plot::draw(&fig) {
                crate::fuzz::one_line("cosim plot (drawing)", &format!("{e:#}"));
            }
        }
        Ok(None) => {}
    }
}
