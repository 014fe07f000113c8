//! Real-time peers: the ring closed over a transport at the pace of the
//! clock. At tick k the plant publishes x_k, then drains both subscribers
//! until ActuatorSample k (and ControlSample k, for the record) came or
//! tick k+1 is due, handing every sample to the world with its arrival time
//! on the plant's clock (ns of simulated time since tick 0), so the world
//! applies it from that moment. It times the hops, learns the peers' skips
//! from the chains the samples carry ([`Skips`]), and waits between polls
//! with the plant's wait strategy (spin, yield, then sleep on the
//! actuator's event, never past the deadline). If no ActuatorSample at all
//! arrives for `--grace`, the silent (or dead) peer is named.

use super::skips::Skips;
use super::stats::Hists;
use crate::engine::{self, Peers, Round};
use crate::node::ports::Ports;
use crate::node::PlantConfig;
use crate::world::{Begun, World};
use shared_types::record::Sink;
use shared_types::ring;
use shared_types::runtime::clock::mono_ns;
use shared_types::runtime::error::check_stop;
use shared_types::runtime::transport::{Rx, Transport, Tx, Wire};
use shared_types::runtime::wait::WaitStrategy;
use shared_types::runtime::NodeError;
use shared_types::services::Role;
use shared_types::wire::{ActuatorSample, ControlSample, HasHeader, Header};
use std::time::Duration;

/// The real-time peers: the ports, the histograms, the skips, and when
/// each peer was last heard.
pub(super) struct RealtimePeers<'a, Tr: Transport> {
    ports: &'a mut Ports<Tr>,
    /// The histograms.
    pub(super) h: Hists,
    /// The peers' skips.
    pub(super) skips: Skips,
    /// Piece-cap hits the actuator reported.
    pub(super) cap_hits: u64,
    last_act_seen: u64,
    last_ctrl_seen: u64,
    grace_ns: u64,
    grace_s: f64,
    wait: WaitStrategy,
    t0: u64,
    period_ns: u64,
    dt_ns: u64,
    n: u32,
    /// Steps after a mode switch that count as "after a switch".
    after_switch_steps: u64,
    last_switch: Option<u64>,
    /// Whether step k counts as "after a switch".
    near_switch: bool,
    /// Arrival of the last own ActuatorSample (j = k): (k, ns monotonic).
    last_own: Option<(u64, u64)>,
    /// When the plant's own step began [ns, monotonic].
    compute_from: u64,
}

impl<Tr: Transport> std::fmt::Debug for RealtimePeers<'_, Tr> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RealtimePeers")
            .field("grace_ns", &self.grace_ns)
            .field("cap_hits", &self.cap_hits)
            .finish_non_exhaustive()
    }
}

/// Simulated time after a mode switch whose steps count as "after a
/// switch" in the latency and jitter split [s].
pub(crate) const AFTER_SWITCH_S: f64 = 0.005;

impl<'a, Tr: Transport> RealtimePeers<'a, Tr> {
    /// Everything allocated here, before the loop; tick 0 is due at `t0`.
    pub(super) fn new(ports: &'a mut Ports<Tr>, cfg: &PlantConfig, world: &World, t0: u64) -> Self {
        let period_ns = cfg.period_ns.max(1);
        let grace_ns = (cfg.grace * 1e9) as u64;
        RealtimePeers {
            ports,
            h: Hists::default(),
            skips: Skips::new(Skips::window(grace_ns, period_ns)),
            cap_hits: 0,
            last_act_seen: t0,
            last_ctrl_seen: t0,
            grace_ns,
            grace_s: cfg.grace,
            wait: cfg.wait,
            t0,
            period_ns,
            dt_ns: world.dt_ns(),
            n: world.order() as u32,
            after_switch_steps: (AFTER_SWITCH_S / world.dt()).round() as u64,
            last_switch: None,
            near_switch: false,
            last_own: None,
            compute_from: 0,
        }
    }

    /// The ports back (the loop is over).
    pub(super) fn ports(&mut self) -> &mut Ports<Tr> {
        self.ports
    }

    /// Monotonic `now` as ns of simulated time since tick 0.
    #[inline]
    fn arrival(&self, now: u64) -> u64 {
        let wall = now.saturating_sub(self.t0) as u128;
        (wall * self.dt_ns as u128 / self.period_ns as u128) as u64
    }

    /// Publish x_k at once.
    #[inline]
    fn publish(&mut self, b: &Begun) -> Result<(), NodeError> {
        let n = self.n;
        self.ports.tx.send_with(|p| {
            engine::write_x(b, n, p);
            p.header.stamps.plant_send_ns = mono_ns();
        })
    }

    /// Every ControlSample waiting: to the record (their own rows), with
    /// their arrival times; whether ControlSample k was among them.
    #[inline]
    fn drain_ctrl<S: Sink>(&mut self, r: &mut Round<'_, S>) -> Result<bool, NodeError> {
        let k = r.k();
        let mut got = false;
        while let Some((cs, j, now)) =
            next_admitted(&mut self.ports.rx_ctrl, &mut self.last_ctrl_seen, k)?
        {
            self.skips.control(j, cs.header.ctrl_prev, r.sink);
            let at = self.arrival(now);
            r.world
                .control(j, &ring::control_record(&cs), Some(at), r.sink);
            got |= j == k;
        }
        Ok(got)
    }

    /// Every ActuatorSample waiting: to the world with its arrival time
    /// and loop latency; the hops of u_k timed; whether u_k was among them.
    #[inline]
    fn drain_act<S: Sink>(&mut self, r: &mut Round<'_, S>) -> Result<bool, NodeError> {
        let k = r.k();
        let mut got = false;
        while let Some((a, j, now)) =
            next_admitted(&mut self.ports.rx_act, &mut self.last_act_seen, k)?
        {
            let st = a.header.stamps;
            let lat = now.saturating_sub(st.plant_send_ns);
            self.h.loop_latency.record(lat);
            self.skips
                .actuator(j, a.header.ctrl_prev, a.header.act_prev, r.sink);
            let at = self.arrival(now);
            let error = ring::actuator_failed(&a);
            r.world.actuator(
                j,
                &ring::actuator_record(&a),
                a.v,
                error,
                Some((at, lat)),
                r.sink,
            );
            self.cap_hits = a.cap_hits;
            if j == k {
                got = true;
                self.own_arrived(k, now, r.tick.scheduled_ns, lat, &st);
            }
        }
        Ok(got)
    }

    /// u_k arrived at `now`: its latency split, its period since u_{k−1},
    /// and its hops.
    #[inline]
    fn own_arrived(
        &mut self,
        k: u64,
        now: u64,
        scheduled: u64,
        lat: u64,
        st: &shared_types::wire::Stamps,
    ) {
        let h = &mut self.h;
        h.loop_latency_co
            .record_correct(now.saturating_sub(scheduled), self.period_ns);
        let (latency, period) = if self.near_switch {
            (&mut h.after_switch, &mut h.u_period_after_switch)
        } else {
            (&mut h.steady, &mut h.u_period_steady)
        };
        latency.record(lat);
        if let Some((pk, pt)) = self.last_own {
            if pk + 1 == k {
                period.record(now.saturating_sub(pt));
            }
        }
        self.last_own = Some((k, now));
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

    /// Poll until ActuatorSample k and ControlSample k came, or the
    /// round's deadline (tick k+1); returns whether u_k came.
    #[inline]
    fn await_step<S: Sink>(&mut self, r: &mut Round<'_, S>) -> Result<bool, NodeError> {
        let (mut got_ctrl, mut got_act) = (false, false);
        let (w, deadline_ns) = (self.wait, r.tick.deadline_ns);
        let mut polls: u64 = 0;
        loop {
            got_ctrl |= self.drain_ctrl(r)?;
            got_act |= self.drain_act(r)?;
            if got_act && got_ctrl {
                return Ok(true);
            }
            let now = mono_ns();
            if now >= deadline_ns {
                return Ok(got_act);
            }
            polls += 1;
            if polls <= w.spins {
                std::hint::spin_loop();
            } else if w.yield_phase && (polls - w.spins <= w.yields || !w.block) {
                std::thread::yield_now();
            } else if w.block {
                let left = Duration::from_nanos((deadline_ns - now).min(1_000_000));
                self.ports.rx_act.block(left)?;
            } else {
                std::hint::spin_loop();
            }
        }
    }

    /// The error naming the peer that went silent for the grace period.
    #[cold]
    fn silent_peer(&mut self, now: u64, k: u64) -> NodeError {
        let p = &mut *self.ports;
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
                ControlSample::NAME
            } else {
                ActuatorSample::NAME
            },
            k,
            timeout: Duration::from_secs_f64(self.grace_s),
        }
    }
}

impl<Tr: Transport> Peers for RealtimePeers<'_, Tr> {
    type Error = NodeError;

    #[inline]
    fn exchange<S: Sink>(&mut self, round: &mut Round<'_, S>) -> Result<(), NodeError> {
        check_stop()?;
        let (b, k) = (round.b, round.k());
        if b.switched {
            self.last_switch = Some(k);
        }
        self.near_switch = self
            .last_switch
            .is_some_and(|ks| k - ks < self.after_switch_steps);
        self.publish(b)?;
        if !self.await_step(round)? {
            // Deadline miss: the step runs with the input in force.
            let now = mono_ns();
            if now.saturating_sub(self.last_act_seen) >= self.grace_ns {
                return Err(self.silent_peer(now, k));
            }
        }
        self.compute_from = mono_ns();
        Ok(())
    }

    #[inline]
    fn stepped(&mut self, _k: u64) {
        self.h
            .plant_compute
            .record(mono_ns().saturating_sub(self.compute_from));
    }
}

/// The next sample waiting on `rx` that step k takes, by [`admit`]'s
/// rules (warm-up pings passed over): the sample, its step j, and when it
/// was taken [ns, monotonic]. Every sample taken, admitted or not, is
/// when its sender was last heard (`seen`).
#[inline]
fn next_admitted<T: Wire + HasHeader>(
    rx: &mut impl Rx<T>,
    seen: &mut u64,
    k: u64,
) -> Result<Option<(T, u64, u64)>, NodeError> {
    while let Some(s) = rx.try_recv()? {
        let now = mono_ns();
        *seen = now;
        if let Some(j) = admit(s.header(), T::SENDER, T::NAME, k)? {
            return Ok(Some((s, j, now)));
        }
    }
    Ok(None)
}

/// The rules for a sample `what` from `peer` received in step k: an END
/// (the peer aborts) is an error, a warm-up ping is passed over (None), a
/// sample of a step after k is out of sequence; else its step j.
#[inline]
fn admit(h: &Header, peer: Role, what: &'static str, k: u64) -> Result<Option<u64>, NodeError> {
    if h.is_end() {
        return Err(NodeError::from_abort(peer, k, h.flags()));
    }
    if h.is_ping() {
        return Ok(None);
    }
    if h.k > k {
        return Err(sequence(peer, what, k, h.k));
    }
    Ok(Some(h.k))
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
