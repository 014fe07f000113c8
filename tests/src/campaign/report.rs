//! What the fault campaign prints and writes: a line per trial, the
//! Markdown table per (mode, signal, victim), and `trials.csv` (one row
//! per trial).

use super::{Fault, Replay, TrialResult};
use shared_types::runtime::Mode;
use shared_types::services::Role;
use std::path::Path;
use std::time::Duration;

impl super::Trial {
    /// Its mode, signal and victim, as the report names them.
    fn names(&self) -> [&'static str; 3] {
        [
            self.mode.name(),
            self.fault.name(),
            self.victim.process_name(),
        ]
    }
}

impl TrialResult {
    /// Each failed check and its detail, `; `-separated (empty if none).
    fn failures_text(&self) -> String {
        let each: Vec<String> = self
            .failures
            .iter()
            .map(|f| format!("{:?}: {}", f.check, f.detail))
            .collect();
        each.join("; ")
    }

    /// One line: the trial and how it went.
    pub fn line(&self) -> String {
        let t = &self.trial;
        let det = self
            .detection
            .map_or("-".to_string(), |d| format!("{} ms", d.as_millis()));
        let verdict = if self.passed() {
            "ok".to_string()
        } else {
            self.failures_text()
        };
        let [mode, fault, victim] = t.names();
        format!(
            "#{:<3} {mode:<8} {fault} {victim:<15} at step {:>5} (seed {:>7}): detected in {det}, exit {}: {verdict}",
            t.index,
            t.step,
            t.seed,
            self.exit.map_or("-".to_string(), |e| e.to_string()),
        )
    }
}

/// Write one row per trial to `path`.
pub fn write_csv(path: &Path, results: &[TrialResult]) -> Result<(), String> {
    let mut s = String::from(
        "trial,mode,signal,victim,seed,step,committed_at,rows,exit,detection_ms,outcome_ms,replay,passed,failures,line\n",
    );
    for r in results {
        let t = &r.trial;
        let ms = |d: Option<Duration>| {
            d.map_or(String::new(), |d| format!("{:.1}", d.as_secs_f64() * 1e3))
        };
        let replay = match &r.replay {
            Replay::NotRealtime => "-".to_string(),
            Replay::Compared => "compared".to_string(),
            Replay::NotReplayable(why) => format!("not replayable: {why}"),
        };
        let failures = r.failures_text();
        let [mode, fault, victim] = t.names();
        s += &format!(
            "{},{mode},{fault},{victim},{},{},{},{},{},{},{},{},{},{},{}\n",
            t.index,
            t.seed,
            t.step,
            r.committed_at,
            r.rows,
            r.exit.map_or(String::new(), |e| e.to_string()),
            ms(r.detection),
            ms(r.outcome_after),
            csv_field(&replay),
            r.passed(),
            csv_field(&failures),
            csv_field(r.fault_line.as_deref().unwrap_or(""))
        );
    }
    std::fs::write(path, s).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The results per (mode, signal, victim) as a Markdown table: trials,
/// passes, median and largest time to detection, replays compared; a
/// total row; then one line per failed trial.
pub fn table(results: &[TrialResult]) -> String {
    let mut keys: Vec<(Mode, Fault, Role)> = results
        .iter()
        .map(|r| (r.trial.mode, r.trial.fault, r.trial.victim))
        .collect();
    keys.sort_by_key(|(m, f, v)| (m.name(), *f, role_order(*v)));
    keys.dedup();
    let mut s = String::from(
        "| mode | signal | victim | trials | passed | detection median | detection max | replays compared |\n\
         |---|---|---|---:|---:|---:|---:|---:|\n",
    );
    let ms = |d: Duration| format!("{} ms", d.as_millis());
    for (m, f, v) in keys {
        let of: Vec<&TrialResult> = results
            .iter()
            .filter(|r| (r.trial.mode, r.trial.fault, r.trial.victim) == (m, f, v))
            .collect();
        let mut det: Vec<Duration> = of.iter().filter_map(|r| r.detection).collect();
        det.sort_unstable();
        let replays = if m == Mode::Realtime {
            format!(
                "{}/{}",
                of.iter().filter(|r| r.replay == Replay::Compared).count(),
                of.len()
            )
        } else {
            "-".to_string()
        };
        s += &format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} |\n",
            m.name(),
            f.name(),
            v.process_name(),
            of.len(),
            of.iter().filter(|r| r.passed()).count(),
            median(&det).map_or("-".to_string(), ms),
            det.last().copied().map_or("-".to_string(), ms),
            replays
        );
    }
    s += &format!(
        "| **all** | | | {} | {} | | | |\n",
        results.len(),
        results.iter().filter(|r| r.passed()).count()
    );
    for r in results.iter().filter(|r| !r.passed()) {
        s += &format!("\nFAILED {} (run folder {})", r.line(), r.dir.display());
    }
    s
}

fn role_order(r: Role) -> usize {
    Role::ALL.iter().position(|x| *x == r).unwrap_or(0)
}

fn median(sorted: &[Duration]) -> Option<Duration> {
    match sorted.len() {
        0 => None,
        n if n % 2 == 1 => Some(sorted[n / 2]),
        n => Some((sorted[n / 2 - 1] + sorted[n / 2]) / 2),
    }
}
