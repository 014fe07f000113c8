//! Why a run's record could not be created, grown, read or rendered, or
//! its folder used: one error type for everything under `record`, each
//! variant one line naming the file or folder and the reason.

/// Why the record could not be created, grown, read or rendered.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RecordError {
    /// Creating or growing the log failed.
    #[error("cannot {what} the record {path}: {reason}")]
    Log {
        /// "create", "grow", "map".
        what: &'static str,
        /// The file.
        path: String,
        /// The OS error.
        reason: String,
    },
    /// A log file that is not one, or of another version or machine.
    #[error("{path} is not a record of this version: {reason}")]
    Format {
        /// The file.
        path: String,
        /// What is wrong.
        reason: String,
    },
    /// The run folder cannot be used: it is a file, or cannot be read or
    /// cleared.
    #[error("cannot use {dir} as a run folder: {reason}")]
    Folder {
        /// The folder.
        dir: String,
        /// Why not.
        reason: String,
    },
    /// The run folder is the folder of the run being replayed.
    #[error("{dir} is the run being replayed; give the replay a folder of its own (--out)")]
    ReplaysItself {
        /// The folder.
        dir: String,
    },
    /// Writing the CSV files failed; the log is kept.
    #[error("cannot write {path}: {reason} (the binary log {log} is kept; `cosim recover` renders it again)")]
    Render {
        /// The file being written.
        path: String,
        /// The OS error.
        reason: String,
        /// The kept log.
        log: String,
    },
}
