//! The in-process reference run: determinism (hash of f64::to_bits of the
//! whole trajectory), seed sensitivity, divergence handling, the trace
//! read back bit for bit, and the CLI's one-line errors.

use cosim::{run_in_process, Next, Simulation};
use plant_proc::WorldConfig;
use shared_types::record::divergence::Signal;
use shared_types::record::trace::{read_trace, TraceHasher};
use shared_types::{Overrides, StepRecord, Valid};
use std::hash::{DefaultHasher, Hash, Hasher};
use std::process::Command;

use crate::common::temp_dir;

fn scenario_with(name: &str, seed: u64, duration: f64, noise: Option<f64>) -> Valid {
    cosim::load_scenario(
        name,
        &Overrides {
            seed: Some(seed),
            duration: Some(duration),
            noise_scale: noise,
            ..Default::default()
        },
    )
    .expect("built-in scenario")
}

fn scenario(name: &str, seed: u64, duration: f64) -> Valid {
    scenario_with(name, seed, duration, None)
}

/// Every row of a run, in order.
fn rows(s: &Valid) -> (Vec<StepRecord>, bool) {
    let mut sim = Simulation::new(s).expect("builds");
    let mut rows = Vec::new();
    loop {
        match sim.next_row() {
            Next::Row(r) => rows.push(*r),
            Next::End(d) => return (rows, d.is_some()),
        }
    }
}

/// (hash of every row's f64 bits, rows, diverged)
fn trajectory_hash(s: &Valid) -> (u64, u64, bool) {
    let (rows, diverged) = rows(s);
    let mut h = TraceHasher::default();
    for r in &rows {
        h.add(r, s.order());
    }
    (h.finish(), rows.len() as u64, diverged)
}

/// A hash of only the named parts of every row.
fn hash_of(rows: &[StepRecord], part: impl Fn(&StepRecord) -> Vec<f64>) -> u64 {
    let mut h = DefaultHasher::new();
    for r in rows {
        for v in part(r) {
            v.to_bits().hash(&mut h);
        }
    }
    h.finish()
}

#[test]
fn same_scenario_and_seed_give_identical_trajectories() {
    for name in ["example2", "example1"] {
        let s = scenario(name, 7, if name == "example1" { 0.5 } else { 5.0 });
        let a = trajectory_hash(&s);
        let b = trajectory_hash(&s);
        assert_eq!(a, b, "{name}");
        assert_eq!(a.1, s.steps(), "{name} ran to the end");
    }
}

/// x and u of every row (what the noise moves; dw differs by construction).
fn x_and_u(r: &StepRecord) -> Vec<f64> {
    let mut v = r.x[..2].to_vec();
    v.push(r.act.map_or(f64::NAN, |a| a.u));
    v
}

#[test]
fn different_seeds_give_different_trajectories() {
    let (a, _) = rows(&scenario("example2", 1, 2.0));
    let (b, _) = rows(&scenario("example2", 2, 2.0));
    assert_eq!(a.len(), b.len());
    assert_ne!(hash_of(&a, x_and_u), hash_of(&b, x_and_u));
}

#[test]
fn noise_off_does_not_depend_on_the_seed() {
    let a = scenario_with("example2", 1, 2.0, Some(0.0));
    let b = scenario_with("example2", 2, 2.0, Some(0.0));
    // dw differs (it is recorded), the state does not: compare the states.
    let (ra, _) = rows(&a);
    let (rb, _) = rows(&b);
    assert_ne!(hash_of(&ra, |r| vec![r.dw]), hash_of(&rb, |r| vec![r.dw]));
    assert_eq!(hash_of(&ra, x_and_u), hash_of(&rb, x_and_u));
}

#[test]
fn noise_path_does_not_depend_on_switching() {
    // The dw column of whole runs with different switching is the same.
    let o = |sw: &str| Overrides {
        seed: Some(5),
        duration: Some(3.0),
        switching: Some(sw.into()),
        ..Default::default()
    };
    let a = cosim::load_scenario("example2", &o("periodic:0.5")).expect("scenario");
    let b = cosim::load_scenario("example2", &o("random:0.05")).expect("scenario");
    let (ra, _) = rows(&a);
    let (rb, _) = rows(&b);
    assert_eq!(ra.len(), rb.len());
    assert_ne!(
        hash_of(&ra, |r| vec![f64::from(r.sigma)]),
        hash_of(&rb, |r| vec![f64::from(r.sigma)]),
        "the switching paths differ"
    );
    assert_eq!(hash_of(&ra, |r| vec![r.dw]), hash_of(&rb, |r| vec![r.dw]));
}

#[test]
fn trace_csv_reads_back_to_the_same_bits() {
    let s = scenario("example1", 4, 0.3);
    let tmp = temp_dir("bits");
    let dir = tmp.path();
    run_in_process(&s, &WorldConfig::default(), dir).expect("run");
    let back = read_trace(&dir.join("trace.csv")).expect("reads");
    let (want, _) = rows(&s);
    assert_eq!(back.n, 3);
    assert_eq!(back.rows.len(), want.len());
    for (a, b) in back.rows.iter().zip(&want) {
        let mut ha = TraceHasher::default();
        let mut hb = TraceHasher::default();
        ha.add(a, 3);
        hb.add(b, 3);
        assert_eq!(ha.finish(), hb.finish(), "row {}", a.k);
    }
}

#[test]
fn trace_files_are_identical_and_follow_the_contract() {
    let s = scenario("example2", 3, 1.0);
    let tmp = temp_dir("ref");
    let dir = tmp.path();
    let (a, b) = (dir.join("a"), dir.join("b"));
    run_in_process(&s, &WorldConfig::default(), &a).expect("run a");
    run_in_process(&s, &WorldConfig::default(), &b).expect("run b");
    let ta = std::fs::read(a.join("trace.csv")).expect("trace a");
    let tb = std::fs::read(b.join("trace.csv")).expect("trace b");
    assert_eq!(ta, tb);
    let text = String::from_utf8(ta).expect("utf8");
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("k,t,sigma,x1,x2,yd,z1,z2,theta1,theta2,iota,vbar,v,varsigma,u,dw")
    );
    assert_eq!(lines.count() as u64, s.steps());
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(a.join("summary.json")).expect("summary"))
            .expect("json");
    for key in [
        "scenario",
        "seed",
        "mode",
        "steps",
        "diverged",
        "diverged_at",
        "z1_rms",
        "z1_max_abs",
        "max_abs_u",
        "max_abs_v",
        "wall_s",
    ] {
        assert!(summary.get(key).is_some(), "summary.json lacks {key}");
    }
    assert_eq!(summary["mode"], "in-process");
    assert_eq!(summary["steps"], 1000);
    assert_eq!(summary["diverged"], false);
    assert!(summary["diverged_at"].is_null());
}

#[test]
fn divergence_stops_the_run_and_keeps_the_trace() {
    let s = scenario("diverge", 1, 2.0);
    let tmp = temp_dir("div");
    let dir = tmp.path();
    let out = run_in_process(&s, &WorldConfig::default(), dir).expect("runs");
    let d = out.divergence.expect("diverges");
    // The `diverge` scenario's v leaves its bound first, at step 24.
    assert_eq!((d.signal, d.k), (Signal::V, 24), "{d}");
    assert!(out.summary.diverged);
    assert_eq!(out.summary.diverged_at, Some(d.t));
    assert_eq!(out.summary.steps, d.k);
    let text = std::fs::read_to_string(dir.join("trace.csv")).expect("trace");
    assert_eq!(text.lines().count() as u64, d.k + 1, "header + rows 0..k-1");
    // every written row is finite
    for line in text.lines().skip(1) {
        for f in line.split(',') {
            let v: f64 = f.parse().expect("number");
            assert!(v.is_finite(), "{line}");
        }
    }
}

#[test]
fn cli_bad_input_is_one_line_and_nonzero() {
    let tmp = temp_dir("cli");
    let dir = tmp.path();
    let bad = dir.join("bad.toml");
    let text = shared_types::scenario::BUILTIN
        .iter()
        .find(|(n, _)| *n == "example2")
        .map(|(_, t)| t.replace("k = [2.0, 4.0]", "k = [2.0]"))
        .expect("example2");
    std::fs::write(&bad, text).expect("write");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec!["--scenario".into(), bad.display().to_string()],
            "controller.k",
        ),
        (
            vec!["--scenario".into(), "/no/such/file.toml".into()],
            "cannot read scenario",
        ),
        (
            vec!["--switching".into(), "sometimes".into()],
            "unknown switching spec",
        ),
        (vec!["--duration".into(), "0.0005".into()], "sim.duration"),
        (
            vec!["--noise-scale".into(), "NaN".into()],
            "sim.noise_scale",
        ),
    ];
    for (args, needle) in cases {
        let out = Command::new(env!("CARGO_BIN_EXE_cosim"))
            .arg("sim")
            .args(&args)
            .arg("--out")
            .arg(dir.join("out"))
            .output()
            .expect("runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: one line: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn cli_divergence_exits_3_with_a_message() {
    let tmp = temp_dir("cli-div");
    let dir = tmp.path();
    let out = Command::new(env!("CARGO_BIN_EXE_cosim"))
        .args(["sim", "--scenario", "diverge", "--out"])
        .arg(dir)
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(3));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("diverged at t ="), "{err}");
    assert!(dir.join("trace.csv").exists() && dir.join("summary.json").exists());
}
