//! Real time with the three processes: every run equals its replay, byte
//! for byte, whatever misses, late arrivals and skips it had (forced here
//! by a rate the machine cannot keep); the replay runs in lockstep under
//! the supervisor and in-process. The plant's loop allocates nothing after
//! warm-up with the hygiene on, and each hygiene item can be turned off
//! and is reported as it is in force. No assertion depends on how fast the
//! machine is.

use cosim_tests::{assert_ok, assert_same_trace, reference, rows, summary, trace, Spec};
use shared_types::record::summary::EndedBy;

/// A real-time run of example2 at `rate` × real time (1000·rate Hz).
fn rt(tag: &str, seed: &str, duration: &str, rate: &str, transport: &str) -> Spec {
    Spec::new(
        tag,
        &[
            "--scenario",
            "example2",
            "--seed",
            seed,
            "--duration",
            duration,
            "--rate-scale",
            rate,
            "--transport",
            transport,
            "--grace",
            "5",
        ],
    )
}

/// The run's replay: in-process, and three processes in lockstep.
fn check_replay(spec: &Spec, seed: &str, duration: &str) {
    let got = spec.trace();
    let s = spec.summary();
    assert_eq!(s.steps as usize, rows(&got));
    assert_eq!(s.timing.unknown_fate, 0, "{:?}", s.timing);
    let replay = format!("replay:{}", spec.out.display());
    let base = [
        "--scenario",
        "example2",
        "--seed",
        seed,
        "--duration",
        duration,
    ];
    let mut a = base.to_vec();
    a.extend(["--latency", &replay, "--actuation", "arrival"]);
    assert_same_trace(&reference(&a), &got, "in-process replay");
    a.extend(["--mode", "lockstep"]);
    let ls = Spec::new("replay", &a);
    assert_ok(&ls.run());
    assert_same_trace(&ls.trace(), &got, "lockstep replay");
    ls.done();
}

#[test]
fn a_real_time_run_equals_its_replay() {
    let spec = rt("rt-1k", "11", "3", "1", "iceoryx2");
    let o = spec.run();
    assert_ok(&o);
    let s = spec.summary();
    assert_eq!(s.ended_by, EndedBy::Completed);
    assert_eq!(s.timing.actuation, "arrival");
    let rt = s.realtime.as_ref().expect("real-time stats");
    assert_eq!(rt.latency.tick_lateness_ns.count, s.steps);
    for name in [
        "loop_latency",
        "loop_latency_co",
        "tick_lateness",
        "ctrl_compute",
    ] {
        assert!(
            spec.out.join(format!("{name}.hgrm")).exists(),
            "{name}.hgrm"
        );
    }
    check_replay(&spec, "11", "3");
    spec.done();
}

#[test]
fn a_real_time_run_with_forced_misses_equals_its_replay() {
    for transport in ["iceoryx2", "uds"] {
        // 50 kHz of wall time: far beyond what the ring can do here.
        let spec = rt("rt-miss", "12", "2", "50", transport);
        let o = spec.run();
        assert!(matches!(o.exit, 0 | 3), "{transport}: {:?}", o.fault);
        let s = spec.summary();
        assert!(s.timing.deadline_misses > 0, "{transport}: {:?}", s.timing);
        assert!(s.timing.late_samples + s.timing.never_arrived > 0);
        check_replay(&spec, "12", "2");
        spec.done();
    }
}

#[test]
fn the_plant_loop_allocates_nothing_after_warm_up_with_the_hygiene_on() {
    let spec = rt("rt-alloc", "14", "2", "1", "iceoryx2");
    let o = spec.run();
    assert_ok(&o);
    let s = spec.summary();
    let rt = s.realtime.expect("real-time stats");
    let a = rt.alloc.expect("counted after warm-up");
    assert_eq!(a.ours, 0, "{a:?}");
    // A counting allocator that is not installed also reads 0: iceoryx2's
    // own allocation per loan proves it counts.
    assert!(a.ipc >= a.ticks && a.ticks > 0, "{a:?}");
    for p in &o.procs[1..] {
        let line = p
            .stderr
            .iter()
            .find(|l| l.contains("allocations after warm-up"))
            .unwrap_or_else(|| panic!("{}: {:?}", p.role, p.stderr));
        assert!(line.contains(": ours 0,"), "{line}");
        let ipc: u64 = line
            .rsplit("iceoryx2 ")
            .next()
            .and_then(|n| n.trim().parse().ok())
            .unwrap_or(0);
        assert!(ipc > 0, "{line}");
    }
    spec.done();
}

#[test]
fn each_hygiene_item_can_be_turned_off_and_is_reported() {
    let mut spec = rt("rt-off", "15", "1", "0.5", "iceoryx2");
    spec.args.extend(
        [
            "--no-fifo",
            "--no-pm-qos",
            "--no-mlockall",
            "--no-timer-slack",
            "--no-pin",
        ]
        .map(String::from),
    );
    let o = spec.run();
    assert_ok(&o);
    assert!(
        o.warnings.is_empty(),
        "nothing to warn about: {:?}",
        o.warnings
    );
    let rt = spec.summary().realtime.expect("real-time stats");
    for (who, h) in [
        ("plant", &rt.rt.plant),
        ("ctrl", &rt.rt.ctrl),
        ("act", &rt.rt.act),
    ] {
        assert_eq!(h.policy, "SCHED_OTHER", "{who}");
        assert!(!h.mlockall && !h.pm_qos, "{who}: {h:?}");
        assert_eq!(h.timer_slack_ns, 50_000, "{who}: the kernel default");
        assert!(h.cpus.len() > 1 || shared_types::runtime::hygiene::online_cpus().len() == 1);
    }
    spec.done();
}

#[test]
fn the_hygiene_that_cannot_be_had_is_warned_once_and_the_run_goes_on() {
    // A PM QoS device that cannot be opened: every process warns, the
    // supervisor says it once, and the run completes.
    let mut spec = rt("rt-warn", "16", "1", "0.5", "iceoryx2");
    spec.args
        .extend(["--no-fifo", "--no-pin"].map(String::from));
    std::env::set_var("COSIM_PM_QOS_DEVICE", "/nonexistent/cpu_dma_latency");
    let o = spec.run();
    std::env::remove_var("COSIM_PM_QOS_DEVICE");
    assert_ok(&o);
    let qos: Vec<&String> = o.warnings.iter().filter(|w| w.contains("PM QoS")).collect();
    assert_eq!(qos.len(), 1, "{:?}", o.warnings);
    assert!(
        qos[0].contains("plant-proc, ctrl-proc, hysteresis-proc"),
        "{}",
        qos[0]
    );
    let rt = summary(&spec.out).realtime.expect("stats");
    assert!(!rt.rt.plant.pm_qos);
    assert_eq!(rows(&trace(&spec.out)), 1000);
    spec.done();
}

#[test]
fn a_non_root_user_gets_warnings_not_failures() {
    // As `nobody` (where the machine lets us switch user): no SCHED_FIFO,
    // no PM QoS, no unlimited mlockall — each warned once; the run goes on.
    if unsafe { libc::geteuid() } != 0 || !std::path::Path::new("/usr/bin/setpriv").exists() {
        eprintln!("skipped: needs root and setpriv to run as another user");
        return;
    }
    let dir = std::env::temp_dir().join(format!("cosim-nobody-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("dir");
    let _ = std::process::Command::new("chmod")
        .args(["777"])
        .arg(&dir)
        .status();
    let out = std::process::Command::new("/usr/bin/setpriv")
        .args(["--reuid=65534", "--regid=65534", "--clear-groups", "--"])
        .arg(cosim_tests::cosim_bin())
        .args([
            "launch",
            "--duration",
            "1",
            "--rate-scale",
            "0.5",
            "--no-status",
            "--out",
        ])
        .arg(dir.join("run"))
        .current_dir(&dir)
        .output()
        .expect("setpriv runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    for what in ["SCHED_FIFO", "PM QoS"] {
        let n = err.lines().filter(|l| l.contains(what)).count();
        assert_eq!(n, 1, "`{what}` warned once: {err}");
    }
    assert_eq!(rows(&trace(&dir.join("run"))), 1000);
    let _ = std::fs::remove_dir_all(&dir);
}
