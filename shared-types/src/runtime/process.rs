//! The one process skeleton of `plant-proc`, `ctrl-proc` and
//! `hysteresis-proc`: parse the flags (a syntax error is clap's exit 2),
//! install the signal handlers, apply the real-time hygiene (each refused
//! item one warning line), settle the wait strategy (never an unbounded
//! poll under SCHED_FIFO), run the role's node, and turn its end into one
//! exit code: 0 done, 1 failed, 3 diverged, 130 interrupted. With
//! `--print-fingerprint` it prints the scenario's fingerprint and exits.

use super::args::CommonArgs;
use super::error::{exit_code, NodeError};
use super::hygiene::{self, Applied};
use super::signals::{install_signal_handlers, stop_requested};
use super::wait::WaitStrategy;
use crate::services::Role;
use crate::wire::Hello;
use std::process::ExitCode;

/// How a node's run ended (its messages are already printed).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Finish {
    /// Every step done.
    Completed,
    /// The run diverged (the record is valid up to it).
    Diverged,
    /// Stopped by SIGINT/SIGTERM (here or in a peer).
    Interrupted,
    /// Failed (the node has printed why).
    Failed,
}

/// A process's flags: the common ones and its role's own
/// ([`super::PlantArgs`] or [`super::PeerArgs`]).
#[derive(clap::Parser, Debug)]
struct Cli<R: clap::Args> {
    #[command(flatten)]
    common: CommonArgs,
    #[command(flatten)]
    own: R,
    /// Print the fingerprint of the effective scenario (the scenario flags
    /// applied; 16 hex digits, as the handshake compares it) and exit: for
    /// a client in another language (docs/WIRE.md §4).
    #[arg(long)]
    print_fingerprint: bool,
}

/// What the skeleton hands to a node.
#[derive(Debug)]
pub struct Context {
    /// Our role.
    pub role: Role,
    /// The hygiene in force (holds the PM QoS request).
    pub hygiene: Applied,
    /// The wait strategy to use.
    pub wait: WaitStrategy,
}

impl Context {
    /// Fill our Hello's hygiene fields.
    pub fn stamp_hello(&self, h: &mut Hello) {
        let r = &self.hygiene.report;
        h.fifo = r.policy.hello_flag();
        h.priority = r.priority;
        h.cpus = r
            .cpus
            .iter()
            .filter(|c| **c < 64)
            .fold(0u64, |m, c| m | (1 << c));
        h.hygiene = u32::from(r.mlockall) | (u32::from(r.pm_qos) << 1);
        h.timer_slack_ns = r.timer_slack_ns;
    }
}

/// The wait to use: `wanted`, or under SCHED_FIFO a bounded version of it
/// followed by a block (with a note of the change).
pub fn settle_wait(wanted: WaitStrategy, fifo: bool) -> (WaitStrategy, Option<String>) {
    if !fifo || !wanted.polls_unbounded() {
        return (wanted, None);
    }
    let mut w = wanted;
    w.block = true;
    if w.yield_phase && w.yields == u64::MAX {
        w.yields = 1_000;
    }
    if !w.yield_phase && w.spins == 0 {
        w.spins = super::args::defaults::SPIN_BEFORE_BLOCK;
    }
    (
        w,
        Some(format!(
            "under SCHED_FIFO a wait may not poll without end (it would starve every other process on its CPU): --wait {wanted} runs as {w}"
        )),
    )
}

/// Run the process of `role`: `node` gets the common flags, the role's own
/// flags `R` and the context.
pub fn main<R, F>(role: Role, node: F) -> ExitCode
where
    R: clap::Args,
    F: FnOnce(&CommonArgs, &R, &Context) -> Result<Finish, NodeError>,
{
    use clap::{CommandFactory, FromArgMatches};
    let name = role.process_name();
    let cmd = Cli::<R>::command()
        .name(name)
        .bin_name(name)
        .version(env!("CARGO_PKG_VERSION"))
        .about(format!(
            "{name}: one of the three processes of the co-simulation (`cosim launch` starts them)"
        ));
    let args = match Cli::<R>::from_arg_matches(&cmd.get_matches()) {
        Ok(a) => a,
        Err(e) => e.exit(),
    };
    let common = &args.common;
    if args.print_fingerprint {
        return match common.scenario.load() {
            Ok(s) => {
                println!("{:016x}", s.fingerprint());
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("{name}: {e}");
                ExitCode::from(exit_code::FAILURE)
            }
        };
    }
    install_signal_handlers();
    if let Err(e) = common.check() {
        eprintln!("{name}: {e}");
        return ExitCode::from(exit_code::FAILURE);
    }
    let applied = hygiene::apply(&common.hygiene(role));
    for w in &applied.warnings {
        eprintln!("{name}: warning: {w}");
    }
    let (wait, note) = settle_wait(common.wait(role), applied.is_fifo());
    if let Some(n) = note {
        eprintln!("{name}: note: {n}");
    }
    let ctx = Context {
        role,
        hygiene: applied,
        wait,
    };
    let code = match node(common, &args.own, &ctx) {
        Ok(Finish::Completed) => 0,
        Ok(Finish::Diverged) => exit_code::DIVERGED,
        Ok(Finish::Interrupted) => exit_code::INTERRUPTED,
        Ok(Finish::Failed) => exit_code::FAILURE,
        Err(e) => {
            eprintln!("{name}: {e}");
            if e.is_interrupt() || stop_requested().is_some() {
                exit_code::INTERRUPTED
            } else {
                exit_code::FAILURE
            }
        }
    };
    ExitCode::from(code)
}
