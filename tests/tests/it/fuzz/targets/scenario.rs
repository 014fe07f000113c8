//! Scenario files: a built-in scenario mutated as text or as a TOML tree
//! (extreme values, removed and unknown keys, grown arrays, wrong types),
//! or random bytes, loaded from a file with random command-line overrides
//! the way every front end loads one. A refusal is one line; an accepted
//! scenario must build all three models and step a few times.

use crate::fuzz::gen::{self, Edit, TreeEdit};
use crate::fuzz::material;
use cosim::Simulation;
use proptest::prelude::*;
use shared_types::scenario::ControllerModel;
use shared_types::{Overrides, Valid};

/// One scenario input.
#[derive(Debug, Clone)]
pub struct Input {
    /// The file.
    pub text: Text,
    /// `--seed`, `--duration`, `--noise-scale`, `--switching`.
    pub overrides: Overrides,
}

/// How the file's text is made.
#[derive(Debug, Clone)]
pub enum Text {
    /// Bytes (a seed with byte edits, or random).
    Bytes(Vec<u8>),
    /// Built-in scenario `seed` with tree edits, then byte edits.
    Tree(usize, Vec<TreeEdit>, Vec<Edit>),
    /// Built-in scenario `seed` on the time grid dt with k steps
    /// (`duration = k·dt`), then tree edits.
    Grid(usize, f64, f64, Vec<TreeEdit>),
}

impl Text {
    fn bytes(&self) -> Vec<u8> {
        match self {
            Text::Bytes(b) => b.clone(),
            Text::Tree(i, tree, edits) => {
                let seeds = material::scenario_texts();
                let t = gen::toml_edited(&seeds[*i % seeds.len()], tree);
                gen::apply_edits(t.as_bytes(), edits)
            }
            Text::Grid(i, dt, k, tree) => {
                let seeds = material::scenario_texts();
                let mut s: toml::Table =
                    seeds[*i % seeds.len()].parse().expect("built-in scenario");
                if let Some(toml::Value::Table(sim)) = s.get_mut("sim") {
                    sim.insert("dt".into(), toml::Value::Float(*dt));
                    sim.insert("duration".into(), toml::Value::Float(dt * k));
                }
                let t = toml::to_string(&s).expect("scenario text");
                gen::toml_edited(&t, tree).into_bytes()
            }
        }
    }
}

/// Overrides as the flags give them (clap parses numbers as Rust does).
pub fn overrides() -> impl Strategy<Value = Overrides> {
    (
        prop::option::weighted(0.2, any::<u64>()),
        prop::option::weighted(0.2, gen::float()),
        prop::option::weighted(0.2, gen::float()),
        prop::option::weighted(0.2, super::switching::spec_text()),
    )
        .prop_map(|(seed, duration, noise_scale, switching)| Overrides {
            seed,
            duration,
            noise_scale,
            switching,
        })
}

/// The generator.
pub fn input() -> impl Strategy<Value = Input> {
    let text = prop_oneof![
        2 => gen::mutated_bytes(material::scenario_texts()).prop_map(Text::Bytes),
        3 => (
            any::<usize>(),
            proptest::collection::vec(gen::tree_edit(), 1..5),
            proptest::collection::vec(gen::edit(), 0..2),
        )
            .prop_map(|(i, t, e)| Text::Tree(i, t, e)),
        1 => (
            any::<usize>(),
            gen::float(),
            prop_oneof![
                Just(1.0),
                Just(2.0),
                Just(20.0),
                Just(1e12),
                Just(1e12 + 1.0),
                Just(2f64.powi(53)),
                1.0..100.0f64
            ],
            proptest::collection::vec(gen::tree_edit(), 0..2),
        )
            .prop_map(|(i, dt, k, t)| Text::Grid(i, dt, k.round(), t)),
    ];
    (text, overrides()).prop_map(|(text, overrides)| Input { text, overrides })
}

/// Load the file as `--scenario PATH` with the overrides.
pub fn run(input: &Input) {
    let dir = crate::fuzz::case_dir("scenario_files");
    let path = dir.path().join("scenario.toml");
    std::fs::write(&path, input.text.bytes()).expect("write scenario");
    let path = path.to_string_lossy().into_owned();
    match shared_types::scenario::load(&path, &input.overrides) {
        Err(e) => crate::fuzz::one_line("scenario", &e.to_string()),
        Ok(v) => exercise(&v),
    }
}

/// An accepted scenario: the three models build and step (with the
/// actuator's piece cap and the sub-steps cut so a case stays short).
pub fn exercise(v: &Valid) {
    let _ = v.fingerprint();
    let mut s = v.scenario().clone();
    s.actuator.max_pieces = s.actuator.max_pieces.min(2000);
    if let ControllerModel::FuzzyBackstepping(c) = &mut s.controller {
        c.substeps = c.substeps.min(64);
    }
    let capped = s
        .into_valid()
        .unwrap_or_else(|e| panic!("a valid scenario with a smaller cap is refused: {e}"));
    let mut sim = Simulation::new(&capped)
        .unwrap_or_else(|e| panic!("a valid scenario is refused by a model: {e}"));
    material::run_rows(&mut sim, capped.modes(), 6);
}
