//! Faults of the three processes, the way a user meets them: a process
//! killed (SIGKILL) or stopped (SIGSTOP) mid-run, a missing peer, a
//! scenario or protocol mismatch, Ctrl-C, an unusable run folder, a full
//! disk while rendering, bad input. Each ends with one line from the
//! supervisor naming the process (and the step), a non-zero exit, survivors
//! that end within the timeout + 1 s, and a record without a torn row: in
//! lockstep a prefix of the in-process run, in real time a prefix of its
//! own replay. "Mid-run" is progress (committed steps), never a sleep.
//! The short fault campaign (a trial of each signal in each mode, random
//! victim and step) closes the file.

use cosim::launch::{cleanup_domain, LaunchOutcome, ProcEnd};
use cosim_tests::campaign::{self, CampaignConfig, Fault, Replay, Trial};
use cosim_tests::{
    assert_prefix, bins, example2, flags, reference, replay, rows, summary, unique_domain,
    wait_for_steps, Scratch, Spec, Started,
};
use shared_types::record::summary::EndedBy;
use shared_types::runtime::signals::process_alive;
use shared_types::runtime::Mode;
use shared_types::services::Role;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Peer timeout of the fault tests [s].
const TIMEOUT: &str = "2";
const TIMEOUT_S: f64 = 2.0;
/// The plant's grace in real time of the fault tests [s].
const GRACE: &str = "0.5";
const GRACE_S: f64 = 0.5;

fn long(mode: &str, seed: &str) -> Vec<&'static str> {
    let mode: &'static str = if mode == "lockstep" {
        "lockstep"
    } else {
        "realtime"
    };
    let seed: &'static str = Box::leak(seed.to_string().into_boxed_str());
    example2(
        seed,
        "100000",
        &["--mode", mode, "--timeout", TIMEOUT, "--grace", GRACE],
    )
}

fn one_line_naming(o: &LaunchOutcome, who: Role) -> String {
    let f = o
        .fault
        .clone()
        .unwrap_or_else(|| panic!("no fault line: {o:?}"));
    assert!(!f.contains('\n'), "one line: {f}");
    assert!(f.starts_with(who.process_name()), "names {who}: {f}");
    f
}

/// The last line of `p`'s stderr that is not a warning or a note: its error.
fn last_error(p: &ProcEnd) -> &str {
    p.stderr
        .iter()
        .rev()
        .find(|l| !l.contains(": warning: ") && !l.contains(": note: "))
        .map_or("", String::as_str)
}

/// The lines of `err` that are not warnings or notes.
fn errors(err: &str) -> Vec<&str> {
    err.lines()
        .filter(|l| !l.contains(": warning: ") && !l.contains(": note: "))
        .collect()
}

/// Wait for the outcome of `r`, resuming `stopped` (SIGCONT) once every
/// other process has ended, as a user would after the fault was named.
fn wait_resuming(r: Started, stopped: Role) -> LaunchOutcome {
    let victim = r.pid(stopped);
    let others: Vec<u32> = Role::ALL
        .iter()
        .filter(|role| **role != stopped)
        .map(|role| r.pid(*role))
        .collect();
    let supervisor = std::thread::spawn(move || r.wait());
    let mut resumed = false;
    while !supervisor.is_finished() {
        if !resumed && others.iter().all(|p| !process_alive(*p)) {
            // SAFETY: kill(2) on a stopped child of ours, not yet reaped.
            unsafe {
                libc::kill(victim as i32, libc::SIGCONT);
            }
            resumed = true;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    supervisor.join().expect("the supervisor's wait")
}

/// Every row of `trace` is whole and their count is the committed steps.
fn whole_rows(spec: &Spec) -> Vec<u8> {
    let t = spec.trace();
    assert!(t.last() == Some(&b'\n'), "the trace ends with a whole row");
    let s = summary(&spec.out);
    assert_eq!(s.steps as usize, rows(&t), "rows = committed steps");
    t
}

/// The in-process run covering `n` rows of example2 seed `seed`.
fn reference_rows(seed: &str, n: usize) -> Vec<u8> {
    let d = format!("{}", (n as f64 + 10.0) * 1e-3);
    reference(&example2(seed, &d, &[]))
}

/// The replay of a real-time run folder, in-process.
fn replay_of(spec: &Spec, seed: &str) -> Vec<u8> {
    replay(&example2(seed, "100000", &[]), &spec.out)
}

/// SIGKILL `victim` mid-run. Each survivor must notice the death by
/// itself: it ends with a code of its own (not the 130 of the supervisor's
/// SIGTERM, sent to whoever is left the timeout + 1 s after it reaped the
/// victim), naming the victim in its last line, within the timeout + 1 s
/// of the kill.
fn kill_mid_run(mode: &str, victim: Role, seed: &str) {
    let spec = Spec::new("kill", &long(mode, seed));
    let r = spec.start();
    wait_for_steps(&r, 1500, Duration::from_secs(60));
    r.signal(victim, libc::SIGKILL);
    let killed_at = r.since_start();
    let o = r.wait();
    let line = one_line_naming(&o, victim);
    assert!(
        line.contains("killed by signal 9 (SIGKILL) at step"),
        "{line}"
    );
    assert!(line.contains(&spec.out.display().to_string()), "{line}");
    assert_eq!(o.exit, 128 + 9);
    assert_eq!(o.proc(victim).signal, Some(libc::SIGKILL), "{victim}");
    for p in o.procs.iter().filter(|p| p.role != victim) {
        let said = last_error(p);
        let noticed = p.after.saturating_sub(killed_at);
        eprintln!(
            "{mode}: {victim} killed; {} noticed in {} ms: {said}",
            p.role,
            noticed.as_millis()
        );
        assert!(
            p.code.is_some_and(|c| c != 0 && c != 130),
            "{mode}, {victim} killed: {} ended with code {:?}, signal {:?}: {said}",
            p.role,
            p.code,
            p.signal
        );
        assert!(
            said.contains(victim.process_name()),
            "{mode}: {} names the dead {victim}: {said}",
            p.role
        );
        assert!(
            noticed <= Duration::from_secs_f64(TIMEOUT_S + 1.0),
            "{mode}, {victim} killed: {} noticed after {noticed:?}, past the timeout + 1 s",
            p.role
        );
    }
    let t = whole_rows(&spec);
    assert!(rows(&t) >= 1500);
    if mode == "lockstep" {
        assert_prefix(&t, &reference_rows(seed, rows(&t)));
    } else {
        let s = summary(&spec.out);
        assert!(
            matches!(s.ended_by, EndedBy::Killed | EndedBy::Error),
            "{victim} killed: plant ended {:?}; {o:?}",
            s.ended_by
        );
        assert_prefix(&t, &replay_of(&spec, seed));
    }
}

#[test]
fn sigkill_of_each_process_in_lockstep() {
    for (victim, seed) in [(Role::Ctrl, "3"), (Role::Actuator, "4"), (Role::Plant, "5")] {
        kill_mid_run("lockstep", victim, seed);
    }
}

#[test]
fn sigkill_of_each_process_in_real_time() {
    for (victim, seed) in [(Role::Ctrl, "6"), (Role::Actuator, "7"), (Role::Plant, "8")] {
        kill_mid_run("realtime", victim, seed);
    }
}

/// The actuator stopped (SIGSTOP) mid-run: the plant, which hears nothing
/// from it, names it in its own line, at the grace in real time and at the
/// timeout in lockstep, timed from the stop to the plant's end (its line is
/// its last act).
#[test]
fn a_stopped_peer_is_named_at_the_grace_in_real_time_and_at_the_timeout_in_lockstep() {
    for (mode, bound) in [("realtime", GRACE_S), ("lockstep", TIMEOUT_S)] {
        let spec = Spec::new("stop", &long(mode, "9"));
        let r = spec.start();
        wait_for_steps(&r, 1500, Duration::from_secs(60));
        r.signal(Role::Actuator, libc::SIGSTOP);
        let stopped_at = r.since_start();
        let o = wait_resuming(r, Role::Actuator);
        let plant = o.proc(Role::Plant);
        let said = last_error(plant);
        assert_eq!(plant.code, Some(1), "{mode}: {said}");
        assert!(
            said.starts_with("plant-proc: ")
                && said.contains("hysteresis-proc")
                && (said.contains("within") || said.contains("no ActuatorSample")),
            "{mode}: the plant names the silent actuator: {said}"
        );
        let noticed = plant.after.saturating_sub(stopped_at);
        eprintln!("{mode}: the plant named the stopped actuator after {noticed:?}");
        assert!(
            noticed >= Duration::from_secs_f64(bound - 0.1)
                && noticed <= Duration::from_secs_f64(bound + 1.0),
            "{mode}: named {noticed:?} after the stop, expected {bound} s (−0.1 s, +1 s)"
        );
        assert_ne!(o.exit, 0);
        whole_rows(&spec);
    }
}

/// A long lockstep run of `seed` (tagged `tag`), once it is past step 500.
fn past_step_500(tag: &str, seed: &str) -> (Spec, Started) {
    let spec = Spec::new(tag, &long("lockstep", seed));
    let r = spec.start();
    wait_for_steps(&r, 500, Duration::from_secs(60));
    (spec, r)
}

#[test]
fn a_run_after_all_three_were_killed_starts_cleanly() {
    let (spec, r) = past_step_500("all-killed", "10");
    r.signal_all(libc::SIGKILL);
    let _ = r.wait();
    // The same domain again, no cleanup call in between.
    let again = Spec::new("again", &["--mode", "lockstep", "--duration", "1"]).in_domain_of(&spec);
    let o = again.launch_spec().start(bins()).expect("starts").wait();
    assert_eq!(o.exit, 0, "{:?}", o.fault);
    assert_eq!(rows(&again.trace()), 1000);
}

#[test]
fn ctrl_c_stops_all_three_cleanly() {
    let (spec, r) = past_step_500("ctrl-c", "11");
    r.signal_all(libc::SIGINT);
    let o = r.wait();
    for p in &o.procs {
        assert_eq!(p.code, Some(130), "{}: {:?}", p.role, p.stderr);
    }
    assert_eq!(summary(&spec.out).ended_by, EndedBy::Interrupted);
    let t = whole_rows(&spec);
    assert_prefix(&t, &reference_rows("11", rows(&t)));
}

/// Ctrl-C to `cosim launch` itself: it forwards SIGINT to the three, each
/// stops as interrupted (on the signal, or on the interrupted END of a
/// peer that saw it first) with 130, the supervisor exits 130 and names no
/// fault.
#[test]
fn ctrl_c_to_the_supervisor_stops_all_three_cleanly() {
    let dir = Scratch::new("sup-ctrl-c");
    let out = dir.join("run");
    let args = long("lockstep", "13");
    let (st, err) = cosim_tests::interrupt_launch(&args, &out, 500, Duration::from_secs(60));
    assert_eq!(st.code(), Some(130), "{err}");
    assert_eq!(
        errors(&err),
        ["cosim launch: interrupted"],
        "no fault line: {err}"
    );
    let log = std::fs::read_to_string(out.join("launch.log")).expect("launch.log");
    for role in Role::ALL {
        let me = role.process_name();
        assert!(
            log.lines()
                .any(|l| l == format!("{me}: ended with exit 130")),
            "{me} at 130: {log}"
        );
        let said: Vec<&str> = log
            .lines()
            .filter(|l| l.starts_with(&format!("{me}: ")))
            .filter(|l| !l.contains(": ended with ") && !l.contains(": allocations after warm-up"))
            .filter(|l| !l.contains(": warning: ") && !l.contains(": note: "))
            .collect();
        assert!(
            said.len() == 1
                && (said[0].contains("interrupted by signal 2")
                    || said[0].contains(" (interrupted)")),
            "{me} stops as interrupted: {log}"
        );
    }
    let s = summary(&out);
    assert_eq!(s.ended_by, EndedBy::Interrupted);
    let t = cosim_tests::trace(&out);
    assert_eq!(s.steps as usize, rows(&t));
    assert!(rows(&t) >= 500);
    assert_prefix(&t, &reference_rows("13", rows(&t)));
}

/// Start the given processes by hand (no supervisor) with per-role flags.
fn by_hand(roles: &[(Role, Vec<String>)], deadline: Duration) -> Vec<(Role, Option<i32>, String)> {
    let b = bins();
    let mut kids: Vec<(Role, std::process::Child)> = roles
        .iter()
        .map(|(role, args)| {
            let exe = match role {
                Role::Plant => &b.plant,
                Role::Ctrl => &b.ctrl,
                Role::Actuator => &b.act,
            };
            let c = Command::new(exe)
                .args(args)
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .expect("spawn");
            (*role, c)
        })
        .collect();
    let start = Instant::now();
    let mut done = Vec::new();
    while !kids.is_empty() {
        let mut i = 0;
        while i < kids.len() {
            if let Ok(Some(st)) = kids[i].1.try_wait() {
                let (role, mut c) = kids.swap_remove(i);
                let mut err = String::new();
                if let Some(mut e) = c.stderr.take() {
                    use std::io::Read;
                    let _ = e.read_to_string(&mut err);
                }
                done.push((role, st.code(), err));
            } else {
                i += 1;
            }
        }
        assert!(start.elapsed() < deadline, "hang");
        std::thread::sleep(Duration::from_millis(5));
    }
    done
}

/// The flags of a lockstep run in `domain` written to `out`, with a peer
/// timeout of `timeout` seconds.
fn base(domain: &str, out: &std::path::Path, timeout: &str) -> Vec<String> {
    flags(&[
        "--mode",
        "lockstep",
        "--duration",
        "3",
        "--timeout",
        timeout,
        "--domain",
        domain,
        "--out",
        &out.display().to_string(),
    ])
}

fn peer_args(a: &[String]) -> Vec<String> {
    // Without the plant-only --out.
    let i = a.iter().position(|x| x == "--out").expect("--out");
    let mut v = a.to_vec();
    v.drain(i..i + 2);
    v
}

/// The missing-peer test's timeout [s]. It is above the default
/// (`defaults::TIMEOUT_S`, 3 s), so a wait of at least this long shows that
/// `--timeout` is the one obeyed.
const MISSING_TIMEOUT: &str = "4";
const MISSING_TIMEOUT_S: f64 = 4.0;
const _: () = assert!(MISSING_TIMEOUT_S > shared_types::runtime::args::defaults::TIMEOUT_S);

/// The plant and the controller, started without the actuator, both give up
/// once their timeout has passed and name it. The wait is timed from before
/// the two are spawned, so it holds their start-up too: under load that
/// took more than 1.5 s in CI. The upper bound is therefore the timeout
/// twice over (a second wait, not a slow start), and a hang is caught by
/// `by_hand`'s deadline.
#[test]
fn a_missing_peer_is_named_within_the_timeout() {
    let d = unique_domain("missing");
    let dir = Scratch::new("missing");
    let out = dir.join("run");
    let a = base(&d, &out, MISSING_TIMEOUT);
    // The clock starts once the executables are built (`bins` may run cargo).
    bins();
    let start = Instant::now();
    let r = by_hand(
        &[(Role::Plant, a.clone()), (Role::Ctrl, peer_args(&a))],
        Duration::from_secs(30),
    );
    let waited = start.elapsed();
    eprintln!("both named the missing actuator after {waited:?}");
    assert!(
        waited >= Duration::from_secs_f64(MISSING_TIMEOUT_S * 0.9),
        "gave up after {waited:?}, before the timeout of {MISSING_TIMEOUT} s"
    );
    assert!(
        waited < Duration::from_secs_f64(MISSING_TIMEOUT_S * 2.0),
        "gave up after {waited:?}, past twice the timeout of {MISSING_TIMEOUT} s"
    );
    for (role, code, err) in &r {
        assert_eq!(*code, Some(1), "{role}: {err}");
        assert!(
            err.contains(&format!("timed out after {MISSING_TIMEOUT}s"))
                && err.contains("hysteresis-proc"),
            "{role}: {err}"
        );
        assert!(!err.contains("panicked"));
    }
    assert_eq!(rows(&cosim_tests::trace(&out)), 0);
    cleanup_domain(&d);
}

/// Panics unless every process of `r` exited 1 with one line (warnings
/// aside) that starts with its name and holds every one of `needles`.
fn refused_in_one_line(r: &[(Role, Option<i32>, String)], needles: &[&str]) {
    for (role, code, err) in r {
        assert_eq!(*code, Some(1), "{role}: {err}");
        let lines = errors(err);
        assert_eq!(lines.len(), 1, "{role}: one line: {err}");
        let line = lines[0];
        assert!(line.starts_with(&format!("{role}: ")), "{line}");
        for needle in needles {
            assert!(line.contains(needle), "{role}: no `{needle}` in: {line}");
        }
        assert!(!line.contains("panicked"), "{line}");
    }
}

fn mismatch(ctrl_extra: &[&str], needle: &str) {
    let d = unique_domain("mismatch");
    let dir = Scratch::new("mismatch");
    let a = base(&d, &dir.join("run"), TIMEOUT);
    let mut c = peer_args(&a);
    c.extend(flags(ctrl_extra));
    let r = by_hand(
        &[
            (Role::Ctrl, c),
            (Role::Actuator, peer_args(&a)),
            (Role::Plant, a.clone()),
        ],
        Duration::from_secs(30),
    );
    refused_in_one_line(&r, &[needle]);
    cleanup_domain(&d);
}

#[test]
fn a_scenario_mismatch_is_refused_by_everyone_in_one_line() {
    mismatch(&["--seed", "2"], "scenario mismatch");
}

#[test]
fn a_protocol_version_mismatch_is_refused() {
    mismatch(&["--protocol", "1"], "protocol mismatch");
}

/// A foreign process holds the controller's data service of the domain
/// with a payload of another size or type name (`foreign-peer`): each of
/// the three refuses to open it, exit 1, in one line naming the service
/// and the domain.
#[test]
fn a_foreign_payload_on_a_service_is_refused_in_one_line() {
    use std::io::BufRead;
    for payload in ["size", "name"] {
        let d = unique_domain("foreign");
        let dir = Scratch::new("foreign");
        let mut foreign = Command::new(env!("CARGO_BIN_EXE_foreign-peer"))
            .args(["--domain", &d, "--payload", payload])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("runs foreign-peer");
        let mut ready = String::new();
        let stdout = foreign.stdout.take().expect("piped");
        let _ = std::io::BufReader::new(stdout).read_line(&mut ready);
        assert_eq!(ready.trim(), "ready", "{:?}", foreign.wait_with_output());
        let a = base(&d, &dir.join("run"), TIMEOUT);
        let r = by_hand(
            &[
                (Role::Ctrl, peer_args(&a)),
                (Role::Actuator, peer_args(&a)),
                (Role::Plant, a.clone()),
            ],
            Duration::from_secs(30),
        );
        for (role, _, err) in &r {
            eprintln!("{payload}: {role}: {}", err.trim());
        }
        let domain = format!("domain `{d}`");
        refused_in_one_line(
            &r,
            &["cannot open", shared_types::services::CONTROL, &domain],
        );
        drop(foreign.stdin.take());
        let st = foreign.wait().expect("foreign-peer ends");
        assert!(st.success(), "{st}");
        cleanup_domain(&d);
    }
}

#[test]
fn an_unusable_run_folder_fails_before_tick_0_with_one_line() {
    let spec = Spec::at(
        flags(&["--mode", "realtime", "--duration", "5"]),
        std::path::PathBuf::from("/proc/no-such-place/run"),
        unique_domain("no-out"),
    );
    let o = spec.run();
    let f = one_line_naming(&o, Role::Plant);
    // Stopped by the supervisor at once (SIGTERM, which each says and ends
    // with 130), not left to time out. No wall-clock bound: under load a
    // start-up alone took seconds in CI.
    for p in o.procs.iter().filter(|p| p.role != Role::Plant) {
        let said = p.stderr.join("\n");
        assert_eq!(p.code, Some(130), "{}: {said}", p.role);
        assert!(
            said.contains("interrupted by signal 15"),
            "{}: {said}",
            p.role
        );
        assert!(!said.contains("timed out"), "{}: {said}", p.role);
    }
    assert!(
        f.contains("before the first step") && f.contains("record"),
        "{f}"
    );
    assert_eq!(o.exit, 1);
}

#[test]
fn a_full_disk_while_rendering_says_so_and_keeps_the_log() {
    let scratch = Scratch::new("full");
    let dir = scratch.path();
    // trace.csv goes to /dev/full: every write fails with ENOSPC.
    std::os::unix::fs::symlink("/dev/full", dir.join("trace.csv")).expect("symlink");
    let out = Command::new(cosim_tests::cosim_bin())
        .args(["sim", "--duration", "2", "--out"])
        .arg(dir)
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("No space left") && err.contains("record.bin"),
        "{err}"
    );
    assert!(dir.join("record.bin").exists(), "the binary log is kept");
    // Rendered again elsewhere, it gives the run.
    std::fs::remove_file(dir.join("trace.csv")).expect("rm");
    let rec = cosim::launch::recover(dir).expect("recovers");
    assert_eq!(rec.committed, 2000);
    assert_eq!(rows(&cosim_tests::trace(dir)), 2000);
}

#[test]
fn bad_input_is_one_line_and_non_zero() {
    let dir = Scratch::new("bad-input");
    let out = dir.join("out").display().to_string();
    let cases: [(&[&str], &str); 6] = [
        (&["--scenario", "no-such-scenario"], "cannot read scenario"),
        (&["--duration", "0.0005"], "sim.duration"),
        (&["--domain", "a/b"], "--domain"),
        (&["--timeout", "0"], "--timeout"),
        (&["--switching", "sometimes"], "--switching"),
        (&["--fifo", "120"], "--fifo"),
    ];
    for role in Role::ALL {
        for (args, needle) in cases {
            let mut a = flags(args);
            if role == Role::Plant {
                a.extend(["--out".into(), out.clone()]);
            }
            let r = by_hand(&[(role, a)], Duration::from_secs(30));
            let (_, code, err) = &r[0];
            assert_eq!(*code, Some(1), "{role} {args:?}: {err}");
            assert_eq!(err.trim().lines().count(), 1, "{role} {args:?}: {err}");
            assert!(err.contains(needle) && !err.contains("panicked"), "{err}");
        }
    }
    // A flag that does not parse is clap's usage error, exit 2; a
    // plant-only flag is refused by the peers.
    for (role, a) in [
        (Role::Ctrl, flags(&["--wait", "bogus"])),
        (Role::Ctrl, flags(&["--out", "x"])),
        (Role::Plant, flags(&["--wake-ahead-us", "5"])),
    ] {
        let r = by_hand(&[(role, a.clone())], Duration::from_secs(30));
        assert_eq!(r[0].1, Some(2), "{role} {a:?}: {}", r[0].2);
        assert!(!r[0].2.contains("panicked"));
    }
}

/// The fault campaign's short version (`scripts/faults.sh` runs the long
/// one): one trial of `fault` in each mode, victim and step drawn from
/// `seed`, with a short timeout and grace so that a stop is over in about
/// a second. Every trial passes, and the real-time one was compared with
/// its replay (a record it could not replay proves nothing). On failure the
/// table names the trials.
fn short_campaign(fault: Fault, seed: u64) {
    let mut results = Vec::new();
    let dir = Scratch::new("campaign");
    for mode in [Mode::Lockstep, Mode::Realtime] {
        let mut cfg = short_config(seed, &dir);
        cfg.modes = vec![mode];
        cfg.faults = vec![fault];
        results.extend(campaign::run(bins(), &cfg, |_| {}).unwrap_or_else(|e| panic!("{e}")));
    }
    assert!(
        results.iter().all(|r| r.passed()),
        "campaign seed {seed}:\n{}",
        campaign::table(&results)
    );
    for r in results.iter().filter(|r| r.trial.mode == Mode::Realtime) {
        assert_eq!(r.replay, Replay::Compared, "{}", r.line());
    }
}

/// One trial with a short timeout and grace, signals at steps 300..=800,
/// in a folder of `dir`.
fn short_config(seed: u64, dir: &Scratch) -> CampaignConfig {
    let mut cfg = CampaignConfig::new(
        1,
        seed,
        dir.join(format!("seed-{seed}-{}", unique_domain(""))),
    );
    cfg.steps = (300, 800);
    cfg.timeout_s = 1.0;
    cfg.grace_s = 0.3;
    cfg
}

#[test]
fn a_sigterm_to_a_peer_blocked_in_real_time_is_an_interrupt_named_once() {
    // In real time ctrl-proc sleeps on its event between samples: the
    // signal wakes that wait, which must end as an interrupt (exit 130
    // everywhere, the summary's Interrupted), not as a failed wait.
    let dir = Scratch::new("campaign-term");
    let cfg = short_config(1, &dir);
    let t = Trial {
        index: 0,
        mode: Mode::Realtime,
        fault: Fault::Term,
        victim: Role::Ctrl,
        step: 300,
        seed: 12,
    };
    let r = campaign::run_trial(bins(), &t, &cfg);
    assert!(r.passed(), "{}", r.line());
    assert_eq!(r.replay, Replay::Compared, "{}", r.line());
}

#[test]
fn campaign_of_sigkill_short() {
    short_campaign(Fault::Kill, 101);
}

#[test]
fn campaign_of_sigterm_short_names_the_interrupted_process() {
    short_campaign(Fault::Term, 202);
}

#[test]
fn campaign_of_sigstop_short() {
    short_campaign(Fault::Stop, 303);
}
