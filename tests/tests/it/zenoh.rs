//! The zenoh transport (`--transport zenoh`): a real-time run whose
//! controller is SIGKILLed is named by its survivors; and, where root and
//! `ip netns` are there, the controller in a network namespace of its own,
//! joined to the plant's by a veth pair this test makes, gives the
//! in-process bytes in lockstep. (Lockstep over zenoh on loopback equals
//! in-process in lockstep.rs; a real-time run over zenoh with forced misses
//! equals its replay in realtime.rs.) All traffic stays on loopback or
//! inside the namespaces made here.

use cosim_tests::{
    assert_same_trace, bins, cosim_bin, example2, reference, replay, run_ok, trace, unique_domain,
    wait_for_steps, Scratch, Spec,
};
use shared_types::services::Role;
use std::process::{Command, Stdio};
use std::time::Duration;

#[test]
fn a_killed_controller_over_zenoh_is_named_by_the_survivors() {
    let spec = Spec::new(
        "zn-kill",
        &example2(
            "6",
            "100000",
            &[
                "--mode",
                "realtime",
                "--transport",
                "zenoh",
                "--timeout",
                "2",
                "--grace",
                "0.5",
            ],
        ),
    );
    let r = spec.start();
    wait_for_steps(&r, 1500, Duration::from_secs(60));
    r.signal(Role::Ctrl, libc::SIGKILL);
    let o = r.wait();
    let fault = o.fault.clone().unwrap_or_default();
    assert!(
        fault.contains("ctrl-proc was killed by signal 9 (SIGKILL) at step"),
        "{fault}"
    );
    assert_eq!(o.exit, 128 + 9, "{o:?}");
    for p in o.procs.iter().filter(|p| p.role != Role::Ctrl) {
        assert!(
            p.code.is_some_and(|c| c != 0 && c != 130),
            "{} noticed by itself: {p:?}",
            p.role
        );
    }
    let s = spec.summary();
    assert!(s.steps >= 1500, "{s:?}");
}

/// Two network namespaces joined by a veth pair, removed on drop.
struct Netns {
    names: [String; 2],
}

impl Netns {
    fn ip(args: &[&str]) -> Result<(), String> {
        run_ok(Command::new("ip").args(args))
    }

    /// [`Netns::make`], or None where this machine has no network
    /// namespaces for the test (it says why, and the test is skipped).
    fn or_skip(net: u8) -> Option<Netns> {
        Netns::make(net)
            .map_err(|why| eprintln!("skipped: no network namespaces here ({why})"))
            .ok()
    }

    /// `A` (10.231.X.1) and `B` (10.231.X.2), or why not.
    fn make(net: u8) -> Result<Netns, String> {
        // SAFETY: geteuid has no preconditions.
        if unsafe { libc::geteuid() } != 0 {
            return Err("not root".into());
        }
        let id = std::process::id() % 100_000;
        let names = [format!("cza{net}{id}"), format!("czb{net}{id}")];
        let ns = Netns {
            names: names.clone(),
        };
        let [a, b] = [names[0].as_str(), names[1].as_str()];
        Netns::ip(&["netns", "add", a])?;
        Netns::ip(&["netns", "add", b])?;
        Netns::ip(&[
            "link", "add", a, "netns", a, "type", "veth", "peer", "name", b, "netns", b,
        ])?;
        let (ia, ib) = (format!("10.231.{net}.1/24"), format!("10.231.{net}.2/24"));
        for (n, addr) in [(a, &ia), (b, &ib)] {
            Netns::ip(&["-n", n, "addr", "add", addr, "dev", n])?;
            Netns::ip(&["-n", n, "link", "set", n, "up"])?;
            Netns::ip(&["-n", n, "link", "set", "lo", "up"])?;
        }
        Ok(ns)
    }
}

impl Netns {
    /// `tc` in namespace `n`.
    fn tc(n: &str, args: &[&str]) -> Result<(), String> {
        let mut a = vec!["-n", n];
        a.extend_from_slice(args);
        run_ok(Command::new("tc").args(&a))
    }
}

impl Drop for Netns {
    fn drop(&mut self) {
        for n in &self.names {
            let _ = Netns::ip(&["netns", "del", n]);
        }
    }
}

/// One run as the README's "Hardware in the loop" gives it, a network
/// namespace for each host: `cosim launch --remote ctrl` in `ns`'s first
/// namespace (the router on 10.231.NET.1:7447), the controller by hand in
/// the second, joined only by the veth pair. `extra` goes to both. The
/// run folder is `out`.
fn remote_run(ns: &Netns, net: u8, extra: &[&str], out: &std::path::Path) {
    let out_s = out.display().to_string();
    let domain = unique_domain("zn-netns");
    let mut run: Vec<&str> = vec!["--scenario", "example2", "--timeout", "20"];
    run.extend_from_slice(extra);
    let (a, b) = (ns.names[0].as_str(), ns.names[1].as_str());
    let launch = Command::new("ip")
        .args(["netns", "exec", a])
        .arg(cosim_bin())
        .arg("launch")
        .args(&run)
        .args(["--domain", &domain])
        .args(["--zenoh-listen", "tcp/0.0.0.0:7447", "--remote", "ctrl"])
        .args(["--no-status", "--out", &out_s])
        .arg("--bin-dir")
        .arg(bins().plant.parent().expect("a folder"))
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("ip netns exec cosim launch");
    // What the launch prints for the other host, with SIM_HOST filled in.
    let mut flags = Spec::at(
        run.iter().map(|s| s.to_string()).collect(),
        out.to_path_buf(),
        domain.clone(),
    )
    .launch_spec();
    flags.common.zenoh_listen = vec!["tcp/0.0.0.0:7447".into()];
    let wiring = flags.zenoh_wiring().expect("wiring");
    let line = flags
        .remote_command(Role::Ctrl, &wiring)
        .replace("SIM_HOST", &format!("10.231.{net}.1"));
    let argv = shell_words::split(&line).expect("one command line");
    assert_eq!(argv[0], "ctrl-proc");
    let ctrl = Command::new("ip")
        .args(["netns", "exec", b])
        .arg(&bins().ctrl)
        .args(&argv[1..])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("ip netns exec ctrl-proc");
    for (name, c) in [("cosim launch", launch), ("ctrl-proc", ctrl)] {
        let o = c.wait_with_output().expect("wait");
        assert!(
            o.status.success(),
            "{name}: {:?}: {}",
            o.status,
            String::from_utf8_lossy(&o.stderr)
        );
    }
}

/// Lockstep, the controller across the veth pair: the in-process bytes.
#[test]
fn a_remote_controller_in_another_network_namespace_gives_the_in_process_bytes() {
    let Some(ns) = Netns::or_skip(7) else {
        return;
    };
    let dir = Scratch::new("zn-netns");
    let out = dir.join("run");
    let run = [
        "--seed",
        "5",
        "--duration",
        "2",
        "--mode",
        "lockstep",
        "--transport",
        "zenoh",
    ];
    remote_run(&ns, 7, &run, &out);
    assert_same_trace(
        &trace(&out),
        &reference(&example2("5", "2", &[])),
        "lockstep, the controller across a veth pair",
    );
    drop(ns);
}

/// Real time, the controller across the veth pair, without and then with
/// `tc netem delay 200us 50us` on the simulation host's side: the loop
/// latency's median moves up, to at least 150 µs (the figures are printed;
/// how far it moves beyond the delay is the benchmark's to say), and each
/// run equals its replay byte for byte.
#[test]
fn netem_delay_on_the_veth_moves_the_loop_latency_and_the_run_still_replays() {
    let Some(ns) = Netns::or_skip(8) else {
        return;
    };
    let dir = Scratch::new("zn-netem");
    let run = [
        "--seed",
        "2",
        "--duration",
        "3",
        "--mode",
        "realtime",
        "--transport",
        "zenoh",
        "--grace",
        "5",
    ];
    let p50 = |out: &std::path::Path| {
        let s = cosim_tests::summary(out);
        s.realtime
            .expect("real-time stats")
            .latency
            .loop_latency_ns
            .p50
    };
    let replays = |out: &std::path::Path| {
        assert_same_trace(
            &replay(&example2("2", "3", &[]), out),
            &trace(out),
            &format!("replay of {}", out.display()),
        );
    };
    let plain = dir.join("plain");
    remote_run(&ns, 8, &run, &plain);
    replays(&plain);
    let delay = [
        "qdisc",
        "add",
        "dev",
        &ns.names[0],
        "root",
        "netem",
        "delay",
        "200us",
        "50us",
    ];
    if let Err(why) = Netns::tc(&ns.names[0], &delay) {
        eprintln!("skipped the delayed run (the plain one ran and replays): {why}");
        return;
    }
    let delayed = dir.join("delayed");
    remote_run(&ns, 8, &run, &delayed);
    replays(&delayed);
    let (a, b) = (p50(&plain), p50(&delayed));
    eprintln!(
        "loop latency p50: {} µs plain, {} µs with netem 200us±50us",
        a / 1000,
        b / 1000
    );
    // Every packet out of the simulation host waits 200 ± 50 µs, x_k's
    // among them: the loop's median cannot be under 150 µs, nor under the
    // plain run's.
    assert!(b >= 150_000 && b > a, "p50 {a} ns → {b} ns");
    drop(ns);
}
