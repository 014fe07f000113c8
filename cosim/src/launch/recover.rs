//! `cosim recover`: render the crash-safe record of a run whose writer
//! died (or finished) into `trace.csv`, `timing.csv` and a `summary.json`
//! saying how far it got. The supervisor calls it when the plant died.
//! Data path: `DIR/record.bin` → [`shared_types::record::log::render`] →
//! the CSV files + a [`Summary`] built from what the record holds.

use shared_types::latency::Actuation;
use shared_types::record::summary::{EndedBy, RunFacts};
use shared_types::record::{RunMode, Summary};
use std::path::Path;

use super::LaunchError;

/// What `cosim recover` produced.
#[derive(Debug, Clone)]
pub struct Recovered {
    /// Steps the record had committed.
    pub committed: u64,
    /// Whether the writer had finished (false: it died).
    pub finished: bool,
    /// The summary written.
    pub summary: Summary,
}

/// Render the record of `dir` (after its writer died): `trace.csv`,
/// `timing.csv` and a `summary.json` saying the run did not finish.
pub fn recover_dir(dir: &Path) -> Result<Recovered, LaunchError> {
    let (info, r) = shared_types::record::log::render(dir)?;
    // The scenario is not in the record: its header names the run.
    let realtime = info.meta.mode == RunMode::Realtime;
    let s = r.summary_of(
        &info.meta.id(),
        None,
        RunFacts {
            mode: info.meta.mode,
            wall_s: 0.0,
            cap_hits: 0,
            ended_by: if info.finished {
                EndedBy::Completed
            } else {
                EndedBy::Killed
            },
            error: (!info.finished).then(|| {
                format!(
                    "the writer died after {} committed steps; recovered from {}",
                    r.committed,
                    dir.join("record.bin").display()
                )
            }),
            // Real time acts on arrival; a lockstep run's rule is not in
            // the record: the one rule's default.
            actuation: Actuation::Arrival,
            latency: if realtime { "measured" } else { "unknown" },
        },
    );
    s.write(dir).map_err(|source| LaunchError::WriteSummary {
        path: dir.join("summary.json"),
        source,
    })?;
    Ok(Recovered {
        committed: r.committed,
        finished: info.finished,
        summary: s,
    })
}

/// [`recover_dir`] with the error as its one line of text.
pub fn recover(dir: &Path) -> Result<Recovered, String> {
    Ok(recover_dir(dir)?)
}
