//! The record's promises where they matter: a writer SIGKILLed between
//! the words of one slot leaves exactly the committed rows, byte-equal to
//! a rendering of the same events by a writer that was not killed; pages
//! dropped from the process keep their words; a record without a planned
//! length takes only the disk it uses.

use super::writer::tear;
use super::{render, LogMeta, Recorder};
use crate::record::scratch;
use crate::record::summary::RunMode;
use crate::record::trace::{ActuatorRecord, ControlRecord};
use crate::record::{Missing, Sink};
use crate::scenario::MAX_ORDER;
use rand::{RngExt, SeedableRng};
use std::path::Path;
use std::sync::atomic::{AtomicI32, Ordering};
use tempfile::TempDir;

const N: usize = 2;
const DT_NS: u64 = 1_000_000;

/// One record event, as the world step reports it.
#[derive(Debug, Clone)]
enum Ev {
    Control(u64, u64, Box<ControlRecord>),
    Actuator(u64, u64, ActuatorRecord, u64),
    Missing(u64, Missing),
    Step(u64, u32, [f64; N], f64),
}

fn meta(steps: u64) -> LogMeta {
    LogMeta {
        n: N,
        steps,
        dt: 1e-3,
        dt_ns: DT_NS,
        seed: 7,
        fingerprint: 0x5eed,
        scenario: "crash".into(),
        mode: RunMode::Lockstep,
        rate_scale: 1.0,
        period_ns: 0,
    }
}

/// The events of `steps` steps: most samples arrive in their own step,
/// some one or two steps late, a few never (some of them skipped).
fn events(steps: u64, seed: u64) -> Vec<Ev> {
    let mut rng = rand_pcg::Lcg128Xsl64::seed_from_u64(seed);
    let value = |rng: &mut rand_pcg::Lcg128Xsl64| {
        (rng.random::<f64>() - 0.5) * 10f64.powi(rng.random_range(-4..4))
    };
    // (step of arrival, arrival [ns], event)
    let mut pending: Vec<(u64, u64, Ev)> = Vec::new();
    let mut out = Vec::new();
    for k in 0..steps {
        for part in 0..2 {
            let late = match rng.random_range(0..100) {
                0..85 => Some(0),
                85..95 => Some(rng.random_range(1..3)),
                _ => None,
            };
            let Some(late) = late else {
                let (gone, skip) = if part == 0 {
                    (Missing::Control, Missing::CtrlSkipped)
                } else {
                    (Missing::Actuator, Missing::ActSkipped)
                };
                out.push(Ev::Missing(k, gone));
                if rng.random_bool(0.5) {
                    pending.push(((k + 1).min(steps - 1), 0, Ev::Missing(k, skip)));
                }
                continue;
            };
            let at = k + late;
            let arrival = at * DT_NS + rng.random_range(0..DT_NS);
            let ev = if part == 0 {
                let mut c = ControlRecord {
                    yd: value(&mut rng),
                    z: [0.0; MAX_ORDER],
                    theta: [0.0; MAX_ORDER],
                    iota: value(&mut rng),
                    vbar: value(&mut rng),
                    v: value(&mut rng),
                };
                for i in 0..N {
                    c.z[i] = value(&mut rng);
                    c.theta[i] = value(&mut rng);
                }
                Ev::Control(k, arrival, Box::new(c))
            } else {
                let a = ActuatorRecord {
                    varsigma: value(&mut rng),
                    u: value(&mut rng),
                };
                Ev::Actuator(k, arrival, a, rng.random_range(1_000..90_000))
            };
            pending.push((at, arrival, ev));
        }
        if rng.random_range(0..1000) == 0 {
            out.push(Ev::Missing(k.saturating_sub(1), Missing::Unknown));
        }
        let mut now: Vec<(u64, u64, Ev)> = Vec::new();
        pending.retain(|p| {
            if p.0 == k {
                now.push(p.clone());
                false
            } else {
                true
            }
        });
        now.sort_by_key(|p| p.1);
        out.extend(now.into_iter().map(|p| p.2));
        let x = [value(&mut rng), value(&mut rng)];
        out.push(Ev::Step(k, rng.random_range(0..3), x, value(&mut rng)));
    }
    out
}

fn feed(sink: &mut impl Sink, evs: &[Ev]) {
    for e in evs {
        match e {
            Ev::Control(j, at, c) => sink.control(*j, *at, c),
            Ev::Actuator(j, at, a, l) => sink.actuator(*j, *at, a, *l),
            Ev::Missing(j, m) => sink.missing(*j, *m),
            Ev::Step(k, s, x, dw) => sink.step(*k, *s, x, *dw),
        }
    }
}

/// `trace.csv` and `timing.csv` of `dir`.
fn csvs(dir: &Path) -> (Vec<u8>, Vec<u8>) {
    let read = |f: &str| std::fs::read(dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
    (read("trace.csv"), read("timing.csv"))
}

/// Render `evs` with a writer that finishes normally.
fn reference(tag: &str, steps: u64, evs: &[Ev]) -> (TempDir, (Vec<u8>, Vec<u8>)) {
    let dir = scratch(&format!("log-{tag}"));
    let mut rec = Recorder::create(dir.path(), &meta(steps)).expect("reference record");
    feed(&mut rec, evs);
    rec.finish().expect("reference render");
    let c = csvs(dir.path());
    (dir, c)
}

/// `dir` renders exactly as `evs` does with a writer that finishes
/// normally (`what`: how `dir`'s record was written).
fn assert_renders_as_reference(dir: &Path, steps: u64, evs: &[Ev], what: &str) {
    let (_r, want) = reference("reference", steps, evs);
    assert!(
        csvs(dir) == want,
        "{what}: the rendering differs from the reference"
    );
}

/// The write end of the pipe a torn child reports on.
static TORN: AtomicI32 = AtomicI32::new(-1);

/// The tear: tell the parent, then wait for its SIGKILL.
fn stop_here() {
    let fd = TORN.load(Ordering::Relaxed);
    // SAFETY: a write of one byte we own to our pipe, then pause.
    unsafe {
        libc::write(fd, b"t".as_ptr().cast(), 1);
        loop {
            libc::pause();
        }
    }
}

/// Where to stop: right after word `word` of slot `slot` is written by
/// event `evs[index]`.
struct Tear {
    index: usize,
    slot: u64,
    word: usize,
}

/// Feed `evs[..=tear.index]` to a writer in a forked child, SIGKILL it
/// between the words of the slot that event writes, and return the
/// record's folder.
fn killed_between_words(tag: &str, steps: u64, evs: &[Ev], tear: &Tear) -> TempDir {
    let dir = scratch(&format!("log-{tag}"));
    let mut fds = [0; 2];
    // SAFETY: pipe fills the two descriptors we own.
    assert_eq!(unsafe { libc::pipe(fds.as_mut_ptr()) }, 0, "pipe");
    // SAFETY: the child only runs the writer and ends with _exit (it never
    // returns into the test harness); see below.
    let pid = unsafe { libc::fork() };
    assert!(pid >= 0, "fork");
    if pid == 0 {
        let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            TORN.store(fds[1], Ordering::Relaxed);
            let Ok(mut rec) = Recorder::create(dir.path(), &meta(steps)) else {
                return;
            };
            feed(&mut rec, &evs[..tear.index]);
            // Most pages leave the process before the tear: their words
            // must still be in the file after the SIGKILL.
            rec.mapping()
                .release_upto(rec.committed().saturating_sub(100));
            tear::arm(rec.slot_ptr(tear.slot), tear.word, stop_here);
            feed(&mut rec, &evs[tear.index..=tear.index]);
        }));
        // Reached only if the tear never came.
        // SAFETY: ends the child at once, without unwinding into the parent's
        // test harness or running its destructors.
        unsafe { libc::_exit(if run.is_ok() { 3 } else { 4 }) }
    }
    // SAFETY: our descriptors; the read end is polled, then read.
    unsafe {
        libc::close(fds[1]);
        let mut p = libc::pollfd {
            fd: fds[0],
            events: libc::POLLIN,
            revents: 0,
        };
        let ready = libc::poll(&mut p, 1, 120_000);
        let mut b = 0u8;
        let got = ready == 1 && libc::read(fds[0], (&mut b as *mut u8).cast(), 1) == 1;
        libc::close(fds[0]);
        libc::kill(pid, libc::SIGKILL);
        let mut status = 0;
        assert_eq!(libc::waitpid(pid, &mut status, 0), pid, "waitpid");
        assert!(got, "the writer stopped before the tear (status {status})");
        assert!(
            libc::WIFSIGNALED(status) && libc::WTERMSIG(status) == libc::SIGKILL,
            "killed by SIGKILL (status {status})"
        );
    }
    dir
}

/// Steps committed by `evs`.
fn steps_in(evs: &[Ev]) -> u64 {
    evs.iter().filter(|e| matches!(e, Ev::Step(..))).count() as u64
}

/// A writer killed after word `word` of the slot written by event `pick`
/// (its index in the events and its slot) leaves a record that renders
/// exactly the committed rows, byte-equal to a reference fed only them.
fn assert_torn_run_renders_its_committed_rows(
    tag: &str,
    word: impl Fn(super::layout::Slot) -> usize,
    pick: impl Fn(&[Ev]) -> (usize, u64),
) {
    const STEPS: u64 = 40_000;
    let evs = events(STEPS, 11);
    let (index, slot) = pick(&evs);
    let tear = Tear {
        index,
        slot,
        word: word(super::layout::Slot::new(N)),
    };
    let crashed = killed_between_words(&format!("{tag}-killed"), STEPS, &evs, &tear);
    let committed = steps_in(&evs[..tear.index]);
    let (info, r) = render(crashed.path()).expect("recover renders the killed record");
    assert!(!info.finished && !r.finished, "the writer did not finish");
    assert_eq!(info.committed, committed, "committed rows");
    let (trace, timing) = csvs(crashed.path());
    let (_reference, (ref_trace, ref_timing)) =
        reference(&format!("{tag}-reference"), STEPS, &evs[..tear.index]);
    for (what, got, want) in [
        ("trace.csv", &trace, &ref_trace),
        ("timing.csv", &timing, &ref_timing),
    ] {
        assert!(got == want, "{tag}: {what} differs from the reference");
        assert_eq!(got.last(), Some(&b'\n'), "{what}: no torn row");
        let rows = got.iter().filter(|b| **b == b'\n').count() as u64;
        assert_eq!(rows, committed + 1, "{what}: header and the committed rows");
    }
}

#[test]
fn a_writer_killed_between_the_words_of_a_step_keeps_exactly_the_committed_rows() {
    // σ and x_0 of step 30,000 written; x_1, ΔW and the counter not.
    assert_torn_run_renders_its_committed_rows(
        "step",
        |s| s.x(0),
        |evs| {
            let index = evs
                .iter()
                .position(|e| matches!(e, Ev::Step(k, ..) if *k == 30_000))
                .expect("step 30,000");
            (index, 30_000)
        },
    );
}

#[test]
fn a_writer_killed_between_the_words_of_a_control_sample_keeps_exactly_the_committed_rows() {
    // y_d and z_0 of ControlSample j written; the rest and its presence not.
    assert_torn_run_renders_its_committed_rows(
        "control",
        |s| s.z(0),
        |evs| {
            evs.iter()
                .enumerate()
                .find_map(|(i, e)| match e {
                    Ev::Control(j, at, _) if *j >= 30_000 && at / DT_NS == *j => Some((i, *j)),
                    _ => None,
                })
                .expect("a control sample on time")
        },
    );
}

#[test]
fn a_writer_killed_between_the_words_of_a_late_sample_keeps_exactly_the_committed_rows() {
    // ς of a late ActuatorSample j (its row already committed) written;
    // u, the latency and its presence not.
    assert_torn_run_renders_its_committed_rows(
        "late",
        |s| s.varsigma(),
        |evs| {
            evs.iter()
                .enumerate()
                .find_map(|(i, e)| match e {
                    Ev::Actuator(j, at, ..) if *j >= 30_000 && at / DT_NS > *j => Some((i, *j)),
                    _ => None,
                })
                .expect("a late actuator sample")
        },
    );
}

#[test]
fn dropped_pages_keep_their_words() {
    const STEPS: u64 = 100_000;
    let evs = events(STEPS, 3);
    let dir = scratch("log-dropped");
    let mut rec = Recorder::create(dir.path(), &meta(STEPS)).expect("record");
    // Every page behind the writer leaves the process after each step.
    for (i, e) in evs.iter().enumerate() {
        feed(&mut rec, std::slice::from_ref(e));
        if matches!(e, Ev::Step(k, ..) if k % 5_000 == 0) || i == evs.len() - 1 {
            rec.mapping().release_upto(rec.committed());
        }
    }
    rec.finish().expect("render");
    assert_renders_as_reference(dir.path(), STEPS, &evs, "pages dropped");
}

#[test]
fn a_record_without_a_planned_length_takes_only_the_disk_it_uses() {
    const STEPS: u64 = 50_000;
    let evs = events(STEPS, 5);
    let dir = scratch("log-until-stopped");
    let mut rec = Recorder::create(dir.path(), &meta(LogMeta::UNTIL_STOPPED)).expect("record");
    feed(&mut rec, &evs);
    let len = std::fs::metadata(dir.path().join(super::LOG_FILE))
        .expect("record.bin")
        .len();
    let slot = (super::layout::slot_words(N) * 8) as u64;
    assert!(
        len >= 4096 + STEPS * slot && len <= 4096 + STEPS * slot + (16 << 20),
        "record.bin is {len} bytes for {STEPS} slots of {slot}"
    );
    let r = rec.finish().expect("render");
    assert_eq!(r.committed, STEPS);
    assert_renders_as_reference(dir.path(), STEPS, &evs, "no planned length");
}

#[test]
fn a_file_is_not_a_run_folder() {
    let dir = scratch("log-afile");
    let file = dir.path().join("afile");
    std::fs::write(&file, b"x").expect("write");
    for out in [file.clone(), file.join("run")] {
        let e = Recorder::create(&out, &meta(10)).expect_err("refused");
        let want = if out == file {
            format!("cannot use {} as a run folder: it is a file", out.display())
        } else {
            format!(
                "cannot use {} as a run folder: {} is a file",
                out.display(),
                file.display()
            )
        };
        assert_eq!(e.to_string(), want);
    }
}
