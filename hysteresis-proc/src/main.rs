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

use anyhow::Result;
use clap::Parser;
use hysteresis_proc::{BoucWen, BoucWenParams};
use shared_types::alloc_count::{AllocSnapshot, CountingAlloc};
use shared_types::ipc::{
    self, exit_code, hello_for, Expect, Iox, IpcError, IpcOptions, Mode, ProcArgs, Rx, Transport,
    TransportKind, Tx, Waiter,
};
use shared_types::rt::sleep_until;
use shared_types::services::{Role, LINKS};
use shared_types::wire::{flags, monotonic_ns, ActuatorSample, ControlSample};
use shared_types::Scenario;
use std::process::ExitCode;

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

/// Samples after which the loop counts as warmed up (allocation report).
const WARMUP: u64 = 1000;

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
    // (wake-ahead, period) [ns]: the real-time sleep between samples.
    let wake = match opts.mode {
        Mode::Realtime => (a.wake_ahead_us * 1000, a.period_ns(s.sim.dt)),
        Mode::Lockstep => (0, 0),
    };
    match a.transport {
        TransportKind::Iceoryx2 => run_loop(Iox::open(&opts)?, &opts, &s, wake, act)?,
        TransportKind::Uds => run_loop(ipc::uds::Uds::open(&opts)?, &opts, &s, wake, act)?,
    }
    Ok(())
}

fn run_loop<Tr: Transport>(
    mut tr: Tr,
    opts: &IpcOptions,
    s: &Scenario,
    wake: (u64, u64),
    mut act: BoucWen,
) -> Result<(), IpcError> {
    let mut rx = tr.subscriber::<ControlSample>(&LINKS[1])?;
    let mut tx = tr.publisher::<ActuatorSample>(&LINKS[2])?;
    let peers = tr.handshake(&hello_for(Role::Actuator, s))?;
    tx.wait_connected(opts.timeout)?;
    rx.wait_connected(opts.timeout)?;
    let waiter = Waiter::new(opts);
    let ctrl_pid = peers.pid(Role::Ctrl);
    let n = s.order() as u32;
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
        let c = match waiter.recv(
            &mut rx,
            Expect {
                peer: Role::Ctrl,
                pid: ctrl_pid,
                what: "ControlSample",
                k,
            },
        ) {
            Ok(c) => c,
            Err(e) => break Err(e),
        };
        if c.header.is_ping() {
            // Warm-up: echo at once, no step.
            let (kk, fl, st) = (c.header.k, c.header.flags, c.header.stamps);
            if let Err(e) = tx.send_with(|a| {
                a.header.k = kk;
                a.header.n = n;
                a.header.flags = fl;
                a.header.stamps = st;
            }) {
                break Err(e);
            }
            continue;
        }
        if c.header.is_end() {
            let fl = c.header.flags;
            let kk = c.header.k;
            let _ = tx.send_with(|a| {
                a.header.k = kk;
                a.header.n = n;
                a.header.flags = fl;
            });
            // END|ABORT: a peer failed; the survivors exit non-zero too.
            if fl & flags::ABORT != 0 {
                forwarded = true;
                break Err(IpcError::from_abort(Role::Ctrl, kk, fl));
            }
            break Ok(());
        }
        if opts.mode == Mode::Realtime && c.header.k > k {
            skipped += c.header.k - k;
            k = c.header.k;
        }
        if c.header.k != k {
            break Err(IpcError::Sequence {
                peer: Role::Ctrl,
                what: "ControlSample",
                expected: k,
                got: c.header.k,
            });
        }
        let recv_ns = monotonic_ns();
        last_stamp = c.header.stamps.plant_send_ns;
        let (out, fl) = match act.step(c.v) {
            Ok(o) => (o, 0),
            Err(_) => (
                hysteresis_proc::ActuatorOut {
                    u: f64::NAN,
                    varsigma: f64::NAN,
                },
                flags::ACTUATOR_ERROR,
            ),
        };
        let cap_hits = act.cap_hits();
        let compute_ns = monotonic_ns().saturating_sub(recv_ns);
        let sent = tx.send_with(|a| {
            a.header.k = k;
            a.header.t = c.header.t;
            a.header.n = n;
            a.header.flags = fl;
            a.header.stamps = c.header.stamps;
            a.header.stamps.act_recv_ns = recv_ns;
            a.header.stamps.act_compute_ns = compute_ns;
            a.u = out.u;
            a.varsigma = out.varsigma;
            a.cap_hits = cap_hits;
            a.header.stamps.act_send_ns = monotonic_ns();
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
        let fl = e.abort_flags(Role::Actuator);
        let _ = tx.send_with(|a| {
            a.header.k = k;
            a.header.n = n;
            a.header.flags = fl;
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
            "hysteresis-proc: allocations after warm-up ({} samples): ours {}, iceoryx2 {}",
            handled - WARMUP,
            d.ours,
            d.ipc
        );
    }
    if mode == Mode::Realtime && skipped > 0 {
        eprintln!("hysteresis-proc: {skipped} control samples skipped (overwritten before read)");
    }
}
