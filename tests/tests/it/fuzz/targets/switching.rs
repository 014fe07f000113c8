//! `--switching` specs and schedule files, and `[switching]` tables as
//! values: each is applied to a valid scenario of m modes and validated
//! the way every front end does; a refusal is one line; an accepted
//! signal is stepped through a run's k (with jumps ahead) and must give
//! a mode in 1..=m at every k, without hanging.

use crate::fuzz::gen;
use crate::fuzz::material;
use plant_proc::Switching;
use proptest::prelude::*;
use proptest::sample::select;
use shared_types::scenario::{parse_switching_override, ModeSpec, Scenario, SwitchingSpec};
use std::sync::OnceLock;

/// One switching input.
#[derive(Debug, Clone)]
pub struct Input {
    /// The signal.
    pub signal: Signal,
    /// m, the number of plant modes.
    pub modes: usize,
    /// dt of the scenario.
    pub dt: f64,
    /// The seed.
    pub seed: u64,
    /// Increments of k between the `mode` calls.
    pub steps: Vec<u64>,
}

/// Where the signal comes from.
#[derive(Debug, Clone)]
pub enum Signal {
    /// `--switching TEXT`; `schedule:` specs name the case's schedule file.
    Flag(String, Option<Vec<u8>>),
    /// A `[switching]` table.
    Table(SwitchingSpec),
}

/// A `--switching` value without a file.
pub fn spec_text() -> impl Strategy<Value = String> {
    let kind = select(
        &[
            "periodic",
            "random",
            "markov",
            "schedule",
            "Periodic",
            "",
            "periodic:",
            "sine",
        ][..],
    );
    let num = prop_oneof![
        3 => select(gen::NUM_TOKENS).prop_map(str::to_string),
        1 => gen::text(),
    ];
    prop_oneof![
        6 => (kind, proptest::collection::vec(num, 0..4))
            .prop_map(|(k, parts)| std::iter::once(k.to_string()).chain(parts).collect::<Vec<_>>().join(":")),
        1 => gen::text(),
    ]
}

/// The text of a schedule file: `t mode` lines, comments, separators,
/// extremes, garbage; or random bytes.
fn schedule_file() -> impl Strategy<Value = Vec<u8>> {
    let token = prop_oneof![
        4 => select(gen::NUM_TOKENS).prop_map(str::to_string),
        2 => (0..5u32).prop_map(|m| m.to_string()),
        1 => gen::text(),
    ];
    let line = prop_oneof![
        6 => (token.clone(), select(&[" ", ",", "\t", ", ", "  ", ";"][..]), token)
            .prop_map(|(a, s, b)| format!("{a}{s}{b}")),
        1 => Just("# a comment".to_string()),
        1 => Just(String::new()),
        1 => gen::text(),
    ];
    let lines = proptest::collection::vec(line, 0..24);
    prop_oneof![
        6 => (lines, select(&["\n", "\r\n", "\r"][..])).prop_map(|(l, eol)| l.join(eol).into_bytes()),
        1 => proptest::collection::vec(any::<u8>(), 0..256),
        1 => (0.0..1.0f64, 1..20000usize).prop_map(|(p, k)| {
            (0..k).map(|i| format!("{} {}\n", i as f64 * p, 1 + i % 2)).collect::<String>().into_bytes()
        }),
    ]
}

fn mode() -> impl Strategy<Value = usize> {
    prop_oneof![4 => 1..5usize, 1 => select(&[0usize, 64, 65, usize::MAX][..])]
}

fn table() -> impl Strategy<Value = SwitchingSpec> {
    prop_oneof![
        (gen::float(), mode()).prop_map(|(period, initial_mode)| SwitchingSpec::Periodic {
            period,
            initial_mode
        }),
        (gen::float(), gen::float(), mode()).prop_map(|(mean_dwell, min_dwell, initial_mode)| {
            SwitchingSpec::Random {
                mean_dwell,
                min_dwell,
                initial_mode,
            }
        }),
        (
            gen::float(),
            proptest::collection::vec(proptest::collection::vec(gen::float(), 0..5), 0..5),
            mode()
        )
            .prop_map(|(rate, jump, initial_mode)| SwitchingSpec::Markov {
                rate,
                jump,
                initial_mode
            }),
        proptest::collection::vec((gen::float(), mode()), 0..12)
            .prop_map(|entries| SwitchingSpec::Schedule { entries }),
    ]
}

/// The generator.
pub fn input() -> impl Strategy<Value = Input> {
    let flag = prop_oneof![
        3 => spec_text().prop_map(|s| Signal::Flag(s, None)),
        2 => schedule_file().prop_map(|f| Signal::Flag(String::new(), Some(f))),
    ];
    (
        prop_oneof![2 => flag, 3 => table().prop_map(Signal::Table)],
        prop_oneof![4 => 1..5usize, 1 => Just(64usize)],
        select(&[1e-3, 1e-4, 1e-9, 0.25, 1.0, 1e-6][..]),
        any::<u64>(),
        proptest::collection::vec(
            prop_oneof![4 => 1..3u64, 1 => 1..1000u64, 1 => Just(1u64 << 40)],
            0..100,
        ),
    )
        .prop_map(|(signal, modes, dt, seed, steps)| Input {
            signal,
            modes,
            dt,
            seed,
            steps,
        })
}

/// `example2` with m modes (copies of its first), step dt, 1000 steps.
fn scenario(m: usize, dt: f64) -> Scenario {
    static BASE: OnceLock<Scenario> = OnceLock::new();
    let mut s = BASE.get_or_init(|| material::builtin("example2")).clone();
    let first: ModeSpec = s.plant.modes[0].clone();
    s.plant.modes = vec![first; m];
    s.sim.dt = dt;
    s.sim.duration = dt * 1000.0;
    s
}

/// Parse, validate, step the signal.
pub fn run(input: &Input) {
    let mut s = scenario(input.modes, input.dt);
    let dir = crate::fuzz::case_dir("switching_specs");
    match &input.signal {
        Signal::Flag(text, file) => {
            let spec = match file {
                Some(bytes) => {
                    let p = dir.path().join("schedule.txt");
                    std::fs::write(&p, bytes).expect("write schedule");
                    format!("schedule:{}", p.display())
                }
                None => text.clone(),
            };
            match parse_switching_override(&spec, &s.switching) {
                Ok(sw) => s.switching = sw,
                Err(e) => return crate::fuzz::one_line("--switching", &e.to_string()),
            }
        }
        Signal::Table(t) => s.switching = t.clone(),
    }
    let v = match s.into_valid() {
        Ok(v) => v,
        Err(e) => return crate::fuzz::one_line("switching", &e.to_string()),
    };
    let m = v.modes();
    let mut sw = Switching::new(&v.switching, m, input.seed, v.sim.dt);
    let steps = v.steps();
    let mut k = 0u64;
    for inc in std::iter::once(0).chain(input.steps.iter().copied()) {
        k = k.saturating_add(inc);
        if k >= steps {
            break;
        }
        let sigma = sw.mode(k);
        assert!(
            (1..=m as u32).contains(&sigma),
            "σ_{k} = {sigma} outside 1..={m} for {:?}",
            v.switching
        );
    }
    let _ = sw.next_switch_time();
}
