//! The protocol of the three roles, over the in-memory transport (threads
//! of this test process, the same node loops as the processes): lockstep
//! equals the in-process run byte for byte (and today's bytes, pinned by
//! hash), whatever the wait strategy and whatever the latency model;
//! zero latency on arrival is ideal actuation; a real-time run with misses
//! and skips (forced by stalling the controller) equals its replay,
//! in-process and over the ring.

use cosim_tests::{
    assert_same_trace, example2, extended, lockstep_replay, mem_run, mem_run_stalled, reference,
    rows, summary, Stall,
};
use shared_types::record::summary::EndedBy;

/// FNV-1a over the bytes of a file: a stable fingerprint of today's traces.
fn fnv(b: &[u8]) -> u64 {
    b.iter().fold(0xcbf2_9ce4_8422_2325, |h, x| {
        (h ^ u64::from(*x)).wrapping_mul(0x0100_0000_01b3)
    })
}

#[test]
fn lockstep_over_memory_equals_the_in_process_run_and_todays_bytes() {
    // (flags, hash of the trace these flags give: pinned, so any change
    // of bytes is a deliberate edit here. The restructuring kept the bytes
    // of the RK4 Bouc–Wen step, 0xa8dc_f13e_ae29_382d for the first case;
    // the exact Bouc–Wen increments changed them in the last digits, and
    // the libm crate's functions in place of the C library's changed them
    // again: 0x6c3a_98af_fc5a_3599 before it. These are the bytes on
    // x86_64 and on aarch64 alike.)
    let cases: [(&[&str], Option<u64>); 5] = [
        (&example2("1", "5", &[]), Some(0x4099_b10b_137a_9182)),
        (
            &["--scenario", "example1", "--seed", "2", "--duration", "0.3"],
            Some(0x0205_7555_681e_17f2),
        ),
        (
            &example2("3", "2", &["--switching", "random:0.05"]),
            Some(0xc924_aed0_6fce_aa6d),
        ),
        (&example2("2", "6", &[]), None),
        (
            &["--scenario", "example1", "--seed", "1", "--duration", "0.6"],
            None,
        ),
    ];
    for (args, golden) in cases {
        let want = reference(args);
        if let Some(h) = golden {
            assert_eq!(fnv(&want), h, "{args:?}: the in-process bytes changed");
        }
        let a = extended(args, &["--mode", "lockstep"]);
        let r = mem_run("mem-eq", &a);
        assert!(
            r.ctrl.1.is_ok() && r.act.1.is_ok(),
            "{:?} {:?}",
            r.ctrl,
            r.act
        );
        assert_same_trace(&r.trace(), &want, &format!("{args:?}"));
        let s = summary(&r.out);
        assert_eq!(s.ended_by, EndedBy::Completed);
        assert_eq!(s.steps as usize, rows(&want));
        assert_eq!(
            s.process.as_ref().map(|p| p.transport.as_str()),
            Some("memory")
        );
    }
}

#[test]
fn every_wait_strategy_gives_the_same_trace_and_says_so() {
    let base = example2("1", "1.5", &[]);
    let want = reference(&base);
    for wait in ["yield", "spin:50,yield", "block", "spin:10,yield:10,block"] {
        let a = extended(&base, &["--mode", "lockstep", "--wait", wait]);
        let r = mem_run("mem-wait", &a);
        assert_same_trace(&r.trace(), &want, wait);
        let s = summary(&r.out);
        let used = s.process.map(|p| p.wait).unwrap_or_default();
        assert_eq!(
            used.parse::<shared_types::runtime::wait::WaitStrategy>(),
            wait.parse(),
            "{wait}: {used}"
        );
    }
}

#[test]
fn a_latency_within_the_step_changes_nothing_under_ideal_actuation() {
    let base = example2("1", "2", &[]);
    let a = extended(&base, &["--latency", "const:700us", "--actuation", "ideal"]);
    assert_same_trace(&reference(&a), &reference(&base), "700 us < dt, ideal");
    let a = extended(
        &base,
        &["--latency", "const:700us", "--actuation", "arrival"],
    );
    assert!(
        reference(&a) != reference(&base),
        "on arrival it acts later"
    );
}

#[test]
fn zero_latency_on_arrival_is_ideal_actuation() {
    let base = example2("1", "5", &[]);
    let ideal = reference(&base);
    assert_eq!(fnv(&ideal), 0x4099_b10b_137a_9182);
    let a = extended(&base, &["--latency", "const:0us", "--actuation", "arrival"]);
    assert_same_trace(&reference(&a), &ideal, "const:0us arrival");
    let a = extended(&base, &["--latency", "none", "--actuation", "ideal"]);
    assert_same_trace(&reference(&a), &ideal, "none ideal");
}

#[test]
fn a_latency_model_gives_the_same_bytes_in_process_and_over_the_ring() {
    for (lat, act) in [
        ("const:2500us", "arrival"),
        ("const:1500us", "ideal"),
        ("uniform:100us:3ms,loss:0.2", "arrival"),
        ("const:300us,loss:0.5", "ideal"),
    ] {
        let args = example2("4", "2", &["--latency", lat, "--actuation", act]);
        let want = reference(&args);
        let ideal = reference(&args[..6]);
        assert!(want != ideal, "{lat}: the latency acts on the physics");
        let a = extended(&args, &["--mode", "lockstep"]);
        let r = mem_run("mem-lat", &a);
        assert_same_trace(&r.trace(), &want, lat);
        let s = summary(&r.out);
        assert_eq!(s.timing.latency, lat);
        if lat.contains("loss") {
            assert!(s.timing.never_arrived > 0, "{lat}: {:?}", s.timing);
        }
        if lat.starts_with("const:2500us") {
            // Every sample lands 2.5 steps late: every step misses.
            assert_eq!(s.timing.deadline_misses, s.steps);
        }
    }
}

#[test]
fn a_realtime_run_with_misses_equals_its_replay() {
    // The controller stalls on sample 300 while the plant ticks 30 more
    // steps (2 kHz of wall time): those steps miss, its late sample arrives
    // after them and the samples it lost meanwhile are skipped.
    let base = example2("6", "1", &[]);
    let a = extended(
        &base,
        &["--mode", "realtime", "--rate-scale", "2", "--grace", "5"],
    );
    let stall = Stall { at: 300, steps: 30 };
    let rt = mem_run_stalled("mem-rt", &a, Some(stall));
    let s = summary(&rt.out);
    assert!(
        s.timing.deadline_misses >= stall.steps,
        "the stall forces {} misses: {:?}",
        stall.steps,
        s.timing
    );
    assert!(
        s.timing.late_samples > 0 && s.timing.never_arrived > 0,
        "{:?}",
        s.timing
    );
    assert_eq!(s.timing.unknown_fate, 0, "{:?}", s.timing);
    let got = rt.trace();
    let dir = rt.out.display().to_string();
    let replay = format!("replay:{dir}");
    // In-process replay.
    let a = extended(&base, &["--latency", &replay]);
    assert_same_trace(&reference(&a), &got, "in-process replay");
    // Lockstep replay over the ring.
    let a = extended(&base, &lockstep_replay(&replay));
    let ls = mem_run("mem-replay", &a);
    assert_same_trace(&ls.trace(), &got, "lockstep replay");
}
