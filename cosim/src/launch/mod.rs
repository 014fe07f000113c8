//! `cosim launch`: the supervisor of the three processes. It starts
//! `ctrl-proc`, `hysteresis-proc` and `plant-proc` in a domain of their own
//! (unique per launch unless one is given), hands each its flags, watches
//! them, forwards SIGINT/SIGTERM, and ends with one exit code (0 ok, 1
//! error, 3 diverged, 130 interrupted, 128+N a process killed by signal N).
//!
//! Faults are named once, the way a user reads them, by the supervisor:
//! "ctrl-proc was killed by signal 9 (SIGKILL) at step 182,087 (t =
//! 182.087 s); trace kept up to step 182,086 in DIR"; a process stopped by
//! a SIGINT/SIGTERM sent to it alone is named alike ("... was interrupted
//! by signal 15 (SIGTERM) at step ..."), while an interrupt through the
//! supervisor (Ctrl-C) is no fault and names nobody. A process that fails
//! before the first step stops the others at once and only its own line is
//! printed; mid-run the survivors notice on their own (within the peer
//! timeout) and are stopped after it. A process that stops answering is
//! named by the line of the peer that waited on it (when its peers time
//! out in a chain, the one whose silent peer did not itself time out). If
//! the plant died, its crash-safe
//! record is rendered here. Every process's stderr, and how it ended
//! ("plant-proc: ended with exit 130"), goes to `DIR/launch.log`;
//! the warnings they share are printed once. On a terminal, a real-time run
//! shows a status line once a second, read from the plant's record.
//!
//! This file says what to launch ([`LaunchSpec`], [`ProcessFlags`], the
//! executables [`Bins`], the `--pin`/`--prio` parsers). The rest, one job
//! each: `supervise` starts and watches the three and gathers their ends;
//! `fault` names the fault and picks the exit code; `status` draws the
//! live status line; [`recover`] renders the record of a dead writer;
//! `foreign` runs a foreign command in a role (`--ctrl-cmd`);
//! `zenoh` wires the three over zenoh (`--transport zenoh`);
//! `cleanup` removes a domain's iceoryx2 files. Data path: flags →
//! [`LaunchSpec`] → [`LaunchSpec::start`] → [`Running`] →
//! [`Running::wait`] → [`LaunchOutcome`].

mod cleanup;
mod error;
mod fault;
mod foreign;
mod outcome;
mod recover;
mod status;
mod supervise;
mod zenoh;

pub use cleanup::cleanup_domain;
pub(crate) use error::LaunchError;
pub use foreign::{Foreign, ForeignCmd};
pub use outcome::{LaunchOutcome, ProcEnd};
pub use recover::{recover, recover_dir, Recovered};
pub use supervise::{catch_signals, Running};
pub use zenoh::parse_remote;

use shared_types::runtime::args::{CommonArgs, HygieneArgs, PeerArgs, PlantArgs};
use shared_types::runtime::hygiene::HygieneConfig;
use shared_types::runtime::mode::Mode;
use shared_types::runtime::transport::ZenohOptions;
use shared_types::runtime::wait::WaitStrategy;
use shared_types::services::Role;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;

/// The three executables.
#[derive(Debug, Clone)]
pub struct Bins {
    /// plant-proc.
    pub plant: PathBuf,
    /// ctrl-proc.
    pub ctrl: PathBuf,
    /// hysteresis-proc.
    pub act: PathBuf,
}

impl Bins {
    /// The executables in folder `dir`.
    pub fn in_dir(dir: &Path) -> Bins {
        Bins {
            plant: dir.join("plant-proc"),
            ctrl: dir.join("ctrl-proc"),
            act: dir.join("hysteresis-proc"),
        }
    }

    /// The executables next to the running one (`target/<profile>/`, also
    /// from `target/<profile>/deps/` for a test executable).
    pub fn beside_me() -> Result<Bins, LaunchError> {
        let exe = std::env::current_exe().map_err(LaunchError::CurrentExe)?;
        let mut dir = exe.parent().ok_or(LaunchError::NoFolder)?.to_path_buf();
        if dir.file_name().is_some_and(|n| n == "deps") {
            if let Some(p) = dir.parent() {
                dir = p.to_path_buf();
            }
        }
        let b = Bins::in_dir(&dir);
        for p in [&b.plant, &b.ctrl, &b.act] {
            if !p.is_file() {
                return Err(LaunchError::MissingExecutable(p.clone()));
            }
        }
        Ok(b)
    }

    /// The executables in `dir` (a `--bin-dir` flag) if given, else
    /// [`Bins::beside_me`].
    pub fn in_dir_or_beside_me(dir: Option<&Path>) -> Result<Bins, LaunchError> {
        dir.map_or_else(Bins::beside_me, |d| Ok(Bins::in_dir(d)))
    }

    fn of(&self, r: Role) -> &Path {
        match r {
            Role::Plant => &self.plant,
            Role::Ctrl => &self.ctrl,
            Role::Actuator => &self.act,
        }
    }
}

/// What to launch.
#[derive(Debug, Clone)]
pub struct LaunchSpec {
    /// The flags of all three.
    pub common: CommonArgs,
    /// The plant's.
    pub plant: PlantArgs,
    /// The peers'.
    pub peer: PeerArgs,
    /// The plant's wait, if not `--wait`'s.
    pub plant_wait: Option<WaitStrategy>,
    /// CPUs of plant, controller, actuator (instead of the defaults).
    pub pin: Option<[Vec<usize>; 3]>,
    /// SCHED_FIFO priorities (1..=99) of plant, controller, actuator
    /// (instead of `--fifo` or the default layout).
    pub prio: Option<[i32; 3]>,
    /// Whether the domain was made up for this launch (removed after).
    pub generated_domain: bool,
    /// Show the live status line (only on a terminal).
    pub status: bool,
    /// Foreign processes in the controller's or actuator's role.
    pub foreign: Foreign,
    /// The process started by hand on another host (`--remote`), if any.
    pub remote: Option<Role>,
}

/// The flags of the three processes, as a user hands them to
/// `cosim launch` (without the supervisor's own).
#[derive(clap::Parser, Debug, Clone)]
pub struct ProcessFlags {
    /// The flags all three take.
    #[command(flatten)]
    pub common: CommonArgs,
    /// The plant's.
    #[command(flatten)]
    pub plant: PlantArgs,
    /// The peers'.
    #[command(flatten)]
    pub peer: PeerArgs,
}

impl ProcessFlags {
    /// Parse `args` (without the program name); a bad flag is one line.
    pub(crate) fn from_args(args: &[String]) -> Result<ProcessFlags, LaunchError> {
        use clap::Parser;
        let v = std::iter::once("cosim".to_string()).chain(args.iter().cloned());
        ProcessFlags::try_parse_from(v).map_err(|e| {
            let text = e.to_string();
            LaunchError::Flags {
                args: args.to_vec(),
                reason: text.lines().next().unwrap_or("").trim().to_string(),
            }
        })
    }

    /// `Self::from_args` with the error as its one line of text.
    pub fn parse_args(args: &[String]) -> Result<ProcessFlags, String> {
        Ok(Self::from_args(args)?)
    }

    /// The spec of a launch of these flags with the mode's default waits,
    /// placement and priorities, a made-up domain and no status line.
    pub fn into_spec(mut self) -> LaunchSpec {
        // A replay's scenario is the run's own (no flag needed).
        self.common
            .scenario
            .replaying(self.plant.latency.as_deref());
        LaunchSpec {
            common: self.common,
            plant: self.plant,
            peer: self.peer,
            plant_wait: None,
            pin: None,
            prio: None,
            generated_domain: true,
            status: false,
            foreign: Foreign::default(),
            remote: None,
        }
    }
}

/// A made-up domain no other run uses.
pub fn unique_domain() -> String {
    use std::sync::atomic::AtomicU32;
    static N: AtomicU32 = AtomicU32::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() % 1_000_000_000_000)
        .unwrap_or(0);
    format!(
        "run-{}-{}-{nanos}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    )
}

/// Parse `--prio P:C:A`: three SCHED_FIFO priorities in 1..=99.
pub fn parse_prio(s: &str) -> Result<[i32; 3], LaunchError> {
    let parts: Vec<&str> = s.split(':').collect();
    let prio = |p: &str| -> Result<i32, LaunchError> {
        match p.trim().parse::<i32>() {
            Ok(v) if (1..=99).contains(&v) => Ok(v),
            _ => Err(LaunchError::Priority {
                spec: s.to_string(),
                part: p.to_string(),
            }),
        }
    };
    match parts[..] {
        [p, c, a] => Ok([prio(p)?, prio(c)?, prio(a)?]),
        _ => Err(LaunchError::PriorityShape(s.to_string())),
    }
}

/// Parse `--pin P:C:A` (each a comma-separated CPU list).
pub fn parse_pin(s: &str) -> Result<[Vec<usize>; 3], LaunchError> {
    let parts: Vec<&str> = s.split(':').collect();
    if parts.len() != 3 {
        return Err(LaunchError::PinShape(s.to_string()));
    }
    let list = |p: &str| -> Result<Vec<usize>, LaunchError> {
        p.split(',')
            .map(|c| {
                c.trim().parse::<usize>().map_err(|_| LaunchError::PinCpu {
                    spec: s.to_string(),
                    part: c.to_string(),
                })
            })
            .collect()
    };
    Ok([list(parts[0])?, list(parts[1])?, list(parts[2])?])
}

impl LaunchSpec {
    /// The run folder the plant will write.
    pub(crate) fn out_dir(&self) -> Result<PathBuf, LaunchError> {
        if let Some(o) = &self.plant.out {
            return Ok(o.clone());
        }
        let s = self.common.scenario.load()?;
        Ok(PathBuf::from(format!(
            "runs/{}-seed{}-{}",
            s.name, s.sim.seed, self.common.mode
        )))
    }

    fn args(&self, role: Role, out: &Path, zenoh: &[ZenohOptions; 3]) -> Vec<String> {
        let mut a = self.common.to_args_shared();
        a.extend(CommonArgs::zenoh_args(zenoh::of(zenoh, role)));
        let wait = match role {
            Role::Plant => self.plant_wait.or(self.common.wait),
            _ => self.common.wait,
        };
        if let Some(w) = wait {
            a.extend(["--wait".into(), w.to_string()]);
        }
        a.extend(self.hygiene_args(role).to_args());
        match role {
            Role::Plant => {
                let mut p = self.plant.clone();
                p.out = Some(out.to_path_buf());
                a.extend(p.to_args());
            }
            _ => a.extend(self.peer.to_args()),
        }
        a
    }

    /// The hygiene flags of `role`: the launch's, with the default layout's
    /// CPU, `--pin` and `--prio` filled in.
    fn hygiene_args(&self, role: Role) -> HygieneArgs {
        let mut hy = self.common.hygiene.clone();
        if self.pin.is_none() && hy.cpu.is_none() && !hy.no_pin {
            // The default layout's one CPU, chosen once here for all three
            // (each process alone would choose at its own start).
            hy.cpu = layout_cpus(self.common.mode);
        }
        if let Some(p) = &self.pin {
            hy.cpu = Some(
                match role {
                    Role::Plant => &p[0],
                    Role::Ctrl => &p[1],
                    Role::Actuator => &p[2],
                }
                .clone(),
            );
        }
        if let Some(p) = self.prio {
            hy.no_fifo = false;
            hy.fifo = Some(match role {
                Role::Plant => p[0],
                Role::Ctrl => p[1],
                Role::Actuator => p[2],
            });
        }
        hy
    }

    /// What a foreign process in `role` is given before it starts: the
    /// place ctrl-proc or hysteresis-proc would take in the layout.
    pub(crate) fn foreign_hygiene(&self, role: Role) -> HygieneConfig {
        self.hygiene_args(role).config(self.common.mode, role)
    }
}

/// The CPUs of the default layout in `mode` (the same for every role),
/// chosen once per supervisor: every launch of this process, and so every
/// round of a benchmark, uses the same CPU.
fn layout_cpus(mode: Mode) -> Option<Vec<usize>> {
    static QUIET: std::sync::OnceLock<Option<Vec<usize>>> = std::sync::OnceLock::new();
    if mode != Mode::Realtime {
        return None;
    }
    QUIET
        .get_or_init(|| {
            shared_types::runtime::args::defaults::cpus(
                mode,
                Role::Plant,
                &shared_types::runtime::hygiene::online_cpus(),
            )
        })
        .clone()
}

/// `1234567` as `1,234,567`.
pub fn thousands(v: u64) -> String {
    let s = v.to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// CPUs this machine has online.
pub(crate) fn cpu_count() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The errors read as one line each, with their cause, as before they
    /// were typed.
    #[test]
    fn errors_are_the_lines_users_read() {
        let line = |e: LaunchError| String::from(e);
        let prio = |s| line(parse_prio(s).expect_err("refused"));
        let pin = |s| line(parse_pin(s).expect_err("refused"));
        for (got, want) in [
            (
                prio("81:0:80"),
                "--prio `81:0:80`: `0` is not a SCHED_FIFO priority in 1..=99",
            ),
            (
                prio("81:80"),
                "--prio `81:80`: expected P:C:A, e.g. 81:80:80",
            ),
            (pin("0:x:1"), "--pin `0:x:1`: `x` is not a CPU number"),
            (pin("0:1"), "--pin `0:1`: expected P:C:A, e.g. 0:1:1"),
        ] {
            assert_eq!(got, want);
        }
        assert_eq!(
            parse_pin("0:1,2:1").ok(),
            Some([vec![0], vec![1, 2], vec![1]])
        );
        let spawn = LaunchError::Spawn {
            path: PathBuf::from("/nowhere/plant-proc"),
            source: std::io::Error::from(std::io::ErrorKind::NotFound),
        };
        assert_eq!(
            line(spawn),
            "cannot start /nowhere/plant-proc: entity not found"
        );
        let flags = ProcessFlags::parse_args(&["--no-such-flag".to_string()]).expect_err("refused");
        assert!(
            flags.starts_with("bad flags [\"--no-such-flag\"]: error: unexpected argument")
                && !flags.contains('\n'),
            "{flags}"
        );
    }
}
