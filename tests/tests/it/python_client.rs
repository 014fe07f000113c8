//! The Python client in the controller's role, in lockstep, with
//! plant-proc and hysteresis-proc started directly:
//!
//! - the Python port of the paper's controller (clients/python/examples/
//!   paper.py) gives ctrl-proc's trace byte for byte — the in-process run
//!   (`cosim sim`) — over example2, example1-noise0.1 and a random
//!   switching signal;
//! - the Python PID (examples/pid.py) follows the law of docs/WIRE.md §8
//!   bit for bit (re-computed here from the trace's t and x1), and gives
//!   the trace of the Rust baseline (`[controller] kind = "pid"`, `cosim
//!   sim`) byte for byte;
//! - a client that speaks another protocol or runs another scenario is
//!   refused in one line, by it and by the Rust processes.
//!
//! Without a Python that has the iceoryx2 wheel the tests say so and pass
//! (python_common: `COSIM_PYTHON`, `COSIM_REQUIRE_PYTHON`).

use crate::python_common::{assert_all_ok, fingerprint, python, Run};
use cosim_tests::{assert_same_trace, example2, extended, reference, replay, rows};
use shared_types::record::trace::read_trace;
use std::time::Duration;

const DEADLINE: Duration = Duration::from_secs(600);

fn lockstep<'a>(args: &[&'a str]) -> Vec<&'a str> {
    let a = extended(args, &["--mode", "lockstep"]);
    a
}

#[test]
fn the_python_port_of_the_paper_controller_equals_ctrl_proc_byte_for_byte() {
    let Some(py) = python() else { return };
    for args in [
        &example2("1", "3", &[])[..],
        &[
            "--scenario",
            "example1-noise0.1",
            "--seed",
            "2",
            "--duration",
            "0.3",
        ][..],
        &example2("3", "3", &["--switching", "random:0.3"])[..],
    ] {
        let mut run = Run::start("py-paper", py, "examples/paper.py", &lockstep(args), &[]);
        let ended = run.wait(DEADLINE);
        assert_all_ok(&ended);
        let got = run.trace();
        let want = reference(args);
        assert!(
            rows(&want) > 1000,
            "{args:?}: a run of {} rows",
            rows(&want)
        );
        assert_same_trace(&got, &want, &format!("paper.py over {args:?}"));
    }
}

#[test]
fn the_python_pid_follows_the_documented_law_bit_for_bit() {
    let Some(py) = python() else { return };
    let args = example2("1", "3", &[]);
    let (kp, ki, kd) = (10.0_f64, 0.5_f64, 5.0_f64);
    let gains = ["--kp", "10", "--ki", "0.5", "--kd", "5"];
    let mut run = Run::start("py-pid", py, "examples/pid.py", &lockstep(&args), &gains);
    let ended = run.wait(DEADLINE);
    assert_all_ok(&ended);
    let trace = read_trace(&run.out.join("trace.csv")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(trace.rows.len(), 3000);
    let s = shared_types::scenario::load("example2", &Default::default()).expect("example2");
    let refr = ctrl_proc::Reference::from_spec(&s.reference);
    let dt = s.sim.dt;
    let (mut e_prev, mut integral) = (None::<f64>, 0.0_f64);
    for r in &trace.rows {
        let c = r.ctrl.as_ref().expect("every row has its ControlSample");
        let yd = refr.value(r.t);
        let e = r.x[0] - yd;
        let ep = e_prev.unwrap_or(e);
        integral += e * dt;
        let de = (e - ep) / dt;
        let v = -((kp * e + ki * integral) + kd * de);
        assert_eq!(c.v.to_bits(), v.to_bits(), "v at step {}", r.k);
        assert_eq!(c.yd.to_bits(), yd.to_bits(), "yd at step {}", r.k);
        assert_eq!(c.z[0].to_bits(), e.to_bits(), "z1 at step {}", r.k);
        assert!(c.theta[0].is_nan() && c.iota.is_nan() && c.vbar.is_nan() && c.z[1].is_nan());
        e_prev = Some(e);
    }
    // The law keeps example2 bounded with these gains.
    let last = trace.rows.last().expect("rows");
    assert!(last.x[0].abs() < 10.0, "x1 = {}", last.x[0]);
}

#[test]
fn a_real_time_run_with_the_python_paper_controller_equals_its_replay() {
    let Some(py) = python() else { return };
    let base = example2("7", "2", &[]);
    let a = extended(&base, &["--mode", "realtime"]);
    let hygiene = ["--no-fifo", "--no-pin"];
    let mut run = Run::start_with(
        "py-rt",
        py,
        "examples/paper.py",
        &a,
        &hygiene,
        &["--grace", "5"],
    );
    let ended = run.wait(DEADLINE);
    // The Python loop can miss deadlines when the machine is busy, and
    // example2 may diverge under misses (the plant's exit 3). The claim
    // holds for whatever rows the run kept, so a divergence is allowed.
    let diverged = ended
        .iter()
        .any(|p| p.name == "plant-proc" && p.code == Some(3) && p.stderr.contains("diverged"));
    if diverged {
        let others: Vec<_> = ended.iter().filter(|p| p.name != "plant-proc").collect();
        assert!(others.iter().all(|p| p.code == Some(0)), "{ended:?}");
    } else {
        assert_all_ok(&ended);
    }
    let got = run.trace();
    let s = cosim_tests::summary(&run.out);
    assert_eq!(rows(&got), s.steps as usize);
    if !diverged {
        assert_eq!(rows(&got), 2000);
    }
    assert_eq!(s.timing.unknown_fate, 0, "{:?}", s.timing);
    // The replay runs ctrl-proc's controller in-process: equal bytes say
    // that the Python loop stepped on exactly the samples it said it did.
    assert_same_trace(
        &replay(&base, &run.out),
        &got,
        "in-process replay of a real-time run with paper.py",
    );
}

#[test]
fn the_python_pid_equals_the_rust_baseline_byte_for_byte() {
    let Some(py) = python() else { return };
    // example2-pd as shipped (a PD), and a PID (ki != 0) under a random
    // switching signal: the scenario's gains are the client's flags.
    let dir = cosim_tests::Scratch::new("pid-scenario");
    let pid = dir.join("example2-pid.toml");
    let text = shared_types::scenario::BUILTIN
        .iter()
        .find(|(n, _)| *n == "example2-pd")
        .map(|(_, t)| *t)
        .expect("example2-pd is built in");
    let text = text
        .replacen("kp = 40.0", "kp = 10.0", 1)
        .replacen("ki = 0.0", "ki = 0.5", 1);
    assert!(text.contains("ki = 0.5"), "the PID file changed its gains");
    std::fs::write(&pid, text).expect("write the PID scenario");
    let pid = pid.to_str().expect("a UTF-8 path");
    let cases: [(&[&str], &[&str]); 2] = [
        (
            &[
                "--scenario",
                "example2-pd",
                "--seed",
                "2",
                "--duration",
                "3",
            ],
            &["--kp", "40", "--ki", "0", "--kd", "5"],
        ),
        (
            &[
                "--scenario",
                pid,
                "--seed",
                "3",
                "--duration",
                "3",
                "--switching",
                "random:0.3",
            ],
            &["--kp", "10", "--ki", "0.5", "--kd", "5"],
        ),
    ];
    for (args, gains) in cases {
        let mut run = Run::start("py-pid-rs", py, "examples/pid.py", &lockstep(args), gains);
        let ended = run.wait(DEADLINE);
        assert_all_ok(&ended);
        let got = run.trace();
        let want = reference(args);
        assert_eq!(rows(&want), 3000, "{args:?}");
        assert_same_trace(&got, &want, &format!("pid.py over {args:?}"));
    }
}

#[test]
fn a_client_of_another_protocol_or_scenario_is_refused_in_one_line() {
    let Some(py) = python() else { return };
    let args = lockstep(&["--scenario", "example2", "--duration", "1"]);
    let mut run = Run::start(
        "py-proto",
        py,
        "examples/pid.py",
        &args,
        &["--protocol", "2"],
    );
    let ended = run.wait(DEADLINE);
    let client = &ended[2];
    assert_eq!(client.code, Some(1), "{}", client.stderr);
    let line = client.stderr.trim();
    assert_eq!(line.lines().count(), 1, "{line}");
    assert!(
        line.contains("protocol mismatch") && line.contains("ctrl-proc speaks v2"),
        "{line}"
    );
    for p in &ended[..2] {
        assert_eq!(p.code, Some(1), "{}: {}", p.name, p.stderr);
        assert!(
            p.stderr
                .contains("protocol mismatch: ctrl-proc speaks protocol v2"),
            "{}: {}",
            p.name,
            p.stderr
        );
    }

    let other = fingerprint(&["--scenario", "example2", "--duration", "2"]);
    let mut run = Run::start(
        "py-fp",
        py,
        "examples/pid.py",
        &args,
        &["--fingerprint", &other],
    );
    let ended = run.wait(DEADLINE);
    let client = &ended[2];
    assert_eq!(client.code, Some(1), "{}", client.stderr);
    assert!(
        client
            .stderr
            .trim()
            .starts_with("pid.py: scenario mismatch:"),
        "{}",
        client.stderr
    );
    assert!(
        client.stderr.contains(&format!("fingerprint {other}")),
        "{}",
        client.stderr
    );
    assert!(
        ended[0].stderr.contains("scenario mismatch"),
        "{}",
        ended[0].stderr
    );
}
