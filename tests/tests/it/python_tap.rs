//! The spare subscriber slot of every data service: a read-only tap (a
//! Python process, clients/python/tests/tap_probe.py) subscribed to the
//! three data services before the run starts changes nothing. In lockstep
//! the trace still equals the in-process run byte for byte, whether the
//! tap reads every sample or never reads one (a full buffer that, without
//! safe overflow, would hold up the ring); in real time the run still
//! equals its replay. Skipped, with the reason, without a Python that has
//! the iceoryx2 wheel (python_common).

use crate::python_common::{client, python};
use cosim_tests::{assert_same_trace, example2, extended, reference, replay, rows, Spec};
use std::io::{BufRead, BufReader};
use std::process::{Child, ChildStdout, Command, Stdio};

/// The tap process, stopped (SIGTERM) when dropped.
struct Tap {
    child: Child,
    out: BufReader<ChildStdout>,
}

impl Tap {
    fn start(py: &std::path::Path, domain: &str, mode: &str, how: &str) -> Tap {
        let mut child = Command::new(py)
            .arg(client("tests/tap_probe.py"))
            .args(["--domain", domain, "--mode", mode, how])
            .stdout(Stdio::piped())
            .spawn()
            .expect("start the tap");
        let mut out = BufReader::new(child.stdout.take().expect("tap stdout"));
        let mut line = String::new();
        out.read_line(&mut line).expect("tap: ready line");
        assert_eq!(line.trim(), "ready", "the tap did not join");
        Tap { child, out }
    }

    /// SIGTERM, then the counts it printed: (plant, control, actuator).
    fn stop(mut self) -> [u64; 3] {
        // SAFETY: kill(2) on our own child's pid.
        unsafe { libc::kill(self.child.id() as i32, libc::SIGTERM) };
        let mut line = String::new();
        self.out.read_line(&mut line).expect("tap: counts line");
        let _ = self.child.wait();
        let n: Vec<u64> = line
            .split_whitespace()
            .map(|kv| {
                kv.rsplit('=')
                    .next()
                    .and_then(|v| v.parse().ok())
                    .expect("count")
            })
            .collect();
        [n[0], n[1], n[2]]
    }
}

impl Drop for Tap {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

#[test]
fn a_tap_changes_nothing_in_lockstep_whether_it_reads_or_not() {
    let Some(py) = python() else { return };
    let args = example2("5", "3", &[]);
    let want = reference(&args);
    for how in ["--hold", "--read"] {
        let a = extended(&args, &["--mode", "lockstep"]);
        let spec = Spec::new("tap-ls", &a);
        let tap = Tap::start(py, &spec.domain, "lockstep", how);
        spec.run_ok();
        assert_same_trace(&spec.trace(), &want, &format!("lockstep with a tap {how}"));
        let seen = tap.stop();
        if how == "--read" {
            assert!(seen.iter().all(|c| *c > 0), "the tap saw {seen:?}");
        } else {
            assert_eq!(seen, [0, 0, 0]);
        }
    }
}

#[test]
fn a_real_time_run_with_a_tap_equals_its_replay() {
    let Some(py) = python() else { return };
    let base = example2("6", "2", &[]);
    let a = extended(&base, &["--grace", "5"]);
    let spec = Spec::new("tap-rt", &a);
    let tap = Tap::start(py, &spec.domain, "realtime", "--read");
    spec.run_ok();
    let got = spec.trace();
    assert_eq!(rows(&got), 2000);
    let seen = tap.stop();
    assert!(seen.iter().all(|c| *c > 0), "the tap saw {seen:?}");
    assert_same_trace(
        &replay(&base, &spec.out),
        &got,
        "in-process replay of a run with a tap",
    );
}
