//! The fault campaign: seeded random faults of the three processes under
//! the supervisor, each trial checked the way a user meets the fault.
//!
//! Data path: `plan` draws the trials from one seed (mode, fault, victim
//! from a shuffled balanced design; step and scenario seed uniformly);
//! [`run_trial`] launches example2 through the harness ([`Spec`]), waits
//! by progress for the step, sends the signal, watches the three until the
//! supervisor has the outcome, and checks it (`check.rs`); [`table`]
//! sums the results up per (mode, signal, victim) and [`write_csv`] writes
//! a row per trial (`report.rs`).
//!
//! The faults: SIGKILL; SIGTERM; SIGSTOP held until every other process
//! has ended (then SIGCONT: the resumed process must end on its own).
//!
//! Time to detection = from the signal to the moment every process but
//! the victim has ended, on the supervisor's clock ([`ProcEnd::after`](cosim::launch::ProcEnd::after),
//! reaped every 5 ms): the moment the run has noticed the fault and the
//! survivors have stopped; the supervisor's outcome (the rendered record,
//! the one line) follows at once. Bounds: under 1 s for SIGKILL and
//! SIGTERM; for SIGSTOP within [−0.1 s, +1 s] of the threshold that
//! applies — the plant's `--grace` in real time when the actuator stops
//! (the plant hears nothing and ends the ring), `--timeout` otherwise (a
//! stopped plant or controller holds the ring's END, so the process after
//! it waits out its own timeout).
//!
//! Checks of every trial: the supervisor's exit code (128 + 9, 130, 1);
//! its one line names the victim (SIGKILL, SIGTERM: "VICTIM was killed /
//! interrupted by signal N (NAME) at step"; SIGSTOP: the survivor's line
//! names the silent process) and the steps the record kept; detection
//! within its bound; every process ended on its own (the survivors with a
//! non-zero code, 130 for SIGTERM); the record rendered without a torn
//! row (trace.csv ends with a whole row, one row per committed step, not
//! fewer than were committed at the signal, the summary's end as the
//! fault implies); in lockstep the trace is a byte prefix of the
//! in-process reference; in real time, where the run can be replayed (no
//! sample of unknown fate), a byte prefix of its own replay.

mod check;
mod report;

pub(crate) use check::check;
pub use report::{table, write_csv};

use crate::{example2, unique_domain, until_steps, Spec};
use cosim::launch::Bins;
use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};
use shared_types::runtime::signals::process_alive;
use shared_types::runtime::Mode;
use shared_types::services::Role;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Steps of the reference beyond the record (the reference must cover it).
const REFERENCE_MARGIN: u64 = 10;
/// Simulated length of every trial's run [s]: far longer than any trial.
const RUN_S: &str = "100000";

/// A fault the campaign injects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Fault {
    /// SIGKILL.
    Kill,
    /// SIGTERM.
    Term,
    /// SIGSTOP, held until the others ended, then SIGCONT.
    Stop,
}

impl Fault {
    /// All three.
    pub(crate) const ALL: [Fault; 3] = [Fault::Kill, Fault::Term, Fault::Stop];

    /// The signal sent.
    pub(crate) fn signal(self) -> i32 {
        match self {
            Fault::Kill => libc::SIGKILL,
            Fault::Term => libc::SIGTERM,
            Fault::Stop => libc::SIGSTOP,
        }
    }

    /// `SIGKILL`, `SIGTERM`, `SIGSTOP`.
    pub(crate) fn name(self) -> &'static str {
        match self {
            Fault::Kill => "SIGKILL",
            Fault::Term => "SIGTERM",
            Fault::Stop => "SIGSTOP",
        }
    }

    /// The supervisor's exit code after this fault.
    pub fn exit_code(self) -> u8 {
        match self {
            Fault::Kill => 128 + libc::SIGKILL as u8,
            Fault::Term => shared_types::runtime::exit_code::INTERRUPTED,
            Fault::Stop => shared_types::runtime::exit_code::FAILURE,
        }
    }
}

/// What a campaign does.
#[derive(Debug, Clone)]
pub struct CampaignConfig {
    /// Trials (≥ 1).
    pub trials: usize,
    /// Seed of the plan: the same seed, the same trials.
    pub seed: u64,
    /// Modes drawn from.
    pub modes: Vec<Mode>,
    /// Faults drawn from.
    pub faults: Vec<Fault>,
    /// Victims drawn from.
    pub victims: Vec<Role>,
    /// Smallest and largest step of the signal (inclusive, ≥ 1).
    pub steps: (u64, u64),
    /// `--timeout` of the runs [s].
    pub timeout_s: f64,
    /// `--grace` of the runs [s].
    pub grace_s: f64,
    /// Folder of the trials' run folders and `trials.csv`.
    pub out: PathBuf,
    /// Keep the run folders of passing trials too (failing ones are kept).
    pub keep: bool,
}

impl CampaignConfig {
    /// `trials` trials of every mode, fault and victim, with the process
    /// defaults for timeout and grace, signals between steps 300 and 3000.
    pub fn new(trials: usize, seed: u64, out: PathBuf) -> CampaignConfig {
        use shared_types::runtime::args::defaults;
        CampaignConfig {
            trials,
            seed,
            modes: vec![Mode::Lockstep, Mode::Realtime],
            faults: Fault::ALL.to_vec(),
            victims: Role::ALL.to_vec(),
            steps: (300, 3000),
            timeout_s: defaults::TIMEOUT_S,
            grace_s: defaults::GRACE_S,
            out,
            keep: false,
        }
    }

    /// Check the values; one line if one cannot be used.
    pub fn check(&self) -> Result<(), String> {
        if self.trials == 0 {
            return Err("--trials must be at least 1".into());
        }
        if self.modes.is_empty() || self.faults.is_empty() || self.victims.is_empty() {
            return Err("nothing to draw from: no mode, fault or victim".into());
        }
        let (lo, hi) = self.steps;
        if lo == 0 || lo > hi || hi > 10_000_000 {
            return Err(format!(
                "steps {lo}..={hi}: expected 1 ≤ min ≤ max ≤ 10000000"
            ));
        }
        for (flag, v) in [("--timeout", self.timeout_s), ("--grace", self.grace_s)] {
            if !(v.is_finite() && v > 0.0 && v <= 600.0) {
                return Err(format!("{flag} {v}: expected seconds in (0, 600]"));
            }
        }
        Ok(())
    }
}

/// One trial of the plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Trial {
    /// Position in the plan (0-based).
    pub index: usize,
    /// Lockstep or real time.
    pub mode: Mode,
    /// The fault.
    pub fault: Fault,
    /// Who gets it.
    pub victim: Role,
    /// Steps committed before the signal is sent.
    pub step: u64,
    /// Scenario seed of the run.
    pub seed: u64,
}

/// The trials of `cfg`: rounds of every (mode, fault, victim) once, each
/// round shuffled, cut at `cfg.trials`; step and seed drawn per trial.
pub(crate) fn plan(cfg: &CampaignConfig) -> Vec<Trial> {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(cfg.seed);
    let mut cells = Vec::new();
    for &m in &cfg.modes {
        for &f in &cfg.faults {
            for &v in &cfg.victims {
                cells.push((m, f, v));
            }
        }
    }
    let mut out = Vec::with_capacity(cfg.trials);
    while out.len() < cfg.trials {
        let mut round = cells.clone();
        round.shuffle(&mut rng);
        for (mode, fault, victim) in round {
            if out.len() == cfg.trials {
                break;
            }
            out.push(Trial {
                index: out.len(),
                mode,
                fault,
                victim,
                step: rng.random_range(cfg.steps.0..=cfg.steps.1),
                seed: rng.random_range(1..=1_000_000u64),
            });
        }
    }
    out
}

/// What was checked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Check {
    /// The run started and reached the step.
    Launch,
    /// The supervisor's exit code.
    Exit,
    /// The supervisor's one line.
    Message,
    /// Time to detection within its bound.
    Detection,
    /// How each process ended.
    Ends,
    /// The rendered record.
    Record,
    /// Lockstep: a prefix of the in-process reference.
    Reference,
    /// Real time: a prefix of its own replay.
    Replay,
    /// The trial did not end by itself (the three were killed).
    Hang,
}

/// A check that failed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Failure {
    /// Which.
    pub check: Check,
    /// What was seen, one line.
    pub detail: String,
}

/// Whether a real-time record was compared with its replay.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Replay {
    /// Lockstep (compared with the reference instead).
    NotRealtime,
    /// Replayed and compared.
    Compared,
    /// The record cannot be replayed exactly (why).
    NotReplayable(String),
}

/// What one trial gave.
#[derive(Debug, Clone)]
pub struct TrialResult {
    /// The trial.
    pub trial: Trial,
    /// Steps committed when the signal was sent.
    pub committed_at: u64,
    /// Rows of the rendered trace.
    pub rows: usize,
    /// Time to detection (module doc), if every survivor ended after the signal.
    pub detection: Option<Duration>,
    /// From the signal to the supervisor's outcome.
    pub outcome_after: Option<Duration>,
    /// The supervisor's exit code.
    pub exit: Option<u8>,
    /// The supervisor's one line.
    pub fault_line: Option<String>,
    /// The replay comparison.
    pub replay: Replay,
    /// The run folder.
    pub dir: PathBuf,
    /// The checks that failed (none: passed).
    pub failures: Vec<Failure>,
}

impl TrialResult {
    /// Whether every check passed.
    pub fn passed(&self) -> bool {
        self.failures.is_empty()
    }
}

/// The flags of a trial's run.
fn run_args(t: &Trial, cfg: &CampaignConfig) -> Vec<String> {
    example2(
        &t.seed.to_string(),
        RUN_S,
        &[
            "--mode",
            t.mode.name(),
            "--timeout",
            &cfg.timeout_s.to_string(),
            "--grace",
            &cfg.grace_s.to_string(),
        ],
    )
    .iter()
    .map(|s| s.to_string())
    .collect()
}

/// The detection bound of a trial: (earliest, latest).
pub(crate) fn detection_bound(t: &Trial, cfg: &CampaignConfig) -> (Duration, Duration) {
    let secs = Duration::from_secs_f64;
    match t.fault {
        Fault::Kill | Fault::Term => (Duration::ZERO, secs(1.0)),
        Fault::Stop => {
            let threshold = if t.mode == Mode::Realtime && t.victim == Role::Actuator {
                cfg.grace_s
            } else {
                cfg.timeout_s
            };
            (secs((threshold - 0.1).max(0.0)), secs(threshold + 1.0))
        }
    }
}

/// Run trial `t` with the executables of `bins`.
pub fn run_trial(bins: &Bins, t: &Trial, cfg: &CampaignConfig) -> TrialResult {
    let dir = cfg.out.join(format!("trial-{:03}", t.index));
    let spec = Spec::at(run_args(t, cfg), dir.join("run"), unique_domain("faults"));
    let mut r = TrialResult {
        trial: *t,
        committed_at: 0,
        rows: 0,
        detection: None,
        outcome_after: None,
        exit: None,
        fault_line: None,
        replay: Replay::NotRealtime,
        dir: dir.clone(),
        failures: Vec::new(),
    };
    let fail =
        |r: &mut TrialResult, check, detail: String| r.failures.push(Failure { check, detail });
    let running = match spec.start_with(bins) {
        Ok(x) => x,
        Err(e) => {
            fail(&mut r, Check::Launch, e);
            return r;
        }
    };
    let pids: Vec<(Role, u32)> = Role::ALL.iter().map(|x| (*x, running.pid(*x))).collect();
    let kill_all = |pids: &[(Role, u32)]| {
        for (_, pid) in pids {
            if process_alive(*pid) {
                // SAFETY: kill(2) on a child of ours that has not been reaped.
                unsafe {
                    libc::kill(*pid as i32, libc::SIGKILL);
                }
            }
        }
    };
    // The signal, once the run is mid-way (progress, not time).
    let reached = until_steps(&running, t.step, Duration::from_secs(60));
    if let Err(e) = reached {
        fail(&mut r, Check::Launch, e);
        kill_all(&pids);
        let _ = running.wait();
        return r;
    }
    r.committed_at = running.committed();
    running.signal(t.victim, t.fault.signal());
    let sig_at = running.since_start();
    let signalled = Instant::now();
    let victim_pid = running.pid(t.victim);
    let survivors: Vec<u32> = pids
        .iter()
        .filter(|(role, _)| *role != t.victim)
        .map(|(_, pid)| *pid)
        .collect();
    let supervisor = std::thread::spawn(move || running.wait());
    let (_, latest) = detection_bound(t, cfg);
    // A stopped victim is resumed once the others ended (or when they are
    // overdue); past the hang deadline the three are killed.
    let resume_by = latest + Duration::from_secs(2);
    let hang_by = resume_by + Duration::from_secs_f64(cfg.timeout_s + 10.0);
    let mut resumed = t.fault != Fault::Stop;
    let mut hung = false;
    while !supervisor.is_finished() {
        let waited = signalled.elapsed();
        if !resumed && (survivors.iter().all(|p| !process_alive(*p)) || waited >= resume_by) {
            // SAFETY: kill(2) on a child of ours that has not been reaped
            // (a stopped process has not exited).
            unsafe {
                libc::kill(victim_pid as i32, libc::SIGCONT);
            }
            resumed = true;
        }
        if !hung && waited >= hang_by {
            hung = true;
            kill_all(&pids);
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let o = match supervisor.join() {
        Ok(o) => o,
        Err(_) => {
            fail(&mut r, Check::Hang, "the supervisor panicked".into());
            return r;
        }
    };
    r.outcome_after = Some(signalled.elapsed());
    if hung {
        fail(
            &mut r,
            Check::Hang,
            format!("not over {hang_by:?} after the signal; the three were killed"),
        );
    }
    check(&mut r, &o, sig_at, cfg);
    if r.passed() && !cfg.keep {
        let _ = std::fs::remove_dir_all(&dir);
    }
    r
}

/// Run every trial of `cfg` in turn; `each` sees each result as it comes.
pub fn run(
    bins: &Bins,
    cfg: &CampaignConfig,
    mut each: impl FnMut(&TrialResult),
) -> Result<Vec<TrialResult>, String> {
    cfg.check()?;
    std::fs::create_dir_all(&cfg.out)
        .map_err(|e| format!("cannot create {}: {e}", cfg.out.display()))?;
    let mut results = Vec::new();
    for t in plan(cfg) {
        let r = run_trial(bins, &t, cfg);
        each(&r);
        results.push(r);
    }
    write_csv(&cfg.out.join("trials.csv"), &results)?;
    Ok(results)
}
