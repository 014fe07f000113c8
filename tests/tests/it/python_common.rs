//! What the Python tests share: a Python with the iceoryx2 wheel, and a run
//! of plant-proc and hysteresis-proc (started directly, with the flags a
//! user writes) around a Python process in the controller's role.
//!
//! The Python: `COSIM_PYTHON` (an interpreter that has the requirements),
//! else a virtual environment made once in the target folder
//! (`target/python-venv`) from `clients/python/requirements.txt`. If
//! neither can be had (no python3, no venv module, no wheel), the tests
//! say why and pass without running, unless `COSIM_REQUIRE_PYTHON=1`,
//! which turns that into a failure (for CI, where Python must be there).

#![allow(dead_code)]

use cosim_tests::{bins, profile_dir, run_ok, unique_domain, Flags, Scratch};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// The workspace root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace root")
        .to_path_buf()
}

/// `clients/python/<rel>`.
pub fn client(rel: &str) -> PathBuf {
    root().join("clients/python").join(rel)
}

fn make_python() -> Result<PathBuf, String> {
    let has_wheel = |py: &Path| run_ok(Command::new(py).args(["-c", "import iceoryx2"]));
    if let Some(p) = std::env::var_os("COSIM_PYTHON") {
        let p = PathBuf::from(p);
        has_wheel(&p).map_err(|e| format!("COSIM_PYTHON: {e}"))?;
        return Ok(p);
    }
    let venv = profile_dir().parent().map_or_else(
        || profile_dir().join("python-venv"),
        |t| t.join("python-venv"),
    );
    let py = venv.join("bin/python");
    if py.exists() && has_wheel(&py).is_ok() {
        return Ok(py);
    }
    run_ok(Command::new("python3").args(["-m", "venv"]).arg(&venv))?;
    run_ok(
        Command::new(&py)
            .args(["-m", "pip", "install", "--quiet", "-r"])
            .arg(client("requirements.txt")),
    )?;
    has_wheel(&py)?;
    Ok(py)
}

/// The Python to run the client with, or None (with the reason printed).
pub fn python() -> Option<&'static Path> {
    static PY: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    match PY.get_or_init(make_python) {
        Ok(p) => Some(p.as_path()),
        Err(e) => {
            if std::env::var_os("COSIM_REQUIRE_PYTHON").is_some_and(|v| v == "1") {
                panic!("COSIM_REQUIRE_PYTHON=1 but no Python client can run: {e}");
            }
            eprintln!("skipped: no Python with the iceoryx2 wheel: {e}");
            None
        }
    }
}

/// The children of a run, killed if the test ends early; its folder and
/// its domain's iceoryx2 files, removed at the end.
pub struct Run {
    /// The run folder (the plant's `--out`).
    pub out: PathBuf,
    children: Vec<(&'static str, Child)>,
    /// The domain the three joined.
    domain: String,
    /// Removed after the children are gone (declared last: dropped last).
    _dir: Scratch,
}

impl Drop for Run {
    fn drop(&mut self) {
        for (_, c) in &mut self.children {
            let _ = c.kill();
            let _ = c.wait();
        }
        cosim::launch::cleanup_domain(&self.domain);
    }
}

/// How one process ended.
#[derive(Debug)]
pub struct Ended {
    /// Which.
    pub name: &'static str,
    /// Its exit code (None: killed by a signal).
    pub code: Option<i32>,
    /// Its stderr.
    pub stderr: String,
}

/// The fingerprint of the scenario flags `args`, as `--print-fingerprint` prints it.
pub fn fingerprint(args: &[&str]) -> String {
    let f = Flags::parse_args(&args.iter().map(|s| s.to_string()).collect::<Vec<_>>())
        .unwrap_or_else(|e| panic!("{e}"));
    let s = f.common.scenario.load().unwrap_or_else(|e| panic!("{e}"));
    format!("{:016x}", s.fingerprint())
}

/// Flags for one process of a [`Run`] beyond the shared ones.
#[derive(Debug, Default, Clone, Copy)]
struct Only<'a> {
    client: &'a [&'a str],
    act: &'a [&'a str],
    plant: &'a [&'a str],
}

impl Run {
    /// Start plant-proc and hysteresis-proc with `args` (scenario and mode
    /// flags) in a fresh domain, and `py script client_args` in the
    /// controller's role with the same flags.
    pub fn start(tag: &str, py: &Path, script: &str, args: &[&str], client_args: &[&str]) -> Run {
        let flags = Only {
            client: client_args,
            ..Only::default()
        };
        Self::spawn(tag, py, script, args, flags)
    }

    /// As [`Self::start`], with `rust_only` flags for plant-proc and
    /// hysteresis-proc (hygiene) and `plant_only` for plant-proc alone.
    pub fn start_with(
        tag: &str,
        py: &Path,
        script: &str,
        args: &[&str],
        rust_only: &[&str],
        plant_only: &[&str],
    ) -> Run {
        let mut p = rust_only.to_vec();
        p.extend(plant_only);
        let flags = Only {
            act: rust_only,
            plant: &p,
            ..Only::default()
        };
        Self::spawn(tag, py, script, args, flags)
    }

    fn spawn(tag: &str, py: &Path, script: &str, args: &[&str], only: Only) -> Run {
        let dir = Scratch::new(tag);
        let out = dir.join("run");
        let domain = unique_domain(tag);
        let b = bins();
        let common: Vec<String> = args
            .iter()
            .map(|s| s.to_string())
            .chain([
                "--domain".into(),
                domain.clone(),
                "--timeout".into(),
                "20".into(),
            ])
            .collect();
        let quiet = |cmd: &mut Command| {
            cmd.stdout(Stdio::null()).stderr(Stdio::piped());
        };
        let mut plant = Command::new(&b.plant);
        plant.args(&common).args(only.plant).arg("--out").arg(&out);
        quiet(&mut plant);
        let mut act = Command::new(&b.act);
        act.args(&common).args(only.act);
        quiet(&mut act);
        let mut cl = Command::new(py);
        cl.arg(client(script))
            .args(&common)
            .args(only.client)
            .env("COSIM_BIN", profile_dir())
            .env_remove("COSIM_FINGERPRINT");
        quiet(&mut cl);
        let mut run = Run {
            out,
            children: Vec::new(),
            domain,
            _dir: dir,
        };
        for (name, cmd) in [
            ("plant-proc", &mut plant),
            ("hysteresis-proc", &mut act),
            (script, &mut cl),
        ] {
            let child = cmd
                .spawn()
                .unwrap_or_else(|e| panic!("cannot start {name}: {e}"));
            run.children.push((name_of(name), child));
        }
        run
    }

    /// Wait for all three (at most `deadline`, then kill: a hang fails).
    pub fn wait(&mut self, deadline: Duration) -> Vec<Ended> {
        let start = Instant::now();
        let mut ended = Vec::new();
        for (name, c) in &mut self.children {
            let status = loop {
                if let Some(st) = c.try_wait().expect("try_wait") {
                    break Some(st);
                }
                if start.elapsed() > deadline {
                    let _ = c.kill();
                    break None;
                }
                std::thread::sleep(Duration::from_millis(5));
            };
            let mut stderr = String::new();
            if let Some(mut e) = c.stderr.take() {
                use std::io::Read;
                let _ = e.read_to_string(&mut stderr);
            }
            let _ = c.wait();
            assert!(
                status.is_some(),
                "{name} did not end within {deadline:?}: {stderr}"
            );
            ended.push(Ended {
                name,
                code: status.and_then(|s| s.code()),
                stderr,
            });
        }
        ended
    }

    /// The trace the plant wrote.
    pub fn trace(&self) -> Vec<u8> {
        cosim_tests::trace(&self.out)
    }
}

fn name_of(script: &str) -> &'static str {
    match script {
        "plant-proc" => "plant-proc",
        "hysteresis-proc" => "hysteresis-proc",
        _ => "python client",
    }
}

/// Panic with every process's stderr unless all exited 0.
pub fn assert_all_ok(e: &[Ended]) {
    if e.iter().any(|p| p.code != Some(0)) {
        let s: Vec<String> = e
            .iter()
            .map(|p| format!("{} exited {:?}: {}", p.name, p.code, p.stderr.trim()))
            .collect();
        panic!("{}", s.join("\n"));
    }
}
