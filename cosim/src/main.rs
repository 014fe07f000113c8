//! `cosim`: the user's command line. `sim` (the in-process run), `launch`
//! (the three processes), `recover` (a record whose writer died), `plot`,
//! `mc`, `mc-merge`, `sweep`, `bench`. Bad input is one line and exit 1;
//! a flag that does not parse is clap's exit 2.

use anyhow::Result;
use clap::parser::ValueSource;
use clap::{Args, CommandFactory, FromArgMatches, Parser, Subcommand};
use cosim::launch::{self, Bins, LaunchSpec};
use shared_types::runtime::args::{CommonArgs, PeerArgs, PlantArgs, ScenarioArgs};
use shared_types::runtime::wait::WaitStrategy;
use std::path::PathBuf;
use std::process::ExitCode;

/// The Wan & Li co-simulation: in-process runs, the three processes, figures, Monte Carlo.
#[derive(Parser, Debug)]
#[command(name = "cosim", version)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// The in-process run: writes DIR/trace.csv, timing.csv and summary.json.
    Sim(SimArgs),
    /// Start and supervise plant-proc, ctrl-proc and hysteresis-proc.
    Launch(Box<LaunchArgs>),
    /// Render the record of a run whose plant died (trace.csv, timing.csv, summary.json).
    Recover(RecoverArgs),
}

#[derive(Args, Debug)]
struct SimArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Output folder (default runs/<scenario>-seed<seed>-in-process).
    #[arg(long)]
    out: Option<PathBuf>,
    /// When u acts: ideal (over the whole step) or arrival (from its arrival time).
    #[arg(long, default_value = "ideal")]
    actuation: String,
    /// Latency model: none | const:DUR | uniform:MIN:MAX | hgrm:FILE | replay:DIR, optionally ,loss:P.
    #[arg(long, default_value = "none")]
    latency: String,
}

#[derive(Args, Debug)]
struct LaunchArgs {
    #[command(flatten)]
    common: CommonArgs,
    #[command(flatten)]
    plant: PlantArgs,
    #[command(flatten)]
    peer: PeerArgs,
    /// The plant's wait strategy (default: --wait, else by mode).
    #[arg(long)]
    plant_wait: Option<WaitStrategy>,
    /// CPUs of plant, controller and actuator, e.g. 0:1:1 (instead of the defaults).
    #[arg(long)]
    pin: Option<String>,
    /// No live status line.
    #[arg(long)]
    no_status: bool,
    /// Folder of the three executables (default: next to cosim).
    #[arg(long)]
    bin_dir: Option<PathBuf>,
}

#[derive(Args, Debug)]
struct RecoverArgs {
    /// The run folder holding record.bin.
    dir: PathBuf,
}

/// Print a line to stdout; a closed pipe (`| head`) is not an error.
fn say(text: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stdout().lock(), "{text}");
}

fn sim(a: &SimArgs) -> Result<u8> {
    let s = a.scenario.load()?;
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("runs/{}-seed{}-in-process", s.name, s.sim.seed)));
    let cfg = plant_proc::WorldConfig {
        actuation: a.actuation.parse().map_err(anyhow::Error::msg)?,
        latency: a.latency.parse().map_err(anyhow::Error::msg)?,
    };
    let outcome = cosim::run_in_process(&s, &cfg, &out)?;
    say(&outcome.summary.human());
    say(&format!(
        "wrote {}/trace.csv, timing.csv and summary.json",
        out.display()
    ));
    match &outcome.divergence {
        Some(d) => {
            eprintln!("cosim: {d}");
            Ok(3)
        }
        None => Ok(0),
    }
}

fn launch_cmd(a: &LaunchArgs, domain_given: bool) -> Result<u8> {
    let mut common = a.common.clone();
    if !domain_given {
        common.domain = launch::unique_domain();
    }
    common.check().map_err(anyhow::Error::msg)?;
    common.scenario.load()?;
    let spec = LaunchSpec {
        common,
        plant: a.plant.clone(),
        peer: a.peer.clone(),
        plant_wait: a.plant_wait,
        pin: a.pin.as_deref().map(launch::parse_pin).transpose().map_err(anyhow::Error::msg)?,
        generated_domain: !domain_given,
        status: !a.no_status,
    };
    let bins = match &a.bin_dir {
        Some(d) => Bins::in_dir(d),
        None => Bins::beside_me().map_err(anyhow::Error::msg)?,
    };
    launch::catch_signals();
    let running = spec.start(&bins).map_err(anyhow::Error::msg)?;
    let o = running.wait();
    for w in &o.warnings {
        eprintln!("cosim launch: {w}");
    }
    for l in &o.proc(shared_types::services::Role::Plant).stdout {
        say(l);
    }
    if let Some(f) = &o.fault {
        eprintln!("cosim launch: {f}");
    } else if o.exit == 3 {
        if let Some(s) = &o.summary {
            if let (Some(t), Some(sig)) = (s.diverged_at, s.diverged_signal) {
                eprintln!("cosim launch: the run diverged at t = {t} s ({sig})");
            }
        }
    } else if o.exit == 130 {
        eprintln!("cosim launch: interrupted");
    }
    Ok(o.exit)
}

fn recover(a: &RecoverArgs) -> Result<u8> {
    let r = launch::recover(&a.dir).map_err(anyhow::Error::msg)?;
    say(&format!(
        "{}: {} committed steps{}; wrote trace.csv, timing.csv and summary.json",
        a.dir.display(),
        launch::thousands(r.committed),
        if r.finished {
            ""
        } else {
            " — the run did not finish"
        }
    ));
    Ok(0)
}

fn main() -> ExitCode {
    let matches = Cli::command().get_matches();
    let cli = match Cli::from_arg_matches(&matches) {
        Ok(c) => c,
        Err(e) => e.exit(),
    };
    let domain_given = matches
        .subcommand_matches("launch")
        .and_then(|m| m.value_source("domain"))
        .is_some_and(|s| s != ValueSource::DefaultValue);
    let r = match &cli.cmd {
        Cmd::Sim(a) => sim(a),
        Cmd::Launch(a) => launch_cmd(a, domain_given),
        Cmd::Recover(a) => recover(a),
    };
    match r {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("cosim: {e:#}");
            ExitCode::FAILURE
        }
    }
}
