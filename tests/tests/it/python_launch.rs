//! A foreign process in the controller's role under the supervisor
//! (`cosim launch --ctrl-cmd "python3 clients/python/examples/pid.py"`):
//!
//! - lockstep with the Python port of the paper's controller equals the
//!   in-process run byte for byte, as through plant-proc alone;
//! - a real-time run with the Python PID equals its replay through the
//!   supervisor with the same command, and its summary gives the Python
//!   controller's compute time per sample;
//! - SIGKILL of the Python controller mid-run is named in one line with its
//!   command, and the record is kept;
//! - a client of another protocol version, and one whose ControlSample has
//!   another size, are each refused in one line naming the command;
//! - a command that never joins (it sleeps, or exits 0 at once) is named at
//!   the timeout.
//!
//! Without a Python that has the iceoryx2 wheel the tests say so and pass
//! (python_common: `COSIM_PYTHON`, `COSIM_REQUIRE_PYTHON`).

use crate::python_common::{client, python};
use cosim::launch::{Foreign, LaunchOutcome, LaunchSpec};
use cosim_tests::{
    assert_ok, assert_same_trace, bins, example2, extended, lockstep_replay, reference, rows,
    wait_for_steps, Spec,
};
use shared_types::record::summary::SchedPolicy;
use shared_types::runtime::hygiene::online_cpus;
use shared_types::services::Role;
use std::path::Path;
use std::time::Duration;

/// `py clients/python/<script> extra`, quoted for the shell-words split.
fn command(py: &Path, script: &str, extra: &str) -> String {
    let c = format!("'{}' '{}'", py.display(), client(script).display());
    if extra.is_empty() {
        c
    } else {
        format!("{c} {extra}")
    }
}

/// The supervisor's spec of `spec` with `ctrl` in the controller's role.
fn with_ctrl(spec: &Spec, ctrl: &str) -> LaunchSpec {
    let mut s = spec.launch_spec();
    s.foreign = Foreign::parse(Some(ctrl), None).unwrap_or_else(|e| panic!("{}", String::from(e)));
    s
}

fn run(spec: &Spec, ctrl: &str) -> LaunchOutcome {
    with_ctrl(spec, ctrl)
        .start(bins())
        .unwrap_or_else(|e| panic!("cannot launch: {e}"))
        .wait()
}

/// The fault line: one line, naming the foreign command in the controller's role.
fn names_the_command(o: &LaunchOutcome, ctrl: &str) -> String {
    let f = o
        .fault
        .clone()
        .unwrap_or_else(|| panic!("no fault line: {o:?}"));
    eprintln!("fault line: {f}");
    assert!(!f.contains('\n'), "one line: {f}");
    assert!(
        f.contains(&format!("ctrl `{ctrl}`")),
        "names the command: {f}"
    );
    f
}

#[test]
fn lockstep_with_the_python_paper_controller_through_the_supervisor_equals_the_in_process_run() {
    let Some(py) = python() else { return };
    let args = example2("4", "2", &["--mode", "lockstep", "--timeout", "20"]);
    let spec = Spec::new("pyl-lock", &args);
    let o = run(&spec, &command(py, "examples/paper.py", ""));
    assert_ok(&o);
    let want = reference(&example2("4", "2", &[]));
    assert_eq!(rows(&want), 2000);
    assert_same_trace(&spec.trace(), &want, "paper.py under cosim launch");
    let log = std::fs::read_to_string(spec.out.join("launch.log")).unwrap_or_default();
    assert!(
        log.lines().all(|l| !l.starts_with("ctrl-proc:")),
        "no ctrl-proc ran: {log}"
    );
}

#[test]
fn a_real_time_run_with_the_python_pid_equals_its_replay_with_the_same_command() {
    let Some(py) = python() else { return };
    let base = example2("5", "2", &[]);
    let mut a = base.to_vec();
    a.extend([
        "--mode",
        "realtime",
        "--timeout",
        "20",
        "--grace",
        "5",
        "--no-fifo",
        "--no-pin",
    ]);
    let ctrl = command(py, "examples/pid.py", "--kp 10 --ki 0.5 --kd 5");
    let spec = Spec::new("pyl-rt", &a);
    let o = run(&spec, &ctrl);
    assert_ok(&o);
    let got = spec.trace();
    assert_eq!(rows(&got), 2000);
    let s = spec.summary();
    let rt = s.realtime.as_ref().expect("a real-time summary");
    let compute = &rt.latency.ctrl_compute_ns;
    assert!(
        compute.count > 1000 && compute.p50 > 0,
        "the Python controller's compute time per sample: {compute:?}"
    );
    // The replay, in lockstep through the supervisor with the same command.
    let replay = format!("replay:{}", spec.out.display());
    let mut a = lockstep_replay(&replay).to_vec();
    a.extend(["--timeout", "20"]);
    let r = Spec::new("pyl-rt-replay", &a);
    let o = run(&r, &ctrl);
    assert_ok(&o);
    assert_same_trace(
        &r.trace(),
        &got,
        "the replay of a real-time run with pid.py",
    );
}

/// In real time a foreign controller takes ctrl-proc's place in the
/// layout: the CPU and SCHED_FIFO priority `--pin` and `--prio` give the
/// controller, as its own Hello reports them (the summary's `rt.ctrl`);
/// the plant's hygiene line names it by its command.
#[test]
fn a_foreign_controller_takes_the_controllers_place_in_the_layout() {
    let Some(py) = python() else { return };
    let base = example2("8", "0.5", &[]);
    let a = extended(
        &base,
        &["--mode", "realtime", "--timeout", "20", "--grace", "5"],
    );
    let spec = Spec::new("pyl-place", &a);
    let ctrl = command(py, "examples/pid.py", "");
    let cpu = *online_cpus().last().expect("a CPU");
    let mut launch = with_ctrl(&spec, &ctrl);
    launch.pin = Some([vec![cpu], vec![cpu], vec![cpu]]);
    launch.prio = Some([61, 66, 71]);
    let o = launch
        .start(bins())
        .unwrap_or_else(|e| panic!("cannot launch: {e}"))
        .wait();
    assert_ok(&o);
    let s = spec.summary();
    let h = &s.realtime.as_ref().expect("a real-time summary").rt;
    assert_eq!(h.ctrl.cpus, vec![cpu], "{h:?}");
    if h.plant.policy == SchedPolicy::Fifo {
        assert_eq!(
            (h.ctrl.policy, h.ctrl.priority),
            (SchedPolicy::Fifo, 66),
            "{h:?}"
        );
    } else {
        // SCHED_FIFO is not permitted here: neither gets it.
        assert_eq!(h.ctrl.policy, SchedPolicy::Other, "{h:?}");
    }
    let named = format!("ctrl `{ctrl}` SCHED_");
    assert!(
        o.proc(Role::Plant)
            .stdout
            .iter()
            .any(|l| l.contains(&named)),
        "{:?}",
        o.proc(Role::Plant).stdout
    );
}

#[test]
fn sigkill_of_the_python_controller_mid_run_is_named_with_its_command() {
    let Some(py) = python() else { return };
    let args = example2("6", "100000", &["--mode", "lockstep", "--timeout", "2"]);
    let ctrl = command(py, "examples/pid.py", "");
    let spec = Spec::new("pyl-kill", &args);
    let running = with_ctrl(&spec, &ctrl)
        .start(bins())
        .unwrap_or_else(|e| panic!("cannot launch: {e}"));
    wait_for_steps(&running, 300, Duration::from_secs(120));
    running.signal(Role::Ctrl, libc::SIGKILL);
    let o = running.wait();
    assert_eq!(o.exit, 128 + 9, "{o:?}");
    let f = names_the_command(&o, &ctrl);
    assert!(
        f.starts_with(&format!(
            "ctrl `{ctrl}` was killed by signal 9 (SIGKILL) at step "
        )),
        "{f}"
    );
    assert!(f.contains("trace kept up to step"), "{f}");
    let t = spec.trace();
    let s = spec.summary();
    assert!(s.steps >= 300, "{} steps kept", s.steps);
    assert_eq!(rows(&t), s.steps as usize, "rows = committed steps");
}

/// example2 for 1 s in lockstep with peer timeout `timeout` [s].
fn lockstep_example2(timeout: &str) -> [&str; 8] {
    [
        "--scenario",
        "example2",
        "--duration",
        "1",
        "--mode",
        "lockstep",
        "--timeout",
        timeout,
    ]
}

/// Launch `script` (under clients/python, with `extra` arguments) as the
/// controller, and require that the launch ends with exit 1 and a one-line
/// failure that names the command, says "before the first step" and holds
/// each of `says`.
fn refused_before_the_first_step(tag: &str, script: &str, extra: &str, says: &[&str]) {
    let Some(py) = python() else { return };
    let ctrl = command(py, script, extra);
    let spec = Spec::new(tag, &lockstep_example2("20"));
    let o = run(&spec, &ctrl);
    assert_eq!(o.exit, 1, "{o:?}");
    let f = names_the_command(&o, &ctrl);
    assert!(f.contains("before the first step"), "{f}");
    for s in says {
        assert!(f.contains(s), "{s:?} not in: {f}");
    }
}

#[test]
fn a_client_of_another_protocol_is_refused_in_one_line_naming_it() {
    refused_before_the_first_step(
        "pyl-proto",
        "examples/pid.py",
        "--protocol 2",
        &["protocol mismatch", "protocol v2", "v3"],
    );
}

#[test]
fn a_client_of_another_payload_size_is_refused_in_one_line_naming_it() {
    refused_before_the_first_step(
        "pyl-size",
        "tests/wrong_size.py",
        "",
        &["cosim/v3/ctrl/control", "is 400 bytes", "gives 392 bytes"],
    );
}

#[test]
fn a_client_that_never_joins_is_named_at_the_timeout() {
    let args = lockstep_example2("1");
    for (tag, ctrl) in [("pyl-sleep", "sleep 30"), ("pyl-true", "true")] {
        let spec = Spec::new(tag, &args);
        let o = run(&spec, ctrl);
        assert_eq!(o.exit, 1, "{ctrl}: {o:?}");
        let f = names_the_command(&o, ctrl);
        assert!(
            f.contains("before the first step")
                && f.contains(&format!("waiting for ctrl `{ctrl}` to join domain")),
            "{f}"
        );
        if ctrl == "true" {
            assert!(f.contains("; ctrl `true` had exited 0 after "), "{f}");
        }
        // The sleeping command was stopped with the run.
        assert!(
            o.proc(Role::Ctrl).signal.is_some() || ctrl == "true",
            "{o:?}"
        );
    }
}
