//! What the record's integration tests share: a scratch folder removed on
//! drop (tempfile's), a run's worth of record events, and reading the process's memory.

#![allow(dead_code)]

use shared_types::record::{ActuatorRecord, ControlRecord, LogMeta, RunMode, Sink};
use shared_types::scenario::MAX_ORDER;
pub use tempfile::TempDir;

/// Plant order of the test records.
pub const N: usize = 2;
/// dt [ns].
pub const DT_NS: u64 = 1_000_000;

/// A fresh folder under the system's temporary folder, removed on drop
/// (also when a test fails).
pub fn scratch(tag: &str) -> TempDir {
    let prefix = format!("shared-types-{tag}-");
    tempfile::Builder::new()
        .prefix(&prefix)
        .tempdir()
        .expect("scratch")
}

/// The log of a test run of `steps` steps.
pub fn meta(steps: u64) -> LogMeta {
    LogMeta {
        n: N,
        steps,
        dt: 1e-3,
        dt_ns: DT_NS,
        seed: 1,
        fingerprint: 0xf00d,
        scenario: "record-test".into(),
        mode: RunMode::Realtime,
        rate_scale: 1.0,
        period_ns: DT_NS,
    }
}

/// The events of step k, as the world reports them: ControlSample and
/// ActuatorSample k on time, then the step.
pub fn step(sink: &mut impl Sink, k: u64) {
    let f = k as f64;
    let at = k * DT_NS;
    let mut c = ControlRecord {
        yd: (f * 1e-3).sin(),
        z: [0.0; MAX_ORDER],
        theta: [0.0; MAX_ORDER],
        iota: f * 1e-4,
        vbar: 1.0 / (f + 1.0),
        v: -f * 1e-2,
    };
    c.z[..N].copy_from_slice(&[f * 1e-6, -f * 1e-5]);
    c.theta[..N].copy_from_slice(&[0.5 + f * 1e-7, 0.25]);
    sink.control(k, at + 1_000, &c);
    let a = ActuatorRecord {
        varsigma: f.sqrt(),
        u: (f * 1e-3).cos(),
    };
    sink.actuator(k, at + 30_000, &a, 29_000 + k % 1000);
    sink.step(
        k,
        (k / 1000 % 2) as u32,
        &[f * 1e-3, -f * 1e-3],
        1e-3 * (f * 0.1).sin(),
    );
}

/// A field of `/proc/self/status` [kB] (0 if absent).
pub fn status_kb(field: &str) -> u64 {
    let s = std::fs::read_to_string("/proc/self/status").expect("/proc/self/status");
    s.lines()
        .find_map(|l| l.strip_prefix(field)?.strip_prefix(':'))
        .and_then(|v| v.split_whitespace().next()?.parse().ok())
        .unwrap_or(0)
}
