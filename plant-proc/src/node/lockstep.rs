//! Lockstep peers: the ring closed over a transport with one sample in
//! flight per hop and nothing dropped. Per step: publish x_k (with a
//! replayed skip's flag), receive ControlSample k and ActuatorSample k,
//! hand them to the world by the ring's rules ([`Round::deliver`], whose
//! latency model says when they arrive: at once by default). The round
//! trip and its five segments are timed. The loop is the engine's, with
//! virtual time: the same loop as `cosim sim`.

use super::outcome::LoopResult;
use super::ports::{check_seq, Ports};
use crate::engine::{self, Peers, Round, Virtual};
use crate::world::World;
use shared_types::record::hist::LatencyHist;
use shared_types::record::summary::{LockstepStats, Segments};
use shared_types::record::{Recorder, Sink};
use shared_types::runtime::clock::mono_ns;
use shared_types::runtime::error::check_stop;
use shared_types::runtime::transport::{Transport, Tx};
use shared_types::runtime::wait::{Expect, Waiter};
use shared_types::runtime::NodeError;
use shared_types::services::Role;
use shared_types::wire::{ActuatorSample, ControlSample};
use std::time::Instant;

/// The lockstep peers over a transport, and the timing of each round trip.
struct Lockstep<'a, Tr: Transport> {
    ports: &'a mut Ports<Tr>,
    waiter: Waiter,
    n: u32,
    round_trip: LatencyHist,
    /// plant→ctrl, ctrl compute, ctrl→act, act compute, act→plant.
    seg: [LatencyHist; 5],
    cap_hits: u64,
}

impl<Tr: Transport> Peers for Lockstep<'_, Tr> {
    type Error = NodeError;

    #[inline]
    fn exchange<S: Sink>(&mut self, round: &mut Round<'_, S>) -> Result<(), NodeError> {
        check_stop()?;
        let (b, k, n) = (round.b, round.k(), self.n);
        self.ports.tx.send_with(|p| {
            engine::write_x(b, n, p);
            p.header.stamps.plant_send_ns = mono_ns();
        })?;
        let pid = |peer| self.ports.peers.pid(peer);
        let ctrl = Expect::sample::<ControlSample>(pid(Role::Ctrl), k);
        let act = Expect::sample::<ActuatorSample>(pid(Role::Actuator), k);
        let c = self.waiter.recv(&mut self.ports.rx_ctrl, ctrl)?;
        check_seq(&c, k)?;
        let a = self.waiter.recv(&mut self.ports.rx_act, act)?;
        let recv_ns = mono_ns();
        check_seq(&a, k)?;
        round.deliver(&c, &a);
        self.cap_hits = a.cap_hits;
        let st = &a.header.stamps;
        self.round_trip
            .record(recv_ns.saturating_sub(st.plant_send_ns));
        let marks = [
            st.plant_send_ns,
            st.ctrl_recv_ns,
            st.ctrl_send_ns,
            st.act_recv_ns,
            st.act_send_ns,
            recv_ns,
        ];
        for (h, w) in self.seg.iter_mut().zip(marks.windows(2)) {
            h.record(w[1].saturating_sub(w[0]));
        }
        Ok(())
    }
}

/// Step until done, then shut the ring down.
pub(super) fn run<Tr: Transport>(
    ports: &mut Ports<Tr>,
    waiter: &Waiter,
    world: &mut World,
    rec: &mut Recorder,
) -> LoopResult {
    let n = world.order() as u32;
    let mut peers = Lockstep {
        ports: &mut *ports,
        waiter: *waiter,
        n,
        round_trip: LatencyHist::new(),
        seg: Default::default(),
        cap_hits: 0,
    };
    let start = Instant::now();
    let end = engine::run(world, &mut peers, &mut Virtual, rec);
    let wall_s = start.elapsed().as_secs_f64();
    let Lockstep {
        round_trip,
        seg,
        cap_hits,
        ..
    } = peers;
    ports.shutdown(&end, rec.committed(), n, waiter);
    let [p2c, cc, c2a, ac, a2p] = seg.map(|h| h.stats());
    LoopResult {
        end,
        wall_s,
        cap_hits,
        lockstep: Some(LockstepStats {
            round_trip_ns: round_trip.stats(),
            segments_ns: Segments {
                plant_to_ctrl: p2c,
                ctrl_compute: cc,
                ctrl_to_act: c2a,
                act_compute: ac,
                act_to_plant: a2p,
            },
        }),
        ..LoopResult::default()
    }
}
