//! `cosim`: the user CLI for in-process work.

use anyhow::Result;
use clap::{Args, Parser, Subcommand};
use shared_types::Overrides;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser, Debug)]
#[command(
    name = "cosim",
    version,
    about = "In-process work on the Wan & Li co-simulation"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// The in-process reference run: writes DIR/trace.csv and DIR/summary.json.
    Sim(SimArgs),
    /// Figures of a run folder (SVG + PNG, written inside DIR).
    Plot(PlotArgs),
    /// Monte Carlo: N independent sample paths in parallel (path i uses seed S + i).
    Mc(McArgs),
}

/// Scenario selection and overrides, shared by every subcommand.
#[derive(Args, Debug, Clone)]
struct ScenarioArgs {
    /// Built-in scenario name (example1, example2, ...) or path to a TOML file.
    #[arg(long, default_value = "example2")]
    scenario: String,
    /// Seed of the noise and switching streams (overrides sim.seed).
    #[arg(long)]
    seed: Option<u64>,
    /// Run length in seconds (overrides sim.duration; a multiple of dt).
    #[arg(long)]
    duration: Option<f64>,
    /// Noise scale s (overrides sim.noise_scale; 0 = deterministic).
    #[arg(long)]
    noise_scale: Option<f64>,
    /// periodic:P | random:MEAN[:MIN] | markov:RATE | schedule:FILE
    #[arg(long)]
    switching: Option<String>,
}

impl ScenarioArgs {
    fn overrides(&self) -> Overrides {
        Overrides {
            seed: self.seed,
            duration: self.duration,
            noise_scale: self.noise_scale,
            switching: self.switching.clone(),
        }
    }
}

#[derive(Args, Debug)]
struct SimArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Output folder (default runs/<scenario>-seed<seed>-in-process).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Also write the figures of the run into the output folder (as `cosim plot`).
    #[arg(long)]
    plot: bool,
}

#[derive(Args, Debug)]
struct PlotArgs {
    /// Run folder holding trace.csv (and summary.json, *.hgrm).
    dir: PathBuf,
}

#[derive(Args, Debug)]
struct McArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Number of sample paths N (path i, 0-based, uses seed S + i).
    #[arg(long)]
    paths: u64,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Time-course grid spacing [s], a multiple of dt (default 0.1).
    #[arg(long)]
    grid: Option<f64>,
    /// Output folder (default runs/<scenario>-mc-seed<S>-n<N>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

fn mc(a: &McArgs) -> Result<bool> {
    let s = cosim::load_scenario(&a.scenario.scenario, &a.scenario.overrides())?;
    if a.threads == Some(0) {
        anyhow::bail!("--threads must be at least 1");
    }
    let out = a.out.clone().unwrap_or_else(|| {
        PathBuf::from(format!(
            "runs/{}-mc-seed{}-n{}",
            s.name, s.sim.seed, a.paths
        ))
    });
    let cfg = cosim::mc::McConfig {
        scenario: s,
        paths: a.paths,
        grid: a.grid,
        threads: a.threads,
        progress: !a.quiet,
    };
    let report = cosim::mc::run(&cfg)?;
    cosim::mc::write(&report, &out)?;
    say(&report.human());
    say(&format!(
        "wrote {} (mc.json, mc_timecourse.csv, mc_paths.csv, mc_timing.json, mc.svg/png)",
        out.display()
    ));
    Ok(true)
}

fn plot(a: &PlotArgs) -> Result<bool> {
    let files = cosim::plot::plot_dir(&a.dir)?;
    say(&format!(
        "wrote {} figure files (SVG + PNG) in {}",
        files.len(),
        a.dir.display()
    ));
    Ok(true)
}

/// Print a line to stdout; a closed pipe (`| head`) is not an error.
fn say(text: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stdout().lock(), "{text}");
}

fn sim(a: &SimArgs) -> Result<bool> {
    let s = cosim::load_scenario(&a.scenario.scenario, &a.scenario.overrides())?;
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("runs/{}-seed{}-in-process", s.name, s.sim.seed)));
    let outcome = cosim::run_in_process(&s, &out)?;
    say(&outcome.summary.human());
    say(&format!(
        "wrote {}/trace.csv and summary.json",
        out.display()
    ));
    if let Some(d) = &outcome.divergence {
        eprintln!("cosim: {d}");
    }
    if a.plot {
        let files = cosim::plot::plot_dir(&out)?;
        say(&format!(
            "wrote {} figure files (SVG + PNG) in {}",
            files.len(),
            out.display()
        ));
    }
    Ok(outcome.divergence.is_none())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let r = match &cli.cmd {
        Cmd::Sim(a) => sim(a),
        Cmd::Plot(a) => plot(a),
        Cmd::Mc(a) => mc(a),
    };
    match r {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(3),
        Err(e) => {
            eprintln!("cosim: {e:#}");
            ExitCode::FAILURE
        }
    }
}
