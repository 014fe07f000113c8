//! `timer-floor`: a timer-only loop at a fixed rate, no IPC and no model,
//! with exactly the real-time hygiene of the plant's loop (the same flags,
//! the same defaults, the same pacer): this machine's own wake-up floor for
//! that configuration.
//!
//! `timer-floor --rate 1000 --seconds 30 [--spin-us N] [hygiene flags] [--json FILE]`
//! prints the tick lateness percentiles and the missed slots (a wake-up a
//! whole period late), and optionally writes them as JSON.
//!
//! Like the plant's pacer it never skips a tick: a stall of L makes the
//! ⌊L/T⌋ ticks it passed late, each a missed slot. cyclictest skips the
//! deadlines a late wake-up passed and counts the stall once; the
//! benchmark lays cyclictest's samples out on the period grid to count its
//! missed slots this way (`cosim/src/bench/floor.rs`). Counted alike, the
//! two agree: run at once on the same CPU (both FIFO 80, 1 kHz, 20 s, a
//! machine loaded by builds), timer-floor and cyclictest saw 6 and 6, then
//! 9 and 8 missed slots, where cyclictest's own count of late wake-ups was
//! 3 and 4; at 10 kHz (10 s) 4,052 and 4,598, then 1,232 and 1,375
//! (cyclictest's own: 1,836 and 632).

use anyhow::Context;
use clap::Parser;
use cosim::bench::TimerFloor;
use shared_types::record::hist::LatencyHist;
use shared_types::runtime::args::{defaults, HygieneArgs, Mode};
use shared_types::runtime::clock::{mono_ns, Pacer};
use shared_types::runtime::hygiene;
use shared_types::services::Role;
use std::path::PathBuf;
use std::process::ExitCode;

/// Timer-only loop with the plant's real-time hygiene: the machine's wake-up floor.
#[derive(Parser, Debug)]
#[command(name = "timer-floor")]
struct Args {
    /// Tick rate [Hz].
    #[arg(long, default_value_t = 1000.0)]
    rate: f64,
    /// Run length [s].
    #[arg(long, default_value_t = 5.0)]
    seconds: f64,
    /// Spin this long before each deadline instead of sleeping [µs].
    #[arg(long, default_value_t = defaults::SPIN_US)]
    spin_us: u64,
    /// The plant's hygiene flags.
    #[command(flatten)]
    hygiene: HygieneArgs,
    /// Write the figures as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
}

fn run(a: &Args) -> anyhow::Result<()> {
    if !(a.rate.is_finite() && a.rate > 0.0 && a.rate <= 1e6) {
        anyhow::bail!("--rate must be a number in (0, 1e6], got {}", a.rate);
    }
    if !(a.seconds.is_finite() && a.seconds > 0.0 && a.seconds <= 86_400.0) {
        anyhow::bail!(
            "--seconds must be a number in (0, 86400], got {}",
            a.seconds
        );
    }
    a.hygiene.check()?;
    let applied = hygiene::apply(&a.hygiene.config(Mode::Realtime, Role::Plant));
    for w in &applied.warnings {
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
        // A tick that wakes a whole period late has missed its slot.
        if t.lateness_ns() >= period {
            misses += 1;
        }
        lateness.record_correct(t.lateness_ns(), period);
        if let Some(prev) = last {
            periods.record(t.actual_ns - prev);
        }
        last = Some(t.actual_ns);
    }
    let r = TimerFloor {
        rate_hz: a.rate,
        ticks,
        spin_us: a.spin_us,
        tick_lateness_ns: lateness.stats(),
        period_ns: periods.stats(),
        miss_rate: misses as f64 / ticks.max(1) as f64,
        missed_slots: misses,
        hygiene: applied.report.clone(),
    };
    let l = &r.tick_lateness_ns;
    println!(
        "timer-floor {} Hz, {} ticks, spin {} µs: lateness p50 {} p99 {} p99.9 {} max {} ns; missed slots {} ({})",
        a.rate, ticks, a.spin_us, l.p50, l.p99, l.p999, l.max, misses, r.hygiene.policy
    );
    if let Some(p) = &a.json {
        r.write(p)
            .with_context(|| format!("cannot write {}", p.display()))?;
    }
    Ok(())
}

fn main() -> ExitCode {
    match run(&Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("timer-floor: {e:#}");
            ExitCode::FAILURE
        }
    }
}
