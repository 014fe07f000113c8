//! `cosim`: the user's command line. `sim` (the in-process run), `launch`
//! (the three processes), `recover` (a record whose writer died), `plot`,
//! `mc`, `mc-merge`, `sweep`, `bench`. Bad input is one line and exit 1;
//! a flag that does not parse is clap's exit 2.

use anyhow::Result;
use clap::parser::ValueSource;
use clap::{Args, CommandFactory, FromArgMatches, Parser, Subcommand};
use cosim::launch::{self, Bins, LaunchSpec};
use shared_types::runtime::args::ScenarioArgs;
use shared_types::runtime::exit_code;
use shared_types::runtime::wait::WaitStrategy;
use std::path::{Path, PathBuf};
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
    /// Figures of a run folder or a Monte Carlo folder (SVG + PNG, written inside DIR).
    Plot(PlotArgs),
    /// Monte Carlo: N independent sample paths in parallel (path i uses seed S + i).
    Mc(McArgs),
    /// Merge the shard folders of `cosim mc --shard I/N` into one Monte Carlo folder.
    McMerge(McMergeArgs),
    /// The Monte Carlo at each of several latency models: sweep.json and a figure.
    Sweep(SweepArgs),
    /// The latency benchmark: bench.json and BENCHMARKS.md.
    Bench(BenchArgs),
    /// Watch a running run from outside: one line a second (time, rate, misses, loop latency, σ, x, v, u).
    Top(TopArgs),
}

#[derive(Args, Debug)]
struct TopArgs {
    /// The run's domain (`cosim launch --domain D`); default: the one domain that has a run.
    #[arg(long)]
    domain: Option<String>,
    /// Seconds between lines.
    #[arg(long, default_value_t = 1.0)]
    every: f64,
}

#[derive(Args, Debug)]
struct PlotArgs {
    /// Run folder holding trace.csv (and summary.json, timing.csv, *.hgrm), or a Monte Carlo folder.
    dir: PathBuf,
}

#[derive(Args, Debug)]
struct McArgs {
    #[command(flatten)]
    ensemble: EnsembleArgs,
    /// Output folder (default runs/<scenario>-mc-seed<S>-n<N>, with -shard<I>of<N> for a shard).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Run only shard I of N (I = 1..N) and write its mergeable statistics
    /// (mc_partial.json) instead of a report; `cosim mc-merge` combines them.
    #[arg(long, value_name = "I/N")]
    shard: Option<cosim::mc::Shard>,
    /// When u acts: arrival (from its arrival time; the default) or ideal (over the whole step).
    #[arg(long)]
    actuation: Option<String>,
    /// Latency model of every path (as for `cosim sim`; not replay).
    #[arg(long, default_value = "none")]
    latency: String,
}

/// The flags of an ensemble of sample paths (`mc`, `sweep`).
#[derive(Args, Debug)]
struct EnsembleArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Number of sample paths (path i, 0-based, uses seed S + i): in all
    /// for `mc` (over all shards), at every point for `sweep`.
    #[arg(long)]
    paths: u64,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Time-course grid spacing [s], a multiple of dt (default 0.1).
    #[arg(long)]
    grid: Option<f64>,
    /// No progress output.
    #[arg(long)]
    quiet: bool,
}

impl EnsembleArgs {
    /// `--paths`, `--grid` and `--threads` (refused if 0, in one line, as
    /// every error here).
    fn ensemble(&self) -> Result<cosim::mc::Ensemble> {
        if self.threads == Some(0) {
            anyhow::bail!("--threads must be at least 1");
        }
        Ok(cosim::mc::Ensemble {
            paths: self.paths,
            grid: self.grid,
            threads: self.threads,
        })
    }

    /// `out`, else runs/<scenario>-<kind>-seed<S>-n<N><suffix>.
    fn out(
        &self,
        out: Option<&Path>,
        s: &shared_types::Valid,
        kind: &str,
        suffix: &str,
    ) -> PathBuf {
        out.map_or_else(
            || {
                PathBuf::from(format!(
                    "runs/{}-{kind}-seed{}-n{}{suffix}",
                    s.name, s.sim.seed, self.paths
                ))
            },
            Path::to_path_buf,
        )
    }
}

#[derive(Args, Debug)]
struct SweepArgs {
    #[command(flatten)]
    ensemble: EnsembleArgs,
    /// One point (repeat the flag): none | const:DUR | uniform:MIN:MAX | hgrm:FILE, optionally ,loss:P.
    #[arg(long = "latency", value_name = "SPEC", required = true)]
    latencies: Vec<String>,
    /// When u acts at every point: arrival (from its arrival time; the default) or ideal.
    #[arg(long)]
    actuation: Option<String>,
    /// A real-time run folder (from `cosim launch --mode realtime`) to mark
    /// on the figure: its loop latency p50/p99 and miss rate (repeatable).
    #[arg(long, value_name = "RUN_DIR")]
    measured: Vec<PathBuf>,
    /// A second scenario (built-in name or TOML file; e.g. the same plant
    /// under another controller) swept at the same points with the same
    /// flags: its sweep goes to OUT/compare/, both on OUT/compare.svg/png.
    #[arg(long, value_name = "SCENARIO")]
    compare: Option<String>,
    /// Output folder (default runs/<scenario>-sweep-seed<S>-n<N>).
    #[arg(long)]
    out: Option<PathBuf>,
}

#[derive(Args, Debug)]
struct McMergeArgs {
    /// Shard folders (the --out of each `cosim mc --shard I/N`), in any order.
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Output folder for mc.json, mc_timecourse.csv, mc_paths.csv, mc_timing.json, mc.svg/png.
    #[arg(long)]
    out: PathBuf,
}

#[derive(Args, Debug)]
struct BenchArgs {
    /// Wall seconds per real-time run (and per floor).
    #[arg(long, default_value_t = 30.0)]
    seconds: f64,
    /// Interleaved rounds: every configuration, then the floors, in each.
    #[arg(long, default_value_t = 3)]
    rounds: usize,
    /// Output folder (default runs/bench-<date>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write BENCHMARKS.md here (default: BENCHMARKS.md of the current folder).
    #[arg(long, default_value = "BENCHMARKS.md")]
    markdown: PathBuf,
    /// Do not write BENCHMARKS.md.
    #[arg(long)]
    no_markdown: bool,
    /// Instead: time the lockstep configurations side by side (wait
    /// strategies, placements, FIFO), `--repeats` runs each.
    #[arg(long)]
    lockstep_study: bool,
    /// Runs per configuration of the lockstep study.
    #[arg(long, default_value_t = 3)]
    repeats: usize,
}

#[derive(Args, Debug)]
struct SimArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Output folder (default runs/<scenario>-seed<seed>-in-process).
    #[arg(long)]
    out: Option<PathBuf>,
    /// When u acts: arrival (from its arrival time; the default) or ideal (over the whole
    /// step). A replay takes the actuation of the run it replays.
    #[arg(long)]
    actuation: Option<String>,
    /// Latency model: none | const:DUR | uniform:MIN:MAX | hgrm:FILE | replay:DIR, optionally ,loss:P.
    #[arg(long, default_value = "none")]
    latency: String,
    /// Also draw the figures of the run into the output folder (as `cosim plot`).
    #[arg(long)]
    plot: bool,
}

#[derive(Args, Debug)]
struct LaunchArgs {
    #[command(flatten)]
    procs: launch::ProcessFlags,
    /// The plant's wait strategy (default: --wait, else by mode).
    #[arg(long)]
    plant_wait: Option<WaitStrategy>,
    /// CPUs of plant, controller and actuator, e.g. 0:1:1 (instead of the defaults).
    #[arg(long)]
    pin: Option<String>,
    /// SCHED_FIFO priorities of plant, controller and actuator, e.g. 81:80:80
    /// (instead of --fifo or the default layout).
    #[arg(long, value_parser = launch::parse_prio)]
    prio: Option<[i32; 3]>,
    /// No live status line.
    #[arg(long)]
    no_status: bool,
    /// Draw the run's figures at the end (as `cosim plot` on its folder).
    #[arg(long)]
    plot: bool,
    /// Folder of the three executables (default: next to cosim).
    #[arg(long)]
    bin_dir: Option<PathBuf>,
    /// Run this command in the controller's role instead of ctrl-proc, e.g.
    /// "python3 clients/python/examples/pid.py" (split as a shell would;
    /// it joins from the COSIM_* variables of docs/WIRE.md §7).
    #[arg(long, value_name = "COMMAND")]
    ctrl_cmd: Option<String>,
    /// Run this command in the actuator's role instead of hysteresis-proc.
    #[arg(long, value_name = "COMMAND")]
    act_cmd: Option<String>,
    /// `ctrl` or `act`: that process runs on another host (with
    /// --transport zenoh and --zenoh-listen); the launch prints its command
    /// line and waits up to --timeout for it.
    #[arg(long, value_parser = launch::parse_remote, value_name = "ROLE")]
    remote: Option<shared_types::services::Role>,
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

/// What `cosim mc` and `cosim mc-merge` write.
const MC_FILES: &str = "mc.json, mc_timecourse.csv, mc_paths.csv, mc_timing.json, mc.svg/png";

/// Print `report`, then that `out` now holds `files`; exit code 0.
fn wrote(report: &str, out: &Path, files: &str) -> Result<u8> {
    say(report);
    say(&format!("wrote {} ({files})", out.display()));
    Ok(0)
}

/// `--actuation`, if given (the one rule of `Actuation` otherwise).
fn actuation(a: Option<&str>) -> Result<Option<shared_types::latency::Actuation>> {
    a.map(|a| a.parse().map_err(|e| anyhow::anyhow!("--actuation: {e}")))
        .transpose()
}

fn sim(a: &SimArgs) -> Result<u8> {
    let mut scenario = a.scenario.clone();
    scenario.replaying(Some(&a.latency));
    let s = scenario.load_finite()?;
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("runs/{}-seed{}-in-process", s.name, s.sim.seed)));
    let cfg = plant_proc::WorldConfig {
        actuation: actuation(a.actuation.as_deref())?,
        latency: a.latency.parse().map_err(anyhow::Error::msg)?,
    };
    let gone = shared_types::record::folder::claim(&out, cfg.latency.replayed())?;
    if let Some(note) = shared_types::record::folder::replaced_note(&out, &gone) {
        say(&note);
    }
    let outcome = cosim::run_in_process(&s, &cfg, &out)?;
    say(&outcome.summary.human());
    say(&format!(
        "wrote {}/trace.csv, timing.csv and summary.json",
        out.display()
    ));
    if a.plot {
        plot_into(&out)?;
    }
    match &outcome.divergence {
        Some(d) => {
            eprintln!("cosim: {d}");
            Ok(exit_code::DIVERGED)
        }
        None => Ok(0),
    }
}

fn plot_into(dir: &std::path::Path) -> Result<()> {
    // Monte Carlo and sweep folders have their own figures; plot knows
    // nothing of either.
    let files = if cosim::sweep::is_sweep_folder(dir) {
        cosim::sweep::replot(dir)?
    } else if cosim::mc::is_mc_folder(dir) {
        cosim::mc::replot(dir)?
    } else {
        cosim::plot::plot_dir(dir)?
    };
    say(&format!(
        "wrote {} figure files (SVG + PNG) in {}",
        files.len(),
        dir.display()
    ));
    Ok(())
}

fn plot(a: &PlotArgs) -> Result<u8> {
    plot_into(&a.dir)?;
    Ok(0)
}

fn mc(a: &McArgs) -> Result<u8> {
    let s = a.ensemble.scenario.load_finite()?;
    let latency: shared_types::latency::LatencySpec =
        a.latency.parse().map_err(anyhow::Error::msg)?;
    if matches!(latency.delay, shared_types::latency::Delay::Replay(_)) {
        anyhow::bail!("--latency replay: a replay is one run; use `cosim sim`");
    }
    let shard = a.shard.map_or(String::new(), |sh| {
        format!("-shard{}of{}", sh.index(), sh.count())
    });
    let out = a.ensemble.out(a.out.as_deref(), &s, "mc", &shard);
    let cfg = cosim::mc::McConfig {
        scenario: s,
        world: plant_proc::WorldConfig {
            actuation: actuation(a.actuation.as_deref())?,
            latency,
        },
        ensemble: a.ensemble.ensemble()?,
        progress: !a.ensemble.quiet,
    };
    if let Some(shard) = a.shard {
        let report = cosim::mc::run_shard(&cfg, shard)?;
        report.write(&out)?;
        say(&report.human());
        say(&format!(
            "wrote {} (mc_partial.json, mc_timing.json); merge with `cosim mc-merge`",
            out.display()
        ));
        return Ok(0);
    }
    let report = cosim::mc::run(&cfg)?;
    cosim::mc::write(&report, &out)?;
    wrote(&report.human(), &out, MC_FILES)
}

fn sweep(a: &SweepArgs) -> Result<u8> {
    let s = a.ensemble.scenario.load_finite()?;
    let latencies = a
        .latencies
        .iter()
        .map(|l| l.parse().map_err(anyhow::Error::msg))
        .collect::<Result<Vec<shared_types::latency::LatencySpec>>>()?;
    let out = a.ensemble.out(a.out.as_deref(), &s, "sweep", "");
    let cfg = cosim::sweep::SweepConfig {
        scenario: s,
        actuation: actuation(a.actuation.as_deref())?.unwrap_or_default(),
        latencies,
        ensemble: a.ensemble.ensemble()?,
        measured: a.measured.clone(),
        progress: !a.ensemble.quiet,
    };
    if let Some(other) = &a.compare {
        let o = shared_types::scenario::load(other, &a.ensemble.scenario.overrides())?;
        let (first, second) = cosim::sweep::compare::run(&cfg, &o)?;
        cosim::sweep::compare::write(&first, &second, &out)?;
        return wrote(
            &format!("{}\n{}", first.human(), second.human()),
            &out,
            &format!(
                "sweep.json, sweep_timing.json, sweep.svg/png; compare/: the same for {}; compare.svg/png: both",
                o.name
            ),
        );
    }
    let report = cosim::sweep::run(&cfg)?;
    cosim::sweep::write(&report, &out)?;
    wrote(
        &report.human(),
        &out,
        "sweep.json, sweep_timing.json, sweep.svg/png",
    )
}

fn mc_merge(a: &McMergeArgs) -> Result<u8> {
    let report = cosim::mc::merge(&a.dirs)?;
    cosim::mc::write(&report, &a.out)?;
    wrote(&report.human(), &a.out, MC_FILES)
}

fn bench(a: &BenchArgs) -> Result<u8> {
    if !(a.seconds.is_finite() && a.seconds > 0.0) {
        anyhow::bail!("--seconds {}: expected a positive number", a.seconds);
    }
    let exe = std::env::current_exe()?;
    let bin_dir = exe
        .parent()
        .ok_or_else(|| anyhow::anyhow!("the executable has no folder"))?
        .to_path_buf();
    let out = a.out.clone().unwrap_or_else(|| {
        let secs = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        PathBuf::from(format!("runs/bench-{secs}"))
    });
    let load = || {
        std::fs::read_to_string("/proc/loadavg")
            .map(|l| l.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
            .unwrap_or_default()
    };
    if a.lockstep_study {
        let bins = cosim::launch::Bins::in_dir(&bin_dir);
        let study = cosim::bench::lockstep_study::run(&bins, &out, a.repeats.max(1), 100.0)?;
        println!("{}", cosim::bench::lockstep_study::table(&study));
        return Ok(0);
    }
    let before = load();
    if a.rounds == 0 {
        anyhow::bail!("--rounds must be at least 1");
    }
    let cfg = cosim::bench::BenchConfig {
        seconds: a.seconds,
        rounds: a.rounds,
        out: out.clone(),
        bin_dir,
        command: format!(
            "scripts/bench.sh {}",
            std::env::args().skip(2).collect::<Vec<_>>().join(" ")
        )
        .trim_end()
        .to_string(),
        markdown: (!a.no_markdown).then(|| a.markdown.clone()),
    };
    let b = cosim::bench::run(&cfg)?;
    let after = load();
    say(&cosim::bench::table(&b));
    for rate in [1000, 10_000] {
        say(&format!("layout study, {} kHz:", rate / 1000));
        say(&cosim::bench::report::layout_table(&b, rate));
    }
    say(&cosim::bench::targets(&b));
    say(&format!(
        "(load average before {before}, after {after}; figures in {})",
        out.display()
    ));
    if let Some(md) = &cfg.markdown {
        cosim::bench::write_markdown(md, &b, &cfg, (&before, &after))?;
        say(&format!("wrote {}", md.display()));
    }
    Ok(0)
}

fn launch_cmd(a: &LaunchArgs, domain_given: bool) -> Result<u8> {
    let mut common = a.procs.common.clone();
    if !domain_given {
        common.domain = launch::unique_domain();
    }
    common.check().map_err(anyhow::Error::msg)?;
    // A replay's scenario is the run's own (no flag needed).
    common.scenario.replaying(a.procs.plant.latency.as_deref());
    common.scenario.load()?;
    let spec = LaunchSpec {
        common,
        plant: a.procs.plant.clone(),
        peer: a.procs.peer.clone(),
        plant_wait: a.plant_wait,
        pin: a.pin.as_deref().map(launch::parse_pin).transpose()?,
        prio: a.prio,
        generated_domain: !domain_given,
        status: !a.no_status,
        foreign: launch::Foreign::parse(a.ctrl_cmd.as_deref(), a.act_cmd.as_deref())?,
        remote: a.remote,
    };
    spec.check_remote()?;
    let bins = Bins::in_dir_or_beside_me(a.bin_dir.as_deref())?;
    launch::catch_signals();
    let running = spec.spawn(&bins)?;
    let o = running.wait();
    let plot_dir = (a.plot && o.out.join("trace.csv").exists()).then(|| o.out.clone());
    for w in &o.warnings {
        eprintln!("cosim launch: {w}");
    }
    for l in &o.proc(shared_types::services::Role::Plant).stdout {
        say(l);
    }
    if let Some(f) = &o.fault {
        eprintln!("cosim launch: {f}");
    } else if o.exit == exit_code::DIVERGED {
        if let Some(s) = &o.summary {
            if let (Some(t), Some(sig)) = (s.diverged_at, s.diverged_signal) {
                eprintln!(
                    "cosim launch: the run diverged at t = {} s ({sig})",
                    shared_types::record::Brief(t)
                );
            }
        }
    } else if o.exit == exit_code::INTERRUPTED {
        eprintln!("cosim launch: interrupted");
    }
    if let Some(d) = plot_dir {
        if let Err(e) = plot_into(&d) {
            eprintln!("cosim launch: plotting {} failed: {e:#}", d.display());
        }
    }
    Ok(o.exit)
}

fn recover(a: &RecoverArgs) -> Result<u8> {
    let r = launch::recover_dir(&a.dir)?;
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

#[cfg(feature = "top")]
fn top(a: &TopArgs) -> Result<u8> {
    if !(a.every.is_finite() && a.every >= 0.01) {
        anyhow::bail!("--every {}: give at least 0.01 s", a.every);
    }
    let domain = cosim::top::pick_domain(a.domain.as_deref())?;
    let every = std::time::Duration::from_secs_f64(a.every);
    Ok(cosim::top::watch(
        &domain,
        every,
        &mut std::io::stdout().lock(),
    )?)
}

#[cfg(not(feature = "top"))]
fn top(_: &TopArgs) -> Result<u8> {
    anyhow::bail!("this cosim was built without the `top` feature (iceoryx2)")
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
        Cmd::Plot(a) => plot(a),
        Cmd::Mc(a) => mc(a),
        Cmd::McMerge(a) => mc_merge(a),
        Cmd::Sweep(a) => sweep(a),
        Cmd::Bench(a) => bench(a),
        Cmd::Top(a) => top(a),
    };
    match r {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("cosim: {e:#}");
            ExitCode::FAILURE
        }
    }
}
