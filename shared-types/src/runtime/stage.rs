//! The loop of the two middle processes of the ring, `ctrl-proc` and
//! `hysteresis-proc`: receive the upstream sample k, step the model,
//! publish sample k downstream. Everything but the model step is the same
//! for both, so it lives here once; each process supplies a [`Stage`].
//!
//! Per sample: a ping (warm-up) is echoed at once with its stamps and no
//! step; an END is forwarded (it is also the plant's acknowledgement) and
//! ends the loop, with an error if it carried ABORT; a replayed skip (the
//! stage's skip flag, or SKIPPED from upstream) is answered with a
//! header-only SKIPPED sample and no step; any other sample must be step k
//! (in real time a later k is accepted and the gap counted as skipped:
//! older samples were overwritten while we were busy). Every output names
//! the step we stepped on before ([`Stage::prev`]), so the plant can tell
//! which samples we skipped. A SIGINT/SIGTERM is looked for before every
//! sample and ends the loop as an interrupt. A failure of our own is announced downstream
//! as END|ABORT (best effort).

use super::alloc_count::AllocSnapshot;
use super::clock::{mono_ns, sleep_until};
use super::error::NodeError;
use super::mode::Mode;
use super::signals::stop_requested;
use super::transport::{Rx, Transport, Tx, Wire};
use super::wait::{Expect, WaitStrategy, Waiter};
use crate::services::{Link, Role};
use crate::wire::{flags, HasHeader, Header, Hello, Stamps, NONE};
use std::time::Duration;

/// Samples after which the loop counts as warmed up (allocation report).
pub const WARMUP: u64 = 1000;

/// What a middle process does with one sample; the rest is [`run`]'s.
pub trait Stage {
    /// The sample received from upstream.
    type In: Wire + HasHeader;
    /// The sample published downstream.
    type Out: Wire + HasHeader;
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
    /// The flag of an input we must not step on (a replayed skip).
    const SKIP: u32;
    /// Input flags we pass downstream unchanged.
    const PASS: u32;

    /// Step the model on sample k.
    fn step(&mut self, input: &Self::In) -> Self::Step;
    /// Write the step's values (and flags, if any) into the outgoing sample;
    /// its header's k, t, n, stamps and prev fields are set by the loop.
    fn fill(step: &Self::Step, out: &mut Self::Out);
    /// Our three stamps in the sample's [`Stamps`]: (receive, compute, send).
    fn hop(st: &mut Stamps) -> (&mut u64, &mut u64, &mut u64);
    /// Our "previous step" field of the header.
    fn prev(h: &mut Header) -> &mut u64;
}

/// How the loop runs.
#[derive(Debug, Clone, Copy)]
pub struct StageConfig {
    /// Lockstep or real time.
    pub mode: Mode,
    /// How to wait for each sample.
    pub wait: WaitStrategy,
    /// Timeout per sample and for the start-up.
    pub timeout: Duration,
    /// Real time: sleep until this long before the next sample is due [ns]
    /// (0 = off).
    pub wake_ahead_ns: u64,
    /// Real time: the wall period [ns].
    pub period_ns: u64,
    /// Our Hello.
    pub hello: Hello,
}

/// What the loop did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StageReport {
    /// Samples stepped on.
    pub handled: u64,
    /// Real time: samples skipped (overwritten before read).
    pub skipped: u64,
    /// Allocations after [`WARMUP`] samples (None if the run was shorter).
    pub alloc: Option<AllocSnapshot>,
}

impl StageReport {
    /// The stderr line of the allocations (ours must be 0), and the skips.
    pub fn lines(&self, role: Role, mode: Mode, skipped_what: &str) -> Vec<String> {
        let name = role.process_name();
        let mut v = Vec::new();
        if let Some(d) = self.alloc {
            v.push(format!(
                "{name}: allocations after warm-up ({} samples): ours {}, iceoryx2 {}",
                self.handled.saturating_sub(WARMUP),
                d.ours,
                d.ipc
            ));
        }
        if mode == Mode::Realtime && self.skipped > 0 {
            v.push(format!(
                "{name}: {} {skipped_what} skipped (overwritten before read)",
                self.skipped
            ));
        }
        v
    }
}

/// Run `stage` over `tr` until the plant's END.
pub fn run<Tr: Transport, S: Stage>(
    mut tr: Tr,
    cfg: &StageConfig,
    mut stage: S,
) -> (StageReport, Result<(), NodeError>) {
    let mut report = StageReport::default();
    let mut rx = match tr.subscriber::<S::In>(S::INPUT) {
        Ok(r) => r,
        Err(e) => return (report, Err(e)),
    };
    let mut tx = match tr.publisher::<S::Out>(S::OUTPUT) {
        Ok(t) => t,
        Err(e) => return (report, Err(e)),
    };
    let connected = tr.handshake(&cfg.hello).and_then(|peers| {
        rx.set_publisher(peers.hello(S::UPSTREAM));
        tx.wait_connected(cfg.timeout)?;
        rx.wait_connected(cfg.timeout)?;
        Ok(peers)
    });
    let peers = match connected {
        Ok(p) => p,
        Err(e) => return (report, Err(e)),
    };
    let waiter = Waiter::new(cfg.wait, cfg.timeout);
    let upstream_pid = peers.pid(S::UPSTREAM);
    let mut k: u64 = 0;
    let mut last: u64 = NONE;
    let mut forwarded = false;
    let mut warm: Option<AllocSnapshot> = None;
    let mut last_stamp: u64 = 0;
    // A header-only sample: k, n, flags and stamps.
    let bare = |o: &mut S::Out, h: &Header, fl: u32, st: Stamps, last: u64| {
        let oh: &mut Header = o.header_mut();
        oh.k = h.k;
        oh.t = h.t;
        oh.n = h.n;
        oh.flags = fl;
        oh.stamps = st;
        oh.ctrl_prev = h.ctrl_prev;
        oh.act_prev = h.act_prev;
        *S::prev(oh) = last;
    };
    let res = loop {
        // A SIGINT/SIGTERM sent to us: checked every step, as the plant
        // does (the wait looks only when it falls back to polling, which a
        // lockstep peer that is always answered in time may never do).
        if let Some(sig) = stop_requested() {
            break Err(NodeError::Interrupted(sig));
        }
        if cfg.mode == Mode::Realtime && cfg.wake_ahead_ns > 0 && last_stamp > 0 {
            // Sleep through most of the period instead of polling it away.
            let at = (last_stamp + cfg.period_ns).saturating_sub(cfg.wake_ahead_ns);
            if mono_ns() < at {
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
            if let Err(e) = tx.send_with(|o| bare(o, &h, h.flags, h.stamps, last)) {
                break Err(e);
            }
            continue;
        }
        if h.is_end() {
            // The run is over: forward the END (downstream learns it from
            // us). END|ABORT: a peer failed; the survivors exit non-zero too.
            let _ = tx.send_with(|o| bare(o, &h, h.flags, Stamps::default(), last));
            if h.flags & flags::ABORT != 0 {
                forwarded = true;
                break Err(NodeError::from_abort(S::UPSTREAM, h.k, h.flags));
            }
            break Ok(());
        }
        if cfg.mode == Mode::Realtime && h.k > k {
            // Older samples were overwritten while we were busy.
            report.skipped += h.k - k;
            k = h.k;
        }
        if h.k != k {
            break Err(NodeError::Sequence {
                peer: S::UPSTREAM,
                what: S::IN_NAME,
                expected: k,
                got: h.k,
            });
        }
        if h.flags & (S::SKIP | flags::SKIPPED) != 0 {
            // A replayed skip: answer without stepping.
            let fl = flags::SKIPPED | (h.flags & S::PASS);
            if let Err(e) = tx.send_with(|o| bare(o, &h, fl, h.stamps, last)) {
                break Err(e);
            }
            k += 1;
            continue;
        }
        let recv_ns = mono_ns();
        last_stamp = h.stamps.plant_send_ns;
        let step = stage.step(&input);
        let compute_ns = mono_ns().saturating_sub(recv_ns);
        let sent = tx.send_with(|o| {
            S::fill(&step, o);
            let oh = o.header_mut();
            oh.k = k;
            oh.t = h.t;
            oh.n = h.n;
            oh.flags |= h.flags & S::PASS;
            oh.stamps = h.stamps;
            oh.ctrl_prev = h.ctrl_prev;
            oh.act_prev = h.act_prev;
            *S::prev(oh) = last;
            let (recv, compute, send) = S::hop(&mut oh.stamps);
            *recv = recv_ns;
            *compute = compute_ns;
            *send = mono_ns();
        });
        if let Err(e) = sent {
            break Err(e);
        }
        last = k;
        k += 1;
        report.handled += 1;
        if report.handled == WARMUP {
            warm = Some(AllocSnapshot::now());
        }
    };
    report.alloc = warm.map(AllocSnapshot::since);
    if let (Err(e), false) = (&res, forwarded) {
        // Tell the others the run is aborted (best effort).
        let fl = e.abort_flags(S::ROLE);
        let h = Header {
            k,
            ..Header::default()
        };
        let _ = tx.send_with(|o| bare(o, &h, fl, Stamps::default(), last));
    }
    (report, res)
}

impl StageConfig {
    /// The loop's settings from the flags of a middle process.
    pub fn from_args(
        c: &super::args::CommonArgs,
        p: &super::args::PeerArgs,
        ctx: &super::process::Context,
        s: &crate::Valid,
    ) -> Result<StageConfig, NodeError> {
        let timeout = c.check()?;
        let mut hello = super::handshake::hello_for(ctx.role, s);
        if let Some(v) = c.protocol {
            hello.protocol = v;
        }
        ctx.stamp_hello(&mut hello);
        Ok(StageConfig {
            mode: c.mode,
            wait: ctx.wait,
            timeout,
            wake_ahead_ns: p.wake_ahead_us * 1000,
            period_ns: c.period_ns(s.sim.dt),
            hello,
        })
    }
}

/// Open the transport of the flags and run `stage` on it until the END;
/// prints the loop's report lines (allocations, skips).
#[cfg(feature = "iceoryx2")]
pub fn serve<S: Stage>(
    c: &super::args::CommonArgs,
    p: &super::args::PeerArgs,
    ctx: &super::process::Context,
    s: &crate::Valid,
    stage: S,
    skipped_what: &str,
) -> Result<super::process::Finish, NodeError> {
    use super::args::TransportKind;
    use super::transport::{iox::Iox, uds::Uds};
    let cfg = StageConfig::from_args(c, p, ctx, s)?;
    let opts = c.transport_options(ctx.role, ctx.wait)?;
    let (report, res) = match c.transport {
        TransportKind::Iceoryx2 => run(Iox::open(&opts)?, &cfg, stage),
        TransportKind::Uds => run(Uds::open(&opts)?, &cfg, stage),
    };
    for line in report.lines(S::ROLE, c.mode, skipped_what) {
        eprintln!("{line}");
    }
    res.map(|()| super::process::Finish::Completed)
}
