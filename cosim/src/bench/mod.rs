//! `cosim bench`: the latency benchmark (figures, not a test), side by
//! side in one sitting under random switching (mean dwell 50 ms), in
//! `--rounds` interleaved rounds: in each, every real-time configuration
//! (the three processes over iceoryx2 and Unix sockets at 1 and 10 kHz:
//! the defaults, the old defaults, polling peers and the layout study —
//! split layouts and a ring layout on each CPU, `configs`), then the
//! floors (`floor`): the timer-only loop with the plant's hygiene, and
//! cyclictest with one thread on each CPU, from which the floor of every
//! CPU set a configuration used is computed. Lockstep and in-process
//! throughput run once at the end. Before each measurement the page cache
//! is written back (sync), and each run's trace and timing CSV files are
//! removed once its summary is read, so one run's disk writes do not fall
//! into the next one's measurement.
//!
//! It reads every run's typed `summary.json` (`Entry`) and the floors'
//! output, writes `bench.json` ([`Bench`]; with every run's summary and
//! histograms, and cyclictest's histogram files, in the output folder)
//! and `BENCHMARKS.md` ([`report`]: the table,
//! the layout study, each row's hygiene, the targets as ratios to the
//! floor of the CPUs used). `--lockstep-study` instead times lockstep
//! configurations side by side ([`lockstep_study`]).

pub(crate) mod configs;
pub(crate) mod entry;
mod error;
pub(crate) mod floor;
pub mod lockstep_study;
pub mod report;

pub use configs::Placement;
pub(crate) use entry::{Entry, Q4};
pub(crate) use error::BenchError;
pub use floor::TimerFloor;
pub use report::{table, targets, write_markdown};

use crate::launch::Bins;
use configs::{launch_with, python_runs, realtime_runs, strings, workload, WORKLOAD};
use serde::{Deserialize, Serialize};
use shared_types::record::Summary;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The rates the floors are measured at [Hz].
const FLOOR_RATES: [u64; 2] = [1000, 10_000];

/// One configuration: how it is shown and run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Config {
    /// Key in [`Bench::runs`].
    pub key: String,
    /// Its loop's rate [Hz] (0: not a real-time loop).
    pub rate_hz: u64,
    /// Its flags (`cosim launch`'s, or the floor's command).
    pub flags: String,
    /// Its row in the layout study, if it has one: what the layout is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub layout: Option<String>,
}

/// `bench.json`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Bench {
    /// Interleaved rounds run.
    pub rounds: usize,
    /// Wall seconds per real-time run.
    pub seconds: f64,
    /// The configurations, in the order they ran within a round.
    pub configs: Vec<Config>,
    /// Every configuration's entries, one per round that produced one.
    pub runs: BTreeMap<String, Vec<Entry>>,
}

impl Bench {
    /// The entries of `key` (none if it never produced one).
    pub(crate) fn entries(&self, key: &str) -> &[Entry] {
        self.runs.get(key).map_or(&[], Vec::as_slice)
    }

    /// The entry of `key` in `round`.
    pub(crate) fn in_round(&self, key: &str, round: usize) -> Option<&Entry> {
        self.entries(key).iter().find(|e| e.round == round)
    }

    /// The cyclictest floor of the CPUs `e` used, at `rate_hz`, in its round.
    pub(crate) fn floor_of(&self, e: &Entry, rate_hz: u64) -> Option<&Entry> {
        let cpus = e.cpus.as_ref()?;
        self.in_round(&floor_key(rate_hz, cpus), e.round)
    }

    /// The configuration of `key`.
    pub(crate) fn config(&self, key: &str) -> Option<&Config> {
        self.configs.iter().find(|c| c.key == key)
    }

    fn push(&mut self, key: &str, e: Entry) {
        self.runs.entry(key.to_string()).or_default().push(e);
    }

    fn add_config(&mut self, c: Config) {
        if self.config(&c.key).is_none() {
            self.configs.push(c);
        }
    }
}

/// The key of the cyclictest floor of `cpus` at `rate_hz`:
/// `cyclictest-1khz-cpu0,1`.
pub(crate) fn floor_key(rate_hz: u64, cpus: &[usize]) -> String {
    format!(
        "cyclictest-{}khz-cpu{}",
        rate_hz / 1000,
        floor::cpu_list(cpus)
    )
}

/// How the benchmark runs.
#[derive(Debug, Clone)]
pub struct BenchConfig {
    /// Wall seconds per real-time run (and per floor).
    pub seconds: f64,
    /// Interleaved rounds.
    pub rounds: usize,
    /// Output folder.
    pub out: PathBuf,
    /// Where the executables are (plant-proc, ..., cosim, timer-floor).
    pub bin_dir: PathBuf,
    /// The command line, for the report.
    pub command: String,
    /// Write BENCHMARKS.md here (None: do not).
    pub markdown: Option<PathBuf>,
}

/// Write the page cache back, so that the last run's files are not
/// written out during the next measurement.
fn settle() {
    // SAFETY: sync(2) takes no arguments and cannot fail.
    unsafe { libc::sync() };
}

/// Remove a run's bulky CSV files once its summary is read (the
/// histograms and summary stay): they are not figures of the benchmark,
/// and removed before they are written back, they cost no disk traffic.
fn drop_csv(dir: &Path) {
    for f in ["trace.csv", "timing.csv"] {
        let _ = std::fs::remove_file(dir.join(f));
    }
}

/// The Python of the controller table and the clients/python folder:
/// `COSIM_PYTHON`, or `.venv/bin/python` of the working folder (the
/// README's), if it imports the iceoryx2 wheel.
fn python_controllers() -> Option<(PathBuf, PathBuf)> {
    let py = std::env::var_os("COSIM_PYTHON")
        .map(PathBuf::from)
        .or_else(|| Some(PathBuf::from(".venv/bin/python")).filter(|p| p.exists()))?;
    // Absolute, but not resolved: a venv's python is a symlink out of it.
    let py = std::path::absolute(&py).unwrap_or(py);
    let client = std::fs::canonicalize("clients/python").ok()?;
    let ok = Command::new(&py)
        .args(["-c", "import iceoryx2"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    ok.then_some((py, client))
}

/// Run the benchmark; returns the figures.
pub fn run(cfg: &BenchConfig) -> Result<Bench, BenchError> {
    std::fs::create_dir_all(&cfg.out).map_err(|source| BenchError::CreateDir {
        path: cfg.out.clone(),
        source,
    })?;
    let bins = Bins::in_dir(&cfg.bin_dir);
    let cpus = shared_types::runtime::hygiene::online_cpus();
    let mut rts = realtime_runs(&cpus);
    match python_controllers() {
        Some((py, client)) => {
            let cpu = cpus.last().copied().unwrap_or(0);
            rts.extend(python_runs(cpu, &py, &client));
        }
        None => eprintln!(
            "cosim bench: no Python with the iceoryx2 wheel (COSIM_PYTHON, or .venv/bin/python): the controller table has ctrl-proc only"
        ),
    }
    let mut b = Bench {
        rounds: cfg.rounds.max(1),
        seconds: cfg.seconds,
        ..Bench::default()
    };
    for rt in &rts {
        b.add_config(Config {
            key: rt.key.clone(),
            rate_hz: rt.rate_hz(),
            flags: rt.flags_text(),
            layout: rt.layout.clone(),
        });
    }
    for round in 1..=b.rounds {
        for rt in &rts {
            let key = &rt.key;
            eprintln!("cosim bench: round {round}/{}: {key}", b.rounds);
            let mut a = workload("realtime", cfg.seconds * rt.factor);
            a.extend(strings(&rt.flags));
            let dir = cfg.out.join(format!("{key}-{round}"));
            settle();
            match launch_with(&bins, &dir, &a, &rt.place, rt.ctrl_cmd.as_deref()) {
                Ok(s) => b.push(
                    key,
                    Entry {
                        round,
                        ..Entry::of_run(&s, &dir)
                    },
                ),
                Err(e) => eprintln!("cosim bench: {key}: {}", e.line()),
            }
            drop_csv(&dir);
        }
        floors(cfg, &cpus, round, &mut b);
    }
    for (key, extra) in [
        ("lockstep-iceoryx2", vec![]),
        ("lockstep-uds", vec!["--transport", "uds"]),
    ] {
        eprintln!("cosim bench: {key}");
        let mut a = workload("lockstep", 100.0);
        a.extend(strings(&extra));
        let dir = cfg.out.join(key);
        settle();
        b.add_config(Config {
            key: key.into(),
            rate_hz: 0,
            flags: format!("--mode lockstep {}", extra.join(" "))
                .trim()
                .to_string(),
            layout: None,
        });
        match launch_with(&bins, &dir, &a, &Placement::default(), None) {
            Ok(s) => b.push(
                key,
                Entry {
                    round: 1,
                    ..Entry::of_summary(&s)
                },
            ),
            Err(e) => eprintln!("cosim bench: {key}: {}", e.line()),
        }
        drop_csv(&dir);
    }
    eprintln!("cosim bench: in-process");
    let dir = cfg.out.join("in-process");
    settle();
    let st = Command::new(cfg.bin_dir.join("cosim"))
        .args(["sim", WORKLOAD[0], WORKLOAD[1], WORKLOAD[2], WORKLOAD[3]])
        .args(["--duration", "200", "--out"])
        .arg(&dir)
        .stdout(std::process::Stdio::null())
        .status();
    b.add_config(Config {
        key: "in-process".into(),
        rate_hz: 0,
        flags: "cosim sim --duration 200".into(),
        layout: None,
    });
    if st.is_ok_and(|s| s.success()) {
        if let Ok(s) = Summary::read(&dir) {
            b.push(
                "in-process",
                Entry {
                    round: 1,
                    ..Entry::of_summary(&s)
                },
            );
        }
    }
    drop_csv(&dir);
    let text = serde_json::to_string_pretty(&b).map_err(|source| BenchError::Serialise {
        what: "bench.json",
        source,
    })? + "\n";
    let path = cfg.out.join("bench.json");
    std::fs::write(&path, text).map_err(|source| BenchError::Write { path, source })?;
    Ok(b)
}

/// The floors of one round: timer-floor at each rate, and cyclictest at
/// each rate with one thread on each of `cpus`, giving the floor of each
/// CPU alone, of all of them, and of every CPU set a run of this round
/// used.
fn floors(cfg: &BenchConfig, cpus: &[usize], round: usize, b: &mut Bench) {
    for rate in FLOOR_RATES {
        let key = format!("timer-{}khz", rate / 1000);
        eprintln!("cosim bench: round {round}/{}: {key}", b.rounds);
        b.add_config(Config {
            key: key.clone(),
            rate_hz: rate,
            flags: format!("timer-floor --rate {rate}"),
            layout: None,
        });
        settle();
        let json = cfg.out.join(format!("{key}-{round}.json"));
        match floor::run_timer_floor(&cfg.bin_dir, rate, cfg.seconds, &json) {
            Ok(e) => b.push(&key, Entry { round, ..e }),
            Err(e) => eprintln!("cosim bench: {key}: {}", e.line()),
        }
    }
    for rate in FLOOR_RATES {
        eprintln!(
            "cosim bench: round {round}/{}: cyclictest at {} kHz on CPUs {}",
            b.rounds,
            rate / 1000,
            floor::cpu_list(cpus)
        );
        settle();
        let hist = cfg.out.join(format!(
            "cyclictest-{}khz-cpu{}-{round}.hist",
            rate / 1000,
            floor::cpu_list(cpus)
        ));
        let c = match floor::run_cyclictest(rate, cfg.seconds, cpus, &hist) {
            Ok(c) => c,
            Err(e) => {
                eprintln!("cosim bench: cyclictest-{}khz: {}", rate / 1000, e.line());
                continue;
            }
        };
        let mut sets: Vec<Vec<usize>> = cpus.iter().map(|c| vec![*c]).collect();
        sets.push(cpus.to_vec());
        for conf in b.configs.iter().filter(|c| c.rate_hz == rate) {
            if let Some(e) = b.in_round(&conf.key, round) {
                sets.extend(e.cpus.clone());
            }
        }
        sets.sort();
        sets.dedup();
        for set in sets {
            let key = floor_key(rate, &set);
            let Some(e) = c.floor(&set) else { continue };
            b.add_config(Config {
                key: key.clone(),
                rate_hz: rate,
                flags: format!(
                    "cyclictest {}",
                    floor::cyclictest_args(c.period_us, cfg.seconds, cpus).join(" ")
                ),
                layout: None,
            });
            b.push(&key, Entry { round, ..e });
        }
    }
}
