//! The checks of one trial of the fault campaign (the list is in the
//! campaign's module doc): exit code, the one line, time to detection, how
//! each process ended, the record, and the prefix of the reference or of
//! the replay. Each failed check is one [`Failure`]; nothing panics.

use super::{
    detection_bound, CampaignConfig, Check, Failure, Fault, Replay, TrialResult, REFERENCE_MARGIN,
    RUN_S,
};
use crate::{check_prefix, example2, reference_in, rows};
use cosim::launch::LaunchOutcome;
use shared_types::record::summary::EndedBy;
use shared_types::record::timing::{self, Skipped};
use shared_types::record::Summary;
use shared_types::runtime::Mode;
use shared_types::services::Role;
use std::path::Path;
use std::time::Duration;

/// Check the outcome `o` of trial `r.trial` (signal sent `sig_at` after the start).
pub(crate) fn check(
    r: &mut TrialResult,
    o: &LaunchOutcome,
    sig_at: Duration,
    cfg: &CampaignConfig,
) {
    let t = r.trial;
    let mut fails: Vec<Failure> = Vec::new();
    let mut fail = |check, detail: String| fails.push(Failure { check, detail });
    let victim = t.victim.process_name();
    r.exit = Some(o.exit);
    r.fault_line = o.fault.clone();

    if o.exit != t.fault.exit_code() {
        fail(
            Check::Exit,
            format!("exit {} (expected {})", o.exit, t.fault.exit_code()),
        );
    }

    // How each process ended.
    let mut last_survivor = Duration::ZERO;
    for p in &o.procs {
        let me = p.role.process_name();
        if p.role == t.victim {
            let ok = match t.fault {
                Fault::Kill => p.signal == Some(libc::SIGKILL),
                Fault::Term => p.code == Some(130),
                Fault::Stop => p.code.is_some_and(|c| c != 0),
            };
            if !ok {
                fail(
                    Check::Ends,
                    format!(
                        "the victim {me} ended with code {:?}, signal {:?}",
                        p.code, p.signal
                    ),
                );
            }
            continue;
        }
        let ok = match t.fault {
            Fault::Term => p.code == Some(130),
            _ => p.code.is_some_and(|c| c != 0 && c != 130),
        };
        if !ok {
            fail(
                Check::Ends,
                format!(
                    "{me} ended with code {:?}, signal {:?}: {}",
                    p.code,
                    p.signal,
                    p.stderr.last().map_or("", String::as_str)
                ),
            );
        }
        last_survivor = last_survivor.max(p.after);
    }
    r.detection = last_survivor.checked_sub(sig_at);
    let (lo, hi) = detection_bound(&t, cfg);
    match r.detection {
        Some(d) if d >= lo && d <= hi => {}
        Some(d) => fail(
            Check::Detection,
            format!(
                "detected in {} ms (bound {}..{} ms)",
                d.as_millis(),
                lo.as_millis(),
                hi.as_millis()
            ),
        ),
        None => fail(
            Check::Detection,
            "a survivor ended before the signal".into(),
        ),
    }

    // The record.
    let trace = std::fs::read(o.out.join("trace.csv"));
    let summary = Summary::read(&o.out);
    let (trace, summary) = match (trace, summary) {
        (Ok(t), Ok(s)) => (t, s),
        (t, s) => {
            fail(
                Check::Record,
                format!(
                    "trace.csv: {}; summary.json: {}",
                    t.err().map_or("ok".to_string(), |e| e.to_string()),
                    s.err().map_or("ok".to_string(), |e| e.to_string())
                ),
            );
            r.failures = fails;
            return;
        }
    };
    r.rows = rows(&trace);
    if trace.last() != Some(&b'\n') {
        fail(Check::Record, "trace.csv ends with a torn row".into());
    }
    if summary.steps as usize != r.rows {
        fail(
            Check::Record,
            format!("{} rows but {} committed steps", r.rows, summary.steps),
        );
    }
    if (r.rows as u64) < r.committed_at {
        fail(
            Check::Record,
            format!(
                "{} rows, fewer than the {} committed at the signal",
                r.rows, r.committed_at
            ),
        );
    }
    let ended = match (t.fault, t.victim) {
        (Fault::Kill, Role::Plant) => EndedBy::Killed,
        (Fault::Term, _) => EndedBy::Interrupted,
        _ => EndedBy::Error,
    };
    if summary.ended_by != ended {
        fail(
            Check::Record,
            format!(
                "the summary says {:?} (expected {ended:?})",
                summary.ended_by
            ),
        );
    }

    // The one line.
    match &o.fault {
        None => fail(Check::Message, "no line naming the fault".into()),
        Some(line) => {
            let lead = match t.fault {
                Fault::Kill => Some(format!(
                    "{victim} was killed by signal 9 (SIGKILL) at step "
                )),
                Fault::Term => Some(format!(
                    "{victim} was interrupted by signal 15 (SIGTERM) at step "
                )),
                Fault::Stop => None,
            };
            let kept = format!(
                "trace kept up to step {} in {}",
                r.rows
                    .checked_sub(1)
                    .map_or("none".to_string(), |k| cosim::launch::thousands(k as u64)),
                o.out.display()
            );
            if line.contains('\n')
                || !lead
                    .as_ref()
                    .map_or(line.contains(victim), |l| line.starts_with(l))
                || !line.ends_with(&kept)
            {
                fail(
                    Check::Message,
                    format!("`{line}` (expected it to name {victim} and end with `{kept}`)"),
                );
            }
        }
    }

    // Against the reference (lockstep) or the replay (real time).
    let scratch = r.dir.join("reference");
    let seed = t.seed.to_string();
    if t.mode == Mode::Lockstep {
        let n = r.rows as u64 + REFERENCE_MARGIN;
        let d = format!("{}.{:03}", n / 1000, n % 1000);
        let args = example2(&seed, &d, &[]);
        match reference_in(&args, &scratch) {
            Ok(full) => {
                if let Err(e) = check_prefix(&trace, &full) {
                    fail(Check::Reference, e);
                }
            }
            Err(e) => fail(Check::Reference, e),
        }
    } else {
        r.replay = replayable(&o.out);
        if r.replay == Replay::Compared {
            let replay = format!("replay:{}", o.out.display());
            let args = example2(
                &seed,
                RUN_S,
                &["--latency", &replay, "--actuation", "arrival"],
            );
            match reference_in(&args, &scratch) {
                Ok(full) => {
                    if let Err(e) = check_prefix(&trace, &full) {
                        fail(Check::Replay, e);
                    }
                }
                Err(e) => fail(Check::Replay, e),
            }
        }
    }
    r.failures.extend(fails);
}

/// Whether the real-time run in `dir` can be replayed exactly.
fn replayable(dir: &Path) -> Replay {
    match timing::read(&dir.join("timing.csv")) {
        Ok(rows) => match rows
            .iter()
            .filter(|r| r.skipped == Some(Skipped::Unknown))
            .count()
        {
            0 => Replay::Compared,
            n => Replay::NotReplayable(format!("{n} samples of unknown fate")),
        },
        // The record check names a missing or broken timing.csv.
        Err(e) => Replay::NotReplayable(e),
    }
}
