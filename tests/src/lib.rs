//! Helpers of the integration tests: find (and if needed build) the three
//! process binaries, start them like `scripts/launch.sh` does, collect their
//! exit codes and stderr, and compute in-process reference traces.
//!
//! The binaries belong to other packages, so `env!("CARGO_BIN_EXE_…")` is not
//! available here. [`bins`] derives the target folder from the test
//! executable (`target/<profile>/deps/<test>`), runs
//! `cargo build [--release] -p plant-proc -p ctrl-proc -p hysteresis-proc`
//! once per test binary (a no-op when `cargo test --workspace` already built
//! them; set `COSIM_TEST_NO_BUILD=1` to skip it), and checks they exist.
//!
//! Nothing here asserts on wall-clock speed: time bounds are generous
//! deadlines that only catch hangs.

use shared_types::Overrides;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::{Mutex, MutexGuard, OnceLock};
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

/// The process roles, in the order of [`Outcome::codes`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Proc {
    /// plant-proc.
    Plant = 0,
    /// ctrl-proc.
    Ctrl = 1,
    /// hysteresis-proc.
    Act = 2,
}

impl Proc {
    /// All three.
    pub const ALL: [Proc; 3] = [Proc::Plant, Proc::Ctrl, Proc::Act];

    /// Executable name.
    pub fn name(self) -> &'static str {
        match self {
            Proc::Plant => "plant-proc",
            Proc::Ctrl => "ctrl-proc",
            Proc::Act => "hysteresis-proc",
        }
    }

    fn path(self, b: &Bins) -> &Path {
        match self {
            Proc::Plant => &b.plant,
            Proc::Ctrl => &b.ctrl,
            Proc::Act => &b.act,
        }
    }
}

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

/// The binaries, built once per test executable if needed.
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
            ]);
            if release {
                cmd.arg("--release");
            }
            // Build into the folder the tests run from.
            if let Some(target) = dir.parent() {
                cmd.env("CARGO_TARGET_DIR", target);
            }
            let st = cmd
                .status()
                .expect("cannot run cargo to build the processes");
            assert!(st.success(), "building the three processes failed: {st}");
        }
        let b = Bins {
            plant: dir.join("plant-proc"),
            ctrl: dir.join("ctrl-proc"),
            act: dir.join("hysteresis-proc"),
        };
        for p in [&b.plant, &b.ctrl, &b.act] {
            assert!(p.exists(), "missing {}", p.display());
        }
        b
    })
}

/// Serialises the tests of one test binary: each starts three busy
/// processes and the machine may have two cores.
pub fn serial() -> MutexGuard<'static, ()> {
    static LOCK: Mutex<()> = Mutex::new(());
    LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

/// A domain name no other test (or run) uses.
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
        .take(20)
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

/// Remove the per-domain files iceoryx2 keeps after the last process left
/// (its 16-byte global management segment in /dev/shm).
pub fn cleanup_domain(domain: &str) {
    let prefix = format!("cosim_{domain}_");
    if let Ok(rd) = std::fs::read_dir("/dev/shm") {
        for e in rd.flatten() {
            if e.file_name().to_string_lossy().starts_with(&prefix) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// What to run.
#[derive(Debug, Clone)]
pub struct Spec {
    /// Scenario name or path.
    pub scenario: String,
    /// Seed.
    pub seed: u64,
    /// Duration [s].
    pub duration: f64,
    /// Noise scale override.
    pub noise_scale: Option<f64>,
    /// Domain.
    pub domain: String,
    /// Output folder of the plant.
    pub out: PathBuf,
    /// Peer timeout [s].
    pub timeout: f64,
    /// Extra flags, all processes (e.g. `--transport uds`).
    pub extra: Vec<String>,
}

impl Spec {
    /// A spec with a fresh domain and output folder.
    pub fn new(scenario: &str, seed: u64, duration: f64) -> Self {
        let domain = unique_domain(scenario);
        let out = scratch(&format!("{scenario}-{seed}")).join("lockstep");
        Spec {
            scenario: scenario.into(),
            seed,
            duration,
            noise_scale: None,
            domain,
            out,
            timeout: 30.0,
            extra: Vec::new(),
        }
    }

    /// The command-line flags for one process.
    pub fn args(&self, p: Proc) -> Vec<String> {
        let mut a = vec![
            "--scenario".into(),
            self.scenario.clone(),
            "--seed".into(),
            self.seed.to_string(),
            "--duration".into(),
            self.duration.to_string(),
            "--domain".into(),
            self.domain.clone(),
            "--timeout".into(),
            self.timeout.to_string(),
        ];
        if let Some(s) = self.noise_scale {
            a.push("--noise-scale".into());
            a.push(s.to_string());
        }
        if p == Proc::Plant {
            a.push("--out".into());
            a.push(self.out.display().to_string());
        }
        a.extend(self.extra.iter().cloned());
        a
    }

    /// The scenario overrides matching the flags.
    pub fn overrides(&self) -> Overrides {
        Overrides {
            seed: Some(self.seed),
            duration: Some(self.duration),
            noise_scale: self.noise_scale,
            switching: None,
        }
    }
}

/// Start one process with `args` (stdout and stderr captured).
pub fn spawn(p: Proc, args: &[String]) -> Child {
    Command::new(p.path(bins()))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {}: {e}", p.name()))
}

/// How one process ended.
#[derive(Debug)]
pub struct Ended {
    /// Exit status.
    pub status: ExitStatus,
    /// Its stderr.
    pub stderr: String,
    /// Its stdout.
    pub stdout: String,
    /// When it ended, since [`wait_all`] was called.
    pub after: Duration,
}

impl Ended {
    /// The exit code (None if killed by a signal).
    pub fn code(&self) -> Option<i32> {
        self.status.code()
    }
}

/// Wait for every child (in any order), killing all of them and panicking
/// if `deadline` passes (a hang).
pub fn wait_all(children: Vec<(Proc, Child)>, deadline: Duration) -> Vec<(Proc, Ended)> {
    use std::io::Read;
    let start = Instant::now();
    let mut pending: Vec<(Proc, Child)> = children;
    let mut done: Vec<(Proc, Ended)> = Vec::new();
    while !pending.is_empty() {
        let mut i = 0;
        while i < pending.len() {
            match pending[i].1.try_wait() {
                Ok(Some(status)) => {
                    let (p, mut c) = pending.swap_remove(i);
                    let mut stderr = String::new();
                    let mut stdout = String::new();
                    if let Some(mut e) = c.stderr.take() {
                        let _ = e.read_to_string(&mut stderr);
                    }
                    if let Some(mut o) = c.stdout.take() {
                        let _ = o.read_to_string(&mut stdout);
                    }
                    done.push((
                        p,
                        Ended {
                            status,
                            stderr,
                            stdout,
                            after: start.elapsed(),
                        },
                    ));
                }
                Ok(None) => i += 1,
                Err(e) => panic!("wait for {}: {e}", pending[i].0.name()),
            }
        }
        if start.elapsed() > deadline {
            let names: Vec<&str> = pending.iter().map(|(p, _)| p.name()).collect();
            for (_, c) in pending.iter_mut() {
                let _ = c.kill();
                let _ = c.wait();
            }
            panic!("processes still running after {deadline:?}: {names:?}");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    done.sort_by_key(|(p, _)| *p as usize);
    done
}

/// Run all three to completion.
pub fn run_three(spec: &Spec) -> Vec<(Proc, Ended)> {
    let children: Vec<(Proc, Child)> = [Proc::Ctrl, Proc::Act, Proc::Plant]
        .into_iter()
        .map(|p| (p, spawn(p, &spec.args(p))))
        .collect();
    let r = wait_all(children, Duration::from_secs(600));
    cleanup_domain(&spec.domain);
    r
}

/// Panic with every process's stderr unless all three exited 0.
pub fn assert_all_ok(r: &[(Proc, Ended)]) {
    let bad: Vec<String> = r
        .iter()
        .filter(|(_, e)| e.code() != Some(0))
        .map(|(p, e)| format!("{} exited {:?}: {}", p.name(), e.status, e.stderr.trim()))
        .collect();
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// The process's result.
pub fn of(r: &[(Proc, Ended)], p: Proc) -> &Ended {
    &r.iter()
        .find(|(q, _)| *q == p)
        .expect("process in result")
        .1
}

/// The in-process reference trace for the spec's scenario and overrides
/// (`cosim::run_in_process`), as bytes.
pub fn reference(spec: &Spec) -> Vec<u8> {
    let s = cosim::load_scenario(&spec.scenario, &spec.overrides())
        .unwrap_or_else(|e| panic!("scenario: {e}"));
    let out = scratch(&format!("ref-{}-{}", spec.scenario, spec.seed));
    cosim::run_in_process(&s, &plant_proc::WorldConfig::default(), &out).unwrap_or_else(|e| panic!("in-process run: {e:#}"));
    let bytes = std::fs::read(out.join("trace.csv")).expect("reference trace");
    let _ = std::fs::remove_dir_all(&out);
    bytes
}

/// The trace the plant wrote.
pub fn trace(spec: &Spec) -> Vec<u8> {
    std::fs::read(spec.out.join("trace.csv"))
        .unwrap_or_else(|e| panic!("{}: {e}", spec.out.join("trace.csv").display()))
}

/// The summary the plant wrote.
pub fn summary(spec: &Spec) -> serde_json::Value {
    let text = std::fs::read_to_string(spec.out.join("summary.json"))
        .unwrap_or_else(|e| panic!("{}: {e}", spec.out.join("summary.json").display()));
    serde_json::from_str(&text).expect("summary.json is JSON")
}

/// Remove the spec's scratch folder (call at the end of a passing test;
/// a failing test keeps it for inspection).
pub fn done(spec: &Spec) {
    if let Some(dir) = spec.out.parent() {
        let _ = std::fs::remove_dir_all(dir);
    }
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
    assert!(
        part.len() <= full.len() && full[..part.len()] == *part,
        "partial trace ({} bytes, {} rows) is not a prefix of the reference ({} bytes)",
        part.len(),
        rows(part),
        full.len()
    );
    assert!(
        part.last() == Some(&b'\n'),
        "partial trace does not end with a whole row"
    );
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

/// Send a signal to a child.
pub fn signal(c: &Child, sig: i32) {
    // SAFETY: kill(2) on our own child's pid.
    unsafe {
        libc::kill(c.id() as i32, sig);
    }
}
