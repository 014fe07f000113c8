//! The benchmark's errors, typed, each with its cause. One configuration
//! that fails is reported in one line (the error and its causes joined by
//! `: `) and the others run on; a failure to write the results stops it.

use crate::launch::LaunchError;
use std::path::PathBuf;

/// What stops one configuration of the benchmark, or the benchmark.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// The supervisor could not start or parse a configuration.
    #[error(transparent)]
    Launch(#[from] LaunchError),
    /// A run left no readable `summary.json` (its one line).
    #[error("{0}")]
    Summary(String),
    /// A folder cannot be created.
    #[error("{}", path.display())]
    CreateDir {
        /// The folder.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A file cannot be read.
    #[error("cannot read {}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A file is not the JSON it should be.
    #[error("{}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// serde_json's error.
        #[source]
        source: serde_json::Error,
    },
    /// A result cannot be written.
    #[error("cannot write {}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A result cannot be serialised.
    #[error("cannot serialise {what}")]
    Serialise {
        /// Which result.
        what: &'static str,
        /// serde_json's error.
        #[source]
        source: serde_json::Error,
    },
    /// cyclictest is not installed.
    #[error("cyclictest is absent ({cause}); install rt-tests")]
    CyclictestAbsent {
        /// Why it could not be started.
        cause: std::io::Error,
    },
    /// cyclictest exited unsuccessfully.
    #[error("cyclictest failed: {0}")]
    CyclictestFailed(String),
    /// cyclictest printed no sample of some thread.
    #[error("cyclictest printed no samples")]
    CyclictestEmpty,
    /// cyclictest's output does not add up.
    #[error("cyclictest's output: {0}")]
    CyclictestOutput(String),
    /// `timer-floor` could not be started.
    #[error("cannot run timer-floor")]
    TimerFloorSpawn(#[source] std::io::Error),
    /// `timer-floor` exited unsuccessfully.
    #[error("timer-floor exited {0}")]
    TimerFloorExit(std::process::ExitStatus),
}

impl BenchError {
    /// The one line: the error and its causes joined by `: `.
    pub(crate) fn line(self) -> String {
        format!("{:#}", anyhow::Error::new(self))
    }
}
