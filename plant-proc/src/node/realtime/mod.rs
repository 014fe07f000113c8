//! The plant's real-time run: the engine's loop with the real-time clock
//! ([`clock`]: tick k due at t0 + k·period, absolute deadlines) and the
//! real-time peers ([`peers`]: x_k out at tick k, every sample in with its
//! arrival time until tick k+1). Every sample that reaches the plant goes
//! to the world with its arrival time on the plant's clock, so the world
//! applies it from that moment (`arrival`, the default) or over the whole
//! step (`ideal`). If u_k did not arrive by tick k+1 that is a deadline
//! miss: the step runs with the input in force. Late samples still reach
//! the record (their own row) and act when they arrive if they are the
//! newest. The record (the crash-safe log) is the row buffer; the
//! histograms are pre-sized; nothing in the loop allocates or makes a
//! system call to record.
//!
//! Before tick 0, [`PINGS`] warm-up pings go around the ring (echoed
//! without stepping the models), so the clock starts with all three
//! processes in their loops. If no ActuatorSample at all arrives for
//! `--grace` seconds, the plant names the silent (or dead) peer and stops.

mod clock;
mod peers;
mod skips;
pub(crate) mod stats;

use super::outcome::{End, LoopResult};
use super::ports::Ports;
use super::PlantConfig;
use crate::engine;
use crate::world::World;
use clock::RtClock;
use peers::RealtimePeers;
pub(crate) use peers::AFTER_SWITCH_S;
use shared_types::record::summary::{AllocReport, HygieneReport, RealtimeStats};
use shared_types::record::Recorder;
use shared_types::runtime::alloc_count::{AllocSnapshot, WARMUP};
use shared_types::runtime::clock::mono_ns;
use shared_types::runtime::transport::{Rx, Transport, Tx};
use shared_types::runtime::wait::{Expect, Waiter};
use shared_types::runtime::NodeError;
use shared_types::services::Role;
use shared_types::wire::{ActuatorSample, ControlSample, Flags, Hello, PlantSample};

/// Delay from the end of the warm-up to tick 0 [ns].
const LEAD_NS: u64 = 2_000_000;
/// Warm-up pings around the ring before tick 0.
pub(crate) const PINGS: u64 = 200;

/// Warm up, tick until done, then shut the ring down.
pub(crate) fn run<Tr: Transport>(
    ports: &mut Ports<Tr>,
    waiter: &Waiter,
    cfg: &PlantConfig,
    world: &mut World,
    rec: &mut Recorder,
) -> LoopResult {
    let n = world.order() as u32;
    let hygiene = HygieneReport {
        plant: cfg.hygiene.clone(),
        ctrl: hygiene_of(ports.peers.hello(Role::Ctrl)),
        act: hygiene_of(ports.peers.hello(Role::Actuator)),
    };
    if let Err(e) = warm_up(ports, waiter, n) {
        let end = End::Failed(e);
        ports.shutdown(&end, 0, n, waiter);
        return LoopResult {
            end,
            ..LoopResult::default()
        };
    }
    let t0 = mono_ns() + LEAD_NS;
    rec.set_t0(t0);
    let mut clock = RtClock::new(t0, cfg.period_ns, cfg.spin_ns);
    let mut peers = RealtimePeers::new(ports, cfg, world, t0);
    let end = engine::run(world, &mut peers, &mut clock, rec);
    let loop_end = mono_ns();
    let allocs = clock.warm.map(AllocSnapshot::since);
    let wall_s = loop_end.saturating_sub(t0) as f64 * 1e-9;
    let committed = rec.committed();
    peers.ports().shutdown(&end, committed, n, waiter);
    peers.skips.flush(committed, rec);
    let mut h = std::mem::take(&mut peers.h);
    let cap_hits = peers.cap_hits;
    h.tick_lateness = clock.lateness;
    h.tick_period = clock.period;
    h.write_hgrms(&cfg.out);
    let sim_s = committed as f64 * world.dt();
    let realtime = RealtimeStats {
        latency: h.latencies(),
        period_ns: cfg.period_ns,
        rate_hz: 1e9 / cfg.period_ns as f64,
        rate_scale: cfg.rate_scale,
        spin_us: cfg.spin_ns / 1000,
        real_time_factor: if wall_s > 0.0 { sim_s / wall_s } else { 0.0 },
        after_switch_window_s: AFTER_SWITCH_S,
        alloc: allocs.map(|d| AllocReport {
            ours: d.ours,
            ipc: d.ipc,
            after_tick: WARMUP,
            ticks: committed.saturating_sub(WARMUP),
        }),
        rt: hygiene,
    };
    LoopResult {
        end,
        wall_s,
        cap_hits,
        realtime: Some(realtime),
        ..LoopResult::default()
    }
}

/// A peer's hygiene as its Hello announced it.
fn hygiene_of(h: &Hello) -> shared_types::record::summary::Hygiene {
    shared_types::record::summary::Hygiene {
        policy: shared_types::record::summary::SchedPolicy::from_hello_flag(h.fifo),
        priority: h.priority,
        cpus: (0..64).filter(|c| h.cpus & (1 << c) != 0).collect(),
        mlockall: h.hygiene & 1 != 0,
        pm_qos: h.hygiene & 2 != 0,
        timer_slack_ns: h.timer_slack_ns,
    }
}

/// Send [`PINGS`] pings around the ring, one at a time, each awaited (with
/// the peer timeout): afterwards all three processes are in their loops
/// with warm caches and page tables. The models are not stepped.
fn warm_up<Tr: Transport>(p: &mut Ports<Tr>, waiter: &Waiter, n: u32) -> Result<(), NodeError> {
    let act_pid = p.peers.pid(Role::Actuator);
    for i in 0..PINGS {
        p.tx.send_with(|s: &mut PlantSample| {
            s.header.k = i;
            s.header.n = n;
            s.header.set_flags(Flags::PING);
        })?;
        loop {
            let a: ActuatorSample = waiter.recv(
                &mut p.rx_act,
                Expect {
                    peer: Role::Actuator,
                    pid: act_pid,
                    what: "warm-up ActuatorSample",
                    k: i,
                },
            )?;
            if a.header.is_end() {
                return Err(NodeError::from_abort(Role::Actuator, 0, a.header.flags()));
            }
            if a.header.is_ping() && a.header.k == i {
                break;
            }
        }
        while let Some(c) = Rx::<ControlSample>::try_recv(&mut p.rx_ctrl)? {
            if c.header.is_end() {
                return Err(NodeError::from_abort(Role::Ctrl, 0, c.header.flags()));
            }
        }
    }
    Ok(())
}
