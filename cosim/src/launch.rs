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

use shared_types::record::log::LogView;
use shared_types::record::summary::EndedBy;
use shared_types::record::{RunMode, Summary};
use shared_types::runtime::args::{CommonArgs, Mode, PeerArgs, PlantArgs};
use shared_types::runtime::exit_code;
use shared_types::runtime::wait::WaitStrategy;
use shared_types::services::{Role, DOMAIN_PREFIX};
use std::io::{BufRead, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicI32, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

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
    pub fn beside_me() -> Result<Bins, String> {
        let exe = std::env::current_exe().map_err(|e| format!("cannot find myself: {e}"))?;
        let mut dir = exe
            .parent()
            .ok_or("the executable has no folder")?
            .to_path_buf();
        if dir.file_name().is_some_and(|n| n == "deps") {
            if let Some(p) = dir.parent() {
                dir = p.to_path_buf();
            }
        }
        let b = Bins::in_dir(&dir);
        for p in [&b.plant, &b.ctrl, &b.act] {
            if !p.is_file() {
                return Err(format!(
                    "missing {} (build the three: cargo build --release -p plant-proc -p ctrl-proc -p hysteresis-proc)",
                    p.display()
                ));
            }
        }
        Ok(b)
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
    pub fn parse_args(args: &[String]) -> Result<ProcessFlags, String> {
        use clap::Parser;
        let v = std::iter::once("cosim".to_string()).chain(args.iter().cloned());
        ProcessFlags::try_parse_from(v).map_err(|e| {
            let text = e.to_string();
            let first = text.lines().next().unwrap_or("").trim();
            format!("bad flags {args:?}: {first}")
        })
    }

    /// The spec of a launch of these flags with the mode's default waits,
    /// placement and priorities, a made-up domain and no status line.
    pub fn into_spec(self) -> LaunchSpec {
        LaunchSpec {
            common: self.common,
            plant: self.plant,
            peer: self.peer,
            plant_wait: None,
            pin: None,
            prio: None,
            generated_domain: true,
            status: false,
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
pub fn parse_prio(s: &str) -> Result<[i32; 3], String> {
    let parts: Vec<&str> = s.split(':').collect();
    let prio = |p: &str| -> Result<i32, String> {
        match p.trim().parse::<i32>() {
            Ok(v) if (1..=99).contains(&v) => Ok(v),
            _ => Err(format!(
                "--prio `{s}`: `{p}` is not a SCHED_FIFO priority in 1..=99"
            )),
        }
    };
    match parts[..] {
        [p, c, a] => Ok([prio(p)?, prio(c)?, prio(a)?]),
        _ => Err(format!("--prio `{s}`: expected P:C:A, e.g. 81:80:80")),
    }
}

/// Parse `--pin P:C:A` (each a comma-separated CPU list).
pub fn parse_pin(s: &str) -> Result<[Vec<usize>; 3], String> {
    let parts: Vec<&str> = s.split(':').collect();
    if parts.len() != 3 {
        return Err(format!("--pin `{s}`: expected P:C:A, e.g. 0:1:1"));
    }
    let list = |p: &str| -> Result<Vec<usize>, String> {
        p.split(',')
            .map(|c| {
                c.trim()
                    .parse::<usize>()
                    .map_err(|_| format!("--pin `{s}`: `{c}` is not a CPU number"))
            })
            .collect()
    };
    Ok([list(parts[0])?, list(parts[1])?, list(parts[2])?])
}

impl LaunchSpec {
    /// The run folder the plant will write.
    pub fn out_dir(&self) -> Result<PathBuf, String> {
        if let Some(o) = &self.plant.out {
            return Ok(o.clone());
        }
        let s = self.common.scenario.load().map_err(|e| e.to_string())?;
        Ok(PathBuf::from(format!(
            "runs/{}-seed{}-{}",
            s.name, s.sim.seed, self.common.mode
        )))
    }

    fn args(&self, role: Role, out: &Path) -> Vec<String> {
        let mut a = self.common.to_args_shared();
        let wait = match role {
            Role::Plant => self.plant_wait.or(self.common.wait),
            _ => self.common.wait,
        };
        if let Some(w) = wait {
            a.extend(["--wait".into(), w.to_string()]);
        }
        let mut hy = self.common.hygiene.clone();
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
        a.extend(hy.to_args());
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

    /// Start the three (controller and actuator first).
    pub fn start(&self, bins: &Bins) -> Result<Running, String> {
        let out = self.out_dir()?;
        let mut children = Vec::new();
        for role in [Role::Ctrl, Role::Actuator, Role::Plant] {
            let child = Command::new(bins.of(role))
                .args(self.args(role, &out))
                .stdin(Stdio::null())
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .map_err(|e| format!("cannot start {}: {e}", bins.of(role).display()));
            match child {
                Ok(c) => children.push((role, c)),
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
        })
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
}

/// How one process ended.
#[derive(Debug, Clone)]
pub struct ProcEnd {
    /// Which.
    pub role: Role,
    /// Exit code, if it exited.
    pub code: Option<i32>,
    /// Signal, if one killed it.
    pub signal: Option<i32>,
    /// Its stderr lines.
    pub stderr: Vec<String>,
    /// Its stdout lines.
    pub stdout: Vec<String>,
    /// When it ended, after the start.
    pub after: Duration,
}

/// How the launch ended.
#[derive(Debug, Clone)]
pub struct LaunchOutcome {
    /// The supervisor's exit code.
    pub exit: u8,
    /// The one line naming the fault, if there was one.
    pub fault: Option<String>,
    /// Each process (plant, controller, actuator).
    pub procs: Vec<ProcEnd>,
    /// The run folder.
    pub out: PathBuf,
    /// The run's summary, if one was written (or recovered).
    pub summary: Option<Summary>,
    /// Warnings of the processes, each once.
    pub warnings: Vec<String>,
}

impl LaunchOutcome {
    /// The process of `role`.
    pub fn proc(&self, role: Role) -> &ProcEnd {
        &self.procs[match role {
            Role::Plant => 0,
            Role::Ctrl => 1,
            Role::Actuator => 2,
        }]
    }
}

/// The signal the supervisor received (SIGINT/SIGTERM), 0 if none.
static SUPERVISOR_SIGNAL: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_signal(sig: libc::c_int) {
    SUPERVISOR_SIGNAL.store(sig, Ordering::Relaxed);
}

/// Catch SIGINT/SIGTERM in the supervisor (they are forwarded).
pub fn catch_signals() {
    for sig in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: a handler that only stores an atomic.
        unsafe {
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = on_signal as *const () as libc::sighandler_t;
            libc::sigemptyset(&mut sa.sa_mask);
            libc::sigaction(sig, &sa, std::ptr::null_mut());
        }
    }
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
                // SAFETY: kill(2) on our own child.
                unsafe {
                    libc::kill(p.child.id() as i32, sig);
                }
            }
        }
    }

    /// Wait for all three, stopping them as the module doc says.
    pub fn wait(mut self) -> LaunchOutcome {
        let mut first: Option<(Role, ExitStatus, Duration, u64)> = None;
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
            let sig = SUPERVISOR_SIGNAL.load(Ordering::Relaxed);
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
                    let (st, at) = p.ended.unwrap_or_else(|| unreachable!("filtered"));
                    let committed = self.committed().max(seen);
                    first = Some((p.role, st, at, committed));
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

    fn finish(self, first: Option<(Role, ExitStatus, Duration, u64)>) -> LaunchOutcome {
        use std::os::unix::process::ExitStatusExt;
        let take = |l: &Lines| l.lock().map(|v| v.clone()).unwrap_or_default();
        let mut procs: Vec<ProcEnd> = [Role::Plant, Role::Ctrl, Role::Actuator]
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
        // Every stderr line into the run folder, for diagnosis, and how
        // each process ended.
        let _ = std::fs::create_dir_all(&self.out);
        if let Ok(mut f) = std::fs::File::create(self.out.join("launch.log")) {
            for p in &procs {
                for l in &p.stderr {
                    let _ = writeln!(f, "{}: {l}", p.role.process_name());
                }
            }
            for p in &procs {
                let how = match (p.code, p.signal) {
                    (Some(c), _) => format!("exit {c}"),
                    (None, Some(sig)) => format!("signal {sig}"),
                    (None, None) => "unknown".to_string(),
                };
                let _ = writeln!(f, "{}: ended with {how}", p.role.process_name());
            }
        }
        if self.generated_domain {
            cleanup_domain(&self.domain);
        }
        let plant = &procs[0];
        let plant_died = plant.signal.is_some();
        let mut summary = Summary::read(&self.out).ok();
        if plant_died || summary.is_none() {
            if let Ok(r) = recover(&self.out) {
                summary = Some(r.summary);
            }
        }
        let warnings = shared_warnings(&procs);
        let interrupted = SUPERVISOR_SIGNAL.load(Ordering::Relaxed) != 0;
        // A process stopped by a signal sent to it alone (not through us):
        // a fault to name, with the signal it says it got.
        let alone = if interrupted {
            None
        } else {
            interrupted_alone(&procs)
        };
        let (exit, fault) = match first {
            None => (0, None),
            Some((first_role, st, _at, committed_then)) => {
                let steps = summary.as_ref().map_or(0, |s| s.steps);
                let role = match (st.code(), alone) {
                    (Some(130), Some((who, _))) => who,
                    _ => blamed(&procs, first_role),
                };
                let p = procs.iter().find(|p| p.role == role);
                let how = match (st.signal(), st.code()) {
                    (Some(sig), _) => format!(
                        "{} was killed by signal {sig} ({})",
                        role.process_name(),
                        signal_name(sig)
                    ),
                    (None, Some(3)) => format!("{} reported a divergence", role.process_name()),
                    (None, Some(130)) => match alone {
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
                        fmt_t(at as f64 * self.dt),
                        if steps == 0 {
                            "none".to_string()
                        } else {
                            thousands(steps - 1)
                        },
                        self.out.display()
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
                    && (st.code() == Some(3) || (st.code() == Some(130) && alone.is_none()));
                (code, (!quiet).then_some(line))
            }
        };
        let exit = if interrupted {
            exit_code::INTERRUPTED
        } else {
            exit
        };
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

fn fmt_t(t: f64) -> String {
    let s = format!("{t:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

fn strip_name(line: &str, role: Role) -> String {
    line.strip_prefix(&format!("{}: ", role.process_name()))
        .unwrap_or(line)
        .to_string()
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
    [Role::Plant, Role::Ctrl, Role::Actuator]
        .into_iter()
        .find(|peer| {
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
        .filter(|p| p.code == Some(exit_code::INTERRUPTED as i32))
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
fn shared_warnings(procs: &[ProcEnd]) -> Vec<String> {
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

/// Remove what iceoryx2 keeps of a domain after its last process left.
pub fn cleanup_domain(domain: &str) {
    let prefix = format!("{DOMAIN_PREFIX}{domain}_");
    let root = shared_types::services::iceoryx2_root();
    for dir in ["/dev/shm", root.as_str()] {
        if let Ok(rd) = std::fs::read_dir(dir) {
            for e in rd.flatten() {
                if e.file_name().to_string_lossy().starts_with(&prefix) {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
    }
    let _ = std::fs::remove_dir_all(std::env::temp_dir().join(format!("cosim-uds-{domain}")));
}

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
pub fn recover(dir: &Path) -> Result<Recovered, String> {
    let (info, r) = shared_types::record::log::render(dir).map_err(|e| e.to_string())?;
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
            if info.meta.mode == RunMode::Realtime {
                "arrival"
            } else {
                "ideal"
            },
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
    s.write(dir)
        .map_err(|e| format!("cannot write {}: {e}", dir.join("summary.json").display()))?;
    Ok(Recovered {
        committed: r.committed,
        finished: info.finished,
        summary: s,
    })
}

/// The live status line of a real-time run (once a second, on a terminal).
struct StatusLine {
    on: bool,
    dt: f64,
    last: Instant,
    shown: bool,
    prev: Option<(Instant, u64)>,
}

impl StatusLine {
    fn new(on: bool, dt: f64) -> Self {
        StatusLine {
            on: on && std::io::stdout().is_terminal(),
            dt,
            last: Instant::now(),
            shown: false,
            prev: None,
        }
    }

    fn tick(&mut self, out: &Path) {
        if !self.on || self.last.elapsed() < Duration::from_secs(1) {
            return;
        }
        self.last = Instant::now();
        let Ok(v) = LogView::open(out) else { return };
        let info = v.info();
        let c = info.committed;
        if c == 0 {
            return;
        }
        let now = Instant::now();
        let rtf = self.prev.map_or(0.0, |(t, k)| {
            (c.saturating_sub(k)) as f64 * self.dt / now.duration_since(t).as_secs_f64().max(1e-9)
        });
        self.prev = Some((now, c));
        // The last second of simulated time at this rate.
        let per_s = if info.meta.period_ns > 0 {
            (1e9 / info.meta.period_ns as f64) as u64
        } else {
            1000
        };
        let from = c.saturating_sub(per_s.max(1));
        let mut lat: Vec<u64> = Vec::with_capacity((c - from) as usize);
        let mut misses = 0u64;
        for j in 0..c {
            let a = v.actuator_arrival(j);
            let step_end = (j + 1) * info.meta.dt_ns;
            if !matches!(a, Some((at, _)) if at < step_end) {
                misses += 1;
            }
            if j >= from {
                if let Some((_, l)) = a {
                    lat.push(l);
                }
            }
        }
        lat.sort_unstable();
        let q = |p: f64| -> f64 {
            if lat.is_empty() {
                0.0
            } else {
                lat[((lat.len() - 1) as f64 * p).round() as usize] as f64 / 1000.0
            }
        };
        let line = format!(
            "\r t = {:.1} s   RTF {:.3}   misses {} ({:.3} %)   loop p50 {:.1} µs   p99 {:.1} µs   ",
            c as f64 * self.dt,
            rtf,
            misses,
            100.0 * misses as f64 / c as f64,
            q(0.5),
            q(0.99)
        );
        let mut o = std::io::stdout().lock();
        let _ = o.write_all(line.as_bytes());
        let _ = o.flush();
        self.shown = true;
    }

    fn clear(&mut self) {
        if self.shown {
            let mut o = std::io::stdout().lock();
            let _ = o.write_all(b"\r\x1b[2K");
            let _ = o.flush();
        }
    }
}

/// CPUs this machine has online.
pub fn cpu_count() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}
