//! `ctrl-proc`: the controller process. For each PlantSample k it computes
//! v_k (and z, θ̂, ι, v̄ for the record) and publishes a ControlSample k to
//! the actuator and the plant. An END from the plant is forwarded to the
//! actuator, then the process exits 0.
//!
//! In real time (`--mode realtime`) it reacts to each PlantSample as it
//! comes: a step skipped because the plant's sample was overwritten (we were
//! too slow) is counted, not an error. At exit it reports on stderr how
//! many allocations its loop made after warm-up (ours, and iceoryx2's).
//!
//! The receive → step → publish loop is [`shared_types::stage`]'s, shared
//! with the other middle process; this file supplies the model step.

use anyhow::Result;
use clap::Parser;
use ctrl_proc::{ControlOut, Controller};
use shared_types::alloc_count::CountingAlloc;
use shared_types::ipc::{self, exit_code, IpcError, ProcArgs};
use shared_types::services::{Link, Role, LINKS};
use shared_types::stage::{self, Stage};
use shared_types::wire::{ControlSample, PlantSample, Stamps};
use std::process::ExitCode;

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

#[derive(Parser, Debug)]
#[command(
    name = "ctrl-proc",
    version,
    about = "The controller process of the three-process co-simulation"
)]
struct Cli {
    #[command(flatten)]
    args: ProcArgs,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    ipc::install_signal_handlers();
    match run(&cli.args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("ctrl-proc: {e:#}");
            let interrupted = e
                .downcast_ref::<IpcError>()
                .map_or(ipc::stop_requested().is_some(), IpcError::is_interrupt);
            ExitCode::from(if interrupted {
                exit_code::INTERRUPTED
            } else {
                exit_code::FAILURE
            })
        }
    }
}

fn run(a: &ProcArgs) -> Result<()> {
    let opts = a.ipc_options(Role::Ctrl)?;
    a.pin()?;
    for w in a.rt_config().apply() {
        eprintln!("ctrl-proc: warning: {w}");
    }
    let s = a.scenario()?;
    let ctrl = Controller::from_scenario(&s)?;
    stage::serve(a, &opts, &s, CtrlStage { ctrl, n: s.order() })?;
    Ok(())
}

/// The controller as the middle stage of the ring: PlantSample k in,
/// ControlSample k out (to the actuator and the plant).
struct CtrlStage {
    ctrl: Controller,
    /// The order n.
    n: usize,
}

impl Stage for CtrlStage {
    type In = PlantSample;
    type Out = ControlSample;
    type Step = ControlOut;
    const ROLE: Role = Role::Ctrl;
    const UPSTREAM: Role = Role::Plant;
    const INPUT: &'static Link = &LINKS[0];
    const OUTPUT: &'static Link = &LINKS[1];
    const IN_NAME: &'static str = "PlantSample";
    const SKIPPED: &'static str = "plant samples";

    #[inline]
    fn step(&mut self, p: &PlantSample) -> ControlOut {
        self.ctrl.step(p.header.t, &p.x[..self.n])
    }

    #[inline]
    fn fill(c: &ControlOut, o: &mut ControlSample) {
        o.v = c.v;
        o.yd = c.yd;
        o.iota = c.iota;
        o.vbar = c.vbar;
        o.z = c.z;
        o.theta = c.theta;
    }

    #[inline]
    fn hop(st: &mut Stamps) -> (&mut u64, &mut u64, &mut u64) {
        (
            &mut st.ctrl_recv_ns,
            &mut st.ctrl_compute_ns,
            &mut st.ctrl_send_ns,
        )
    }
}
