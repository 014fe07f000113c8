//! The harness of the integration tests.
//!
//! Two ways to run the three roles, with the same flags a user writes:
//!
//! - [`mem_run`]: the three nodes as threads of the test process over the
//!   in-memory transport — the protocol in milliseconds;
//! - [`Spec`] → [`Spec::start`] / [`Spec::run`]: the three processes under
//!   the supervisor (`cosim::launch`), for what needs processes (kill,
//!   signals, mismatch, domains, real time).
//!
//! The process binaries belong to other packages, so `env!("CARGO_BIN_EXE_…")`
//! is not available here: [`bins`] finds the three (and `cosim`) in the
//! target folder of the test executable, where `cargo test --workspace`
//! (or `cargo build --workspace`) put them, and refuses, in one line, a
//! missing one or one older than a source file it was built from. Nothing
//! here builds them. Nothing here asserts on wall-clock speed: time bounds
//! are deadlines that only catch hangs.
//!
//! Everything a test makes is removed when the test ends, passed or
//! failed: [`Scratch`] folders, the run folders and iceoryx2 domains of a
//! [`Spec`], the processes of [`Started`] (killed if still running).
//! `COSIM_TEST_KEEP=1` keeps the folders and says where they are.
//!
//! Two tools are built on the harness: [`campaign`], the seeded fault
//! campaign (`scripts/faults.sh`; its short version is in the fault
//! tests), and [`soak`], the long real-time run sampled for memory and
//! descriptor growth (`scripts/soak.sh`). Their checks return typed
//! results instead of panicking.

pub mod campaign;
pub mod soak;

use cosim::launch::{Bins, LaunchOutcome, LaunchSpec, Running};
use plant_proc::node::outcome::Outcome;
use plant_proc::node::PlantConfig;
use shared_types::record::log::LogView;
use shared_types::record::Summary;
use shared_types::ring::Stage;
use shared_types::runtime::hygiene::Applied;
use shared_types::runtime::process::{settle_wait, Context};
use shared_types::runtime::stage::{self, StageConfig, StageReport};
use shared_types::runtime::transport::mem::{Mem, MemDomain};
use shared_types::runtime::NodeError;
use shared_types::services::Role;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

/// The flags of the three processes, parsed as `cosim launch` parses them.
pub use cosim::launch::ProcessFlags as Flags;

/// `target/<profile>` of the running test executable.
pub fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("current_exe");
    let deps = exe.parent().expect("test exe has a folder");
    if deps.file_name().is_some_and(|n| n == "deps") {
        deps.parent().expect("deps has a parent").to_path_buf()
    } else {
        deps.to_path_buf()
    }
}

/// The three executables (and `cosim`) of this build, found once per
/// test executable; a missing or stale one is a one-line panic saying how
/// to build it.
pub fn bins() -> &'static Bins {
    static BINS: OnceLock<Result<Bins, String>> = OnceLock::new();
    let found = BINS.get_or_init(|| {
        let dir = profile_dir();
        let b = Bins::in_dir(&dir);
        for p in [&b.plant, &b.ctrl, &b.act, &dir.join("cosim")] {
            fresh(p)?;
        }
        Ok(b)
    });
    found.as_ref().unwrap_or_else(|e| panic!("{e}"))
}

/// Whether executable `exe` exists and is not older than any file cargo
/// built it from (its dep-info, `exe.d`); if not, one line saying so.
fn fresh(exe: &Path) -> Result<(), String> {
    let build = "build them with `cargo build --release --workspace` (or run `cargo test --workspace --release`)";
    let mtime = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified());
    let built = mtime(exe).map_err(|e| format!("missing {} ({e}): {build}", exe.display()))?;
    let deps = std::fs::read_to_string(exe.with_extension("d")).unwrap_or_default();
    // `target: dep dep ...`, a space inside a path escaped as `\ `.
    let list = deps.split_once(": ").map_or("", |(_, l)| l);
    let mut path = String::new();
    let mut chars = list.chars().chain(std::iter::once('\n')).peekable();
    while let Some(c) = chars.next() {
        match c {
            '\\' if chars.peek() == Some(&' ') => path.push(' '),
            ' ' | '\n' => {
                let src = Path::new(&path);
                if !path.is_empty() && mtime(src).is_ok_and(|t| t > built) {
                    return Err(format!(
                        "{} is older than {}: {build}",
                        exe.display(),
                        src.display()
                    ));
                }
                path.clear();
            }
            c => path.push(c),
        }
    }
    Ok(())
}

/// The `cosim` executable next to the processes.
pub fn cosim_bin() -> PathBuf {
    bins();
    profile_dir().join("cosim")
}

/// A domain no other test (or run) uses.
pub fn unique_domain(tag: &str) -> String {
    use std::sync::atomic::{AtomicU32, Ordering};
    static N: AtomicU32 = AtomicU32::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    let tag: String = tag
        .chars()
        .rev()
        .take(16)
        .collect::<Vec<_>>()
        .into_iter()
        .rev()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect();
    format!(
        "t-{tag}-{}-{}-{nanos}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    )
}

/// Whether `COSIM_TEST_KEEP` asks to keep the folders of the tests.
fn keep() -> bool {
    std::env::var_os("COSIM_TEST_KEEP").is_some_and(|v| !v.is_empty() && v != "0")
}

/// A fresh, empty folder under the system temp dir (`cosim-tests-TAG-…`),
/// removed with all it holds when dropped, also when the test panics
/// (`COSIM_TEST_KEEP=1` keeps it and prints where).
#[derive(Debug)]
pub struct Scratch(tempfile::TempDir);

impl Scratch {
    /// A new folder whose name holds `tag`.
    pub fn new(tag: &str) -> Scratch {
        let d = tempfile::Builder::new()
            .prefix(&format!("cosim-tests-{tag}-"))
            .disable_cleanup(keep())
            .tempdir()
            .unwrap_or_else(|e| panic!("cannot create a folder for {tag}: {e}"));
        Scratch(d)
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        self.0.path()
    }

    /// `path/p`.
    pub fn join(&self, p: impl AsRef<Path>) -> PathBuf {
        self.0.path().join(p)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if keep() {
            eprintln!("kept {}", self.path().display());
        }
    }
}

/// Run `cmd` to its end (stdin and stdout closed): `Ok` if it succeeded,
/// else the command, how it ended and the last line of its stderr.
pub fn run_ok(cmd: &mut Command) -> Result<(), String> {
    let out = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .output()
        .map_err(|e| format!("{cmd:?}: {e}"))?;
    if out.status.success() {
        return Ok(());
    }
    let err = String::from_utf8_lossy(&out.stderr);
    Err(format!(
        "{cmd:?} failed ({}): {}",
        out.status,
        err.trim().lines().last().unwrap_or("")
    ))
}

/// Flags as owned strings.
pub fn flags(a: &[&str]) -> Vec<String> {
    a.iter().map(|s| s.to_string()).collect()
}

/// A run of the three processes under the supervisor. Its folder (if it
/// made one) and its domain's iceoryx2 files are removed when the last
/// clone is dropped.
#[derive(Debug, Clone)]
pub struct Spec {
    /// Flags for all three (scenario, mode, ...), as a user writes them.
    pub args: Vec<String>,
    /// The run folder.
    pub out: PathBuf,
    /// The domain.
    pub domain: String,
    _owned: Arc<Owned>,
}

/// What a [`Spec`] removes when it goes: its scratch folder and its domain.
#[derive(Debug)]
struct Owned {
    _scratch: Option<Scratch>,
    domain: String,
}

impl Drop for Owned {
    fn drop(&mut self) {
        cosim::launch::cleanup_domain(&self.domain);
    }
}

impl Spec {
    /// `args` in a fresh domain and run folder.
    pub fn new(tag: &str, args: &[&str]) -> Spec {
        let s = Scratch::new(tag);
        let mut spec = Spec::at(flags(args), s.join("run"), unique_domain(tag));
        spec._owned = Arc::new(Owned {
            _scratch: Some(s),
            domain: spec.domain.clone(),
        });
        spec
    }

    /// `args` with run folder `out` (not removed after) in `domain`
    /// (cleaned after).
    pub fn at(args: Vec<String>, out: PathBuf, domain: String) -> Spec {
        Spec {
            args,
            out,
            _owned: Arc::new(Owned {
                _scratch: None,
                domain: domain.clone(),
            }),
            domain,
        }
    }

    /// The same flags and run folder in the domain of `other` (which
    /// cleans it).
    pub fn in_domain_of(mut self, other: &Spec) -> Spec {
        self.domain = other.domain.clone();
        self
    }

    /// The parsed flags (domain and run folder added).
    pub(crate) fn flags(&self) -> Flags {
        self.try_flags().unwrap_or_else(|e| panic!("{e}"))
    }

    /// [`Self::flags`], a bad flag as one line.
    pub(crate) fn try_flags(&self) -> Result<Flags, String> {
        let mut a = self.args.clone();
        a.extend(["--domain".into(), self.domain.clone()]);
        a.extend(["--out".into(), self.out.display().to_string()]);
        Flags::parse_args(&a)
    }

    /// The supervisor's spec.
    pub fn launch_spec(&self) -> LaunchSpec {
        self.try_launch_spec().unwrap_or_else(|e| panic!("{e}"))
    }

    /// [`Self::launch_spec`], a bad flag as one line.
    pub fn try_launch_spec(&self) -> Result<LaunchSpec, String> {
        self.try_flags().map(Flags::into_spec)
    }

    /// Start the three (killed if the test ends before they do).
    pub fn start(&self) -> Started {
        Started(Some(
            self.start_with(bins())
                .unwrap_or_else(|e| panic!("cannot launch: {e}")),
        ))
    }

    /// Start the three executables of `bins`; any failure is one line.
    pub fn start_with(&self, bins: &Bins) -> Result<Running, String> {
        self.try_launch_spec()?.start(bins)
    }

    /// Run the three to the end.
    pub fn run(&self) -> LaunchOutcome {
        self.start().wait()
    }

    /// [`Spec::run`] a run that must succeed ([`assert_ok`]).
    pub fn run_ok(&self) -> LaunchOutcome {
        let o = self.run();
        assert_ok(&o);
        o
    }

    /// The trace the plant wrote.
    pub fn trace(&self) -> Vec<u8> {
        trace(&self.out)
    }

    /// The summary the plant wrote.
    pub fn summary(&self) -> Summary {
        summary(&self.out)
    }
}

/// The three processes of a [`Spec`] while they run; dropped before they
/// ended (a test that failed), they are killed and reaped.
#[derive(Debug)]
pub struct Started(Option<Running>);

impl Started {
    /// Wait for the three to end, as the supervisor does.
    pub fn wait(mut self) -> LaunchOutcome {
        self.0.take().expect("running until waited for").wait()
    }
}

impl std::ops::Deref for Started {
    type Target = Running;
    fn deref(&self) -> &Running {
        self.0.as_ref().expect("running until waited for")
    }
}

impl Drop for Started {
    fn drop(&mut self) {
        if let Some(r) = self.0.take() {
            r.signal_all(libc::SIGKILL);
            let _ = r.wait();
        }
    }
}

/// Panic with every process's stderr unless the launch exited 0.
pub fn assert_ok(o: &LaunchOutcome) {
    if o.exit != 0 {
        let mut s = format!("launch exited {} ({:?})\n", o.exit, o.fault);
        for p in &o.procs {
            s += &format!(
                "{} code {:?} signal {:?}: {}\n",
                p.role.process_name(),
                p.code,
                p.signal,
                p.stderr.join(" | ")
            );
        }
        panic!("{s}");
    }
}

/// `dir/trace.csv`.
pub fn trace(dir: &Path) -> Vec<u8> {
    std::fs::read(dir.join("trace.csv"))
        .unwrap_or_else(|e| panic!("{}: {e}", dir.join("trace.csv").display()))
}

/// `dir/summary.json`.
pub fn summary(dir: &Path) -> Summary {
    Summary::read(dir).unwrap_or_else(|e| panic!("{e}"))
}

/// The flags of most tests' runs: `--scenario example2 --seed SEED
/// --duration D` [s], then `more`.
pub fn example2<'a>(seed: &'a str, duration: &'a str, more: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec![
        "--scenario",
        "example2",
        "--seed",
        seed,
        "--duration",
        duration,
    ];
    a.extend_from_slice(more);
    a
}

/// `args` followed by `more`.
pub fn extended<'a>(args: &[&'a str], more: &[&'a str]) -> Vec<&'a str> {
    [args, more].concat()
}

/// The in-process replay of run folder `run`: the [`reference()`] trace of
/// `args` with `--latency replay:RUN`.
pub fn replay(args: &[&str], run: &Path) -> Vec<u8> {
    let latency = format!("replay:{}", run.display());
    reference(&extended(args, &["--latency", &latency]))
}

/// `cosim sim --latency replay:RUN --out OUT` as a user types it: its exit
/// code and stderr.
pub fn sim_replay(run: &Path, out: &Path) -> (Option<i32>, String) {
    let latency = format!("replay:{}", run.display());
    let o = Command::new(cosim_bin())
        .args(["sim", "--latency", &latency, "--out"])
        .arg(out)
        .output()
        .expect("runs cosim sim");
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// The flags that replay `latency` (`replay:DIR`) over the ring in
/// lockstep, each u acting from its recorded arrival: how a real-time run
/// is replayed through the processes.
pub fn lockstep_replay(latency: &str) -> [&str; 6] {
    [
        "--mode",
        "lockstep",
        "--latency",
        latency,
        "--actuation",
        "arrival",
    ]
}

/// The in-process trace of `args` (scenario flags, --latency, --actuation).
pub fn reference(args: &[&str]) -> Vec<u8> {
    let dir = Scratch::new("ref");
    reference_in(args, &dir.join("out")).unwrap_or_else(|e| panic!("{e}"))
}

/// [`reference()`] run in folder `out` (removed after); any failure (a bad
/// flag, a replay that cannot be built) is one line.
pub fn reference_in(args: &[&str], out: &Path) -> Result<Vec<u8>, String> {
    let f = Flags::parse_args(&flags(args))?;
    let s = f
        .common
        .scenario
        .load()
        .map_err(|e| format!("scenario: {e}"))?;
    let cfg = plant_proc::WorldConfig {
        actuation: f.plant.actuation.as_deref().map(str::parse).transpose()?,
        latency: f.plant.latency.as_deref().unwrap_or("none").parse()?,
    };
    let run = cosim::run_in_process(&s, &cfg, out)
        .map_err(|e| format!("in-process run: {e:#}"))
        .and_then(|_| {
            std::fs::read(out.join("trace.csv"))
                .map_err(|e| format!("{}: {e}", out.join("trace.csv").display()))
        });
    let _ = std::fs::remove_dir_all(out);
    run
}

/// Rows of a trace (lines minus the header).
pub fn rows(trace: &[u8]) -> usize {
    trace
        .iter()
        .filter(|b| **b == b'\n')
        .count()
        .saturating_sub(1)
}

/// Panic unless `part` is `full` cut after a whole row (header included).
pub fn assert_prefix(part: &[u8], full: &[u8]) {
    if let Err(e) = check_prefix(part, full) {
        panic!("{e}");
    }
}

/// Whether `part` is `full` cut after a whole row (header included); if
/// not, one line saying where they part.
pub(crate) fn check_prefix(part: &[u8], full: &[u8]) -> Result<(), String> {
    if part.len() > full.len() || full[..part.len()] != *part {
        let at = part
            .iter()
            .zip(full)
            .position(|(a, b)| a != b)
            .unwrap_or(part.len().min(full.len()));
        return Err(format!(
            "partial trace ({} bytes, {} rows) is not a prefix of the reference ({} bytes, {} rows): first difference in line {}",
            part.len(),
            rows(part),
            full.len(),
            rows(full),
            part[..at].iter().filter(|b| **b == b'\n').count() + 1
        ));
    }
    if part.last() != Some(&b'\n') {
        return Err("partial trace does not end with a whole row".into());
    }
    Ok(())
}

/// Byte equality with a helpful message (first differing line).
pub fn assert_same_trace(got: &[u8], want: &[u8], what: &str) {
    if got == want {
        return;
    }
    let g = String::from_utf8_lossy(got);
    let w = String::from_utf8_lossy(want);
    for (i, (a, b)) in g.lines().zip(w.lines()).enumerate() {
        if a != b {
            panic!(
                "{what}: traces differ at line {}:\n  got  {a}\n  want {b}",
                i + 1
            );
        }
    }
    panic!(
        "{what}: traces differ in length: {} vs {} rows",
        rows(got),
        rows(want)
    );
}

/// What an in-memory run produced.
#[derive(Debug)]
pub struct MemRun {
    /// The plant's outcome.
    pub plant: Outcome,
    /// The controller's loop.
    pub ctrl: (StageReport, Result<(), NodeError>),
    /// The actuator's loop.
    pub act: (StageReport, Result<(), NodeError>),
    /// The run folder.
    pub out: PathBuf,
    /// Its parent, removed with the run.
    _dir: Scratch,
}

impl MemRun {
    /// The trace.
    pub fn trace(&self) -> Vec<u8> {
        trace(&self.out)
    }
}

fn context(role: Role, f: &Flags) -> Context {
    let (wait, _) = settle_wait(f.common.wait(role), false);
    Context {
        role,
        hygiene: Applied::none(),
        wait,
    }
}

/// Run the three nodes as threads over the in-memory transport with the
/// flags `args` (as a user writes them; no hygiene is applied).
pub fn mem_run(tag: &str, args: &[&str]) -> MemRun {
    mem_run_stalled(tag, args, None)
}

/// A stall of the controller: on sample `at` it waits until the plant has
/// committed `steps` more steps (progress, not time), then steps on.
#[derive(Debug, Clone, Copy)]
pub struct Stall {
    /// The sample the controller stalls on.
    pub at: u64,
    /// Steps the plant commits meanwhile.
    pub steps: u64,
}

/// A stage that stalls as [`Stall`] says, reading the plant's progress from
/// its record in `out`.
struct Stalled<S> {
    inner: S,
    stall: Stall,
    out: PathBuf,
}

impl<S: Stage> Stage for Stalled<S> {
    type In = S::In;
    type Out = S::Out;
    const ROLE: Role = S::ROLE;

    fn process(&mut self, input: &Self::In, out: &mut Self::Out) {
        use shared_types::wire::HasHeader;
        if input.header().k == self.stall.at {
            let committed = || LogView::open(&self.out).map_or(0, |v| v.committed());
            let until = committed() + self.stall.steps;
            let start = std::time::Instant::now();
            // Bounded, so that a plant that stopped cannot hang the test.
            while committed() < until && start.elapsed() < Duration::from_secs(60) {
                std::thread::sleep(Duration::from_micros(200));
            }
        }
        self.inner.process(input, out)
    }
}

/// [`mem_run`] with the controller stalled as `stall` says (a forced
/// miss whatever the speed of the machine).
pub fn mem_run_stalled(tag: &str, args: &[&str], stall: Option<Stall>) -> MemRun {
    let dir = Scratch::new(tag);
    let out = dir.join("mem");
    let f = Spec::at(flags(args), out.clone(), unique_domain(tag)).flags();
    let domain = MemDomain::new();
    let peer = |role: Role| {
        let f = f.clone();
        let domain = domain.clone();
        let out = out.clone();
        std::thread::spawn(move || -> (StageReport, Result<(), NodeError>) {
            let ctx = context(role, &f);
            let s = match f.common.scenario.load() {
                Ok(s) => s,
                Err(e) => return (StageReport::default(), Err(e.into())),
            };
            let cfg = match StageConfig::from_args(&f.common, &f.peer, &ctx, &s) {
                Ok(c) => c,
                Err(e) => return (StageReport::default(), Err(e)),
            };
            let opts = match f.common.transport_options(role, ctx.wait) {
                Ok(o) => o,
                Err(e) => return (StageReport::default(), Err(e)),
            };
            let tr = match Mem::open(&domain, &opts) {
                Ok(t) => t,
                Err(e) => return (StageReport::default(), Err(e)),
            };
            match role {
                Role::Ctrl => {
                    let inner = ctrl_proc::CtrlStage::from_scenario(&s);
                    match stall {
                        Some(stall) => stage::run(tr, &cfg, Stalled { inner, stall, out }),
                        None => stage::run(tr, &cfg, inner),
                    }
                }
                _ => stage::run(tr, &cfg, hysteresis_proc::ActStage::from_scenario(&s)),
            }
        })
    };
    let ctrl = peer(Role::Ctrl);
    let act = peer(Role::Actuator);
    let ctx = context(Role::Plant, &f);
    let cfg = PlantConfig::from_args(&f.common, &f.plant, &ctx).expect("plant config");
    let opts = plant_proc::node::mem_options(&cfg);
    let tr = Mem::open(&domain, &opts).expect("mem transport");
    let plant = plant_proc::node::run_with(tr, &cfg).expect("plant run");
    let ctrl = ctrl.join().expect("controller thread");
    let act = act.join().expect("actuator thread");
    MemRun {
        plant,
        ctrl,
        act,
        out,
        _dir: dir,
    }
}

/// Wait (by progress, not time) until the plant committed `steps` steps.
pub fn wait_for_steps(r: &Running, steps: u64, deadline: Duration) {
    if let Err(e) = until_steps(r, steps, deadline) {
        panic!("{e}");
    }
}

/// Wait (by progress) until the plant committed `steps` steps; fails with
/// one line if a process ended first or `deadline` passed first.
pub fn until_steps(r: &Running, steps: u64, deadline: Duration) -> Result<(), String> {
    let start = std::time::Instant::now();
    let roles = Role::ALL;
    loop {
        let c = r.committed();
        if c >= steps {
            return Ok(());
        }
        if let Some(gone) = roles
            .iter()
            .find(|role| !shared_types::runtime::signals::process_alive(r.pid(**role)))
        {
            return Err(format!(
                "{} ended at step {c}, before step {steps}",
                gone.process_name()
            ));
        }
        if start.elapsed() >= deadline {
            return Err(format!(
                "the run made no progress in {deadline:?} (step {c} of {steps})"
            ));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// `cosim launch ARGS --no-status --out OUT`, Ctrl-C to it once the record
/// in `out` has `steps` committed steps — by progress, failing after
/// `progress` without it or if it ends first — then how it ended and its
/// stderr (failing 30 s after the signal).
pub fn interrupt_launch<S: AsRef<std::ffi::OsStr>>(
    args: impl IntoIterator<Item = S>,
    out: &Path,
    steps: u64,
    progress: Duration,
) -> (std::process::ExitStatus, String) {
    let mut child = Command::new(cosim_bin())
        .arg("launch")
        .args(args)
        .args(["--no-status", "--out"])
        .arg(out)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("runs cosim launch");
    let start = Instant::now();
    while LogView::open(out).map_or(0, |v| v.committed()) < steps {
        if let Ok(Some(st)) = child.try_wait() {
            let o = child.wait_with_output().expect("output");
            panic!(
                "cosim launch ended before step {steps}: {st}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
        }
        if start.elapsed() > progress {
            let _ = child.kill();
            let _ = child.wait();
            panic!("no progress in {progress:?}");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    // SAFETY: kill(2) on our own child, not yet reaped.
    unsafe {
        libc::kill(child.id() as i32, libc::SIGINT);
    }
    let at = Instant::now();
    while child.try_wait().ok().flatten().is_none() {
        if at.elapsed() > Duration::from_secs(30) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("cosim launch did not end 30 s after Ctrl-C");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let o = child.wait_with_output().expect("cosim launch's output");
    (o.status, String::from_utf8_lossy(&o.stderr).into_owned())
}
