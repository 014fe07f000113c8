//! The supervisor's errors, typed, each with its cause. A user reads one
//! line: the error and its causes joined by `: ` (as `{:#}` of an
//! `anyhow::Error` prints them, and as [`From<LaunchError> for String`]
//! writes them), e.g. `cannot start target/release/plant-proc: No such file
//! or directory (os error 2)`.

use shared_types::record::RecordError;
use shared_types::ScenarioError;
use std::path::PathBuf;

/// Everything that stops `cosim launch` or `cosim recover` before or
/// outside the run itself (a run's own end is a [`super::LaunchOutcome`]).
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    /// The running executable cannot be found.
    #[error("cannot find myself")]
    CurrentExe(#[source] std::io::Error),
    /// The running executable has no parent folder.
    #[error("the executable has no folder")]
    NoFolder,
    /// One of the three executables is not built.
    #[error("missing {} (build the three: cargo build --release -p plant-proc -p ctrl-proc -p hysteresis-proc)", .0.display())]
    MissingExecutable(PathBuf),
    /// The processes' flags do not parse.
    #[error("bad flags {args:?}: {reason}")]
    Flags {
        /// The flags given.
        args: Vec<String>,
        /// clap's first line.
        reason: String,
    },
    /// `--prio P:C:A` has a value that is not a priority.
    #[error("--prio `{spec}`: `{part}` is not a SCHED_FIFO priority in 1..=99")]
    Priority {
        /// The flag's value.
        spec: String,
        /// The offending part.
        part: String,
    },
    /// `--prio` is not three values.
    #[error("--prio `{0}`: expected P:C:A, e.g. 81:80:80")]
    PriorityShape(String),
    /// `--pin` is not three lists.
    #[error("--pin `{0}`: expected P:C:A, e.g. 0:1:1")]
    PinShape(String),
    /// `--pin` has a value that is not a CPU number.
    #[error("--pin `{spec}`: `{part}` is not a CPU number")]
    PinCpu {
        /// The flag's value.
        spec: String,
        /// The offending part.
        part: String,
    },
    /// The scenario does not load.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A process cannot be started.
    #[error("cannot start {}", path.display())]
    Spawn {
        /// Its executable.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A `--ctrl-cmd`/`--act-cmd` line does not split into a command.
    #[error("{flag} `{line}`: {reason}")]
    ForeignCmd {
        /// The flag.
        flag: &'static str,
        /// Its value.
        line: String,
        /// Why it does not split.
        reason: String,
    },
    /// The record cannot be read or rendered.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// `--remote` without what it needs.
    #[error("--remote {}: {reason}", .role.process_name())]
    Remote {
        /// The remote role.
        role: shared_types::services::Role,
        /// What is missing.
        reason: String,
    },
    /// No loopback port for the zenoh router of the run.
    #[error("cannot find a free loopback port for zenoh")]
    ZenohPort(#[source] std::io::Error),
    /// The recovered summary cannot be written.
    #[error("cannot write {}", path.display())]
    WriteSummary {
        /// `DIR/summary.json`.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
}

impl From<LaunchError> for String {
    /// The one line: the error and its causes joined by `: `.
    fn from(e: LaunchError) -> String {
        format!("{:#}", anyhow::Error::new(e))
    }
}
