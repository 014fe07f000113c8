//! Real-time fixed-rate mode (issue 4).
//!
//! No assertion depends on how fast the machine is: a real-time run is
//! compared byte for byte with the lockstep run only when it reported zero
//! deadline misses; otherwise the test checks that the misses it reported
//! are exactly the rows that held u, and that the trace before the first
//! miss is the lockstep trace. Time bounds only catch hangs.

use cosim_tests::{
    assert_all_ok, assert_same_trace, cleanup_domain, of, reference, rows, run_three, serial,
    signal, spawn, summary, trace, wait_all, Proc, Spec,
};
use std::process::Child;
use std::time::{Duration, Instant};

/// A real-time spec at an easy wall rate (500 Hz: rate-scale 0.5 for
/// example2's dt = 1e-3, 0.05 for example1's 1e-4), peers waiting on events
/// (the real-time default of launch.sh).
fn rt_spec(scenario: &str, seed: u64, duration: f64, transport: &str) -> Spec {
    let mut s = Spec::new(scenario, seed, duration);
    s.out = s.out.with_file_name(format!("realtime-{transport}"));
    let scale = if scenario == "example1" {
        "0.05"
    } else {
        "0.5"
    };
    s.extra = vec![
        "--mode".into(),
        "realtime".into(),
        "--rate-scale".into(),
        scale.into(),
        "--wait".into(),
        "block".into(),
        "--events".into(),
        "--transport".into(),
        transport.into(),
    ];
    s
}

/// The lockstep run of the same (scenario, seed) by the three processes.
fn lockstep_trace(rt: &Spec) -> Vec<u8> {
    let mut spec = Spec::new(&rt.scenario, rt.seed, rt.duration);
    spec.extra = rt
        .extra
        .chunks(2)
        .filter(|p| p[0] == "--transport")
        .flatten()
        .cloned()
        .collect();
    let r = run_three(&spec);
    assert_all_ok(&r);
    let t = trace(&spec);
    assert_eq!(summary(&spec)["mode"], "lockstep");
    cosim_tests::done(&spec);
    t
}

/// Lines of a trace (header first).
fn lines(t: &[u8]) -> Vec<&str> {
    std::str::from_utf8(t)
        .expect("UTF-8 trace")
        .lines()
        .collect()
}

/// Index of a column in the header.
fn col(header: &str, name: &str) -> usize {
    header
        .split(',')
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

/// The contract of a run that reported misses: the missed steps are listed
/// (count == deadline_misses), each such row holds the previous row's u and
/// ς, and every row before the first miss is the lockstep row.
fn check_misses(got: &[u8], want: &[u8], s: &serde_json::Value) {
    let misses = s["deadline_misses"].as_u64().expect("deadline_misses");
    let listed: Vec<u64> = s["missed_steps"]
        .as_array()
        .expect("missed_steps")
        .iter()
        .map(|v| v.as_u64().expect("step index"))
        .collect();
    if s["missed_steps_truncated"] == false {
        assert_eq!(listed.len() as u64, misses, "every miss is listed");
    }
    let steps = s["steps"].as_u64().expect("steps");
    let rate = s["miss_rate"].as_f64().expect("miss_rate");
    assert!((rate - misses as f64 / steps as f64).abs() < 1e-12);
    let g = lines(got);
    let w = lines(want);
    let (cu, cvs) = (col(g[0], "u"), col(g[0], "varsigma"));
    let field = |line: &str, c: usize| line.split(',').nth(c).expect("field").to_string();
    for &k in &listed {
        let row = g[k as usize + 1];
        let (u, vs) = (field(row, cu), field(row, cvs));
        if k == 0 {
            assert_eq!((u.as_str(), vs.as_str()), ("0", "0"), "row 0 holds u = 0");
        } else {
            let prev = g[k as usize];
            assert_eq!(u, field(prev, cu), "missed step {k} holds u_(k-1)");
            assert_eq!(vs, field(prev, cvs), "missed step {k} holds varsigma_(k-1)");
        }
    }
    let first = listed.first().map_or(rows(got), |&k| k as usize);
    // Lines 0..=first: the header and rows 0..first-1.
    for (i, line) in g.iter().enumerate().take(first + 1) {
        assert_eq!(
            Some(line),
            w.get(i),
            "line {i} (before the first miss, at step {first})"
        );
    }
}

/// One real-time run against the lockstep run of the same (scenario, seed).
fn realtime_vs_lockstep(scenario: &str, seed: u64, duration: f64, transport: &str) {
    let spec = rt_spec(scenario, seed, duration, transport);
    let want = lockstep_trace(&spec);
    let r = run_three(&spec);
    let got = trace(&spec);
    let s = summary(&spec);
    assert_eq!(s["mode"], "realtime");
    assert_eq!(s["steps"].as_u64(), Some(rows(&got) as u64));
    let misses = s["deadline_misses"].as_u64().expect("deadline_misses");
    if misses > 0 && s["ended_by"] == "diverged" {
        // Held inputs changed the physics and the path left its bound:
        // legitimate in real time; the plant exits 3.
        assert_eq!(of(&r, Proc::Plant).code(), Some(3));
    } else {
        assert_all_ok(&r);
        assert_eq!(rows(&got), rows(&want), "a real-time run does every step");
    }
    if misses == 0 {
        assert_same_trace(&got, &want, &format!("{scenario} seed {seed} realtime"));
    } else {
        eprintln!("{scenario} seed {seed} ({transport}): {misses} deadline misses; checking they are reported correctly");
        check_misses(&got, &want, &s);
    }
    // Histograms and their files.
    for name in [
        "loop_latency",
        "tick_lateness",
        "tick_period",
        "ctrl_compute",
    ] {
        let h = &s["latency"][format!("{name}_ns")];
        for q in ["p50", "p90", "p99", "p999", "p9999", "max", "count"] {
            assert!(h[q].is_u64(), "{name}.{q} in summary.json");
        }
        assert!(spec.out.join(format!("{name}.hgrm")).exists());
    }
    // One tick per row; a run that diverged also ticked the step whose
    // check failed (that row is not written).
    let ticks = rows(&got) as u64 + u64::from(s["ended_by"] == "diverged");
    assert_eq!(
        s["latency"]["tick_lateness_ns"]["count"].as_u64(),
        Some(ticks)
    );
    assert!(s["real_time_factor"].as_f64().is_some_and(|f| f > 0.0));
    cosim_tests::done(&spec);
}

#[test]
fn realtime_without_misses_is_the_lockstep_run_example2() {
    let _g = serial();
    realtime_vs_lockstep("example2", 11, 3.0, "iceoryx2");
}

#[test]
fn realtime_without_misses_is_the_lockstep_run_example1() {
    let _g = serial();
    // example1: dt = 1e-4, 5 kHz at rate-scale 0.5.
    realtime_vs_lockstep("example1", 12, 0.5, "iceoryx2");
}

#[test]
fn realtime_over_unix_sockets_too() {
    let _g = serial();
    realtime_vs_lockstep("example2", 13, 2.0, "uds");
}

#[test]
fn plant_loop_allocates_nothing_after_warm_up() {
    let _g = serial();
    let spec = rt_spec("example2", 14, 2.0, "iceoryx2");
    let r = run_three(&spec);
    assert_all_ok(&r);
    let s = summary(&spec);
    let alloc = &s["alloc"];
    assert_eq!(alloc["ours"].as_u64(), Some(0), "plant loop: {alloc}");
    assert!(
        alloc["ipc"].is_u64(),
        "iceoryx2's count is reported: {alloc}"
    );
    assert!(alloc["ticks"].as_u64().is_some_and(|t| t > 0));
    for p in [Proc::Ctrl, Proc::Act] {
        let err = &of(&r, p).stderr;
        assert!(
            err.contains("allocations after warm-up") && err.contains(": ours 0,"),
            "{}: {err}",
            p.name()
        );
    }
    cosim_tests::done(&spec);
}

#[test]
fn killing_the_controller_mid_run_stops_the_plant_cleanly() {
    let _g = serial();
    let mut spec = rt_spec("example2", 15, 60.0, "iceoryx2");
    spec.timeout = 3.0;
    spec.extra.extend(["--grace".into(), "0.3".into()]);
    let children: Vec<(Proc, Child)> = [Proc::Ctrl, Proc::Act, Proc::Plant]
        .into_iter()
        .map(|p| (p, spawn(p, &spec.args(p))))
        .collect();
    // Mid-run: the trace is written after the loop, so wait a while.
    std::thread::sleep(Duration::from_secs(3));
    let ctrl = &children
        .iter()
        .find(|(p, _)| *p == Proc::Ctrl)
        .expect("ctrl")
        .1;
    signal(ctrl, libc::SIGKILL);
    let killed = Instant::now();
    let r = wait_all(children, Duration::from_secs(30));
    assert!(killed.elapsed() < Duration::from_secs(30), "hang");
    cleanup_domain(&spec.domain);
    assert_eq!(of(&r, Proc::Ctrl).code(), None, "SIGKILLed");
    for p in [Proc::Plant, Proc::Act] {
        let e = of(&r, p);
        assert!(
            e.code().is_some_and(|c| c != 0),
            "{} exits non-zero: {:?} {}",
            p.name(),
            e.status,
            e.stderr
        );
        assert!(
            e.stderr.contains("ctrl-proc"),
            "{} names ctrl-proc: {}",
            p.name(),
            e.stderr
        );
        assert!(!e.stderr.contains("panicked"), "{}", e.stderr);
    }
    let got = trace(&spec);
    let s = summary(&spec);
    assert_eq!(s["ended_by"], "error");
    assert_eq!(s["steps"].as_u64(), Some(rows(&got) as u64));
    assert!(rows(&got) > 0, "rows before the kill are written");
    assert!(
        s["deadline_misses"].as_u64().is_some_and(|m| m > 0),
        "the plant held u during the grace period"
    );
    let mut r = spec.clone();
    r.duration = (rows(&got) as f64 + 10.0) * 1e-3;
    let want = reference(&r);
    check_misses(&got, &want, &s);
}
