//! The valid material the generators mutate, made once per test process
//! by the product itself: the built-in scenarios and their expressions, a
//! short recorded run (trace.csv, timing.csv, summary.json, an `.hgrm`),
//! binary logs (`record.bin`) of finished and unfinished runs, and a small
//! Monte Carlo folder.

use cosim::{Next, Simulation};
use plant_proc::WorldConfig;
use shared_types::latency::Actuation;
use shared_types::record::hist::LatencyHist;
use shared_types::record::summary::{HygieneReport, Latencies, RealtimeStats};
use shared_types::record::{LogMeta, Recorder, RunMode, Summary};
use shared_types::scenario::{Scenario, BUILTIN};
use shared_types::{Overrides, Valid};
use std::path::Path;
use std::sync::OnceLock;

/// The text of every built-in scenario.
pub fn scenario_texts() -> Vec<String> {
    BUILTIN.iter().map(|(_, t)| t.to_string()).collect()
}

/// Every plant expression of the built-in scenarios.
pub fn expressions() -> Vec<String> {
    let mut v = Vec::new();
    for (name, text) in BUILTIN {
        let s = Scenario::from_toml(text, name).expect("built-in scenario");
        for m in &s.plant.modes {
            v.extend(m.f.iter().chain(&m.g).chain(&m.psi).cloned());
        }
    }
    v.sort();
    v.dedup();
    v
}

/// A built-in scenario, parsed.
pub fn builtin(name: &str) -> Scenario {
    Scenario::load(name).expect("built-in scenario").scenario
}

/// `example2` cut to `duration` seconds, validated.
pub fn short(name: &str, duration: f64) -> Valid {
    shared_types::scenario::load(
        name,
        &Overrides {
            duration: Some(duration),
            ..Overrides::default()
        },
    )
    .expect("short built-in scenario")
}

/// The scenario of the recorded material: `example2`, 20 steps.
pub fn base_valid() -> &'static Valid {
    static V: OnceLock<Valid> = OnceLock::new();
    V.get_or_init(|| short("example2", 0.02))
}

/// The latency model of the recorded run: late, lost and in-time samples.
pub const BASE_LATENCY: &str = "uniform:300us:2500us,loss:0.2";

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// A recorded run's files, as text.
#[derive(Debug)]
pub struct RunFiles {
    /// `trace.csv`.
    pub trace: String,
    /// `timing.csv`.
    pub timing: String,
    /// `summary.json` as written.
    pub summary: String,
    /// The same summary as a real-time run's (so `cosim plot` reads
    /// `timing.csv` too).
    pub summary_rt: String,
    /// An `.hgrm` percentile distribution.
    pub hgrm: String,
}

/// The recorded run of [`base_valid`] with [`BASE_LATENCY`] on arrival.
pub fn run_files() -> &'static RunFiles {
    static F: OnceLock<RunFiles> = OnceLock::new();
    F.get_or_init(|| {
        let dir = super::case_dir("material");
        let cfg = WorldConfig {
            actuation: Some(Actuation::Arrival),
            latency: BASE_LATENCY.parse().expect("latency"),
        };
        cosim::run_in_process(base_valid(), &cfg, dir.path()).expect("material run");
        let summary = read(&dir.path().join("summary.json"));
        let mut s: Summary = serde_json::from_str(&summary).expect("summary");
        s.mode = RunMode::Realtime;
        s.realtime = Some(RealtimeStats {
            latency: Latencies::default(),
            period_ns: 1_000_000,
            rate_hz: 1000.0,
            rate_scale: 1.0,
            spin_us: 0,
            real_time_factor: 1.0,
            after_switch_window_s: 0.005,
            alloc: None,
            rt: HygieneReport::default(),
        });
        let mut h = LatencyHist::new();
        for v in 1..=500u64 {
            h.record(v * v * 37);
        }
        RunFiles {
            trace: read(&dir.path().join("trace.csv")),
            timing: read(&dir.path().join("timing.csv")),
            summary,
            summary_rt: serde_json::to_string_pretty(&s).expect("summary"),
            hgrm: h.hgrm().to_text(),
        }
    })
}

/// `record.bin` of a run of `v`: finished (and kept), or stopped after
/// `stop_after` steps without finishing (as a killed writer leaves it).
fn log_of(v: &Valid, cfg: &WorldConfig, mode: RunMode, stop_after: Option<u64>) -> Vec<u8> {
    let dir = super::case_dir("material");
    let mut sim = Simulation::with_config(v, cfg).expect("material simulation");
    let meta = LogMeta {
        n: v.order(),
        steps: sim.steps(),
        dt: v.sim.dt,
        dt_ns: v.dt_ns(),
        seed: v.sim.seed,
        fingerprint: v.fingerprint(),
        scenario: v.name.clone(),
        mode,
        rate_scale: 1.0,
        period_ns: if mode == RunMode::Realtime {
            v.dt_ns()
        } else {
            0
        },
    };
    let mut rec = Recorder::create(dir.path(), &meta).expect("material record");
    let mut k = 0;
    while stop_after.is_none_or(|s| k < s) {
        match sim.step_into(&mut rec) {
            Ok(true) => k += 1,
            _ => break,
        }
    }
    if stop_after.is_none() {
        rec.keep_log(true);
        rec.finish().expect("material render");
    } else {
        drop(rec);
    }
    std::fs::read(dir.path().join("record.bin")).expect("material record.bin")
}

/// The scenario of the order-3 log: `example1`, 6 steps.
fn order3_valid() -> &'static Valid {
    static V: OnceLock<Valid> = OnceLock::new();
    V.get_or_init(|| short("example1", 0.0006))
}

/// Binary logs: finished with latency, unfinished, a real-time one of order 3.
pub fn logs() -> &'static [Vec<u8>] {
    static L: OnceLock<Vec<Vec<u8>>> = OnceLock::new();
    L.get_or_init(|| {
        let lat = WorldConfig {
            actuation: Some(Actuation::Arrival),
            latency: BASE_LATENCY.parse().expect("latency"),
        };
        let plain = WorldConfig::default();
        vec![
            log_of(base_valid(), &lat, RunMode::InProcess, None),
            log_of(base_valid(), &plain, RunMode::Lockstep, Some(9)),
            log_of(order3_valid(), &lat, RunMode::Realtime, None),
        ]
    })
}

/// The scenario log `i` of [`logs`] was recorded with.
pub fn log_scenario(i: usize) -> &'static Valid {
    match i {
        2 => order3_valid(),
        _ => base_valid(),
    }
}

/// A Monte Carlo folder's files, as text.
#[derive(Debug)]
pub struct McFiles {
    /// `mc.json`.
    pub json: String,
    /// `mc_timecourse.csv`.
    pub timecourse: String,
}

/// A three-path Monte Carlo run of `example2` over 0.05 s.
pub fn mc_files() -> &'static McFiles {
    static F: OnceLock<McFiles> = OnceLock::new();
    F.get_or_init(|| {
        let dir = super::case_dir("material");
        let cfg = cosim::mc::McConfig {
            scenario: short("example2", 0.05),
            world: WorldConfig::default(),
            ensemble: cosim::mc::Ensemble {
                paths: 3,
                grid: Some(0.01),
                threads: Some(1),
            },
            progress: false,
        };
        let report = cosim::mc::run(&cfg).expect("material Monte Carlo");
        cosim::mc::write(&report, dir.path()).expect("material Monte Carlo files");
        McFiles {
            json: read(&dir.path().join("mc.json")),
            timecourse: read(&dir.path().join("mc_timecourse.csv")),
        }
    })
}

/// Run up to `steps` rows of a simulation; every σ must be a mode.
pub fn run_rows(sim: &mut Simulation, modes: usize, steps: usize) {
    for _ in 0..steps {
        match sim.next_row() {
            Next::Row(r) => assert!(
                (1..=modes as u32).contains(&r.sigma),
                "row {} has mode {} of {modes}",
                r.k,
                r.sigma
            ),
            Next::End(_) => break,
        }
    }
}
