//! The contract between the three processes and every front end.
//!
//! - [`scenario`]: the TOML scenario format and its validation.
//! - [`trace`]: `trace.csv` / `summary.json`, written the same way by every recorder.
//! - [`rt`]: monotonic clock, deadline pacer, latency histograms, real-time hygiene.
//! - [`alloc_count`]: a counting global allocator (zero allocations in the loops).
//! - [`ipc`], [`services`], [`wire`]: the IPC contract; [`stage`]: the loop of
//!   the two middle processes (controller, actuator).

pub mod alloc_count;
pub mod rt;
pub mod scenario;
pub mod trace;

pub use scenario::{Overrides, Scenario, ScenarioError, MAX_ORDER};
pub use trace::{Divergence, Recorder, StepRecord, Summary, TraceStats, TraceWriter};

// IPC contract (issue 3): wire types, service names, the shared IPC layer.
pub mod ipc;
pub mod services;
pub mod stage;
pub mod wire;
