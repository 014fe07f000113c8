//! `timer-floor`: a timer-only loop at a fixed rate, no IPC and no model —
//! this machine's own wake-up floor, for comparison with the real-time
//! co-simulation (same pacer as plant-proc: sleep to `spin` before the
//! absolute deadline, then spin).
//!
//! `timer-floor --rate 1000 --seconds 30 [--spin-us 50] [--cpu N] [--fifo P] [--json FILE]`
//! prints tick lateness and period percentiles [ns] and optionally writes them
//! as JSON.

use anyhow::{bail, Context, Result};
use clap::Parser;
use shared_types::rt::{mono_ns, LatencyHist, Pacer, RtConfig};
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    name = "timer-floor",
    about = "Timer-only loop: the machine's wake-up floor"
)]
struct Args {
    /// Tick rate [Hz].
    #[arg(long, default_value_t = 1000.0)]
    rate: f64,
    /// Run length [s].
    #[arg(long, default_value_t = 5.0)]
    seconds: f64,
    /// Spin this long before each deadline instead of sleeping [µs].
    #[arg(long, default_value_t = 50)]
    spin_us: u64,
    /// Pin to this CPU.
    #[arg(long)]
    cpu: Option<usize>,
    /// SCHED_FIFO priority (warns and carries on where not permitted).
    #[arg(long)]
    fifo: Option<i32>,
    /// Lock memory (mlockall).
    #[arg(long)]
    mlockall: bool,
    /// Write the figures as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
}

fn run(a: &Args) -> Result<()> {
    if !(a.rate.is_finite() && a.rate > 0.0) {
        bail!("--rate must be a positive number, got {}", a.rate);
    }
    if !(a.seconds.is_finite() && a.seconds > 0.0) {
        bail!("--seconds must be a positive number, got {}", a.seconds);
    }
    let rt = RtConfig {
        cpu: a.cpu,
        fifo_priority: a.fifo,
        mlockall: a.mlockall,
    };
    for w in rt.apply() {
        eprintln!("timer-floor: warning: {w}");
    }
    let period = (1e9 / a.rate).round() as u64;
    let ticks = (a.seconds * a.rate).round() as u64;
    let mut lateness = LatencyHist::new();
    let mut periods = LatencyHist::new();
    let mut pacer = Pacer::new(mono_ns() + 1_000_000, period, a.spin_us * 1000);
    let mut last = None;
    let mut misses = 0u64;
    for _ in 0..ticks {
        let t = pacer.wait();
        // a tick that wakes a whole period late has missed its slot
        if t.lateness_ns() >= period {
            misses += 1;
        }
        lateness.record_correct(t.lateness_ns(), period);
        if let Some(prev) = last {
            periods.record(t.actual_ns - prev);
        }
        last = Some(t.actual_ns);
    }
    let j = serde_json::json!({
        "rate_hz": a.rate,
        "ticks": ticks,
        "spin_us": a.spin_us,
        "tick_lateness_ns": lateness.stats_json(),
        "period_ns": periods.stats_json(),
        "miss_rate": misses as f64 / ticks.max(1) as f64,
    });
    let l = &j["tick_lateness_ns"];
    println!(
        "timer-floor {} Hz, {} ticks, spin {} µs: lateness p50 {} p99 {} p99.9 {} max {} ns; missed slots {}",
        a.rate, ticks, a.spin_us, l["p50"], l["p99"], l["p999"], l["max"], misses
    );
    if let Some(p) = &a.json {
        std::fs::write(p, serde_json::to_string_pretty(&j)? + "\n")
            .with_context(|| format!("cannot write {}", p.display()))?;
    }
    Ok(())
}

fn main() -> std::process::ExitCode {
    match run(&Args::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("timer-floor: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
