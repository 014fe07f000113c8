//! The record of a run: what the plant (or `cosim sim`) leaves in the run
//! folder, and the events it is made of.
//!
//! Data path: the world step reports, in order, the samples that reach the
//! plant during step k ([`Sink::control`], [`Sink::actuator`]), what it
//! learns about samples that never will ([`Sink::missing`]), then commits
//! the step ([`Sink::step`]). Two sinks consume these events:
//!
//! - [`Recorder`] ([`log`]): a memory-mapped binary log in the run folder,
//!   crash-safe (a SIGKILL loses at most the row being written), rendered
//!   at the end into `trace.csv` ([`trace`]) and `timing.csv` ([`timing`]),
//!   with `summary.json` ([`summary`]);
//! - [`RowAssembler`] ([`rows`]): whole rows in memory, for the Monte
//!   Carlo statistics and the tests.
//!
//! A sample's fields belong to its own row j whenever it arrives; they are
//! kept if it arrived before the end of the last committed step.

pub mod divergence;
mod error;
pub mod float;
pub mod folder;
pub mod hist;
pub mod log;
pub mod rows;
pub mod summary;
pub mod timing;
pub mod trace;

/// A fresh folder `shared-types-TAG-…` under the system's temporary
/// folder, removed on drop (also when a test fails): the record's unit
/// tests' scratch folder.
#[cfg(test)]
pub(crate) fn scratch(tag: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("shared-types-{tag}-"))
        .tempdir()
        .expect("scratch")
}

pub use divergence::{Brief, Divergence, Signal};
pub use error::RecordError;
pub use log::{LogMeta, Recorder};
pub use rows::RowAssembler;
pub use summary::{RunMode, Summary, TraceStats};
pub use trace::{ActuatorRecord, ControlRecord, StepRecord};

impl LogMeta {
    /// The record's header facts for a run of scenario `s` making `steps`
    /// steps in `mode`; real time adds its rate scale and wall period.
    pub fn of(
        s: &crate::Valid,
        steps: u64,
        mode: RunMode,
        rate_scale: f64,
        period_ns: u64,
    ) -> Self {
        let realtime = mode == RunMode::Realtime;
        LogMeta {
            n: s.order(),
            steps,
            dt: s.sim.dt,
            dt_ns: s.dt_ns(),
            seed: s.sim.seed,
            fingerprint: s.fingerprint(),
            scenario: s.name.clone(),
            mode,
            rate_scale: if realtime { rate_scale } else { 1.0 },
            period_ns: if realtime { period_ns } else { 0 },
        }
    }
}

/// What the plant learned about a sample that will never arrive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Missing {
    /// ControlSample j will never reach the plant (lost, or skipped).
    Control,
    /// ActuatorSample j will never reach the plant (lost, or skipped).
    Actuator,
    /// The controller never stepped on sample j (so neither did the
    /// actuator): replays skip it too.
    CtrlSkipped,
    /// The actuator never stepped on ControlSample j: replays skip it too.
    ActSkipped,
    /// The plant could not tell whether the peers stepped on sample j.
    Unknown,
}

/// Receives the record of a run, event by event (see the module doc).
/// Arrival times are ns of simulated time since tick 0; an arrival in
/// [k·dt, (k+1)·dt) belongs to step k.
pub trait Sink {
    /// ControlSample j reached the plant at `arrival_ns`.
    fn control(&mut self, j: u64, arrival_ns: u64, c: &ControlRecord);
    /// ActuatorSample j reached the plant at `arrival_ns`; `latency_ns` is
    /// the wall time from x_j published to its receipt (0 outside real time).
    fn actuator(&mut self, j: u64, arrival_ns: u64, a: &ActuatorRecord, latency_ns: u64);
    /// Sample j will never arrive, or was skipped.
    fn missing(&mut self, j: u64, what: Missing);
    /// Step k is complete: σ_k, x_k and the ΔW_k that stepped it.
    fn step(&mut self, k: u64, sigma: u32, x: &[f64], dw: f64);
    /// The first failure of the sink (a record that cannot grow), after
    /// which the run must stop; an in-memory sink never fails.
    #[inline]
    fn error(&self) -> Option<&RecordError> {
        None
    }
}
