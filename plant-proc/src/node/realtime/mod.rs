//! The plant's real-time loop: it ticks every dt / rate-scale of wall time
//! against absolute deadlines (sleep, then spin the last `--spin-us`). At
//! tick k it begins step k and publishes x_k, then awaits ActuatorSample k
//! (and ControlSample k, for the record) until tick k+1 ([`await_step`]).
//! Every sample that reaches the plant goes to the world with its arrival
//! time on the plant's clock — ns of simulated time since tick 0 — so the
//! world applies it from that moment (`arrival`, the default) or over the
//! whole step (`ideal`). If u_k did not arrive by tick k+1 that is a
//! deadline miss: the step runs with the input in force. Late samples still
//! reach the record (their own row) and act when they arrive if they are
//! the newest. The record (the crash-safe log) is the row buffer; the
//! histograms are pre-sized; nothing in the loop allocates or makes a
//! system call to record.
//!
//! Before tick 0, [`PINGS`] warm-up pings go around the ring (echoed
//! without stepping the models), so the clock starts with all three
//! processes in their loops. If no ActuatorSample at all arrives for
//! `--grace` seconds, the plant names the silent (or dead) peer and stops.

pub mod await_step;
pub mod skips;
pub mod stats;

use super::outcome::{End, LoopResult, Outcome};
use super::ports::{connect, Ports};
use super::PlantConfig;
use crate::world::World;
use await_step::Inbox;
use shared_types::record::summary::{AllocReport, HygieneReport, RealtimeStats};
use shared_types::record::Recorder;
use shared_types::runtime::alloc_count::AllocSnapshot;
use shared_types::runtime::clock::{mono_ns, Pacer};
use shared_types::runtime::signals::stop_requested;
use shared_types::runtime::transport::{Rx, Transport, Tx};
use shared_types::runtime::wait::{Expect, Waiter};
use shared_types::runtime::NodeError;
use shared_types::services::Role;
use shared_types::wire::{flags, ActuatorSample, ControlSample, Hello, PlantSample};

/// Ticks after which the loop counts as warmed up (allocation report).
pub const WARMUP: u64 = 1000;
/// Ticks within this much simulated time after a mode switch count as
/// "after a switch" in the latency split [s].
pub const AFTER_SWITCH_S: f64 = 0.005;
/// Delay from the end of the warm-up to tick 0 [ns].
const LEAD_NS: u64 = 2_000_000;
/// Warm-up pings around the ring before tick 0.
pub const PINGS: u64 = 200;

/// Connect, warm up, tick until done, shut down, render.
pub fn run<Tr: Transport>(mut tr: Tr, cfg: &PlantConfig, world: World, rec: Recorder) -> Outcome {
    let transport = tr.name();
    let mut ports = match connect(&mut tr, &cfg.hello, cfg.timeout) {
        Ok(p) => p,
        Err(e) => return Outcome::finish(LoopResult::failed(e, transport), rec, &world, cfg),
    };
    let n = world.order() as u32;
    let waiter = Waiter::new(cfg.wait, cfg.timeout);
    let mut inbox = Inbox::new(world, rec, cfg, &ports);
    let hygiene = HygieneReport {
        plant: cfg.hygiene.clone(),
        ctrl: hygiene_of(ports.peers.hello(Role::Ctrl)),
        act: hygiene_of(ports.peers.hello(Role::Actuator)),
    };
    if let Err(e) = warm_up(&mut ports, &waiter, n) {
        let end = End::Failed(e);
        ports.shutdown(&end, 0, n, &waiter);
        let r = LoopResult::failed_end(end, transport);
        return Outcome::finish(r, inbox.rec, &inbox.world, cfg);
    }
    let t0 = mono_ns() + LEAD_NS;
    inbox.start(t0);
    let mut pacer = Pacer::new(t0, cfg.period_ns, cfg.spin_ns);
    let after_switch_steps = (AFTER_SWITCH_S / inbox.world.dt()).round() as u64;
    let mut last_switch: Option<u64> = None;
    let mut warm: Option<AllocSnapshot> = None;
    let mut prev_actual = 0u64;
    let end = loop {
        let k = inbox.world.k();
        if k == WARMUP {
            warm = Some(AllocSnapshot::now());
        }
        if let Some(sig) = stop_requested() {
            break End::Failed(NodeError::Interrupted(sig));
        }
        if k >= inbox.world.steps() {
            break End::Completed;
        }
        let tick = pacer.wait();
        inbox.h.tick_lateness.record(tick.lateness_ns());
        if k > 0 {
            inbox
                .h
                .tick_period
                .record(tick.actual_ns.saturating_sub(prev_actual));
        }
        prev_actual = tick.actual_ns;
        let b = match inbox.world.begin() {
            Ok(Some(b)) => b,
            Ok(None) => break End::Completed,
            Err(d) => break End::Diverged(d),
        };
        if b.switched {
            last_switch = Some(k);
        }
        let mut send_ns = 0;
        let sent = ports.tx.send_with(|p| {
            p.header.k = k;
            p.header.t = b.t;
            p.header.n = n;
            p.sigma = b.sigma;
            p.x = b.x;
            send_ns = mono_ns();
            p.header.stamps.plant_send_ns = send_ns;
        });
        if let Err(e) = sent {
            break End::Failed(e);
        }
        let near_switch = last_switch.is_some_and(|ks| k - ks < after_switch_steps);
        let got = match inbox.await_step(
            &mut ports,
            k,
            pacer.deadline(k + 1),
            tick.scheduled_ns,
            near_switch,
        ) {
            Ok(g) => g,
            Err(e) => break End::Failed(e),
        };
        if !got {
            // Deadline miss: the step runs with the input in force.
            let now = mono_ns();
            if now.saturating_sub(inbox.last_act_seen) >= inbox.grace_ns {
                break End::Failed(inbox.silent_peer(&mut ports, now, k));
            }
        }
        let compute = mono_ns();
        if let Err(d) = inbox.world.finish(&mut inbox.rec) {
            break End::Diverged(d);
        }
        if let Some(e) = inbox.rec.error() {
            break End::Failed(NodeError::Record(e.clone()));
        }
        inbox
            .h
            .plant_compute
            .record(mono_ns().saturating_sub(compute));
    };
    let loop_end = mono_ns();
    let allocs = warm.map(AllocSnapshot::since);
    let wall_s = loop_end.saturating_sub(t0) as f64 * 1e-9;
    let committed = inbox.rec.committed();
    ports.shutdown(&end, committed, n, &waiter);
    inbox.skips.flush(committed, &mut inbox.rec);
    inbox.h.write_hgrms(&cfg.out);
    let sim_s = committed as f64 * inbox.world.dt();
    let realtime = RealtimeStats {
        latency: inbox.h.latencies(),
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
    let r = LoopResult {
        end,
        wall_s,
        transport,
        cap_hits: inbox.cap_hits,
        lockstep: None,
        realtime: Some(realtime),
    };
    Outcome::finish(r, inbox.rec, &inbox.world, cfg)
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
            s.header.flags = flags::PING;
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
                return Err(NodeError::from_abort(Role::Actuator, 0, a.header.flags));
            }
            if a.header.is_ping() && a.header.k == i {
                break;
            }
        }
        while let Some(c) = Rx::<ControlSample>::try_recv(&mut p.rx_ctrl)? {
            if c.header.is_end() {
                return Err(NodeError::from_abort(Role::Ctrl, 0, c.header.flags));
            }
        }
    }
    Ok(())
}
