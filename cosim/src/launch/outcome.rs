//! How a launch ended: each process's end ([`ProcEnd`]), the first
//! failure the supervisor saw ([`FirstFailure`]) and the whole
//! [`LaunchOutcome`]. Data path: the supervisor (`supervise.rs`) fills
//! them; `fault.rs` turns them into the verdict, `foreign.rs` names a
//! foreign process in their lines.

use shared_types::record::Summary;
use shared_types::services::Role;
use std::path::PathBuf;
use std::process::ExitStatus;
use std::time::Duration;

/// How one process ended.
#[derive(Debug, Clone)]
pub struct ProcEnd {
    /// Which.
    pub role: Role,
    /// Exit code, if it exited.
    pub code: Option<i32>,
    /// Signal, if one killed it.
    pub signal: Option<i32>,
    /// Its stderr lines.
    pub stderr: Vec<String>,
    /// Its stdout lines.
    pub stdout: Vec<String>,
    /// When it ended, after the start.
    pub after: Duration,
}

/// How the launch ended.
#[derive(Debug, Clone)]
pub struct LaunchOutcome {
    /// The supervisor's exit code.
    pub exit: u8,
    /// The one line naming the fault, if there was one.
    pub fault: Option<String>,
    /// Each process (plant, controller, actuator).
    pub procs: Vec<ProcEnd>,
    /// The run folder.
    pub out: PathBuf,
    /// The run's summary, if one was written (or recovered).
    pub summary: Option<Summary>,
    /// Warnings of the processes, each once.
    pub warnings: Vec<String>,
}

impl LaunchOutcome {
    /// The process of `role`.
    pub fn proc(&self, role: Role) -> &ProcEnd {
        self.procs
            .iter()
            .find(|p| p.role == role)
            .unwrap_or_else(|| panic!("{role} ran on another host (--remote)"))
    }
}

/// The first process that ended unsuccessfully, as the supervisor saw it.
#[derive(Debug, Clone, Copy)]
pub(super) struct FirstFailure {
    /// Which.
    pub(super) role: Role,
    /// How it ended.
    pub(super) status: ExitStatus,
    /// Steps committed by then (the largest count seen before).
    pub(super) committed: u64,
}
