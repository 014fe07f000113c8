//! The three-process lockstep co-simulation gives the in-process reference
//! run bit for bit (issue 3).
//!
//! Every test compares whole `trace.csv` files byte for byte; none depends
//! on wall-clock speed.

use cosim_tests::{
    assert_all_ok, assert_same_trace, of, reference, rows, run_three, serial, spawn, summary,
    trace, wait_all, Proc, Spec,
};
use std::time::Duration;

/// One scenario, one seed: lockstep == in-process, ≥ 5,000 steps.
fn check_equal(scenario: &str, seed: u64, duration: f64, min_rows: usize) {
    let spec = Spec::new(scenario, seed, duration);
    let want = reference(&spec);
    let r = run_three(&spec);
    assert_all_ok(&r);
    let got = trace(&spec);
    assert_same_trace(&got, &want, &format!("{scenario} seed {seed}"));
    assert!(
        rows(&got) >= min_rows,
        "{scenario} seed {seed}: only {} rows",
        rows(&got)
    );
    let s = summary(&spec);
    assert_eq!(s["mode"], "lockstep");
    assert_eq!(s["steps"].as_u64(), Some(rows(&got) as u64));
    assert_eq!(s["seed"].as_u64(), Some(seed));
    cosim_tests::done(&spec);
}

#[test]
fn example2_noise_on_matches_in_process_two_seeds() {
    let _g = serial();
    // dt = 1e-3: 6 s = 6,000 steps, noise scale 1 (the scenario's).
    for seed in [1, 2] {
        check_equal("example2", seed, 6.0, 5_000);
    }
}

#[test]
fn example1_noise_on_matches_in_process_two_seeds() {
    let _g = serial();
    // dt = 1e-4: 0.6 s = 6,000 steps, noise scale 1 (the scenario's).
    for seed in [1, 2] {
        check_equal("example1", seed, 0.6, 5_000);
    }
}

#[test]
fn diverging_run_matches_in_process_prefix_and_exits_3() {
    let _g = serial();
    let spec = Spec::new("diverge", 1, 10.0);
    let want = reference(&spec);
    let r = run_three(&spec);
    let plant = of(&r, Proc::Plant);
    assert_eq!(plant.code(), Some(3), "plant: {}", plant.stderr);
    assert!(plant.stderr.contains("diverged"), "{}", plant.stderr);
    for p in [Proc::Ctrl, Proc::Act] {
        assert_eq!(
            of(&r, p).code(),
            Some(0),
            "{}: {}",
            p.name(),
            of(&r, p).stderr
        );
    }
    assert_same_trace(&trace(&spec), &want, "diverge");
    assert_eq!(summary(&spec)["diverged"], true);
}

#[test]
fn two_lockstep_runs_are_identical() {
    let _g = serial();
    let a = Spec::new("example2", 7, 5.0);
    let b = Spec::new("example2", 7, 5.0);
    assert_all_ok(&run_three(&a));
    assert_all_ok(&run_three(&b));
    assert_same_trace(&trace(&a), &trace(&b), "run 1 vs run 2");
    assert_same_trace(&trace(&a), &reference(&a), "run vs reference");
    cosim_tests::done(&a);
    cosim_tests::done(&b);
}

#[test]
fn concurrent_runs_in_different_domains_both_match() {
    let _g = serial();
    let a = Spec::new("example2", 3, 5.0);
    let b = Spec::new("example2", 4, 5.0);
    assert_ne!(a.domain, b.domain);
    // All six processes at once.
    let mut children = Vec::new();
    for spec in [&a, &b] {
        for p in [Proc::Ctrl, Proc::Act, Proc::Plant] {
            children.push((p, spawn(p, &spec.args(p))));
        }
    }
    let r = wait_all(children, Duration::from_secs(600));
    cosim_tests::cleanup_domain(&a.domain);
    cosim_tests::cleanup_domain(&b.domain);
    assert_all_ok(&r);
    assert_same_trace(&trace(&a), &reference(&a), "domain a");
    assert_same_trace(&trace(&b), &reference(&b), "domain b");
    cosim_tests::done(&a);
    cosim_tests::done(&b);
}

#[test]
fn unix_socket_transport_matches_too() {
    let _g = serial();
    let mut spec = Spec::new("example2", 1, 5.0);
    spec.extra = vec!["--transport".into(), "uds".into()];
    let r = run_three(&spec);
    assert_all_ok(&r);
    assert_same_trace(&trace(&spec), &reference(&spec), "uds");
    assert_eq!(summary(&spec)["transport"], "uds");
}

#[test]
fn every_wait_strategy_gives_the_same_trace() {
    let _g = serial();
    let want = reference(&Spec::new("example2", 1, 2.0));
    for wait in ["spin:50,yield", "yield", "spin:10,yield:10,block", "block"] {
        let mut spec = Spec::new("example2", 1, 2.0);
        spec.extra = vec!["--wait".into(), wait.into()];
        let r = run_three(&spec);
        assert_all_ok(&r);
        assert_same_trace(&trace(&spec), &want, wait);
        cosim_tests::done(&spec);
    }
}

#[test]
fn divergence_on_v_or_u_stops_at_the_same_row_as_in_process() {
    let _g = serial();
    // example2 with a divergence limit its controller exceeds (|v| reaches
    // ~390 in the first seconds): the run stops on v_k or u_k, not on x_k.
    let text = shared_types::scenario::BUILTIN
        .iter()
        .find(|(n, _)| *n == "example2")
        .expect("example2 is built in")
        .1
        .replace("[sim]\n", "[sim]\ndivergence_limit = 50.0\n");
    let dir = cosim_tests::scratch("limit");
    let path = dir.join("example2-limit50.toml");
    std::fs::write(&path, text).expect("write scenario");
    let spec = Spec::new(path.to_str().expect("utf-8 path"), 1, 10.0);
    let want = reference(&spec);
    let r = run_three(&spec);
    let plant = of(&r, Proc::Plant);
    assert_eq!(plant.code(), Some(3), "plant: {}", plant.stderr);
    for p in [Proc::Ctrl, Proc::Act] {
        assert_eq!(
            of(&r, p).code(),
            Some(0),
            "{}: {}",
            p.name(),
            of(&r, p).stderr
        );
    }
    let got = trace(&spec);
    assert_same_trace(&got, &want, "limit 50");
    let s = summary(&spec);
    assert_eq!(s["diverged"], true);
    let sig = s["diverged_signal"].as_str().unwrap_or("");
    assert!(sig == "v" || sig == "u", "diverged on {sig}");
    assert!(rows(&got) > 0);
}
