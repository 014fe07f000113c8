//! The loop of the two middle processes of the ring, `ctrl-proc` and
//! `hysteresis-proc`: receive the upstream sample k, answer it through the
//! ring's rules ([`crate::ring::respond`]: skips, header, the stage's
//! `process`), stamp the hop, publish sample k downstream. Each process
//! supplies only its [`Stage`]; its place in the ring (`crate::ring::hop`)
//! follows from its role.
//!
//! Per sample: a ping (warm-up) is echoed at once with its stamps and no
//! step; an END is forwarded (it is also the plant's acknowledgement) and
//! ends the loop, with an error if it carried ABORT; any other sample must
//! be step k (in real time a later k is accepted and the gap counted as
//! skipped: older samples were overwritten while we were busy). Every
//! output names the step we stepped on before, so the plant can tell which
//! samples we skipped. A SIGINT/SIGTERM is looked for before every sample
//! and ends the loop as an interrupt. A failure of our own is announced
//! downstream as END|ABORT (best effort).

use super::alloc_count::{AllocSnapshot, WARMUP};
use super::clock::{mono_ns, sleep_until};
use super::error::check_stop;
use super::error::NodeError;
use super::mode::Mode;
use super::transport::{Rx, Transport, Tx, Wire};
use super::wait::{Expect, WaitStrategy, Waiter};
use crate::ring::{self, Stage};
use crate::wire::{Flags, HasHeader, Header, Hello, Stamps, NONE};
use std::time::Duration;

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
    /// The stderr lines of the allocations (ours must be 0; the
    /// transport's are counted apart, see [`super::alloc_count::transport_note`])
    /// and of the skips.
    pub fn lines(&self, mode: Mode, skipped_what: &str, transport: &str) -> Vec<String> {
        let mut v = Vec::new();
        if let Some(d) = self.alloc {
            v.push(format!(
                "allocations after warm-up ({} samples): ours {}, {transport} {} ({})",
                self.handled.saturating_sub(WARMUP),
                d.ours,
                d.ipc,
                super::alloc_count::transport_note(transport)
            ));
        }
        if mode == Mode::Realtime && self.skipped > 0 {
            v.push(format!(
                "{} {skipped_what} skipped (overwritten before read)",
                self.skipped
            ));
        }
        v
    }
}

/// What one received sample asks of the loop.
enum Flow {
    /// Go on with the next sample.
    Next,
    /// The run is over (the END was forwarded).
    Done,
}

/// The loop's state between samples.
struct StageLoop<'a, Tr: Transport, S: Stage>
where
    S::In: Wire,
    S::Out: Wire,
{
    rx: Tr::Rx<S::In>,
    tx: Tr::Tx<S::Out>,
    cfg: &'a StageConfig,
    waiter: Waiter,
    upstream_pid: u32,
    /// The step expected next.
    k: u64,
    /// The step we stepped on last ([`NONE`] before the first).
    last: u64,
    /// The plant's send stamp of the last sample stepped on [ns].
    last_stamp: u64,
    report: StageReport,
    warm: Option<AllocSnapshot>,
}

/// A stage's two connected ports and the upstream peer's pid.
struct Ports<Tr: Transport, S: Stage>
where
    S::In: Wire,
    S::Out: Wire,
{
    rx: Tr::Rx<S::In>,
    tx: Tr::Tx<S::Out>,
    upstream_pid: u32,
}

/// Open both ports of the stage's hop, shake hands, wait for the
/// connections.
fn connect<Tr: Transport, S: Stage>(
    tr: &mut Tr,
    cfg: &StageConfig,
) -> Result<Ports<Tr, S>, NodeError>
where
    S::In: Wire,
    S::Out: Wire,
{
    let hop = ring::hop(S::ROLE);
    let mut rx = tr.subscriber::<S::In>(hop.input)?;
    let mut tx = tr.publisher::<S::Out>(hop.output)?;
    let peers = tr.handshake(&cfg.hello)?;
    rx.set_publisher(peers.hello(S::In::SENDER));
    tx.wait_connected(cfg.timeout)?;
    rx.wait_connected(cfg.timeout)?;
    Ok(Ports {
        rx,
        tx,
        upstream_pid: peers.pid(S::In::SENDER),
    })
}

impl<Tr: Transport, S: Stage> StageLoop<'_, Tr, S>
where
    S::In: Wire,
    S::Out: Wire,
{
    /// Real time: sleep through most of the period instead of polling it
    /// away (`--wake-ahead-us`).
    fn doze(&self) {
        if self.cfg.mode == Mode::Realtime && self.cfg.wake_ahead_ns > 0 && self.last_stamp > 0 {
            let at = (self.last_stamp + self.cfg.period_ns).saturating_sub(self.cfg.wake_ahead_ns);
            if mono_ns() < at {
                sleep_until(at);
            }
        }
    }

    /// Send a header-only answer to `h`.
    fn bare(&mut self, h: &Header, flags: Flags, stamps: Stamps) -> Result<(), NodeError> {
        let (role, last) = (S::ROLE, self.last);
        self.tx.send_with(|o| {
            *o.header_mut() = ring::answer_header(role, h, flags, stamps, last);
        })
    }

    /// Receive one sample and answer it.
    fn serve_one(&mut self, stage: &mut S) -> Result<Flow, NodeError> {
        // A SIGINT/SIGTERM sent to us: checked every step, as the plant
        // does (the wait looks only when it falls back to polling, which a
        // lockstep peer that is always answered in time may never do).
        check_stop()?;
        self.doze();
        let expect = Expect::sample::<S::In>(self.upstream_pid, self.k);
        let input = self.waiter.recv(&mut self.rx, expect)?;
        let h = *input.header();
        if h.is_ping() {
            // Warm-up: echo at once, no step.
            self.bare(&h, h.flags(), h.stamps)?;
            return Ok(Flow::Next);
        }
        if h.is_end() {
            // The run is over: forward the END (downstream learns it from
            // us). END|ABORT: a peer failed; the survivors exit non-zero too.
            let _ = self.bare(&h, h.flags(), Stamps::default());
            if h.flags().contains(Flags::ABORT) {
                return Err(NodeError::from_abort(S::In::SENDER, h.k, h.flags()));
            }
            return Ok(Flow::Done);
        }
        if self.cfg.mode == Mode::Realtime && h.k > self.k {
            // Older samples were overwritten while we were busy.
            self.report.skipped += h.k - self.k;
            self.k = h.k;
        }
        if h.k != self.k {
            return Err(NodeError::Sequence {
                peer: S::In::SENDER,
                what: S::In::NAME,
                expected: self.k,
                got: h.k,
            });
        }
        let recv_ns = mono_ns();
        let mut last = self.last;
        let mut stepped = false;
        self.tx.send_with(|o| {
            stepped = ring::respond(stage, &input, &mut last, o);
            let compute_ns = mono_ns().saturating_sub(recv_ns);
            if stepped {
                let st = &mut o.header_mut().stamps;
                ring::stamp(S::ROLE, st, recv_ns, compute_ns, mono_ns());
            }
        })?;
        self.k += 1;
        if stepped {
            self.last_stamp = h.stamps.plant_send_ns;
            self.last = last;
            self.report.handled += 1;
            if self.report.handled == WARMUP {
                self.warm = Some(AllocSnapshot::now());
            }
        }
        Ok(Flow::Next)
    }
}

/// Run `stage` over `tr` until the plant's END.
pub fn run<Tr: Transport, S: Stage>(
    mut tr: Tr,
    cfg: &StageConfig,
    mut stage: S,
) -> (StageReport, Result<(), NodeError>)
where
    S::In: Wire,
    S::Out: Wire,
{
    let Ports {
        rx,
        tx,
        upstream_pid,
    } = match connect::<Tr, S>(&mut tr, cfg) {
        Ok(c) => c,
        Err(e) => return (StageReport::default(), Err(e)),
    };
    let mut l: StageLoop<'_, Tr, S> = StageLoop {
        rx,
        tx,
        cfg,
        waiter: Waiter::new(cfg.wait, cfg.timeout),
        upstream_pid,
        k: 0,
        last: NONE,
        last_stamp: 0,
        report: StageReport::default(),
        warm: None,
    };
    let res = loop {
        match l.serve_one(&mut stage) {
            Ok(Flow::Next) => {}
            Ok(Flow::Done) => break Ok(()),
            Err(e) => break Err(e),
        }
    };
    l.report.alloc = l.warm.map(AllocSnapshot::since);
    if let Err(e) = &res {
        if !matches!(e, NodeError::PeerAborted { .. }) {
            // Tell the others the run is aborted (best effort); a
            // forwarded abort has been passed on already.
            let h = Header {
                k: l.k,
                ..Header::default()
            };
            let _ = l.bare(&h, e.abort_flags(S::ROLE), Stamps::default());
        }
    }
    (l.report, res)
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
) -> Result<super::process::Finish, NodeError>
where
    S::In: Wire,
    S::Out: Wire,
{
    use super::args::TransportKind;
    use super::transport::{iox::Iox, uds::Uds};
    let cfg = StageConfig::from_args(c, p, ctx, s)?;
    let opts = c.transport_options(ctx.role, ctx.wait)?;
    let (report, res) = match c.transport {
        TransportKind::Iceoryx2 => run(Iox::open(&opts)?, &cfg, stage),
        TransportKind::Uds => run(Uds::open(&opts)?, &cfg, stage),
        #[cfg(feature = "zenoh")]
        TransportKind::Zenoh => run(super::transport::zenoh::Zenoh::open(&opts)?, &cfg, stage),
        #[cfg(not(feature = "zenoh"))]
        TransportKind::Zenoh => return Err(super::transport::zenoh_missing()),
    };
    for line in report.lines(c.mode, skipped_what, c.transport.name()) {
        eprintln!("{}: {line}", S::ROLE.process_name());
    }
    res.map(|()| super::process::Finish::Completed)
}
