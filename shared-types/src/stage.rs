//! The loop of the two middle processes of the ring, `ctrl-proc` and
//! `hysteresis-proc`: receive the upstream sample k, step the model,
//! publish sample k downstream. Everything but the model step is the same
//! for both, so it lives here once; each process supplies a [`Stage`].
//!
//! Per sample: a ping (warm-up) is echoed at once with its stamps and no
//! step; an END is forwarded (it is also the plant's acknowledgement) and
//! ends the loop, with an error if it carried ABORT; any other sample must
//! be step k (in real time a later k is accepted and the gap counted as
//! skipped: older samples were overwritten while we were busy). A failure
//! of our own is announced downstream as END|ABORT (best effort). At exit
//! one stderr line reports the loop's allocations after warm-up (ours must
//! be 0; iceoryx2's own are counted apart) and, in real time, the skips.

use crate::alloc_count::AllocSnapshot;
use crate::ipc::{
    self, hello_for, Expect, Iox, IpcError, IpcOptions, Mode, ProcArgs, Rx, Transport,
    TransportKind, Tx, Waiter,
};
use crate::rt::sleep_until;
use crate::scenario::Scenario;
use crate::services::{Link, Role};
use crate::wire::{flags, monotonic_ns, HasHeader, Header, Stamps};

/// Samples after which the loop counts as warmed up (allocation report).
pub const WARMUP: u64 = 1000;

/// What a middle process does with one sample; the rest is [`serve`]'s.
pub trait Stage {
    /// The sample received from upstream.
    type In: ipc::Wire + HasHeader;
    /// The sample published downstream.
    type Out: ipc::Wire + HasHeader;
    /// The model's result of one step, kept outside the sample so that the
    /// step is timed apart from the send.
    type Step;
    /// Our role.
    const ROLE: Role;
    /// Who publishes [`Self::In`].
    const UPSTREAM: Role;
    /// The link we subscribe to.
    const INPUT: &'static Link;
    /// The link we publish on.
    const OUTPUT: &'static Link;
    /// Name of [`Self::In`] in error messages, e.g. "PlantSample".
    const IN_NAME: &'static str;
    /// What a skipped input is called in the report, e.g. "plant samples".
    const SKIPPED: &'static str;

    /// Step the model on sample k.
    fn step(&mut self, input: &Self::In) -> Self::Step;
    /// Write the step's values (and flags, if any) into the outgoing sample;
    /// its header's k, t, n and stamps are set by the loop.
    fn fill(step: &Self::Step, out: &mut Self::Out);
    /// Our three stamps in the sample's [`Stamps`]: (receive, compute, send).
    fn hop(st: &mut Stamps) -> (&mut u64, &mut u64, &mut u64);
}

/// Open the transport of the flags and run `stage` until the plant's END.
pub fn serve<S: Stage>(
    a: &ProcArgs,
    opts: &IpcOptions,
    s: &Scenario,
    stage: S,
) -> Result<(), IpcError> {
    // (wake-ahead, period) [ns]: the real-time sleep between samples.
    let wake = match opts.mode {
        Mode::Realtime => (a.wake_ahead_us * 1000, a.period_ns(s.sim.dt)),
        Mode::Lockstep => (0, 0),
    };
    match a.transport {
        TransportKind::Iceoryx2 => run_loop(Iox::open(opts)?, opts, s, wake, stage),
        TransportKind::Uds => run_loop(ipc::uds::Uds::open(opts)?, opts, s, wake, stage),
    }
}

fn run_loop<Tr: Transport, S: Stage>(
    mut tr: Tr,
    opts: &IpcOptions,
    s: &Scenario,
    wake: (u64, u64),
    mut stage: S,
) -> Result<(), IpcError> {
    let mut rx = tr.subscriber::<S::In>(S::INPUT)?;
    let mut tx = tr.publisher::<S::Out>(S::OUTPUT)?;
    let peers = tr.handshake(&hello_for(S::ROLE, s))?;
    tx.wait_connected(opts.timeout)?;
    rx.wait_connected(opts.timeout)?;
    let waiter = Waiter::new(opts);
    let upstream_pid = peers.pid(S::UPSTREAM);
    let n = s.order() as u32;
    let mut k: u64 = 0;
    let mut forwarded = false;
    let mut handled: u64 = 0;
    let mut skipped: u64 = 0;
    let mut warm: Option<AllocSnapshot> = None;
    let (wake_ahead, period) = wake;
    let mut last_stamp: u64 = 0;
    // A header-only sample: k, n and flags (pings keep their stamps).
    let bare = |o: &mut S::Out, k: u64, fl: u32, st: Stamps| {
        let h: &mut Header = o.header_mut();
        h.k = k;
        h.n = n;
        h.flags = fl;
        h.stamps = st;
    };
    let res = loop {
        if wake_ahead > 0 && last_stamp > 0 {
            // Sleep through most of the period instead of polling it away.
            let at = (last_stamp + period).saturating_sub(wake_ahead);
            if monotonic_ns() < at {
                sleep_until(at);
            }
        }
        let expect = Expect {
            peer: S::UPSTREAM,
            pid: upstream_pid,
            what: S::IN_NAME,
            k,
        };
        let input = match waiter.recv(&mut rx, expect) {
            Ok(p) => p,
            Err(e) => break Err(e),
        };
        let h = *input.header();
        if h.is_ping() {
            // Warm-up: echo at once, no step.
            if let Err(e) = tx.send_with(|o| bare(o, h.k, h.flags, h.stamps)) {
                break Err(e);
            }
            continue;
        }
        if h.is_end() {
            // The run is over: forward the END (downstream learns it from
            // us). END|ABORT: a peer failed; the survivors exit non-zero too.
            let _ = tx.send_with(|o| bare(o, h.k, h.flags, Stamps::default()));
            if h.flags & flags::ABORT != 0 {
                forwarded = true;
                break Err(IpcError::from_abort(S::UPSTREAM, h.k, h.flags));
            }
            break Ok(());
        }
        if opts.mode == Mode::Realtime && h.k > k {
            // Older samples were overwritten while we were busy.
            skipped += h.k - k;
            k = h.k;
        }
        if h.k != k {
            break Err(IpcError::Sequence {
                peer: S::UPSTREAM,
                what: S::IN_NAME,
                expected: k,
                got: h.k,
            });
        }
        let recv_ns = monotonic_ns();
        last_stamp = h.stamps.plant_send_ns;
        let step = stage.step(&input);
        let compute_ns = monotonic_ns().saturating_sub(recv_ns);
        let sent = tx.send_with(|o| {
            S::fill(&step, o);
            let oh = o.header_mut();
            oh.k = k;
            oh.t = h.t;
            oh.n = n;
            oh.stamps = h.stamps;
            let (recv, compute, send) = S::hop(&mut oh.stamps);
            *recv = recv_ns;
            *compute = compute_ns;
            *send = monotonic_ns();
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
    report::<S>(warm, handled, skipped, opts.mode);
    if let (Err(e), false) = (&res, forwarded) {
        // Tell the others the run is aborted (best effort).
        let fl = e.abort_flags(S::ROLE);
        let _ = tx.send_with(|o| bare(o, k, fl, Stamps::default()));
    }
    res
}

/// One stderr line: the loop's allocations after warm-up (ours must be 0)
/// and, in real time, the steps skipped.
fn report<S: Stage>(warm: Option<AllocSnapshot>, handled: u64, skipped: u64, mode: Mode) {
    let name = S::ROLE.process_name();
    if let Some(w) = warm {
        let d = AllocSnapshot::since(w);
        eprintln!(
            "{name}: allocations after warm-up ({} samples): ours {}, iceoryx2 {}",
            handled - WARMUP,
            d.ours,
            d.ipc
        );
    }
    if mode == Mode::Realtime && skipped > 0 {
        eprintln!(
            "{name}: {skipped} {} skipped (overwritten before read)",
            S::SKIPPED
        );
    }
}
