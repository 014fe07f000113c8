//! A foreign process in a role: `cosim launch --ctrl-cmd "python3
//! clients/python/examples/pid.py"` (or `--act-cmd`) runs that command
//! instead of ctrl-proc (hysteresis-proc). The command line is split as a
//! POSIX shell would (the `shell-words` crate: quotes and backslashes, no
//! expansion, no pipes) and executed directly, so its pid is the client's
//! own; it runs in a process group of its own, and the supervisor's
//! signals go to that group. What it needs to join is in its environment
//! (docs/WIRE.md §7, the names `clients/python/cosim_client/options.py`
//! reads). In real time it takes the place in the layout the process it
//! replaces would take: its CPU and SCHED_FIFO priority (the ring layout's,
//! or `--pin`, `--prio`, `--fifo`, `--cpu`, `--no-fifo`, `--no-pin`) and a
//! 1 ns timer slack, set between fork and exec, so every thread it makes
//! inherits them; it locks no memory (mlockall does not survive exec).
//! Data path: `--ctrl-cmd` → [`ForeignCmd::parse`] → [`Foreign`] in the
//! [`LaunchSpec`] → [`command`] (argv + `COSIM_*` + the placement) → the
//! supervisor, which names the process by [`ForeignCmd::name`] in its
//! lines.

use super::outcome::ProcEnd;
use super::{Bins, LaunchError, LaunchSpec};
use shared_types::runtime::args::Mode;
use shared_types::runtime::hygiene::{self, cpu_set, HygieneConfig};
use shared_types::services::{iceoryx2_root, Role};
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::Command;

/// The variables the supervisor sets for a foreign process (docs/WIRE.md
/// §7); any of them it does not set is removed from the inherited
/// environment, so a stale `COSIM_SEED` cannot change the client's run.
pub(crate) const VARIABLES: [&str; 12] = [
    "COSIM_DOMAIN",
    "COSIM_IOX_ROOT",
    "COSIM_SCENARIO",
    "COSIM_SEED",
    "COSIM_DURATION",
    "COSIM_NOISE_SCALE",
    "COSIM_SWITCHING",
    "COSIM_MODE",
    "COSIM_TIMEOUT",
    "COSIM_FINGERPRINT",
    "COSIM_WAIT",
    "COSIM_BIN",
];

/// One foreign command line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ForeignCmd {
    /// The line as given.
    pub line: String,
    /// The line split into program and arguments.
    pub argv: Vec<String>,
}

impl ForeignCmd {
    /// Split `line` as a shell would; an empty line or an unclosed quote
    /// is refused in one line naming `flag`.
    pub(crate) fn parse(flag: &'static str, line: &str) -> Result<ForeignCmd, LaunchError> {
        let bad = |reason: String| LaunchError::ForeignCmd {
            flag,
            line: line.to_string(),
            reason,
        };
        let argv = shell_words::split(line).map_err(|e| bad(e.to_string()))?;
        if argv.is_empty() {
            return Err(bad("no command".into()));
        }
        Ok(ForeignCmd {
            line: line.to_string(),
            argv,
        })
    }

    /// How the supervisor names it: "ctrl `python3 pid.py`".
    pub(crate) fn name(&self, role: Role) -> String {
        format!("{} `{}`", role_word(role), self.line.trim())
    }
}

/// The role's short word: plant, ctrl, act.
fn role_word(role: Role) -> &'static str {
    match role {
        Role::Plant => "plant",
        Role::Ctrl => "ctrl",
        Role::Actuator => "act",
    }
}

/// The foreign processes of a launch (None: ours).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Foreign {
    /// In the controller's role (`--ctrl-cmd`).
    pub ctrl: Option<ForeignCmd>,
    /// In the actuator's role (`--act-cmd`).
    pub act: Option<ForeignCmd>,
}

impl Foreign {
    /// From the two flags' values.
    pub fn parse(ctrl: Option<&str>, act: Option<&str>) -> Result<Foreign, LaunchError> {
        Ok(Foreign {
            ctrl: ctrl
                .map(|l| ForeignCmd::parse("--ctrl-cmd", l))
                .transpose()?,
            act: act.map(|l| ForeignCmd::parse("--act-cmd", l)).transpose()?,
        })
    }

    /// The foreign command in `role`, if any.
    pub(crate) fn of(&self, role: Role) -> Option<&ForeignCmd> {
        match role {
            Role::Ctrl => self.ctrl.as_ref(),
            Role::Actuator => self.act.as_ref(),
            Role::Plant => None,
        }
    }

    /// `line` with each foreign role's process name ("ctrl-proc") replaced
    /// by how the supervisor names the command in that role.
    pub(crate) fn rename(&self, line: &str) -> String {
        let mut s = line.to_string();
        for role in [Role::Ctrl, Role::Actuator] {
            if let Some(c) = self.of(role) {
                s = s.replace(role.process_name(), &c.name(role));
            }
        }
        s
    }
}

/// The environment of a foreign process (docs/WIRE.md §7): name, value.
pub(super) fn environment(
    spec: &LaunchSpec,
    bins: &Bins,
) -> Result<Vec<(String, String)>, LaunchError> {
    let c = &spec.common;
    let sc = &c.scenario;
    let valid = sc.load()?;
    // A scenario file is handed as an absolute path (the client may
    // resolve relative paths elsewhere); a built-in name as it is.
    let scenario = match std::fs::canonicalize(sc.name()) {
        Ok(p) if p.is_file() => p.display().to_string(),
        _ => sc.name().to_string(),
    };
    let mut env = vec![
        ("COSIM_DOMAIN", c.domain.clone()),
        ("COSIM_IOX_ROOT", iceoryx2_root()),
        ("COSIM_SCENARIO", scenario),
        (
            "COSIM_MODE",
            match c.mode {
                Mode::Lockstep => "lockstep",
                Mode::Realtime => "realtime",
            }
            .to_string(),
        ),
        ("COSIM_TIMEOUT", c.timeout.to_string()),
        ("COSIM_FINGERPRINT", format!("{:016x}", valid.fingerprint())),
    ];
    if let Some(s) = sc.seed {
        env.push(("COSIM_SEED", s.to_string()));
    }
    if let Some(d) = sc.duration {
        env.push(("COSIM_DURATION", d.to_string()));
    }
    if let Some(n) = sc.noise_scale {
        env.push(("COSIM_NOISE_SCALE", n.to_string()));
    }
    if let Some(s) = &sc.switching {
        env.push(("COSIM_SWITCHING", s.clone()));
    }
    if let Some(w) = c.wait.map(|w| w.to_string()) {
        if ["yield", "block", "spin"].contains(&w.as_str()) {
            env.push(("COSIM_WAIT", w));
        }
    }
    if let Some(dir) = bins.plant.parent().filter(|d| *d != Path::new("")) {
        env.push(("COSIM_BIN", dir.display().to_string()));
    }
    Ok(env.into_iter().map(|(k, v)| (k.to_string(), v)).collect())
}

/// The command that starts `cmd` with environment `env`, in a process
/// group of its own, placed by `hygiene` (its CPUs, SCHED_FIFO priority
/// and timer slack; the rest of `hygiene` is the process's own business).
pub(super) fn command(
    cmd: &ForeignCmd,
    env: &[(String, String)],
    hygiene: &HygieneConfig,
) -> Command {
    let mut c = Command::new(&cmd.argv[0]);
    c.args(&cmd.argv[1..]);
    for v in VARIABLES {
        c.env_remove(v);
    }
    c.envs(env.iter().map(|(k, v)| (k, v)));
    c.process_group(0);
    if let Some(place) = Placement::of(hygiene) {
        // SAFETY: the closure runs in the child between fork and exec and
        // only makes hygiene's three `set_*` system calls on data prepared
        // before the fork (async-signal-safe: no allocation, no lock).
        unsafe {
            c.pre_exec(move || {
                place.apply();
                Ok(())
            });
        }
    }
    c
}

/// Where a foreign process runs, prepared before the fork.
#[derive(Clone, Copy)]
struct Placement {
    cpus: Option<libc::cpu_set_t>,
    fifo: Option<i32>,
    timer_slack: bool,
}

impl Placement {
    /// The placement `hygiene` asks for; None if it asks for nothing.
    fn of(hygiene: &HygieneConfig) -> Option<Placement> {
        // A CPU out of range leaves it unpinned (its Hello says so).
        let cpus = hygiene
            .cpus
            .as_deref()
            .filter(|c| !c.is_empty())
            .and_then(|c| cpu_set(c).ok());
        let p = Placement {
            cpus,
            fifo: hygiene.fifo,
            timer_slack: hygiene.timer_slack,
        };
        (p.cpus.is_some() || p.fifo.is_some() || p.timer_slack).then_some(p)
    }

    /// Apply it to the calling process. A call that is not permitted
    /// leaves that item as it was: the process's Hello reports what is in
    /// force, and [`unplaced`] says so.
    fn apply(&self) {
        if self.timer_slack {
            hygiene::set_timer_slack_1ns();
        }
        if let Some(set) = &self.cpus {
            hygiene::set_affinity(set);
        }
        if let Some(prio) = self.fifo {
            hygiene::set_fifo(prio);
        }
    }
}

/// The warning to print if process `pid`, started as `who`, did not get
/// the SCHED_FIFO priority `hygiene` asked for (not permitted here). A
/// process whose policy cannot be read gets none (an unreaped process
/// that has exited keeps its policy, so an instant exit reads right).
pub(super) fn unplaced(pid: u32, who: &str, hygiene: &HygieneConfig) -> Option<String> {
    let prio = hygiene.fifo?;
    // SAFETY: reads the policy of a process; no memory is passed.
    let policy = unsafe { libc::sched_getscheduler(pid as libc::pid_t) };
    (policy >= 0 && policy != libc::SCHED_FIFO).then(|| {
        format!(
            "SCHED_FIFO {prio} not permitted for {who}; it runs SCHED_OTHER (--no-fifo silences this)"
        )
    })
}

/// A line of `cmd`'s stderr without its own name in front ("pid.py: "),
/// the name being the file name of a word of the command.
pub(super) fn own_line(cmd: &ForeignCmd, line: &str) -> String {
    let own = line.split_once(": ").filter(|(who, _)| {
        cmd.argv
            .iter()
            .any(|w| Path::new(w).file_name().is_some_and(|n| n == *who))
    });
    own.map_or(line, |(_, rest)| rest).to_string()
}

/// The supervisor's fault line with the foreign processes named by their
/// commands; before the first step, a foreign process that had exited 0
/// (without joining) is said so.
pub(super) fn name_in(foreign: &Foreign, line: &str, procs: &[ProcEnd], steps: u64) -> String {
    let mut s = foreign.rename(line);
    if steps == 0 {
        for p in procs {
            if let (Some(c), Some(0)) = (foreign.of(p.role), p.code) {
                s += &format!(
                    "; {} had exited 0 after {:.1} s",
                    c.name(p.role),
                    p.after.as_secs_f64()
                );
            }
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A command line splits as a shell's would; a bad one is one line.
    #[test]
    fn a_command_line_splits_as_a_shell_would() {
        let c = ForeignCmd::parse("--ctrl-cmd", "python3 'my dir/pid.py' --kp 10")
            .expect("a good line");
        assert_eq!(c.argv, ["python3", "my dir/pid.py", "--kp", "10"]);
        assert_eq!(c.name(Role::Ctrl), "ctrl `python3 'my dir/pid.py' --kp 10`");
        let e = String::from(ForeignCmd::parse("--act-cmd", "python3 'x").expect_err("refused"));
        assert_eq!(e, "--act-cmd `python3 'x`: missing closing quote");
        let e = String::from(ForeignCmd::parse("--ctrl-cmd", "  ").expect_err("refused"));
        assert_eq!(e, "--ctrl-cmd `  `: no command");
        let f = Foreign::parse(Some("python3 pid.py"), None).expect("parses");
        assert_eq!(
            own_line(f.ctrl.as_ref().expect("ctrl"), "pid.py: x: y"),
            "x: y"
        );
        assert_eq!(
            f.rename("protocol mismatch: ctrl-proc speaks protocol v2, plant-proc speaks v3"),
            "protocol mismatch: ctrl `python3 pid.py` speaks protocol v2, plant-proc speaks v3"
        );
    }
}
