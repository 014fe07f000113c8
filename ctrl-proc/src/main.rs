//! `ctrl-proc`: the controller process of the three-process co-simulation; the node
//! is [`ctrl_proc::node`].

use clap::Parser;
use shared_types::runtime::alloc_count::CountingAlloc;
use shared_types::runtime::process::{self, ProcessArgs};
use shared_types::runtime::{CommonArgs, PeerArgs};
use shared_types::services::Role;
use std::process::ExitCode;

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

/// The controller process of the three-process co-simulation.
#[derive(Parser, Debug)]
#[command(name = "ctrl-proc", version)]
struct Cli {
    #[command(flatten)]
    common: CommonArgs,
    #[command(flatten)]
    peer: PeerArgs,
}

impl ProcessArgs for Cli {
    fn common(&self) -> &CommonArgs {
        &self.common
    }
}

fn main() -> ExitCode {
    process::main::<Cli, _>(Role::Ctrl, |cli, ctx| {
        ctrl_proc::node::main(&cli.common, &cli.peer, ctx)
    })
}
