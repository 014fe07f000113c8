//! `soak` (run by `scripts/soak.sh`): one real-time run of M minutes of
//! example2 with the launch defaults, its three processes sampled every
//! 10 s for resident memory and open descriptors (`DIR/soak.csv`), judged
//! for growth as `cosim_tests::soak` defines it. Prints the figures as a
//! Markdown table; exits 0 when the run completed and nothing grew, or
//! when it completed too short to be judged (the last line says so), 1 on
//! growth, a failed run or bad input (one line), 2 on a flag clap rejects.

use clap::Parser;
use cosim::launch::Bins;
use cosim_tests::soak::{self, Conclusion, SoakConfig};
use std::path::PathBuf;
use std::process::ExitCode;

/// One long real-time run, sampled for memory and descriptor growth.
#[derive(Parser, Debug)]
#[command(name = "soak")]
struct Args {
    /// Length of the run [min].
    #[arg(long, default_value_t = 60.0)]
    minutes: f64,
    /// Built-in scenario name or path (example2-pd: the PD baseline on
    /// example2's plant, which rides out stalls the paper's controller
    /// diverges on).
    #[arg(long, default_value = "example2")]
    scenario: String,
    /// Wall rate over the scenario's: 10 runs example2 (dt = 1 ms) at 10 kHz.
    #[arg(long, default_value_t = 1.0)]
    rate_scale: f64,
    /// Run folder (default `runs/soak-<unix seconds>`).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Folder of the three executables (default: next to this one).
    #[arg(long)]
    bin_dir: Option<PathBuf>,
}

fn run(a: &Args) -> Result<Conclusion, String> {
    let out = a.out.clone().unwrap_or_else(|| {
        let secs = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        PathBuf::from(format!("runs/soak-{secs}"))
    });
    let mut cfg = SoakConfig::new(a.minutes, a.rate_scale, out)?;
    cfg.scenario = a.scenario.clone();
    let bins = Bins::in_dir_or_beside_me(a.bin_dir.as_deref())?;
    eprintln!(
        "soak: {} min of {} in real time at {}× its rate, sampled every {} s (warm-up {} s); samples in {}",
        cfg.minutes,
        cfg.scenario,
        cfg.rate_scale,
        cfg.every.as_secs(),
        cfg.warmup.as_secs(),
        cfg.out.join("soak.csv").display()
    );
    let r = soak::run(&bins, &cfg)?;
    println!("{}", soak::table(&r));
    let steps = r.outcome.summary.as_ref().map_or(0, |s| s.steps);
    println!(
        "run: exit {}, {} steps, {} samples per process; RSS in MiB, growth in KiB (judged: VmRSS less the mapped record, end − after warm-up, medians of {})",
        r.outcome.exit,
        cosim::launch::thousands(steps),
        r.samples.len() / shared_types::services::Role::ALL.len(),
        soak::MEDIAN_OF
    );
    let covered = r.samples.last().map_or(0.0, |s| s.t_s / 60.0);
    if let Some(f) = &r.outcome.fault {
        eprintln!(
            "soak: the run failed after {covered:.1} of {} min: {f}",
            cfg.minutes
        );
    } else if let Some((t, sig)) = r
        .outcome
        .summary
        .as_ref()
        .and_then(|s| s.diverged_at.zip(s.diverged_signal))
    {
        eprintln!(
            "soak: the run diverged at t = {} s ({sig}), after {covered:.1} of {} min",
            shared_types::record::Brief(t),
            cfg.minutes
        );
    } else if r.outcome.exit != 0 {
        eprintln!("soak: the run exited {}", r.outcome.exit);
    }
    Ok(r.conclusion())
}

fn main() -> ExitCode {
    let a = Args::parse();
    match run(&a) {
        Ok(Conclusion::Flat) => ExitCode::SUCCESS,
        Ok(Conclusion::NotJudged) => {
            eprintln!(
                "soak: NOT JUDGED: the run completed but was too short to judge growth (run longer; the figures are for information)"
            );
            ExitCode::SUCCESS
        }
        Ok(Conclusion::Grew) => {
            eprintln!("soak: FAILED: memory or descriptors grew (see the table)");
            ExitCode::FAILURE
        }
        Ok(Conclusion::RunFailed) => {
            eprintln!("soak: FAILED: the run did not complete");
            ExitCode::FAILURE
        }
        Err(e) => {
            eprintln!("soak: {e}");
            ExitCode::FAILURE
        }
    }
}
