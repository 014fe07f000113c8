//! `ctrl-proc`: the controller process. For each PlantSample k it computes
//! v_k (and z, θ̂, ι, v̄ for the record) and publishes a ControlSample k to
//! the actuator and the plant. An END from the plant is forwarded to the
//! actuator, then the process exits 0.
//!
//! In real time (`--mode realtime`) it reacts to each PlantSample as it
//! comes: a step skipped because the plant's sample was overwritten (we were
//! too slow) is counted, not an error. At exit it reports on stderr how
//! many allocations its loop made after warm-up (ours, and iceoryx2's).

use anyhow::Result;
use clap::Parser;
use ctrl_proc::Controller;
use shared_types::alloc_count::{AllocSnapshot, CountingAlloc};
use shared_types::ipc::{
    self, exit_code, hello_for, Expect, Iox, IpcError, IpcOptions, Mode, ProcArgs, Rx, Transport,
    TransportKind, Tx, Waiter,
};
use shared_types::rt::sleep_until;
use shared_types::services::{Role, LINKS};
use shared_types::wire::{flags, monotonic_ns, ControlSample, PlantSample};
use shared_types::Scenario;
use std::process::ExitCode;

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

/// Samples after which the loop counts as warmed up (allocation report).
const WARMUP: u64 = 1000;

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
    // (wake-ahead, period) [ns]: the real-time sleep between samples.
    let wake = match opts.mode {
        Mode::Realtime => (a.wake_ahead_us * 1000, a.period_ns(s.sim.dt)),
        Mode::Lockstep => (0, 0),
    };
    match a.transport {
        TransportKind::Iceoryx2 => run_loop(Iox::open(&opts)?, &opts, &s, wake, ctrl)?,
        TransportKind::Uds => run_loop(ipc::uds::Uds::open(&opts)?, &opts, &s, wake, ctrl)?,
    }
    Ok(())
}

fn run_loop<Tr: Transport>(
    mut tr: Tr,
    opts: &IpcOptions,
    s: &Scenario,
    wake: (u64, u64),
    mut ctrl: Controller,
) -> Result<(), IpcError> {
    let mut rx = tr.subscriber::<PlantSample>(&LINKS[0])?;
    let mut tx = tr.publisher::<ControlSample>(&LINKS[1])?;
    let peers = tr.handshake(&hello_for(Role::Ctrl, s))?;
    tx.wait_connected(opts.timeout)?;
    rx.wait_connected(opts.timeout)?;
    let waiter = Waiter::new(opts);
    let plant_pid = peers.pid(Role::Plant);
    let n = s.order();
    let mut k: u64 = 0;
    let mut forwarded = false;
    let mut handled: u64 = 0;
    let mut skipped: u64 = 0;
    let mut warm: Option<AllocSnapshot> = None;
    let (wake_ahead, period) = wake;
    let mut last_stamp: u64 = 0;
    let res = loop {
        if wake_ahead > 0 && last_stamp > 0 {
            // Sleep through most of the period instead of polling it away.
            let at = (last_stamp + period).saturating_sub(wake_ahead);
            if monotonic_ns() < at {
                sleep_until(at);
            }
        }
        let p = match waiter.recv(
            &mut rx,
            Expect {
                peer: Role::Plant,
                pid: plant_pid,
                what: "PlantSample",
                k,
            },
        ) {
            Ok(p) => p,
            Err(e) => break Err(e),
        };
        if p.header.is_ping() {
            // Warm-up: echo at once, no step.
            let (kk, fl, st) = (p.header.k, p.header.flags, p.header.stamps);
            if let Err(e) = tx.send_with(|c| {
                c.header.k = kk;
                c.header.n = n as u32;
                c.header.flags = fl;
                c.header.stamps = st;
            }) {
                break Err(e);
            }
            continue;
        }
        if p.header.is_end() {
            // The run is over: forward the END (the actuator learns it from
            // us) — it is also our acknowledgement to the plant.
            let fl = p.header.flags;
            let kk = p.header.k;
            let _ = tx.send_with(|c| {
                c.header.k = kk;
                c.header.n = n as u32;
                c.header.flags = fl;
            });
            if fl & flags::ABORT != 0 {
                forwarded = true;
                break Err(IpcError::from_abort(Role::Plant, kk, fl));
            }
            break Ok(());
        }
        if opts.mode == Mode::Realtime && p.header.k > k {
            // Older samples were overwritten while we were busy.
            skipped += p.header.k - k;
            k = p.header.k;
        }
        if p.header.k != k {
            break Err(IpcError::Sequence {
                peer: Role::Plant,
                what: "PlantSample",
                expected: k,
                got: p.header.k,
            });
        }
        let recv_ns = monotonic_ns();
        last_stamp = p.header.stamps.plant_send_ns;
        let c = ctrl.step(p.header.t, &p.x[..n]);
        let compute_ns = monotonic_ns().saturating_sub(recv_ns);
        let sent = tx.send_with(|o| {
            o.header.k = k;
            o.header.t = p.header.t;
            o.header.n = n as u32;
            o.header.stamps.plant_send_ns = p.header.stamps.plant_send_ns;
            o.header.stamps.ctrl_recv_ns = recv_ns;
            o.header.stamps.ctrl_compute_ns = compute_ns;
            o.v = c.v;
            o.yd = c.yd;
            o.iota = c.iota;
            o.vbar = c.vbar;
            o.z = c.z;
            o.theta = c.theta;
            o.header.stamps.ctrl_send_ns = monotonic_ns();
        });
        if let Err(e) = sent {
            break Err(e);
        }
        k += 1;
        handled += 1;
        if handled == WARMUP {
            warm = Some(AllocSnapshot::now());
        }
    };
    report_allocs(warm, handled, skipped, opts.mode);
    if let (Err(e), false) = (&res, forwarded) {
        // Tell the others the run is aborted (best effort).
        let fl = e.abort_flags(Role::Ctrl);
        let _ = tx.send_with(|c| {
            c.header.k = k;
            c.header.n = n as u32;
            c.header.flags = fl;
        });
    }
    res
}

/// One stderr line: the loop's allocations after warm-up (ours must be 0)
/// and, in real time, the steps skipped.
fn report_allocs(warm: Option<AllocSnapshot>, handled: u64, skipped: u64, mode: Mode) {
    if let Some(w) = warm {
        let d = AllocSnapshot::since(w);
        eprintln!(
            "ctrl-proc: allocations after warm-up ({} samples): ours {}, iceoryx2 {}",
            handled - WARMUP,
            d.ours,
            d.ipc
        );
    }
    if mode == Mode::Realtime && skipped > 0 {
        eprintln!("ctrl-proc: {skipped} plant samples skipped (overwritten before read)");
    }
}
