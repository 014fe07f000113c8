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
}

fn sim(a: &SimArgs) -> Result<bool> {
    let s = cosim::load_scenario(&a.scenario.scenario, &a.scenario.overrides())?;
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("runs/{}-seed{}-in-process", s.name, s.sim.seed)));
    let outcome = cosim::run_in_process(&s, &out)?;
    println!("{}", outcome.summary.human());
    println!("wrote {}/trace.csv and summary.json", out.display());
    if let Some(d) = &outcome.divergence {
        eprintln!("cosim: {d}");
    }
    Ok(outcome.divergence.is_none())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let r = match &cli.cmd {
        Cmd::Sim(a) => sim(a),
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
