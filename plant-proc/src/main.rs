//! `plant-proc`: the plant process of the three-process co-simulation (it owns time
//! and records the run); the node is [`plant_proc::node`], the skeleton
//! (flags, signals, hygiene, exit codes) `shared_types::runtime::process`.

use shared_types::runtime::alloc_count::CountingAlloc;
use shared_types::runtime::process;
use shared_types::runtime::PlantArgs;
use shared_types::services::Role;
use std::process::ExitCode;

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

fn main() -> ExitCode {
    process::main::<PlantArgs, _>(Role::Plant, plant_proc::node::main)
}
