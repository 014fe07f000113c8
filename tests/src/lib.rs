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
//! is not available here: [`bins`] derives the target folder from the test
//! executable and builds the three (and `cosim`) once per test binary (a
//! no-op when `cargo test --workspace` already built them;
//! `COSIM_TEST_NO_BUILD=1` skips it). Nothing here asserts on wall-clock
//! speed: time bounds are deadlines that only catch hangs.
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
use shared_types::record::Summary;
use shared_types::runtime::hygiene::Applied;
use shared_types::runtime::process::{settle_wait, Context};
use shared_types::runtime::stage::{self, StageConfig, StageReport};
use shared_types::runtime::transport::mem::{Mem, MemDomain};
use shared_types::runtime::NodeError;
use shared_types::services::Role;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::time::Duration;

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

/// The three executables (and `cosim`), built once per test executable.
pub fn bins() -> &'static Bins {
    static BINS: OnceLock<Bins> = OnceLock::new();
    BINS.get_or_init(|| {
        let dir = profile_dir();
        let release = dir.file_name().is_some_and(|n| n == "release");
        if std::env::var_os("COSIM_TEST_NO_BUILD").is_none() {
            let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
            let root = Path::new(env!("CARGO_MANIFEST_DIR"))
                .parent()
                .expect("workspace root")
                .to_path_buf();
            let mut cmd = Command::new(cargo);
            cmd.current_dir(&root).args([
                "build",
                "--quiet",
                "-p",
                "plant-proc",
                "-p",
                "ctrl-proc",
                "-p",
                "hysteresis-proc",
                "-p",
                "cosim",
            ]);
            if release {
                cmd.arg("--release");
            }
            if let Some(target) = dir.parent() {
                cmd.env("CARGO_TARGET_DIR", target);
            }
            let st = cmd
                .status()
                .expect("cannot run cargo to build the processes");
            assert!(st.success(), "building the three processes failed: {st}");
        }
        let b = Bins::in_dir(&dir);
        for p in [&b.plant, &b.ctrl, &b.act] {
            assert!(p.exists(), "missing {}", p.display());
        }
        b
    })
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

/// A fresh scratch folder under the system temp dir.
pub fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir()
        .join("cosim-tests")
        .join(unique_domain(tag));
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

/// Flags as owned strings.
pub fn flags(a: &[&str]) -> Vec<String> {
    a.iter().map(|s| s.to_string()).collect()
}

/// A run of the three processes under the supervisor.
#[derive(Debug, Clone)]
pub struct Spec {
    /// Flags for all three (scenario, mode, ...), as a user writes them.
    pub args: Vec<String>,
    /// The run folder.
    pub out: PathBuf,
    /// The domain.
    pub domain: String,
}

impl Spec {
    /// `args` in a fresh domain and run folder.
    pub fn new(tag: &str, args: &[&str]) -> Spec {
        Spec {
            args: flags(args),
            out: scratch(tag).join("run"),
            domain: unique_domain(tag),
        }
    }

    /// The parsed flags (domain and run folder added).
    pub fn flags(&self) -> Flags {
        self.try_flags().unwrap_or_else(|e| panic!("{e}"))
    }

    /// [`Self::flags`], a bad flag as one line.
    pub fn try_flags(&self) -> Result<Flags, String> {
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

    /// Start the three.
    pub fn start(&self) -> Running {
        self.start_with(bins())
            .unwrap_or_else(|e| panic!("cannot launch: {e}"))
    }

    /// Start the three executables of `bins`; any failure is one line.
    pub fn start_with(&self, bins: &Bins) -> Result<Running, String> {
        self.try_launch_spec()?.start(bins)
    }

    /// Run the three to the end.
    pub fn run(&self) -> LaunchOutcome {
        self.start().wait()
    }

    /// The trace the plant wrote.
    pub fn trace(&self) -> Vec<u8> {
        trace(&self.out)
    }

    /// The summary the plant wrote.
    pub fn summary(&self) -> Summary {
        summary(&self.out)
    }

    /// Remove the scratch folder (a failing test keeps it for inspection).
    pub fn done(&self) {
        if let Some(dir) = self.out.parent() {
            let _ = std::fs::remove_dir_all(dir);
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

/// The in-process trace of `args` (scenario flags, --latency, --actuation).
pub fn reference(args: &[&str]) -> Vec<u8> {
    reference_in(args, &scratch("ref")).unwrap_or_else(|e| panic!("{e}"))
}

/// [`reference`] run in folder `out` (removed after); any failure (a bad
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
pub fn check_prefix(part: &[u8], full: &[u8]) -> Result<(), String> {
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
}

impl MemRun {
    /// The trace.
    pub fn trace(&self) -> Vec<u8> {
        trace(&self.out)
    }

    /// Remove the run folder.
    pub fn done(&self) {
        let _ = std::fs::remove_dir_all(&self.out);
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
    let out = scratch(tag).join("mem");
    let f = Spec {
        args: flags(args),
        out: out.clone(),
        domain: unique_domain(tag),
    }
    .flags();
    let domain = MemDomain::new();
    let peer = |role: Role| {
        let f = f.clone();
        let domain = domain.clone();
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
                Role::Ctrl => stage::run(tr, &cfg, ctrl_proc::node::CtrlStage::from_scenario(&s)),
                _ => {
                    let act = hysteresis_proc::BoucWen::from_scenario(&s);
                    stage::run(tr, &cfg, hysteresis_proc::node::ActStage(act))
                }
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
    let roles = [Role::Plant, Role::Ctrl, Role::Actuator];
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
