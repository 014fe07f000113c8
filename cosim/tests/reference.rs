//! The in-process reference run: determinism (hash of f64::to_bits of the
//! whole trajectory), seed sensitivity, divergence handling, and the CLI's
//! one-line errors.

use cosim::{run_in_process, Simulation, StepEnd};
use shared_types::{Overrides, Scenario, StepRecord};
use std::hash::{DefaultHasher, Hash, Hasher};
use std::path::PathBuf;
use std::process::Command;

fn scenario(name: &str, seed: u64, duration: f64) -> Scenario {
    cosim::load_scenario(
        name,
        &Overrides {
            seed: Some(seed),
            duration: Some(duration),
            ..Default::default()
        },
    )
    .expect("built-in scenario")
}

fn hash_row(h: &mut DefaultHasher, r: &StepRecord, n: usize) {
    r.k.hash(h);
    r.sigma.hash(h);
    let scalars = [r.t, r.yd, r.iota, r.vbar, r.v, r.varsigma, r.u, r.dw];
    for v in scalars
        .iter()
        .chain(&r.x[..n])
        .chain(&r.z[..n])
        .chain(&r.theta[..n])
    {
        v.to_bits().hash(h);
    }
}

/// (hash of every row's f64 bits, rows, diverged)
fn trajectory_hash(s: &Scenario) -> (u64, u64, bool) {
    let mut sim = Simulation::new(s).expect("builds");
    let mut h = DefaultHasher::new();
    let mut rows = 0;
    loop {
        match sim.step() {
            StepEnd::Row(r) => {
                hash_row(&mut h, &r, s.order());
                rows += 1;
            }
            StepEnd::Done => return (h.finish(), rows, false),
            StepEnd::Diverged(_) => return (h.finish(), rows, true),
        }
    }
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

#[test]
fn different_seeds_give_different_trajectories() {
    let a = trajectory_hash(&scenario("example2", 1, 2.0));
    let b = trajectory_hash(&scenario("example2", 2, 2.0));
    assert_ne!(a.0, b.0);
    assert_eq!(a.1, b.1);
}

#[test]
fn noise_off_does_not_depend_on_the_seed() {
    let mut a = scenario("example2", 1, 2.0);
    let mut b = scenario("example2", 2, 2.0);
    a.sim.noise_scale = 0.0;
    b.sim.noise_scale = 0.0;
    // dw differs (it is recorded), the state does not: compare the states.
    let states = |s: &Scenario| {
        let mut sim = Simulation::new(s).expect("builds");
        let mut h = DefaultHasher::new();
        while let StepEnd::Row(r) = sim.step() {
            for x in &r.x[..2] {
                x.to_bits().hash(&mut h);
            }
            r.u.to_bits().hash(&mut h);
        }
        h.finish()
    };
    assert_eq!(states(&a), states(&b));
}

#[test]
fn trace_files_are_identical_and_follow_the_contract() {
    let s = scenario("example2", 3, 1.0);
    let dir = std::env::temp_dir().join(format!("cosim-ref-{}", std::process::id()));
    let (a, b) = (dir.join("a"), dir.join("b"));
    run_in_process(&s, &a).expect("run a");
    run_in_process(&s, &b).expect("run b");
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
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn divergence_stops_the_run_and_keeps_the_trace() {
    let s = scenario("diverge", 1, 2.0);
    let dir = std::env::temp_dir().join(format!("cosim-div-{}", std::process::id()));
    let out = run_in_process(&s, &dir).expect("runs");
    let d = out.divergence.expect("diverges");
    assert!(
        d.signal == "x1" || d.signal == "v" || d.signal == "u",
        "{d}"
    );
    assert!(d.t < 0.25, "blows up before t = 0.2 s: {d}");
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
    let _ = std::fs::remove_dir_all(&dir);
}

fn cosim_bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_cosim"))
}

#[test]
fn cli_bad_input_is_one_line_and_nonzero() {
    let dir = std::env::temp_dir().join(format!("cosim-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp");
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
        let out = Command::new(cosim_bin())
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
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn cli_divergence_exits_3_with_a_message() {
    let dir = std::env::temp_dir().join(format!("cosim-cli-div-{}", std::process::id()));
    let out = Command::new(cosim_bin())
        .args(["sim", "--scenario", "diverge", "--out"])
        .arg(&dir)
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(3));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("diverged at t ="), "{err}");
    assert!(dir.join("trace.csv").exists() && dir.join("summary.json").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
