//! The contract between the three processes and every front end, and (with
//! the `runtime` feature) the runtime that makes them processes.
//!
//! The ring ([`wire`] has its diagram): plant-proc publishes x_k,
//! ctrl-proc answers v_k, hysteresis-proc answers u_k.
//!
//! The contract: [`scenario`] (the TOML format and the one validator),
//! [`wire`] (the samples) and [`services`] (their names and roles),
//! [`latency`] (latency-model specs), [`record`] (what a run leaves:
//! the crash-safe log, `trace.csv`, `timing.csv`, `summary.json`, `.hgrm`)
//! and [`math`] (the operators of plant expressions, over the `libm` crate).
//! The models depend on the contract only; `runtime` adds transports,
//! waiting, the process skeleton and the middle processes' loop.

pub mod latency;
pub mod math;
mod names;
pub mod record;
pub mod ring;
pub mod scenario;
pub mod services;
pub mod text;
pub mod wire;

#[cfg(feature = "runtime")]
pub mod runtime;

pub use record::{Divergence, Recorder, StepRecord, Summary, TraceStats};
pub use scenario::{Overrides, Scenario, ScenarioError, Valid, MAX_ORDER};
