//! A disk that fills while the record grows: the writer stops with one
//! line naming the record, the reason and the step; every committed row
//! is kept, and both ends of a run render them on the same disk: the
//! writer's own `finish`, and `render` (what `cosim recover` does) after a
//! writer that stopped and died. The disk is a small tmpfs mounted for the
//! test (skipped, saying why, where mounting is not permitted).

use crate::common::{scratch, step, TempDir};
use shared_types::record::log::{render, LOG_FILE};
use shared_types::record::{LogMeta, Recorder};
use std::path::{Path, PathBuf};
use std::process::Command;

/// A tmpfs of `size` mounted on a scratch folder; unmounted and removed
/// on drop (also when a test fails).
struct Tmpfs {
    dir: PathBuf,
}

impl Tmpfs {
    fn mount(tag: &str, size: &str) -> Result<Tmpfs, String> {
        let dir = std::env::temp_dir().join(format!("shared-types-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let out = Command::new("mount")
            .args(["-t", "tmpfs", "-o"])
            .arg(format!("size={size}"))
            .args(["tmpfs"])
            .arg(&dir)
            .output();
        match out {
            Ok(o) if o.status.success() => Ok(Tmpfs { dir }),
            Ok(o) => {
                let _ = std::fs::remove_dir(&dir);
                Err(String::from_utf8_lossy(&o.stderr).trim().to_string())
            }
            Err(e) => {
                let _ = std::fs::remove_dir(&dir);
                Err(format!("cannot run mount: {e}"))
            }
        }
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.dir).status();
        let _ = std::fs::remove_dir(&self.dir);
    }
}

/// Record into `dir` until the disk stops it; returns the recorder, its
/// one-line error and the steps committed.
fn record_until_full(dir: &Path) -> (Recorder, String, u64) {
    let mut rec =
        Recorder::create(dir, &crate::common::meta(LogMeta::UNTIL_STOPPED)).expect("record");
    for k in 0..50_000_000 {
        step(&mut rec, k);
        if let Some(e) = rec.error() {
            let e = e.to_string();
            let committed = rec.committed();
            return (rec, e, committed);
        }
    }
    panic!("a 32 MiB disk held 50,000,000 steps");
}

/// The error names the record, the disk and the step, in one line.
fn assert_one_line_naming(e: &str, dir: &Path, committed: u64) {
    assert_eq!(e.lines().count(), 1, "{e}");
    let log = dir.join(LOG_FILE);
    assert!(
        e.starts_with(&format!("cannot grow the record {}: ", log.display())),
        "{e}"
    );
    assert!(
        e.contains("the disk has") || e.contains("No space left"),
        "{e}"
    );
    assert!(e.ends_with(&format!("(at step {committed})")), "{e}");
}

/// `trace.csv` and `timing.csv` of the same events, rendered on a roomy
/// disk by a writer that was not stopped.
fn reference(steps: u64) -> (TempDir, Vec<u8>, Vec<u8>) {
    let dir = scratch("record-full-reference");
    let mut rec = Recorder::create(dir.path(), &crate::common::meta(steps)).expect("reference");
    for k in 0..steps {
        step(&mut rec, k);
    }
    rec.finish().expect("reference render");
    let (t, m) = csvs(dir.path());
    (dir, t, m)
}

fn csvs(dir: &Path) -> (Vec<u8>, Vec<u8>) {
    let read = |f: &str| std::fs::read(dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
    (read("trace.csv"), read("timing.csv"))
}

#[test]
fn a_full_disk_stops_the_record_in_one_line_and_keeps_every_committed_row() {
    let disk = match Tmpfs::mount("record-full", "32m") {
        Ok(d) => d,
        Err(why) => {
            println!("skipped: cannot mount a tmpfs here ({why})");
            return;
        }
    };

    // The writer stops, then renders on the same full disk.
    let run = disk.dir.join("finished");
    let (rec, e, committed) = record_until_full(&run);
    assert_one_line_naming(&e, &run, committed);
    assert!(committed > 10_000, "{committed} steps on 32 MiB");
    let r = rec
        .finish()
        .expect("the stopped record renders on its own disk");
    assert_eq!(r.committed, committed);
    let (_ref_dir, ref_trace, ref_timing) = reference(committed);
    let (trace, timing) = csvs(&run);
    assert!(trace == ref_trace, "trace.csv keeps every committed row");
    assert!(timing == ref_timing, "timing.csv keeps every committed row");
    std::fs::remove_dir_all(&run).expect("clear");

    // The writer stops and dies (no finish): the record is rendered by
    // what `cosim recover` calls, on the same disk.
    let run = disk.dir.join("died");
    let (rec, e, committed) = record_until_full(&run);
    assert_one_line_naming(&e, &run, committed);
    drop(rec);
    let (info, r) = render(&run).expect("recover renders the stopped record");
    assert!(!info.finished);
    assert_eq!((info.committed, r.committed), (committed, committed));
    let (_ref_dir, ref_trace, ref_timing) = reference(committed);
    let (trace, timing) = csvs(&run);
    assert!(trace == ref_trace, "recovered trace.csv");
    assert!(timing == ref_timing, "recovered timing.csv");
    println!("a 32 MiB disk held {committed} steps, rendered on it: {e}");
}
