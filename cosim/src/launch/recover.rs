//! `cosim recover`: render the crash-safe record of a run whose writer
//! died (or finished) into `trace.csv`, `timing.csv` and a `summary.json`
//! saying how far it got. The supervisor calls it when the plant died.
//! Data path: `DIR/record.bin` → [`shared_types::record::log::render`] →
//! the CSV files + a [`Summary`] built from what the record holds.

use shared_types::latency::Actuation;
use shared_types::record::summary::EndedBy;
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
    // The scenario is not in the record: what the record holds is used.
    let mut s = Summary {
        scenario: info.meta.scenario.clone(),
        scenario_fingerprint: format!("{:016x}", info.meta.fingerprint),
        seed: info.meta.seed,
        mode: info.meta.mode,
        steps: 0,
        diverged: false,
        diverged_at: None,
        diverged_signal: None,
        z1_rms: None,
        z1_max_abs: None,
        max_abs_u: 0.0,
        max_abs_v: 0.0,
        wall_s: 0.0,
        actuator_cap_hits: 0,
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
        timing: r.timing.summary(
            r.committed,
            // Real time acts on arrival; a lockstep run's rule is not in
            // the record: the one rule's default.
            Actuation::Arrival,
            if info.meta.mode == RunMode::Realtime {
                "measured"
            } else {
                "unknown"
            },
        ),
        process: None,
        lockstep: None,
        realtime: None,
    };
    r.stats.fill(&mut s, None);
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
