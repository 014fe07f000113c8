//! `hysteresis-proc`: the Bouc–Wen actuator process of the three-process co-simulation; the node is [`hysteresis_proc::node`], the skeleton
//! (flags, signals, hygiene, exit codes) `shared_types::runtime::process`.

use shared_types::runtime::alloc_count::CountingAlloc;
use shared_types::runtime::process;
use shared_types::runtime::PeerArgs;
use shared_types::services::Role;
use std::process::ExitCode;

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

fn main() -> ExitCode {
    process::main::<PeerArgs, _>(Role::Actuator, hysteresis_proc::node::main)
}
