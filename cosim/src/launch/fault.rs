//! Naming the fault: from how each process ended and what its stderr
//! says, the one line a user reads ("ctrl-proc was killed by signal 9
//! (SIGKILL) at step 182,087 (t = 182.087 s); trace kept up to step
//! 182,086 in DIR"), the supervisor's exit code, and the processes'
//! warnings, each text once. Data path: [`ProcEnd`]s (+ the first failure
//! and the committed steps) → [`verdict`] → (exit code, fault line).

use super::outcome::{FirstFailure, ProcEnd};
use super::thousands;
use shared_types::runtime::exit_code;
use shared_types::services::Role;
use std::os::unix::process::ExitStatusExt;
use std::path::Path;

/// [`exit_code::DIVERGED`] as a process's exit status.
const DIVERGED: i32 = exit_code::DIVERGED as i32;
/// [`exit_code::INTERRUPTED`] as a process's exit status.
const INTERRUPTED: i32 = exit_code::INTERRUPTED as i32;

/// What the verdict needs of the run besides its processes.
#[derive(Debug, Clone, Copy)]
pub(super) struct RunState<'a> {
    /// Steps in the (possibly recovered) summary.
    pub(super) steps: u64,
    /// Whether the supervisor itself was interrupted (Ctrl-C, SIGTERM).
    pub(super) interrupted: bool,
    /// Simulated step [s].
    pub(super) dt: f64,
    /// The run folder.
    pub(super) out: &'a Path,
}

/// The supervisor's exit code and the one line naming the fault (None: no
/// fault to name — a clean end, a divergence, or an interrupt through us).
pub(super) fn verdict(
    first: Option<&FirstFailure>,
    procs: &[ProcEnd],
    run: RunState<'_>,
) -> (u8, Option<String>) {
    let interrupted = run.interrupted;
    // A process stopped by a signal sent to it alone (not through us):
    // a fault to name, with the signal it says it got.
    let alone = if interrupted {
        None
    } else {
        interrupted_alone(procs)
    };
    let (exit, fault) = match first {
        None => (0, None),
        Some(&FirstFailure {
            role: first_role,
            status: st,
            committed: committed_then,
        }) => {
            let steps = run.steps;
            let role = match (st.code(), alone) {
                (Some(INTERRUPTED), Some((who, _))) => who,
                _ => blamed(procs, first_role),
            };
            let p = procs.iter().find(|p| p.role == role);
            let how = match (st.signal(), st.code()) {
                (Some(sig), _) => format!(
                    "{} was killed by signal {sig} ({})",
                    role.process_name(),
                    signal_name(sig)
                ),
                (None, Some(DIVERGED)) => format!("{} reported a divergence", role.process_name()),
                (None, Some(INTERRUPTED)) => match alone {
                    Some((_, sig)) => format!(
                        "{} was interrupted by signal {sig} ({})",
                        role.process_name(),
                        signal_name(sig)
                    ),
                    None => format!("{} was interrupted", role.process_name()),
                },
                (None, Some(c)) => format!(
                    "{} failed (exit {c}): {}",
                    role.process_name(),
                    p.and_then(last_error)
                        .map_or("no message".to_string(), |l| strip_name(l, role))
                ),
                (None, None) => format!("{} ended", role.process_name()),
            };
            let line = if committed_then == 0 && steps == 0 {
                match how.split_once(": ") {
                    Some((who, why)) => format!("{who} before the first step: {why}"),
                    None => format!("{how} before the first step"),
                }
            } else {
                let at = committed_then.max(steps);
                format!(
                    "{how} at step {} (t = {} s); trace kept up to step {} in {}",
                    thousands(at),
                    fmt_t(at as f64 * run.dt),
                    if steps == 0 {
                        "none".to_string()
                    } else {
                        thousands(steps - 1)
                    },
                    run.out.display()
                )
            };
            let code = match (st.signal(), st.code()) {
                _ if interrupted => exit_code::INTERRUPTED,
                (Some(sig), _) => (128 + sig).clamp(0, 255) as u8,
                (None, Some(c)) => c.clamp(0, 255) as u8,
                _ => exit_code::FAILURE,
            };
            // A divergence or an interrupt through us is not a fault to name.
            let quiet = st.signal().is_none()
                && (st.code() == Some(DIVERGED)
                    || (st.code() == Some(INTERRUPTED) && alone.is_none()));
            (code, (!quiet).then_some(line))
        }
    };
    let exit = if interrupted {
        exit_code::INTERRUPTED
    } else {
        exit
    };
    (exit, fault)
}

fn signal_name(sig: i32) -> &'static str {
    match sig {
        libc::SIGKILL => "SIGKILL",
        libc::SIGTERM => "SIGTERM",
        libc::SIGINT => "SIGINT",
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGABRT => "SIGABRT",
        libc::SIGBUS => "SIGBUS",
        libc::SIGSTOP => "SIGSTOP",
        libc::SIGHUP => "SIGHUP",
        libc::SIGPIPE => "SIGPIPE",
        libc::SIGXFSZ => "SIGXFSZ",
        _ => "signal",
    }
}

fn fmt_t(t: f64) -> String {
    let s = format!("{t:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

/// `line` without its process's name in front (`ctrl-proc: `), if it has it.
fn strip_name(line: &str, role: Role) -> String {
    line.strip_prefix(&format!("{}: ", role.process_name()))
        .unwrap_or(line)
        .to_string()
}

/// `line` with its process's name in front once (`ctrl-proc: …`).
pub(super) fn with_name(line: &str, role: Role) -> String {
    format!("{}: {}", role.process_name(), strip_name(line, role))
}

/// The last line of `p`'s stderr that is not a warning: its error.
fn last_error(p: &ProcEnd) -> Option<&String> {
    p.stderr.iter().rev().find(|l| !l.contains("warning:"))
}

/// The peer whose silence `role`'s error names ("no … from PEER within"),
/// if it ended on a timeout.
fn waited_on(procs: &[ProcEnd], role: Role) -> Option<Role> {
    let p = procs.iter().find(|p| p.role == role && p.code == Some(1))?;
    let line = last_error(p)?;
    Role::ALL.into_iter().find(|peer| {
        *peer != role && line.contains(&format!(" from {} within ", peer.process_name()))
    })
}

/// The process whose line names the fault, starting from `first`, the
/// first to fail: a stopped process is waited for by its downstream peer
/// and, through it, by the next one, and the two time out together; when
/// the one reaped first waited on a peer that itself timed out waiting,
/// that peer's line is the one naming the silent process.
fn blamed(procs: &[ProcEnd], first: Role) -> Role {
    let mut who = first;
    for _ in 0..2 {
        match waited_on(procs, who) {
            Some(p) if p != first && waited_on(procs, p).is_some() => who = p,
            _ => break,
        }
    }
    who
}

/// The process that says a signal interrupted it (exit 130, "interrupted by
/// signal N" on its stderr, not an abort relayed by a peer), and N.
fn interrupted_alone(procs: &[ProcEnd]) -> Option<(Role, i32)> {
    let marker = "interrupted by signal ";
    procs
        .iter()
        .filter(|p| p.code == Some(INTERRUPTED))
        .find_map(|p| {
            let sig = p.stderr.iter().find_map(|l| {
                let rest = &l[l.find(marker)? + marker.len()..];
                let digits: String = rest.chars().take_while(char::is_ascii_digit).collect();
                digits.parse::<i32>().ok()
            })?;
            Some((p.role, sig))
        })
}

/// The warnings of the processes, each text once, naming who gave it.
pub(super) fn shared_warnings(procs: &[ProcEnd]) -> Vec<String> {
    let mut seen: Vec<(String, Vec<&'static str>)> = Vec::new();
    for p in procs {
        for l in &p.stderr {
            let body = strip_name(l, p.role);
            let Some(w) = body
                .strip_prefix("warning: ")
                .or(body.strip_prefix("note: "))
            else {
                continue;
            };
            match seen.iter_mut().find(|(t, _)| t == w) {
                Some((_, who)) => who.push(p.role.process_name()),
                None => seen.push((w.to_string(), vec![p.role.process_name()])),
            }
        }
    }
    seen.into_iter()
        .map(|(t, who)| format!("warning: {t} ({})", who.join(", ")))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::with_name;
    use shared_types::services::Role;

    /// launch.log names each line's process once, whether the process
    /// prefixed the line itself or not.
    #[test]
    fn a_line_names_its_process_once() {
        assert_eq!(
            with_name("ctrl-proc: warning: x", Role::Ctrl),
            "ctrl-proc: warning: x"
        );
        assert_eq!(
            with_name("thread 'main' panicked", Role::Plant),
            "plant-proc: thread 'main' panicked"
        );
    }
}
