//! `fault-campaign` (run by `scripts/faults.sh`): seeded random faults of
//! the three processes — SIGKILL, SIGTERM, SIGSTOP held past the grace —
//! at random steps, in lockstep and in real time, each trial checked as
//! `cosim_tests::campaign` says. Prints the seed first, a line per trial,
//! then the table per (mode, signal, victim); writes `DIR/trials.csv`.
//! Exits 0 when every trial passed, 1 otherwise or on bad input (one
//! line), 2 on a flag clap rejects.

use clap::Parser;
use cosim::launch::Bins;
use cosim_tests::campaign::{self, CampaignConfig};
use shared_types::runtime::args::defaults;
use std::path::PathBuf;
use std::process::ExitCode;

/// Random faults of the three processes, each trial checked.
#[derive(Parser, Debug)]
#[command(name = "fault-campaign")]
struct Args {
    /// Number of trials.
    #[arg(long, default_value_t = 60)]
    trials: usize,
    /// Seed of the plan (default: from the clock; printed either way).
    #[arg(long)]
    seed: Option<u64>,
    /// Peer timeout of the runs [s].
    #[arg(long, default_value_t = defaults::TIMEOUT_S)]
    timeout: f64,
    /// Real-time grace of the runs [s].
    #[arg(long, default_value_t = defaults::GRACE_S)]
    grace: f64,
    /// Earliest step of a signal.
    #[arg(long, default_value_t = 300)]
    min_step: u64,
    /// Latest step of a signal.
    #[arg(long, default_value_t = 3000)]
    max_step: u64,
    /// Folder of the trials (default `runs/faults-<seed>`).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Keep the run folders of passing trials too.
    #[arg(long)]
    keep: bool,
    /// Folder of the three executables (default: next to this one).
    #[arg(long)]
    bin_dir: Option<PathBuf>,
}

fn run(a: &Args) -> Result<bool, String> {
    let seed = a.seed.unwrap_or_else(|| {
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(1, |d| d.as_nanos() as u64 % 1_000_000_000)
    });
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("runs/faults-{seed}")));
    let mut cfg = CampaignConfig::new(a.trials, seed, out);
    cfg.timeout_s = a.timeout;
    cfg.grace_s = a.grace;
    cfg.steps = (a.min_step, a.max_step);
    cfg.keep = a.keep;
    cfg.check()?;
    let bins = Bins::in_dir_or_beside_me(a.bin_dir.as_deref())?;
    println!(
        "fault campaign: seed {seed} (again: --seed {seed}), {} trials, --timeout {} --grace {}, signals at steps {}..={}, folders in {}",
        cfg.trials,
        cfg.timeout_s,
        cfg.grace_s,
        cfg.steps.0,
        cfg.steps.1,
        cfg.out.display()
    );
    let results = campaign::run(&bins, &cfg, |r| println!("{}", r.line()))?;
    println!();
    println!("{}", campaign::table(&results));
    println!();
    println!(
        "detection = signal → every other process ended (supervisor's clock, 5 ms reaping); seed {seed}; trials in {}",
        cfg.out.join("trials.csv").display()
    );
    Ok(results.iter().all(|r| r.passed()))
}

fn main() -> ExitCode {
    let a = Args::parse();
    match run(&a) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => {
            eprintln!("fault-campaign: some trials FAILED (see the table)");
            ExitCode::FAILURE
        }
        Err(e) => {
            eprintln!("fault-campaign: {e}");
            ExitCode::FAILURE
        }
    }
}
