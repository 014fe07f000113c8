//! `plant-proc`: the plant process of the three-process co-simulation (it
//! owns time and records the run); the node is [`plant_proc::node`].

use clap::Parser;
use shared_types::runtime::alloc_count::CountingAlloc;
use shared_types::runtime::process::{self, ProcessArgs};
use shared_types::runtime::{CommonArgs, PlantArgs};
use shared_types::services::Role;
use std::process::ExitCode;

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

/// The plant process of the three-process co-simulation (records the run).
#[derive(Parser, Debug)]
#[command(name = "plant-proc", version)]
struct Cli {
    #[command(flatten)]
    common: CommonArgs,
    #[command(flatten)]
    plant: PlantArgs,
}

impl ProcessArgs for Cli {
    fn common(&self) -> &CommonArgs {
        &self.common
    }
}

fn main() -> ExitCode {
    process::main::<Cli, _>(Role::Plant, |cli, ctx| {
        plant_proc::node::main(&cli.common, &cli.plant, ctx)
    })
}
