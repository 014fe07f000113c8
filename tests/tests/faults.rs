//! Faults of the three-process co-simulation (issue 3): a missing peer, a
//! peer killed mid-run, a scenario mismatch, Ctrl-C, bad input. Each ends
//! with the documented error, a non-zero exit, within the timeout, and a
//! partial trace that is a prefix of the reference; a fresh run in the same
//! domain afterwards succeeds.
//!
//! Time bounds here only catch hangs (timeout + generous slack); no
//! assertion depends on how fast the machine is. "Mid-run" is defined by
//! progress (the plant has flushed trace rows), not by a sleep.

use cosim_tests::{
    assert_all_ok, assert_prefix, assert_same_trace, cleanup_domain, of, reference, rows,
    run_three, scratch, serial, signal, spawn, trace, wait_all, Ended, Proc, Spec,
};
use std::process::Child;
use std::time::{Duration, Instant};

/// Peer timeout used by the fault tests [s].
const TIMEOUT: f64 = 3.0;
/// Slack on top of the timeout before a test calls it a hang.
const SLACK: Duration = Duration::from_secs(20);

fn fault_spec(tag_seed: u64) -> Spec {
    let mut s = Spec::new("example2", tag_seed, 3.0);
    s.timeout = TIMEOUT;
    s
}

/// A full, short run in `domain` succeeds and matches the reference.
fn fresh_run_succeeds(domain: &str) {
    let mut spec = Spec::new("example2", 1, 2.0);
    spec.domain = domain.to_string();
    let r = run_three(&spec);
    assert_all_ok(&r);
    assert_same_trace(&trace(&spec), &reference(&spec), "fresh run after a fault");
    cosim_tests::done(&spec);
}

fn one_line_error(e: &Ended, name: &str, needle: &str) {
    let err = e.stderr.trim();
    assert!(
        err.contains(needle),
        "{name}: expected `{needle}` in stderr, got: {err}"
    );
    assert!(!err.contains("panicked"), "{name} panicked: {err}");
}

fn nonzero(e: &Ended, name: &str) {
    assert!(
        e.code().is_some_and(|c| c != 0),
        "{name}: expected a non-zero exit, got {:?} ({})",
        e.status,
        e.stderr.trim()
    );
}

#[test]
fn missing_peer_is_named_within_the_timeout() {
    let _g = serial();
    let spec = fault_spec(1);
    let start = Instant::now();
    let children: Vec<(Proc, Child)> = [Proc::Ctrl, Proc::Plant]
        .into_iter()
        .map(|p| (p, spawn(p, &spec.args(p))))
        .collect();
    let r = wait_all(children, Duration::from_secs_f64(TIMEOUT) + SLACK);
    assert!(start.elapsed() >= Duration::from_secs_f64(TIMEOUT * 0.9));
    for p in [Proc::Plant, Proc::Ctrl] {
        let e = of(&r, p);
        nonzero(e, p.name());
        one_line_error(e, p.name(), "timed out");
        one_line_error(e, p.name(), "hysteresis-proc");
    }
    // The plant still wrote a (header-only) trace and a summary.
    let got = trace(&spec);
    assert_eq!(rows(&got), 0);
    assert_prefix(&got, &reference(&spec));
    assert_eq!(cosim_tests::summary(&spec)["ended_by"], "error");
    cleanup_domain(&spec.domain);
    fresh_run_succeeds(&spec.domain);
}

#[test]
fn scenario_mismatch_is_refused_by_everyone() {
    let _g = serial();
    let spec = fault_spec(1);
    let mut other = spec.clone();
    other.seed = 2; // a different seed is a different scenario
    let children = vec![
        (Proc::Ctrl, spawn(Proc::Ctrl, &other.args(Proc::Ctrl))),
        (Proc::Act, spawn(Proc::Act, &spec.args(Proc::Act))),
        (Proc::Plant, spawn(Proc::Plant, &spec.args(Proc::Plant))),
    ];
    let r = wait_all(children, Duration::from_secs_f64(TIMEOUT) + SLACK);
    for p in Proc::ALL {
        let e = of(&r, p);
        nonzero(e, p.name());
        one_line_error(e, p.name(), "scenario mismatch");
    }
    one_line_error(
        of(&r, Proc::Plant),
        "plant-proc",
        "ctrl-proc runs `example2` seed 2",
    );
    let got = trace(&spec);
    assert_eq!(rows(&got), 0);
    assert_prefix(&got, &reference(&spec));
    cleanup_domain(&spec.domain);
    fresh_run_succeeds(&spec.domain);
}

/// Start a run long enough never to finish by itself, and wait until the
/// plant has flushed rows (progress, not time).
fn start_long_run(spec: &Spec) -> Vec<(Proc, Child)> {
    let children: Vec<(Proc, Child)> = [Proc::Ctrl, Proc::Act, Proc::Plant]
        .into_iter()
        .map(|p| (p, spawn(p, &spec.args(p))))
        .collect();
    let path = spec.out.join("trace.csv");
    let start = Instant::now();
    loop {
        let len = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        if len > 4096 {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "the run made no progress"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    children
}

/// The reference trace cut to cover `rows` rows (+ margin): rows do not
/// depend on the planned duration.
fn reference_covering(spec: &Spec, n_rows: usize) -> Vec<u8> {
    let mut r = spec.clone();
    r.duration = (n_rows as f64 + 10.0) * 1e-3; // example2: dt = 1e-3
    reference(&r)
}

fn kill_mid_run(victim: Proc) {
    let _g = serial();
    let mut spec = fault_spec(3);
    spec.duration = 100_000.0; // 1e8 steps: never ends by itself
    let children = start_long_run(&spec);
    let victim_child = &children
        .iter()
        .find(|(p, _)| *p == victim)
        .expect("victim")
        .1;
    signal(victim_child, libc::SIGKILL);
    let killed_at = Instant::now();
    let r = wait_all(children, Duration::from_secs_f64(TIMEOUT) + SLACK);
    assert!(killed_at.elapsed() < Duration::from_secs_f64(TIMEOUT) + SLACK);
    for p in Proc::ALL {
        let e = of(&r, p);
        if p == victim {
            assert_eq!(e.code(), None, "{} was SIGKILLed", p.name());
            continue;
        }
        nonzero(e, p.name());
        one_line_error(e, p.name(), victim.name());
    }
    if victim != Proc::Plant {
        let got = trace(&spec);
        assert!(rows(&got) > 0);
        assert_prefix(&got, &reference_covering(&spec, rows(&got)));
        let s = cosim_tests::summary(&spec);
        assert_eq!(s["ended_by"], "error");
        assert_eq!(s["steps"].as_u64(), Some(rows(&got) as u64));
    }
    cleanup_domain(&spec.domain);
    fresh_run_succeeds(&spec.domain);
}

#[test]
fn controller_killed_mid_run() {
    kill_mid_run(Proc::Ctrl);
}

#[test]
fn actuator_killed_mid_run() {
    kill_mid_run(Proc::Act);
}

#[test]
fn plant_killed_mid_run() {
    kill_mid_run(Proc::Plant);
}

/// Start a long run, send `sig` to the `targets`, and check that all three
/// exit 130 and the trace is a prefix of the reference. Returns the spec.
fn interrupt_long_run(seed: u64, targets: &[Proc], sig: i32) -> Spec {
    let mut spec = fault_spec(seed);
    spec.duration = 100_000.0;
    let children = start_long_run(&spec);
    for (p, c) in &children {
        if targets.contains(p) {
            signal(c, sig);
        }
    }
    let r = wait_all(children, Duration::from_secs_f64(TIMEOUT) + SLACK);
    for p in Proc::ALL {
        assert_eq!(
            of(&r, p).code(),
            Some(130),
            "{}: {}",
            p.name(),
            of(&r, p).stderr
        );
    }
    let got = trace(&spec);
    assert_prefix(&got, &reference_covering(&spec, rows(&got)));
    spec
}

#[test]
fn ctrl_c_stops_all_three_cleanly() {
    let _g = serial();
    let spec = interrupt_long_run(4, &Proc::ALL, libc::SIGINT);
    assert_eq!(cosim_tests::summary(&spec)["ended_by"], "interrupted");
    cleanup_domain(&spec.domain);
    fresh_run_succeeds(&spec.domain);
}

#[test]
fn sigterm_to_the_plant_alone_stops_the_peers() {
    let _g = serial();
    let spec = interrupt_long_run(5, &[Proc::Plant], libc::SIGTERM);
    cleanup_domain(&spec.domain);
}

#[test]
fn bad_input_is_one_line_and_non_zero() {
    let _g = serial();
    let dir = scratch("bad-input");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["--scenario", "no-such-scenario"],
            "cannot read scenario",
        ),
        (vec!["--duration", "0.0005"], "sim.duration"),
        (vec!["--domain", "a/b"], "--domain"),
        (vec!["--timeout", "0"], "--timeout"),
        (vec!["--switching", "sometimes"], "--switching"),
    ];
    for p in Proc::ALL {
        for (args, needle) in &cases {
            let mut a: Vec<String> = args.iter().map(|s| s.to_string()).collect();
            a.push("--out".into());
            a.push(dir.join("out").display().to_string());
            let a: Vec<String> = if p == Proc::Plant {
                a
            } else {
                a[..a.len() - 2].to_vec()
            };
            let r = wait_all(vec![(p, spawn(p, &a))], Duration::from_secs(60));
            let e = of(&r, p);
            assert_eq!(e.code(), Some(1), "{} {args:?}: {}", p.name(), e.stderr);
            one_line_error(e, p.name(), needle);
            assert_eq!(e.stderr.trim().lines().count(), 1, "{}", e.stderr);
        }
    }
    // Flag syntax errors are clap's (exit 2), still no panic.
    let r = wait_all(
        vec![(
            Proc::Ctrl,
            spawn(Proc::Ctrl, &["--wait".into(), "bogus".into()]),
        )],
        Duration::from_secs(60),
    );
    assert_eq!(of(&r, Proc::Ctrl).code(), Some(2));
    assert!(!of(&r, Proc::Ctrl).stderr.contains("panicked"));
}

/// The actuator runs a different noise scale than the other two; the plant
/// starts `plant_after` after them. Every process must report the mismatch
/// and the plant writes no row.
fn actuator_mismatch(transport: &str, plant_after: Duration) {
    let mut spec = fault_spec(1);
    spec.extra = vec!["--transport".into(), transport.into()];
    let mut other = spec.clone();
    other.noise_scale = Some(0.5);
    let ctrl = spawn(Proc::Ctrl, &spec.args(Proc::Ctrl));
    let act = spawn(Proc::Act, &other.args(Proc::Act));
    std::thread::sleep(plant_after);
    let plant = spawn(Proc::Plant, &spec.args(Proc::Plant));
    let children = vec![(Proc::Ctrl, ctrl), (Proc::Act, act), (Proc::Plant, plant)];
    let r = wait_all(children, Duration::from_secs_f64(TIMEOUT) + SLACK);
    for p in Proc::ALL {
        let e = of(&r, p);
        nonzero(e, p.name());
        one_line_error(e, p.name(), "scenario mismatch");
    }
    assert_eq!(rows(&trace(&spec)), 0);
    cleanup_domain(&spec.domain);
}

#[test]
fn scenario_mismatch_over_unix_sockets_too() {
    let _g = serial();
    actuator_mismatch("uds", Duration::ZERO);
}

/// Two mismatched processes meet and refuse each other before the third
/// has started: the third still hears of the mismatch (the refusers keep
/// their Hello visible until both peers have it, up to the timeout) rather
/// than timing out on an empty domain. 0.8 s is well inside the 3 s
/// timeout; the outcome does not depend on whether the two met by then.
#[test]
fn mismatch_reaches_a_late_third_process() {
    let _g = serial();
    actuator_mismatch("iceoryx2", Duration::from_millis(800));
}

#[test]
fn mismatch_reaches_a_late_third_process_over_unix_sockets() {
    let _g = serial();
    actuator_mismatch("uds", Duration::from_millis(800));
}
