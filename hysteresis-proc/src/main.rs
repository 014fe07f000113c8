//! `hysteresis-proc`: the Bouc–Wen actuator process. For each ControlSample
//! k it steps ς along v_k − v_{k−1} and publishes ActuatorSample{k, u, ς}
//! to the plant. A non-finite v_k is reported with
//! [`flags::ACTUATOR_ERROR`] (the plant's check of v_k stops the run, as in
//! the in-process run). An END from the controller is forwarded to the
//! plant (its acknowledgement), then the process exits 0.
//!
//! In real time (`--mode realtime`) it reacts to each ControlSample as it
//! comes: ς follows the v of the samples it actually received (a skipped
//! step is counted). At exit it reports on stderr how many allocations its
//! loop made after warm-up (ours, and iceoryx2's).
//!
//! The receive → step → publish loop is [`shared_types::stage`]'s, shared
//! with the other middle process; this file supplies the model step.

use anyhow::Result;
use clap::Parser;
use hysteresis_proc::{ActuatorOut, BoucWen, BoucWenParams};
use shared_types::alloc_count::CountingAlloc;
use shared_types::ipc::{self, exit_code, IpcError, ProcArgs};
use shared_types::services::{Link, Role, LINKS};
use shared_types::stage::{self, Stage};
use shared_types::wire::{flags, ActuatorSample, ControlSample, Stamps};
use std::process::ExitCode;

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

#[derive(Parser, Debug)]
#[command(
    name = "hysteresis-proc",
    version,
    about = "The Bouc-Wen actuator process of the three-process co-simulation"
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
            eprintln!("hysteresis-proc: {e:#}");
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
    let opts = a.ipc_options(Role::Actuator)?;
    a.pin()?;
    for w in a.rt_config().apply() {
        eprintln!("hysteresis-proc: warning: {w}");
    }
    let s = a.scenario()?;
    let act = BoucWen::new(BoucWenParams::from_scenario(&s))?;
    stage::serve(a, &opts, &s, ActStage(act))?;
    Ok(())
}

/// The actuator as the last middle stage of the ring: ControlSample k in,
/// ActuatorSample k out (to the plant).
struct ActStage(BoucWen);

/// One actuator step: the output, the sample's flags (0, or
/// [`flags::ACTUATOR_ERROR`] for a non-finite v_k), the cap-hit count.
struct ActStep {
    out: ActuatorOut,
    flags: u32,
    cap_hits: u64,
}

impl Stage for ActStage {
    type In = ControlSample;
    type Out = ActuatorSample;
    type Step = ActStep;
    const ROLE: Role = Role::Actuator;
    const UPSTREAM: Role = Role::Ctrl;
    const INPUT: &'static Link = &LINKS[1];
    const OUTPUT: &'static Link = &LINKS[2];
    const IN_NAME: &'static str = "ControlSample";
    const SKIPPED: &'static str = "control samples";

    #[inline]
    fn step(&mut self, c: &ControlSample) -> ActStep {
        let (out, flags) = match self.0.step(c.v) {
            Ok(o) => (o, 0),
            Err(_) => (
                ActuatorOut {
                    u: f64::NAN,
                    varsigma: f64::NAN,
                },
                flags::ACTUATOR_ERROR,
            ),
        };
        ActStep {
            out,
            flags,
            cap_hits: self.0.cap_hits(),
        }
    }

    #[inline]
    fn fill(st: &ActStep, a: &mut ActuatorSample) {
        a.header.flags = st.flags;
        a.u = st.out.u;
        a.varsigma = st.out.varsigma;
        a.cap_hits = st.cap_hits;
    }

    #[inline]
    fn hop(st: &mut Stamps) -> (&mut u64, &mut u64, &mut u64) {
        (
            &mut st.act_recv_ns,
            &mut st.act_compute_ns,
            &mut st.act_send_ns,
        )
    }
}
