//! The three processes in lockstep under the supervisor: byte for byte the
//! in-process run over iceoryx2 and over Unix sockets, in concurrent
//! domains; divergence named by signal and step (on v and on x); and the
//! supervisor's exit codes through `cosim launch`.

use cosim_tests::{
    assert_ok, assert_same_trace, cosim_bin, example2, extended, reference, rows, sim_replay,
    summary, trace, Scratch, Spec,
};
use shared_types::record::divergence::Signal;
use shared_types::record::summary::EndedBy;
use std::process::Command;

/// A scenario that diverges on x1 (v stays 0: γ = 0 and ι(0) = 0, so the
/// open-loop plant dx1 = x1 dt grows past the limit of 100).
const DIVERGE_X: &str = r#"
name = "diverge-x"
[sim]
dt = 1e-3
duration = 10.0
noise_scale = 0.0
divergence_limit = 100.0
[plant]
x0 = [1.0]
[[plant.modes]]
f = ["x1 + u"]
[switching]
kind = "periodic"
period = 5.0
[actuator]
mu1 = 1.0
mu2 = 1.0
beta = 1.0
chi = 0.5
[controller]
k = [1.0]
a = [1.0]
lambda = [0.0]
gamma_i = [0.0]
gamma = 0.0
theta0 = [0.0]
[reference]
terms = []
"#;

fn lockstep(tag: &str, args: &[&str]) -> Spec {
    let a = extended(args, &["--mode", "lockstep"]);
    Spec::new(tag, &a)
}

#[test]
fn three_processes_equal_the_in_process_run_over_iceoryx2_unix_sockets_and_zenoh() {
    for (args, transport) in [
        (&example2("1", "6", &[])[..], "iceoryx2"),
        (
            &["--scenario", "example1", "--seed", "2", "--duration", "0.6"][..],
            "iceoryx2",
        ),
        (&example2("3", "3", &[])[..], "uds"),
        (&example2("4", "3", &[])[..], "zenoh"),
    ] {
        let a = extended(args, &["--transport", transport]);
        let spec = lockstep("ls-eq", &a);
        spec.run_ok();
        let got = spec.trace();
        assert_same_trace(
            &got,
            &reference(args),
            &format!("{args:?} over {transport}"),
        );
        let s = spec.summary();
        assert_eq!(s.steps as usize, rows(&got));
        assert_eq!(
            s.process.as_ref().map(|p| p.transport.as_str()),
            Some(transport)
        );
    }
}

#[test]
fn concurrent_runs_in_different_domains_both_match() {
    let a = lockstep("ls-a", &example2("3", "4", &[]));
    let b = lockstep("ls-b", &example2("4", "4", &[]));
    assert_ne!(a.domain, b.domain);
    let (ra, rb) = (a.start(), b.start());
    let (oa, ob) = (ra.wait(), rb.wait());
    assert_ok(&oa);
    assert_ok(&ob);
    assert_same_trace(
        &a.trace(),
        &reference(&a.args[..6].iter().map(String::as_str).collect::<Vec<_>>()),
        "a",
    );
    assert_same_trace(
        &b.trace(),
        &reference(&b.args[..6].iter().map(String::as_str).collect::<Vec<_>>()),
        "b",
    );
}

#[test]
fn a_divergence_on_v_is_named_with_its_step() {
    let args = ["--scenario", "diverge", "--seed", "1", "--duration", "10"];
    let spec = lockstep("ls-div-v", &args);
    let o = spec.run();
    assert_eq!(o.exit, 3, "{:?}", o.fault);
    assert_same_trace(&spec.trace(), &reference(&args), "diverge");
    let s = spec.summary();
    assert_eq!(s.ended_by, EndedBy::Diverged);
    assert_eq!(s.diverged_signal, Some(Signal::V));
    assert_eq!(s.steps, 24, "v leaves its bound at step 24");
}

#[test]
fn a_divergence_on_x_is_named_with_its_step() {
    let dir = Scratch::new("div-x");
    let path = dir.join("diverge-x.toml");
    std::fs::write(&path, DIVERGE_X).expect("write scenario");
    let p = path.display().to_string();
    let args = ["--scenario", p.as_str()];
    let spec = lockstep("ls-div-x", &args);
    let o = spec.run();
    assert_eq!(o.exit, 3, "{:?}", o.fault);
    let want = reference(&args);
    assert_same_trace(&spec.trace(), &want, "diverge-x");
    let s = spec.summary();
    assert_eq!(s.diverged_signal, Some(Signal::X(0)));
    // x1 = 1.001^k passes 100 at k = 4608.
    assert_eq!(s.steps, 4608);
    // Its replay has the record's 4608 rows, then finds x1 past its bound
    // at step 4608 again, with its value (not taken from the record).
    let (code, err) = sim_replay(&spec.out, &dir.join("replay"));
    assert_eq!(code, Some(3), "{err}");
    assert!(
        err.contains("diverged at t = 4.608 s (step 4608): x1 = 100.0"),
        "{err}"
    );
    assert_same_trace(&trace(&dir.join("replay")), &want, "diverge-x replay");
}

/// `cosim launch ARGS` (a fresh domain), its exit code and stderr.
fn cosim_launch(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(cosim_bin())
        .arg("launch")
        .args(args)
        .arg("--no-status")
        .output()
        .expect("runs cosim launch");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

#[test]
fn the_supervisor_exit_codes() {
    let dir = Scratch::new("launch-codes");
    let o = dir.join("ok").display().to_string();
    let (code, err) = cosim_launch(&[
        "--mode",
        "lockstep",
        "--duration",
        "1",
        "--out",
        &o,
        "--plot",
    ]);
    assert_eq!(code, Some(0), "{err}");
    assert!(summary(&dir.join("ok")).steps == 1000);
    for fig in ["y_yd.svg", "z1.png", "hysteresis.svg"] {
        assert!(dir.join("ok").join(fig).is_file(), "--plot draws {fig}");
    }
    let d = dir.join("div").display().to_string();
    let (code, err) = cosim_launch(&["--mode", "lockstep", "--scenario", "diverge", "--out", &d]);
    assert_eq!(code, Some(3), "{err}");
    assert!(err.contains("diverged"), "{err}");
    // Bad input: one line, exit 1; a flag that does not parse: clap's 2.
    let (code, err) = cosim_launch(&["--scenario", "no-such", "--out", &o]);
    assert_eq!(code, Some(1), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    let (code, err) = cosim_launch(&["--wait", "bogus"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(!err.contains("panicked"));
}

#[test]
fn each_launch_gets_a_domain_of_its_own() {
    // Two launches at once without --domain: they never see each other.
    let dir = Scratch::new("launch-domains");
    let run = |name: &str| {
        let out = dir.join(name).display().to_string();
        std::thread::spawn(move || {
            cosim_launch(&[
                "--mode",
                "lockstep",
                "--duration",
                "2",
                "--seed",
                "5",
                "--out",
                &out,
            ])
        })
    };
    let (a, b) = (run("a"), run("b"));
    let (ca, ea) = a.join().expect("a");
    let (cb, eb) = b.join().expect("b");
    assert_eq!((ca, cb), (Some(0), Some(0)), "{ea}\n{eb}");
    assert_eq!(
        std::fs::read(dir.join("a/trace.csv")).expect("a"),
        std::fs::read(dir.join("b/trace.csv")).expect("b")
    );
}
