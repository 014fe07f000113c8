//! The record's resident memory does not grow with the run: the writer
//! keeps only a window of `record.bin` mapped, and the renderer drops the
//! rows it has written. Measured in this process (a test binary of its
//! own, so no other test allocates beside it), with the pages locked as
//! they fault in, as the plant's real-time hygiene does.

mod common;

use common::{scratch, status_kb, step};
use shared_types::record::Recorder;

/// The most of `record.bin` that may be resident [kB]: the window the
/// grower keeps (4 MiB behind the writer, up to three 1 MiB chunks
/// ahead), with room to spare.
const RECORD_KB: u64 = 16 << 10;

/// Resident kB of the mappings of a `record.bin` (from `/proc/self/smaps`).
fn record_kb() -> u64 {
    let smaps = std::fs::read_to_string("/proc/self/smaps").expect("/proc/self/smaps");
    shared_types::record::log::resident_kb(&smaps)
}

/// What is resident now [kB].
#[derive(Debug, Clone, Copy)]
struct Resident {
    anon: u64,
    file: u64,
    record: u64,
}

/// What is resident once the grower has caught up with the writer (it
/// drops the pages behind it in rounds of 10 ms): waited on for up to 2 s.
fn settled() -> Resident {
    for _ in 0..200 {
        if record_kb() <= RECORD_KB {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    Resident {
        anon: status_kb("RssAnon"),
        file: status_kb("RssFile") + status_kb("RssShmem"),
        record: record_kb(),
    }
}

#[test]
fn the_records_resident_memory_does_not_grow_with_the_run() {
    // SAFETY: plain syscall with flag constants (as the plant's hygiene).
    let locked =
        unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE | libc::MCL_ONFAULT) } == 0;
    if !locked {
        eprintln!(
            "mlockall not permitted here ({}): measured without locked pages",
            std::io::Error::last_os_error()
        );
    }
    const SHORT: u64 = 2_000_000;
    const LONG: u64 = 8_000_000;
    let dir = scratch("record-memory");
    let mut rec = Recorder::create(dir.path(), &common::meta(LONG)).expect("record");
    for k in 0..SHORT {
        step(&mut rec, k);
    }
    let short = settled();
    for k in SHORT..LONG {
        step(&mut rec, k);
    }
    let long = settled();
    assert!(rec.error().is_none(), "{:?}", rec.error());
    let slot = (3 * common::N as u64 + 12) * 8;
    println!(
        "record of {SHORT} / {LONG} steps ({} / {} MiB): resident anonymous {} / {} kB, \
         file-backed {} / {} kB, of it record.bin {} / {} kB (pages locked: {locked})",
        (SHORT * slot) >> 20,
        (LONG * slot) >> 20,
        short.anon,
        long.anon,
        short.file,
        long.file,
        short.record,
        long.record
    );
    assert!(
        long.anon <= short.anon + 1024,
        "anonymous memory grew with the run: {} kB → {} kB",
        short.anon,
        long.anon
    );
    for (steps, r) in [(SHORT, short), (LONG, long)] {
        assert!(
            r.record <= RECORD_KB,
            "{} kB of record.bin resident after {steps} steps",
            r.record
        );
    }
    assert!(
        long.file <= short.file + RECORD_KB,
        "file-backed memory grew with the run: {} kB → {} kB",
        short.file,
        long.file
    );
    drop(rec);

    // Rendering a long record: the peak of the whole process stays bounded
    // (the rows are formatted a block at a time, and their pages dropped).
    const RENDERED: u64 = 1_000_000;
    let dir = scratch("record-memory-render");
    let mut rec = Recorder::create(dir.path(), &common::meta(RENDERED)).expect("record");
    for k in 0..RENDERED {
        step(&mut rec, k);
    }
    let r = rec.finish().expect("render");
    assert_eq!(r.committed, RENDERED);
    let trace_mib = std::fs::metadata(dir.path().join("trace.csv"))
        .expect("trace.csv")
        .len()
        >> 20;
    let peak = status_kb("VmHWM");
    println!(
        "peak resident memory of the process after rendering {RENDERED} rows \
         ({trace_mib} MiB of trace.csv): {peak} kB"
    );
    assert!(
        peak <= 96 << 10,
        "peak resident memory {peak} kB (trace.csv {trace_mib} MiB)"
    );
}
