//! The supervisor proper: start the three processes (controller and
//! actuator first), capture their output, watch them every 5 ms, forward
//! SIGINT/SIGTERM (to a foreign process's whole group), stop the survivors once one failed (SIGTERM after the
//! peer timeout plus 1 s, or at once before the first step; SIGKILL 2 s
//! later), and turn their ends into one [`LaunchOutcome`]. Data path:
//! [`LaunchSpec`] → children (stderr/stdout lines captured by threads) →
//! [`ProcEnd`]s → `launch.log`, the record recovered if the plant died,
//! [`super::fault::verdict`] → [`LaunchOutcome`].

use super::cleanup::cleanup_domain;
use super::fault;
use super::foreign::{self, Foreign};
use super::outcome::{FirstFailure, LaunchOutcome, ProcEnd};
use super::recover::recover_dir;
use super::status::StatusLine;
use super::{Bins, LaunchError, LaunchSpec};
use shared_types::record::log::LogView;
use shared_types::record::Summary;
use shared_types::runtime::args::Mode;
use shared_types::runtime::signals::{install_signal_handlers, stop_requested};
use shared_types::services::Role;
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

impl LaunchSpec {
    /// Start the three (controller and actuator first).
    pub fn spawn(&self, bins: &Bins) -> Result<Running, LaunchError> {
        let out = self.out_dir()?;
        let env = if self.foreign == Foreign::default() {
            Vec::new()
        } else {
            foreign::environment(self, bins)?
        };
        let zenoh = self.zenoh_wiring()?;
        let mut children = Vec::new();
        if let Some(role) = self.remote {
            eprintln!(
                "cosim launch: waiting up to {} s for {} on the other host; run there:\n  {}",
                self.common.timeout,
                role.process_name(),
                self.remote_command(role, &zenoh)
            );
        }
        for role in [Role::Ctrl, Role::Actuator, Role::Plant] {
            if self.remote == Some(role) {
                continue;
            }
            let theirs = self
                .foreign
                .of(role)
                .map(|f| (f, self.foreign_hygiene(role)));
            let (mut cmd, path) = match &theirs {
                Some((f, hygiene)) => (
                    foreign::command(f, &env, hygiene),
                    PathBuf::from(&f.argv[0]),
                ),
                None => {
                    let mut c = Command::new(bins.of(role));
                    c.args(self.args(role, &out, &zenoh));
                    (c, bins.of(role).to_path_buf())
                }
            };
            let child = cmd
                .stdin(Stdio::null())
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .map_err(|source| LaunchError::Spawn { path, source });
            match child {
                Ok(c) => {
                    if let Some((f, hygiene)) = &theirs {
                        if let Some(w) = foreign::unplaced(c.id(), &f.name(role), hygiene) {
                            eprintln!("cosim launch: warning: {w}");
                        }
                    }
                    children.push((role, c));
                }
                Err(e) => {
                    for (_, c) in &mut children {
                        let _ = c.kill();
                        let _ = c.wait();
                    }
                    return Err(e);
                }
            }
        }
        let started = Instant::now();
        let procs = children
            .into_iter()
            .map(|(role, mut c)| {
                let out = capture(c.stdout.take());
                let err = capture(c.stderr.take());
                Proc {
                    role,
                    group: self.foreign.of(role).is_some(),
                    child: c,
                    stdout: out,
                    stderr: err,
                    ended: None,
                }
            })
            .collect();
        Ok(Running {
            procs,
            started,
            out,
            domain: self.common.domain.clone(),
            generated_domain: self.generated_domain,
            timeout: Duration::from_secs_f64(self.common.timeout),
            dt: self.common.scenario.load().map(|s| s.sim.dt).unwrap_or(0.0),
            status: self.status && self.common.mode == Mode::Realtime,
            foreign: self.foreign.clone(),
        })
    }

    /// [`Self::spawn`] with the error as its one line of text.
    pub fn start(&self, bins: &Bins) -> Result<Running, String> {
        Ok(self.spawn(bins)?)
    }
}

type Lines = Arc<Mutex<Vec<String>>>;

fn capture<R: std::io::Read + Send + 'static>(r: Option<R>) -> Lines {
    let lines: Lines = Arc::new(Mutex::new(Vec::new()));
    if let Some(r) = r {
        let l = Arc::clone(&lines);
        std::thread::spawn(move || {
            for line in std::io::BufReader::new(r).lines() {
                let Ok(line) = line else { break };
                if let Ok(mut v) = l.lock() {
                    v.push(line);
                }
            }
        });
    }
    lines
}

/// One child.
#[derive(Debug)]
struct Proc {
    role: Role,
    /// A foreign process, leader of its own process group (signalled as a group).
    group: bool,
    child: Child,
    stdout: Lines,
    stderr: Lines,
    ended: Option<(ExitStatus, Duration)>,
}

/// The three processes while they run.
#[derive(Debug)]
pub struct Running {
    procs: Vec<Proc>,
    started: Instant,
    out: PathBuf,
    domain: String,
    generated_domain: bool,
    timeout: Duration,
    dt: f64,
    status: bool,
    foreign: Foreign,
}

/// Catch SIGINT/SIGTERM in the supervisor (they are forwarded): the one
/// handler of the runtime, read with [`stop_requested`].
pub fn catch_signals() {
    install_signal_handlers();
}

impl Running {
    /// The pid of `role`.
    pub fn pid(&self, role: Role) -> u32 {
        self.procs
            .iter()
            .find(|p| p.role == role)
            .map_or(0, |p| p.child.id())
    }

    /// Send `sig` to `role`.
    pub fn signal(&self, role: Role, sig: i32) {
        let pid = self.pid(role);
        if pid > 0 {
            // SAFETY: kill(2) on our own child.
            unsafe {
                libc::kill(pid as i32, sig);
            }
        }
    }

    /// Send `sig` to each of the three (those running on this host).
    pub fn signal_all(&self, sig: i32) {
        for role in Role::ALL {
            self.signal(role, sig);
        }
    }

    /// The run folder.
    pub fn out(&self) -> &Path {
        &self.out
    }

    /// Time since the three were started: the clock of [`ProcEnd::after`].
    pub fn since_start(&self) -> Duration {
        self.started.elapsed()
    }

    /// Steps committed so far by the plant (0 before its record exists).
    pub fn committed(&self) -> u64 {
        LogView::open(&self.out).map_or(0, |v| v.committed())
    }

    fn reap(&mut self) {
        let now = self.started.elapsed();
        for p in &mut self.procs {
            if p.ended.is_none() {
                if let Ok(Some(st)) = p.child.try_wait() {
                    p.ended = Some((st, now));
                }
            }
        }
    }

    fn stop_all(&self, sig: i32) {
        for p in &self.procs {
            if p.ended.is_none() {
                // A foreign process with whatever it started.
                let pid = if p.group {
                    -(p.child.id() as i32)
                } else {
                    p.child.id() as i32
                };
                // SAFETY: kill(2) on our own child (or its process group).
                unsafe {
                    libc::kill(pid, sig);
                }
            }
        }
    }

    /// Wait for all three, stopping them as the module doc says.
    pub fn wait(mut self) -> LaunchOutcome {
        let mut first: Option<FirstFailure> = None;
        let mut stop_at: Option<Instant> = None;
        let mut killed_at: Option<Instant> = None;
        let mut forwarded = false;
        let mut status = StatusLine::new(self.status, self.dt);
        // Steps seen committed, every 50 ms: the plant removes its record
        // once rendered, so a failure reaped after that must not read as
        // one before the first step.
        let mut seen: u64 = 0;
        let mut rounds: u64 = 0;
        loop {
            if first.is_none() && rounds.is_multiple_of(10) {
                seen = seen.max(self.committed());
            }
            rounds += 1;
            self.reap();
            let sig = stop_requested().unwrap_or(0);
            if sig != 0 && !forwarded {
                forwarded = true;
                self.stop_all(sig);
                stop_at = Some(Instant::now() + self.timeout + Duration::from_secs(1));
            }
            if first.is_none() {
                if let Some(p) = self
                    .procs
                    .iter()
                    .filter(|p| p.ended.is_some_and(|(st, _)| !st.success()))
                    .min_by_key(|p| p.ended.map(|e| e.1))
                {
                    let (st, _) = p.ended.unwrap_or_else(|| unreachable!("filtered"));
                    let committed = self.committed().max(seen);
                    first = Some(FirstFailure {
                        role: p.role,
                        status: st,
                        committed,
                    });
                    if committed == 0 && sig == 0 {
                        // Start-up failure: nothing to wait for.
                        self.stop_all(libc::SIGTERM);
                        stop_at = Some(Instant::now() + Duration::from_secs(2));
                    } else {
                        stop_at = Some(Instant::now() + self.timeout + Duration::from_secs(1));
                    }
                }
            }
            if self.procs.iter().all(|p| p.ended.is_some()) {
                break;
            }
            if let Some(t) = stop_at {
                if Instant::now() >= t && killed_at.is_none() {
                    self.stop_all(libc::SIGTERM);
                    killed_at = Some(Instant::now());
                }
            }
            if let Some(t) = killed_at {
                if t.elapsed() > Duration::from_secs(2) {
                    self.stop_all(libc::SIGKILL);
                }
            }
            status.tick(&self.out);
            std::thread::sleep(Duration::from_millis(5));
        }
        status.clear();
        // Let the reader threads take the last lines.
        std::thread::sleep(Duration::from_millis(20));
        self.finish(first)
    }

    fn finish(self, first: Option<FirstFailure>) -> LaunchOutcome {
        use std::os::unix::process::ExitStatusExt;
        let take = |l: &Lines| l.lock().map(|v| v.clone()).unwrap_or_default();
        let mut procs: Vec<ProcEnd> = Role::ALL
            .iter()
            .filter_map(|r| self.procs.iter().find(|p| p.role == *r))
            .map(|p| {
                let (st, after) = p.ended.unwrap_or_else(|| unreachable!("all ended"));
                ProcEnd {
                    role: p.role,
                    code: st.code(),
                    signal: st.signal(),
                    stderr: take(&p.stderr),
                    stdout: take(&p.stdout),
                    after,
                }
            })
            .collect();
        for p in &mut procs {
            if let Some(f) = self.foreign.of(p.role) {
                p.stderr = p.stderr.iter().map(|l| foreign::own_line(f, l)).collect();
            }
            // The plant's lines (its hygiene line) name the roles' processes.
            p.stdout = p.stdout.iter().map(|l| self.foreign.rename(l)).collect();
        }
        write_log(&self.out, &procs, &self.foreign);
        if self.generated_domain {
            cleanup_domain(&self.domain);
        }
        let plant = &procs[0];
        let plant_died = plant.signal.is_some();
        let mut summary = Summary::read(&self.out).ok();
        if plant_died || summary.is_none() {
            if let Ok(r) = recover_dir(&self.out) {
                summary = Some(r.summary);
            }
        }
        let warnings = fault::shared_warnings(&procs);
        let interrupted = stop_requested().is_some();
        let steps = summary.as_ref().map_or(0, |s| s.steps);
        let (exit, fault) = fault::verdict(
            first.as_ref(),
            &procs,
            fault::RunState {
                steps,
                interrupted,
                dt: self.dt,
                out: &self.out,
            },
        );
        let fault = fault.map(|f| foreign::name_in(&self.foreign, &f, &procs, steps));
        for p in &mut procs {
            p.stdout.retain(|l| !l.is_empty());
        }
        LaunchOutcome {
            exit,
            fault,
            procs,
            out: self.out,
            summary,
            warnings,
        }
    }
}

/// Every stderr line into `out/launch.log`, for diagnosis: each once, with
/// its process's name once (the processes prefix their own lines; a line
/// without it, such as a panic, gets it here); then how each process ended
/// (`plant-proc: ended with exit 130`).
fn write_log(out: &Path, procs: &[ProcEnd], foreign: &Foreign) {
    let _ = std::fs::create_dir_all(out);
    if let Ok(f) = std::fs::File::create(out.join("launch.log")) {
        let mut f = std::io::BufWriter::new(f);
        for p in procs {
            let name = foreign.of(p.role).map(|c| c.name(p.role));
            for l in &p.stderr {
                let _ = match &name {
                    Some(n) => writeln!(f, "{n}: {l}"),
                    None => writeln!(f, "{}", fault::with_name(l, p.role)),
                };
            }
        }
        for p in procs {
            let how = match (p.code, p.signal) {
                (Some(c), _) => format!("exit {c}"),
                (None, Some(sig)) => format!("signal {sig}"),
                (None, None) => "unknown".to_string(),
            };
            let name = foreign
                .of(p.role)
                .map_or_else(|| p.role.process_name().to_string(), |c| c.name(p.role));
            let _ = writeln!(f, "{name}: ended with {how}");
        }
        let _ = f.flush();
    }
}
