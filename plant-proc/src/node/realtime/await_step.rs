//! Awaiting step k's samples until tick k+1: drain both subscribers, hand
//! every sample to the world with its arrival time, time the hops, learn
//! the peers' skips; wait between polls with the plant's wait strategy
//! (spin, yield, then sleep on the actuator's event, never past the
//! deadline).

use super::skips::Skips;
use super::stats::Hists;
use crate::node::lockstep::{actuator_record, control_record};
use crate::node::ports::Ports;
use crate::node::PlantConfig;
use crate::world::World;
use shared_types::record::Recorder;
use shared_types::runtime::clock::mono_ns;
use shared_types::runtime::transport::{Rx, Transport};
use shared_types::runtime::wait::WaitStrategy;
use shared_types::runtime::NodeError;
use shared_types::services::Role;
use shared_types::wire::{flags, Header};
use std::time::Duration;

/// The loop's receiving state: the world and the record the samples go
/// to, the histograms, the skips, and when each peer was last heard.
pub struct Inbox {
    /// The world.
    pub world: World,
    /// The record.
    pub rec: Recorder,
    /// The histograms.
    pub h: Hists,
    /// The peers' skips.
    pub skips: Skips,
    /// Last ActuatorSample seen [ns, monotonic].
    pub last_act_seen: u64,
    /// Last ControlSample seen [ns, monotonic].
    pub last_ctrl_seen: u64,
    /// `--grace` [ns].
    pub grace_ns: u64,
    /// Piece-cap hits the actuator reported.
    pub cap_hits: u64,
    wait: WaitStrategy,
    t0: u64,
    period_ns: u64,
    dt_ns: u64,
    grace_s: f64,
}

impl std::fmt::Debug for Inbox {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Inbox")
            .field("grace_ns", &self.grace_ns)
            .field("cap_hits", &self.cap_hits)
            .finish_non_exhaustive()
    }
}

impl Inbox {
    /// Everything allocated here, before the loop.
    pub fn new<Tr: Transport>(
        world: World,
        rec: Recorder,
        cfg: &PlantConfig,
        _p: &Ports<Tr>,
    ) -> Self {
        let steps = world.steps();
        let dt_ns = world.dt_ns();
        Inbox {
            world,
            rec,
            h: Hists::default(),
            skips: Skips::new(steps),
            last_act_seen: 0,
            last_ctrl_seen: 0,
            grace_ns: (cfg.grace * 1e9) as u64,
            cap_hits: 0,
            wait: cfg.wait,
            t0: 0,
            period_ns: cfg.period_ns.max(1),
            dt_ns,
            grace_s: cfg.grace,
        }
    }

    /// Tick 0 is due at `t0` [ns, monotonic].
    pub fn start(&mut self, t0: u64) {
        self.t0 = t0;
        self.last_act_seen = t0;
        self.last_ctrl_seen = t0;
        self.rec.set_t0(t0);
    }

    /// Monotonic `now` as ns of simulated time since tick 0.
    #[inline]
    fn arrival(&self, now: u64) -> u64 {
        let wall = now.saturating_sub(self.t0) as u128;
        (wall * self.dt_ns as u128 / self.period_ns as u128) as u64
    }

    /// Poll until ActuatorSample k and ControlSample k came, or `until`
    /// (tick k+1); returns whether u_k came.
    #[inline]
    pub fn await_step<Tr: Transport>(
        &mut self,
        p: &mut Ports<Tr>,
        k: u64,
        until: u64,
        scheduled: u64,
        near_switch: bool,
    ) -> Result<bool, NodeError> {
        let (mut got_ctrl, mut got_act) = (false, false);
        let w = self.wait;
        let mut polls: u64 = 0;
        loop {
            while let Some(cs) = p.rx_ctrl.try_recv()? {
                let now = mono_ns();
                self.last_ctrl_seen = now;
                end_is_abort(&cs.header, Role::Ctrl, k)?;
                if cs.header.is_ping() {
                    continue;
                }
                let j = cs.header.k;
                if j > k {
                    return Err(sequence(Role::Ctrl, "ControlSample", k, j));
                }
                self.skips.control(j, cs.header.ctrl_prev, &mut self.rec);
                let at = self.arrival(now);
                self.world
                    .control(j, &control_record(&cs), Some(at), &mut self.rec);
                got_ctrl |= j == k;
            }
            while let Some(a) = p.rx_act.try_recv()? {
                let now = mono_ns();
                self.last_act_seen = now;
                end_is_abort(&a.header, Role::Actuator, k)?;
                if a.header.is_ping() {
                    continue;
                }
                let j = a.header.k;
                if j > k {
                    return Err(sequence(Role::Actuator, "ActuatorSample", k, j));
                }
                let st = a.header.stamps;
                let lat = now.saturating_sub(st.plant_send_ns);
                self.h.loop_latency.record(lat);
                self.skips
                    .actuator(j, a.header.ctrl_prev, a.header.act_prev, &mut self.rec);
                let at = self.arrival(now);
                let error = a.header.flags & flags::ACTUATOR_ERROR != 0;
                self.world.actuator(
                    j,
                    &actuator_record(&a),
                    a.v,
                    error,
                    Some((at, lat)),
                    &mut self.rec,
                );
                self.cap_hits = a.cap_hits;
                if j == k {
                    got_act = true;
                    let h = &mut self.h;
                    h.loop_latency_co
                        .record_correct(now.saturating_sub(scheduled), self.period_ns);
                    if near_switch {
                        h.after_switch.record(lat);
                    } else {
                        h.steady.record(lat);
                    }
                    h.plant_to_ctrl
                        .record(st.ctrl_recv_ns.saturating_sub(st.plant_send_ns));
                    h.ctrl_compute.record(st.ctrl_compute_ns);
                    h.ctrl_residence
                        .record(st.ctrl_send_ns.saturating_sub(st.ctrl_recv_ns));
                    h.ctrl_to_act
                        .record(st.act_recv_ns.saturating_sub(st.ctrl_send_ns));
                    h.act_compute.record(st.act_compute_ns);
                    h.act_residence
                        .record(st.act_send_ns.saturating_sub(st.act_recv_ns));
                    h.act_to_plant.record(now.saturating_sub(st.act_send_ns));
                }
            }
            if got_act && got_ctrl {
                return Ok(true);
            }
            let now = mono_ns();
            if now >= until {
                return Ok(got_act);
            }
            polls += 1;
            if polls <= w.spins {
                std::hint::spin_loop();
            } else if w.yield_phase && (polls - w.spins <= w.yields || !w.block) {
                std::thread::yield_now();
            } else if w.block {
                let left = Duration::from_nanos((until - now).min(1_000_000));
                p.rx_act.block(left)?;
            } else {
                std::hint::spin_loop();
            }
        }
    }

    /// The error naming the peer that went silent for the grace period.
    #[cold]
    pub fn silent_peer<Tr: Transport>(&mut self, p: &mut Ports<Tr>, now: u64, k: u64) -> NodeError {
        let died = |peer, pid| NodeError::PeerDied {
            peer,
            pid,
            what: "ActuatorSample",
            k,
        };
        let (ctrl_pid, act_pid) = (p.peers.pid(Role::Ctrl), p.peers.pid(Role::Actuator));
        if !p.rx_ctrl.publisher_alive() {
            return died(Role::Ctrl, ctrl_pid);
        }
        if !p.rx_act.publisher_alive() {
            return died(Role::Actuator, act_pid);
        }
        let peer = if now.saturating_sub(self.last_ctrl_seen) >= self.grace_ns {
            Role::Ctrl
        } else {
            Role::Actuator
        };
        NodeError::Timeout {
            peer,
            what: if peer == Role::Ctrl {
                "ControlSample"
            } else {
                "ActuatorSample"
            },
            k,
            timeout: Duration::from_secs_f64(self.grace_s),
        }
    }
}

#[inline]
fn end_is_abort(h: &Header, peer: Role, k: u64) -> Result<(), NodeError> {
    if h.is_end() {
        return Err(NodeError::from_abort(peer, k, h.flags));
    }
    Ok(())
}

#[cold]
fn sequence(peer: Role, what: &'static str, expected: u64, got: u64) -> NodeError {
    NodeError::Sequence {
        peer,
        what,
        expected,
        got,
    }
}
