//! `--latency` specs: the grammar (delays with units at their extremes,
//! `,loss:P`, unknown kinds), random text, `hgrm:FILE` with a mutated
//! percentile file, and `replay:DIR` with a mutated record of the very
//! scenario and seed (so the replay is checked past its fingerprint). A
//! refusal is one line; an accepted model drives a short run of the three
//! models with ideal and on-arrival actuation.

use crate::fuzz::gen::{self, CsvEdit, Edit, TreeEdit};
use crate::fuzz::material;
use cosim::Simulation;
use plant_proc::{LatencyModel, WorldConfig};
use proptest::prelude::*;
use proptest::sample::select;
use shared_types::latency::{Actuation, LatencySpec};

/// One latency input.
#[derive(Debug, Clone)]
pub struct Input {
    /// The spec.
    pub spec: Spec,
    /// On-arrival (true) or ideal actuation.
    pub arrival: bool,
}

/// Where the spec comes from.
#[derive(Debug, Clone)]
pub enum Spec {
    /// The text as given.
    Text(String),
    /// `hgrm:FILE` (with `,loss:P` if given) and the file's content.
    Hgrm(File, Option<String>),
    /// `replay:DIR`: the folder's summary.json and timing.csv.
    Replay(Option<Json>, Option<File>),
}

/// A mutated text file.
#[derive(Debug, Clone)]
pub enum File {
    /// Cell edits (whitespace- or comma-separated), then byte edits.
    Cells(Vec<CsvEdit>, Vec<Edit>),
    /// Random bytes.
    Bytes(Vec<u8>),
}

impl File {
    pub fn bytes(&self, seed: &str, sep: char) -> Vec<u8> {
        match self {
            File::Cells(cells, edits) => {
                gen::apply_edits(gen::csv_edited(seed, sep, cells).as_bytes(), edits)
            }
            File::Bytes(b) => b.clone(),
        }
    }
}

/// A mutated JSON file.
#[derive(Debug, Clone)]
pub struct Json(pub Vec<TreeEdit>, pub Vec<Edit>);

impl Json {
    pub fn bytes(&self, seed: &str) -> Vec<u8> {
        gen::apply_edits(gen::json_edited(seed, &self.0).as_bytes(), &self.1)
    }
}

/// A mutated table or random bytes.
pub fn file() -> impl Strategy<Value = File> {
    prop_oneof![
        6 => (
            proptest::collection::vec(gen::csv_edit(), 0..4),
            proptest::collection::vec(gen::edit(), 0..2)
        )
            .prop_map(|(c, e)| File::Cells(c, e)),
        1 => proptest::collection::vec(any::<u8>(), 0..300).prop_map(File::Bytes),
    ]
}

/// A mutated JSON document.
pub fn json() -> impl Strategy<Value = Json> {
    (
        proptest::collection::vec(gen::tree_edit(), 0..3),
        proptest::collection::vec(gen::edit(), 0..2),
    )
        .prop_map(|(t, e)| Json(t, e))
}

fn duration() -> impl Strategy<Value = String> {
    let unit = select(&["ns", "us", "µs", "ms", "s", "", "h", "S", " us", "us "][..]);
    prop_oneof![
        5 => (select(gen::NUM_TOKENS), unit.clone()).prop_map(|(n, u)| format!("{n}{u}")),
        3 => (0..5000u32, unit).prop_map(|(n, u)| format!("{n}{u}")),
        1 => gen::text(),
    ]
}

fn loss() -> impl Strategy<Value = Option<String>> {
    prop::option::weighted(
        0.3,
        prop_oneof![
            3 => select(gen::NUM_TOKENS).prop_map(str::to_string),
            3 => (0.0..1.0f64).prop_map(|p| p.to_string()),
            1 => gen::text(),
        ],
    )
}

/// The generator.
pub fn input() -> impl Strategy<Value = Input> {
    let model = prop_oneof![
        1 => Just("none".to_string()),
        3 => duration().prop_map(|d| format!("const:{d}")),
        3 => (duration(), duration()).prop_map(|(a, b)| format!("uniform:{a}:{b}")),
        1 => (select(&["", "none:", "hgrm:", "replay:", "const", "uniform:1us", "Const:1us", "sometimes"][..]), gen::text())
            .prop_map(|(k, t)| format!("{k}{t}")),
    ];
    let text = (model, loss()).prop_map(|(m, l)| match l {
        Some(p) => format!("{m},loss:{p}"),
        None => m,
    });
    let spec = prop_oneof![
        4 => text.prop_map(Spec::Text),
        1 => gen::text().prop_map(Spec::Text),
        2 => (file(), loss()).prop_map(|(f, l)| Spec::Hgrm(f, l)),
        2 => (prop::option::weighted(0.9, json()), prop::option::weighted(0.9, file()))
            .prop_map(|(s, t)| Spec::Replay(s, t)),
    ];
    (spec, any::<bool>()).prop_map(|(spec, arrival)| Input { spec, arrival })
}

/// Parse, build the model, run a few steps.
pub fn run(input: &Input) {
    let files = material::run_files();
    let dir = crate::fuzz::case_dir("latency_specs");
    let text = match &input.spec {
        Spec::Text(t) => t.clone(),
        Spec::Hgrm(f, loss) => {
            let p = dir.path().join("loop_latency.hgrm");
            std::fs::write(&p, f.bytes(&files.hgrm, ' ')).expect("write hgrm");
            match loss {
                Some(l) => format!("hgrm:{},loss:{l}", p.display()),
                None => format!("hgrm:{}", p.display()),
            }
        }
        Spec::Replay(summary, timing) => {
            let d = dir.path();
            if let Some(s) = summary {
                std::fs::write(d.join("summary.json"), s.bytes(&files.summary))
                    .expect("write summary");
            }
            if let Some(t) = timing {
                std::fs::write(d.join("timing.csv"), t.bytes(&files.timing, ','))
                    .expect("write timing");
            }
            format!("replay:{}", d.display())
        }
    };
    let spec = match text.parse::<LatencySpec>() {
        Ok(s) => s,
        Err(e) => return crate::fuzz::one_line("--latency", &e),
    };
    let v = material::base_valid();
    let model = match LatencyModel::new(&spec, v) {
        Ok(m) => m,
        Err(e) => return crate::fuzz::one_line("--latency (model)", &e),
    };
    let _ = model.max_delay_ns(v.dt_ns());
    // A replay takes its actuation from the run it replays (a conflicting
    // one is refused, by design); the others take the input's.
    let actuation = if spec.replayed().is_some() {
        None
    } else if input.arrival {
        Some(Actuation::Arrival)
    } else {
        Some(Actuation::Ideal)
    };
    let cfg = WorldConfig {
        actuation,
        latency: spec,
    };
    let mut sim = Simulation::with_config(v, &cfg)
        .unwrap_or_else(|e| panic!("a latency model that builds is refused by the world: {e}"));
    let _ = sim.world().max_lag_steps();
    material::run_rows(&mut sim, v.modes(), 25);
}
