//! Real time with the three processes: every run equals its replay, byte
//! for byte, whatever misses, late arrivals and skips it had (forced here
//! by stopping the controller while the plant ticks on); the replay runs in
//! lockstep under the supervisor and in-process. A run's histograms hold
//! the counts its summary gives, and `cosim sweep --measured` reads the
//! run folder. The plant's loop allocates nothing after warm-up with the
//! hygiene on, nor while it catches up after a stall of its own, and each
//! hygiene item can be turned off and is reported as it is in force. A
//! run with `--duration inf` goes until Ctrl-C, is rendered, and its
//! replay (as the README writes it) equals it. No assertion depends on
//! how fast the machine is.

use cosim::launch::LaunchOutcome;
use cosim_tests::{
    assert_ok, assert_same_trace, cosim_bin, example2, extended, reference, rows, sim_replay,
    summary, trace, wait_for_steps, Scratch, Spec,
};
use shared_types::record::hist::Hgrm;
use shared_types::record::summary::{EndedBy, Summary};
use shared_types::runtime::exit_code;
use shared_types::services::Role;
use std::process::Command;
use std::time::Duration;

/// A real-time run of example2 at `rate` × real time (1000·rate Hz).
fn rt(tag: &str, seed: &str, duration: &str, rate: &str, transport: &str) -> Spec {
    Spec::new(
        tag,
        &example2(
            seed,
            duration,
            &[
                "--rate-scale",
                rate,
                "--transport",
                transport,
                "--grace",
                "5",
            ],
        ),
    )
}

/// The run's replay, of the run of scenario flags `base`: in-process, and
/// three processes in lockstep; each ends as the run did.
fn check_replay(spec: &Spec, base: &[&str]) {
    let got = spec.trace();
    let s = spec.summary();
    assert_eq!(s.steps as usize, rows(&got));
    assert_eq!(s.timing.unknown_fate, 0, "{:?}", s.timing);
    let replay = format!("replay:{}", spec.out.display());
    let mut a = extended(base, &["--latency", &replay]);
    assert_same_trace(&reference(&a), &got, "in-process replay");
    a.extend(["--mode", "lockstep"]);
    let ls = Spec::new("replay", &a);
    let o = ls.run();
    assert_ended_as(&o, &s);
    assert_eq!(ls.summary().ended_by, s.ended_by, "lockstep replay");
    assert_same_trace(&ls.trace(), &got, "lockstep replay");
}

/// The launch exited as its summary says the run ended: 0 if it
/// completed, [`exit_code::DIVERGED`] if it diverged; anything else fails
/// with every process's stderr ([`assert_ok`]).
fn assert_ended_as(o: &LaunchOutcome, s: &Summary) {
    if s.ended_by == EndedBy::Diverged && o.exit == exit_code::DIVERGED {
        return;
    }
    assert_ok(o);
    assert_eq!(s.ended_by, EndedBy::Completed, "{:?}", o.fault);
}

/// Every `.hgrm` of run folder `dir` read back: its count is the one its
/// summary gives (read through the summary's type), one file for each of
/// the summary's histograms.
fn check_histograms(dir: &std::path::Path) {
    let s = summary(dir);
    let rt = s.realtime.as_ref().expect("real-time stats");
    let latency = serde_json::to_value(&rt.latency).expect("the histograms as JSON");
    let mut seen = 0;
    for e in std::fs::read_dir(dir).expect("run folder").flatten() {
        let path = e.path();
        if path.extension().is_none_or(|x| x != "hgrm") {
            continue;
        }
        let name = path
            .file_stem()
            .and_then(|s| s.to_str())
            .expect("a name")
            .to_string();
        let h = Hgrm::read(&path).unwrap_or_else(|e| panic!("{e}"));
        let want = latency[format!("{name}_ns")]["count"]
            .as_u64()
            .unwrap_or_else(|| panic!("{name}.hgrm: no such histogram in summary.json"));
        assert_eq!(h.count, want, "{name}.hgrm count vs summary.json");
        assert_eq!(
            h.rows.last().map_or(0, |r| r.total),
            want,
            "{name}.hgrm: the last row's total count"
        );
        seen += 1;
    }
    let names = latency.as_object().map_or(0, |o| o.len());
    assert_eq!(seen, names, "one .hgrm per histogram of the summary");
}

/// `cosim sweep --measured DIR` marks what the run folder measured.
fn check_sweep_reads(dir: &std::path::Path) {
    let out = Scratch::new("rt-sweep");
    let o = Command::new(cosim_bin())
        .args([
            "sweep",
            "--scenario",
            "example2",
            "--paths",
            "2",
            "--duration",
            "0.05",
            "--latency",
            "none",
            "--quiet",
            "--measured",
        ])
        .arg(dir)
        .arg("--out")
        .arg(out.path())
        .output()
        .expect("runs cosim sweep");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    let j = cosim::sweep::read_sweep_json(out.path()).expect("typed sweep.json");
    let s = summary(dir);
    let rt = s.realtime.as_ref().expect("real-time stats");
    assert_eq!(j.measured.len(), 1);
    let m = &j.measured[0];
    assert_eq!(m.run, dir.display().to_string());
    assert_eq!((m.scenario.as_str(), m.steps), ("example2", s.steps));
    assert_eq!((m.period_ns, m.rate_hz), (1_000_000, 1000.0));
    assert_eq!(m.rate_label(), "1 kHz");
    let l = &rt.latency.loop_latency_ns;
    assert_eq!(
        (m.loop_latency_p50_ns, m.loop_latency_p99_ns),
        (l.p50, l.p99)
    );
    assert_eq!(
        (m.deadline_misses, m.miss_rate),
        (s.timing.deadline_misses, s.timing.miss_rate)
    );
}

#[test]
fn a_real_time_run_equals_its_replay() {
    let spec = rt("rt-1k", "11", "3", "1", "iceoryx2");
    let o = spec.run();
    let s = spec.summary();
    // A loaded machine's misses move the physics: example2 may diverge
    // after them (once in CI, at step 1055: v = -1.36e7). What this test
    // claims holds for either ending, and the replay must end alike
    // (`check_replay`). Without a miss it completes: seed 11 does in
    // process and in lockstep, and a constant delay of 1 ms (a period)
    // diverged no path of 100 in `cosim sweep`.
    assert_ended_as(&o, &s);
    let diverged = s.ended_by == EndedBy::Diverged;
    assert!(
        !diverged || s.timing.deadline_misses > 0,
        "diverged without a miss: {:?}",
        s.timing
    );
    assert_eq!(s.timing.actuation, "arrival");
    let rt = s.realtime.as_ref().expect("real-time stats");
    // A tick per step, and one more for the step that diverged.
    assert_eq!(
        rt.latency.tick_lateness_ns.count,
        s.steps + u64::from(diverged)
    );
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
    check_histograms(&spec.out);
    check_sweep_reads(&spec.out);
    check_replay(&spec, &example2("11", "3", &[]));
}

#[test]
fn a_real_time_run_with_forced_misses_equals_its_replay() {
    for transport in ["iceoryx2", "uds", "zenoh"] {
        // The controller is stopped at step 300 while the plant ticks 30
        // more steps (progress, not time): those steps miss on any
        // machine, the late samples arrive after them and the samples the
        // controller lost meanwhile are skipped.
        let spec = rt("rt-miss", "12", "1", "1", transport);
        let r = spec.start();
        wait_for_steps(&r, 300, Duration::from_secs(60));
        r.signal(Role::Ctrl, libc::SIGSTOP);
        let stopped = r.committed();
        wait_for_steps(&r, stopped + 30, Duration::from_secs(60));
        r.signal(Role::Ctrl, libc::SIGCONT);
        let o = r.wait();
        // The misses move the physics, and a loaded machine adds misses
        // of its own: example2 may diverge after them (once in CI, at step
        // 963). What this test claims is the replay, which then diverges
        // alike.
        let s = spec.summary();
        assert_ended_as(&o, &s);
        assert!(
            s.timing.deadline_misses >= 30,
            "{transport}: {:?}",
            s.timing
        );
        assert!(
            s.timing.late_samples > 0 && s.timing.never_arrived > 0,
            "{transport}: {:?}",
            s.timing
        );
        check_replay(&spec, &example2("12", "1", &[]));
    }
}

/// A real-time run that diverges replays to its ending: the same rows, and
/// the divergence at the same step on the same signal with exit 3, in
/// process and in lockstep. The arrival that diverged is not in the
/// record, so the replay takes that ending from it, and says so.
#[test]
fn a_real_time_run_that_diverges_replays_to_its_ending() {
    let base = ["--scenario", "diverge", "--seed", "1", "--duration", "10"];
    let spec = Spec::new("rt-div", &extended(&base, &["--grace", "5"]));
    let o = spec.run();
    let s = spec.summary();
    assert_ended_as(&o, &s);
    assert_eq!(s.ended_by, EndedBy::Diverged, "{:?}", o.fault);
    check_replay(&spec, &base);
    let dir = Scratch::new("rt-div-sim");
    let (code, err) = sim_replay(&spec.out, &dir.join("out"));
    assert_eq!(code, Some(3), "{err}");
    let step = format!("(step {}): v, as the run it replays did", s.steps);
    assert!(err.contains(&step), "{err}");
}

#[test]
fn the_plant_loop_allocates_nothing_after_warm_up_in_the_default_layout() {
    let spec = rt("rt-alloc", "14", "2", "1", "iceoryx2");
    let o = spec.run_ok();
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
            .and_then(|n| n.split_whitespace().next())
            .and_then(|n| n.parse().ok())
            .unwrap_or(0);
        assert!(ipc > 0, "{line}");
    }
    // The default layout (docs/BENCHMARKS.md, the layout study): all three
    // on one CPU, the quietest, at SCHED_FIFO priorities rising along the
    // ring, where the kernel grants FIFO.
    let online = shared_types::runtime::hygiene::online_cpus();
    let h = &rt.rt;
    if online.len() > 1 {
        assert_eq!(h.plant.cpus.len(), 1, "{h:?}");
        assert!(online.contains(&h.plant.cpus[0]), "{h:?}");
        assert!(
            h.ctrl.cpus == h.plant.cpus && h.act.cpus == h.plant.cpus,
            "{h:?}"
        );
    }
    if h.plant.policy == "SCHED_FIFO" {
        use shared_types::runtime::args::defaults::RING_PRIO;
        let got = [h.plant.priority, h.ctrl.priority, h.act.priority];
        assert_eq!(got, RING_PRIO, "{h:?}");
        assert!(RING_PRIO[0] < RING_PRIO[1] && RING_PRIO[1] < RING_PRIO[2]);
    }
}

/// A plant stalled for 300 ms catches up on the 300 ticks it missed, and
/// each of them adds a ControlSample and an ActuatorSample that are due
/// together, later: the world holds them without allocating (it once grew
/// its arrival heaps here, 64 samples deep). linear-pd, whose plant holds
/// a 300 ms old input without diverging.
#[test]
fn the_plant_loop_allocates_nothing_while_it_catches_up_after_a_stall() {
    let spec = Spec::new(
        "rt-stall",
        &[
            "--scenario",
            "linear-pd",
            "--seed",
            "3",
            "--duration",
            "3",
            "--grace",
            "5",
        ],
    );
    let r = spec.start();
    // After the warm-up (1,000 ticks), where the count starts.
    wait_for_steps(&r, 1200, Duration::from_secs(60));
    r.signal(Role::Plant, libc::SIGSTOP);
    std::thread::sleep(Duration::from_millis(300));
    r.signal(Role::Plant, libc::SIGCONT);
    let o = r.wait();
    assert_ok(&o);
    let s = spec.summary();
    let rt = s.realtime.expect("real-time stats");
    // The stall happened: the ticks caught up on all missed.
    assert!(s.timing.deadline_misses >= 250, "{:?}", s.timing);
    let a = rt.alloc.expect("counted after warm-up");
    assert_eq!(a.ours, 0, "{a:?}");
    assert!(a.ipc >= a.ticks && a.ticks > 0, "{a:?}");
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
    let o = spec.run_ok();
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
}

#[test]
fn the_hygiene_that_cannot_be_had_is_warned_once_and_the_run_goes_on() {
    // A PM QoS device that cannot be opened (given to `cosim launch`
    // alone, and through it to the three): every process warns, the
    // supervisor says it once, and the run completes.
    let dir = Scratch::new("rt-warn");
    let out = dir.join("run");
    let o = Command::new(cosim_bin())
        .env("COSIM_PM_QOS_DEVICE", "/nonexistent/cpu_dma_latency")
        .args([
            "launch",
            "--scenario",
            "example2",
            "--seed",
            "16",
            "--duration",
            "1",
            "--rate-scale",
            "0.5",
            "--grace",
            "5",
            "--no-fifo",
            "--no-pin",
            "--no-status",
            "--out",
        ])
        .arg(&out)
        .output()
        .expect("runs cosim launch");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    let qos: Vec<&str> = err.lines().filter(|w| w.contains("PM QoS")).collect();
    assert_eq!(qos.len(), 1, "{err}");
    assert!(
        qos[0].starts_with("cosim launch: warning: ")
            && qos[0].contains("plant-proc, ctrl-proc, hysteresis-proc"),
        "{}",
        qos[0]
    );
    let rt = summary(&out).realtime.expect("stats");
    assert!(!rt.rt.plant.pm_qos);
    assert_eq!(rows(&trace(&out)), 1000);
}

#[test]
fn a_non_root_user_gets_warnings_not_failures() {
    // As `nobody` (where the machine lets us switch user): no SCHED_FIFO,
    // no PM QoS, no unlimited mlockall — each warned once; the run goes on.
    if unsafe { libc::geteuid() } != 0 || !std::path::Path::new("/usr/bin/setpriv").exists() {
        eprintln!("skipped: needs root and setpriv to run as another user");
        return;
    }
    let scratch = Scratch::new("nobody");
    let dir = scratch.path();
    let _ = std::process::Command::new("chmod")
        .args(["777"])
        .arg(dir)
        .status();
    let out = std::process::Command::new("/usr/bin/setpriv")
        .args(["--reuid=65534", "--regid=65534", "--clear-groups", "--"])
        .arg(cosim_bin())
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
        .current_dir(dir)
        .output()
        .expect("setpriv runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    for what in ["SCHED_FIFO", "PM QoS"] {
        let n = err.lines().filter(|l| l.contains(what)).count();
        assert_eq!(n, 1, "`{what}` warned once: {err}");
    }
    assert_eq!(rows(&trace(&dir.join("run"))), 1000);
}

/// `--duration inf`: the run goes on past its scenario's duration (1 s
/// here) until Ctrl-C to `cosim launch` (sent after 2000 committed steps,
/// by progress); it ends as an interrupted run does (exit 130, no fault
/// line, the record rendered with every committed step), and its replay,
/// as the README writes it (`cosim sim --latency replay:DIR`, and lockstep
/// under the supervisor), makes exactly those steps, byte for byte.
#[test]
fn a_run_until_stopped_ends_on_ctrl_c_and_equals_its_replay() {
    let dir = Scratch::new("rt-inf");
    // example2 with a scenario duration of 1 s (1000 steps).
    let text = shared_types::scenario::BUILTIN
        .iter()
        .find(|(n, _)| *n == "example2")
        .map(|(_, t)| t.replace("duration = 40.0", "duration = 1.0"))
        .expect("example2");
    assert!(text.contains("duration = 1.0"), "the duration line moved");
    let file = dir.join("short.toml");
    std::fs::write(&file, text).expect("write the scenario");
    let out = dir.join("run");
    let file = file.to_str().expect("a UTF-8 path");
    let args = [
        "--scenario",
        file,
        "--seed",
        "21",
        "--duration",
        "inf",
        "--grace",
        "5",
    ];
    let (st, err) = cosim_tests::interrupt_launch(args, &out, 2000, Duration::from_secs(120));
    assert_eq!(st.code(), Some(130), "{err}");
    let said: Vec<&str> = err
        .lines()
        .filter(|l| !l.contains(": warning: ") && !l.contains(": note: "))
        .collect();
    assert_eq!(said, ["cosim launch: interrupted"], "no fault line: {err}");
    let s = summary(&out);
    assert_eq!(s.ended_by, EndedBy::Interrupted);
    let got = trace(&out);
    assert_eq!(
        s.steps as usize,
        rows(&got),
        "a trace row per committed step"
    );
    assert!(s.steps >= 2000, "{} steps", s.steps);
    let timing = std::fs::read(out.join("timing.csv")).expect("timing.csv");
    assert_eq!(rows(&timing), rows(&got), "a timing row per committed step");
    assert_eq!(s.timing.unknown_fate, 0, "{:?}", s.timing);
    assert!(!out.join("record.bin").exists(), "the record was rendered");

    // The replay, in-process, exactly as the README writes it.
    let replay = format!("replay:{}", out.display());
    let again = dir.join("replay");
    let r = Command::new(cosim_bin())
        .args(["sim", "--latency", &replay, "--out"])
        .arg(&again)
        .output()
        .expect("runs cosim sim");
    assert_eq!(
        r.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    assert_same_trace(&trace(&again), &got, "in-process replay");
    // And in lockstep under the supervisor.
    let ls = Spec::new(
        "rt-inf-replay",
        &["--mode", "lockstep", "--latency", &replay],
    );
    ls.run_ok();
    assert_same_trace(&ls.trace(), &got, "lockstep replay");
}

/// `--duration inf` where a run has an end: refused in one line.
#[test]
fn duration_inf_is_refused_where_a_run_has_an_end() {
    let dir = Scratch::new("inf-refused");
    let out = dir.join("run");
    let o = |a: &[&str]| {
        Command::new(cosim_bin())
            .args(a)
            .arg("--out")
            .arg(&out)
            .output()
            .expect("runs cosim")
    };
    for (what, args) in [
        ("sim", vec!["sim", "--duration", "inf"]),
        ("mc", vec!["mc", "--paths", "2", "--duration", "inf"]),
        (
            "sweep",
            vec![
                "sweep",
                "--paths",
                "2",
                "--latency",
                "none",
                "--duration",
                "inf",
            ],
        ),
        (
            "lockstep",
            vec![
                "launch",
                "--mode",
                "lockstep",
                "--duration",
                "inf",
                "--no-status",
            ],
        ),
    ] {
        let r = o(&args);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_ne!(r.status.code(), Some(0), "{what}: {err}");
        let lines: Vec<&str> = err.lines().collect();
        assert_eq!(lines.len(), 1, "{what}: one line: {err}");
        assert!(
            lines[0].ends_with("--duration inf: only a real-time run can go until it is stopped"),
            "{what}: {err}"
        );
        assert!(!out.join("trace.csv").exists(), "{what}: nothing ran");
    }
}
