//! `cosim top`, the live tap, against a running real-time run: started
//! before the run it waits for it, then prints its figures once a period;
//! Ctrl-C makes it leave with exit 0 while the run goes on; a second tap
//! joins the same run midway and ends by itself when the run does; and
//! the run, watched all along, still equals its replay byte for byte. No
//! assertion depends on how fast the machine is (progress, not time).

use cosim_tests::{assert_ok, assert_same_trace, cosim_bin, replay, Spec};
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{channel, Receiver};
use std::time::Duration;

/// A `cosim top` process and its stdout lines.
struct Top {
    child: Child,
    lines: Receiver<String>,
}

impl Top {
    fn start(domain: &str) -> Top {
        let mut child = Command::new(cosim_bin())
            .args(["top", "--domain", domain, "--every", "0.2"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("runs cosim top");
        let out = child.stdout.take().expect("stdout");
        let (tx, lines) = channel();
        std::thread::spawn(move || {
            for l in BufReader::new(out).lines().map_while(Result::ok) {
                if tx.send(l).is_err() {
                    break;
                }
            }
        });
        Top { child, lines }
    }

    /// The lines up to and including the first that `until` accepts.
    fn read_until(&self, until: impl Fn(&str) -> bool, what: &str) -> Vec<String> {
        let mut seen = Vec::new();
        loop {
            match self.lines.recv_timeout(Duration::from_secs(60)) {
                Ok(l) => {
                    let done = until(&l);
                    seen.push(l);
                    if done {
                        return seen;
                    }
                }
                Err(e) => panic!("cosim top: no {what} ({e}); it printed {seen:?}"),
            }
        }
    }

    fn exit_code(mut self) -> Option<i32> {
        for _ in 0..2000 {
            if let Some(st) = self.child.try_wait().expect("try_wait") {
                return st.code();
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let _ = self.child.kill();
        panic!("cosim top did not end within 10 s");
    }
}

impl Drop for Top {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn is_figures(l: &str) -> bool {
    l.starts_with("t ")
}

/// The watched run is linear-pd's: stable for any latency below 0.35 s, so
/// the deadline misses of a loaded machine (the other tests of this binary
/// run beside it) cannot make it diverge before the second tap joins.
#[test]
fn the_tap_watches_leaves_rejoins_and_changes_nothing() {
    let args = [
        "--scenario",
        "linear-pd",
        "--seed",
        "17",
        "--duration",
        "6",
        "--grace",
        "5",
    ];
    let spec = Spec::new("top", &args);
    // Before the run: it waits for one.
    let first = Top::start(&spec.domain);
    let run = spec.start();
    let seen = first.read_until(is_figures, "line of figures");
    assert!(
        seen.iter()
            .any(|l| l.starts_with("cosim top: watching domain") && l.ends_with("(real time)")),
        "{seen:?}"
    );
    let line = seen.last().expect("a line");
    for part in ["steps/s", "RTF", "loop p50", "σ ", "x [", "u "] {
        assert!(line.contains(part), "{part}: {line}");
    }
    assert!(
        !line.contains("misses -"),
        "real time counts misses: {line}"
    );
    // Ctrl-C: it leaves, exit 0; the run goes on.
    // SAFETY: kill(2) on our own child, not yet reaped.
    unsafe {
        libc::kill(first.child.id() as i32, libc::SIGINT);
    }
    assert_eq!(first.exit_code(), Some(0), "cosim top on Ctrl-C");
    // A second tap joins midway and ends with the run.
    let second = Top::start(&spec.domain);
    second.read_until(is_figures, "line of figures after rejoining");
    let o = run.wait();
    assert_ok(&o);
    let tail = second.read_until(|l| l.ends_with("ended"), "end of the run");
    assert!(
        tail.last().is_some_and(|l| l.contains(&spec.domain)),
        "{tail:?}"
    );
    assert_eq!(
        second.exit_code(),
        Some(0),
        "cosim top at the end of the run"
    );
    // The watched run equals its replay.
    assert_same_trace(
        &replay(&args, &spec.out),
        &spec.trace(),
        "the replay of the watched run",
    );
}

#[test]
fn top_without_a_run_or_with_a_bad_domain_says_so_in_one_line() {
    let o = Command::new(cosim_bin())
        .args(["top", "--domain", "no/such"])
        .output()
        .expect("runs cosim top");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("--domain"), "{err}");
}
