//! The lockstep loop: each step waits for the whole ring, so exactly one
//! sample is in flight per hop and nothing is dropped. Per step: begin
//! (σ_k, check x_k), publish x_k (with a replayed skip's flag), receive
//! ControlSample k and ActuatorSample k, hand them to the world (whose
//! latency model says when they arrive: at once by default), finish the
//! step. The round trip and its five segments are timed.

use super::outcome::{End, LoopResult, Outcome};
use super::ports::{check_seq, connect};
use super::PlantConfig;
use crate::latency::Skip;
use crate::world::World;
use shared_types::record::hist::LatencyHist;
use shared_types::record::summary::{LockstepStats, Segments};
use shared_types::record::{ActuatorRecord, ControlRecord, Missing, Recorder};
use shared_types::runtime::clock::mono_ns;
use shared_types::runtime::signals::stop_requested;
use shared_types::runtime::transport::{Transport, Tx};
use shared_types::runtime::wait::{Expect, Waiter};
use shared_types::runtime::NodeError;
use shared_types::services::Role;
use shared_types::wire::{flags, ActuatorSample, ControlSample};
use std::time::Instant;

/// The record of a ControlSample.
pub fn control_record(c: &ControlSample) -> ControlRecord {
    ControlRecord {
        yd: c.yd,
        z: c.z,
        theta: c.theta,
        iota: c.iota,
        vbar: c.vbar,
        v: c.v,
    }
}

/// The record of an ActuatorSample.
pub fn actuator_record(a: &ActuatorSample) -> ActuatorRecord {
    ActuatorRecord {
        u: a.u,
        varsigma: a.varsigma,
    }
}

/// Connect, step until done, shut down, render.
pub fn run<Tr: Transport>(
    mut tr: Tr,
    cfg: &PlantConfig,
    mut world: World,
    mut rec: Recorder,
) -> Outcome {
    let transport = tr.name();
    let mut ports = match connect(&mut tr, &cfg.hello, cfg.timeout) {
        Ok(p) => p,
        Err(e) => return Outcome::finish(LoopResult::failed(e, transport), rec, &world, cfg),
    };
    let waiter = Waiter::new(cfg.wait, cfg.timeout);
    let n = world.order() as u32;
    let (ctrl_pid, act_pid) = (ports.peers.pid(Role::Ctrl), ports.peers.pid(Role::Actuator));
    let mut round_trip = LatencyHist::new();
    let mut seg: [LatencyHist; 5] = Default::default();
    let mut cap_hits = 0;
    let start = Instant::now();
    let end = loop {
        if let Some(sig) = stop_requested() {
            break End::Failed(NodeError::Interrupted(sig));
        }
        let b = match world.begin() {
            Ok(Some(b)) => b,
            Ok(None) => break End::Completed,
            Err(d) => break End::Diverged(d),
        };
        let k = b.k;
        let skip = match b.skip {
            Skip::None => 0,
            Skip::Ctrl => flags::SKIP_CTRL,
            Skip::Act => flags::SKIP_ACT,
        };
        let sent = ports.tx.send_with(|p| {
            p.header.k = k;
            p.header.t = b.t;
            p.header.n = n;
            p.header.flags = skip;
            p.sigma = b.sigma;
            p.x = b.x;
            p.header.stamps.plant_send_ns = mono_ns();
        });
        if let Err(e) = sent {
            break End::Failed(e);
        }
        let expect = |peer, pid, what| Expect { peer, pid, what, k };
        let c = match waiter.recv(
            &mut ports.rx_ctrl,
            expect(Role::Ctrl, ctrl_pid, "ControlSample"),
        ) {
            Ok(c) => c,
            Err(e) => break End::Failed(e),
        };
        if let Err(e) = check_seq(&c.header, Role::Ctrl, "ControlSample", k) {
            break End::Failed(e);
        }
        let a = match waiter.recv(
            &mut ports.rx_act,
            expect(Role::Actuator, act_pid, "ActuatorSample"),
        ) {
            Ok(a) => a,
            Err(e) => break End::Failed(e),
        };
        let recv_ns = mono_ns();
        if let Err(e) = check_seq(&a.header, Role::Actuator, "ActuatorSample", k) {
            break End::Failed(e);
        }
        if c.header.flags & flags::SKIPPED != 0 {
            world.missing(k, Missing::CtrlSkipped, &mut rec);
        } else {
            world.control(k, &control_record(&c), None, &mut rec);
            if a.header.flags & flags::SKIPPED != 0 {
                world.missing(k, Missing::ActSkipped, &mut rec);
            } else {
                let error = a.header.flags & flags::ACTUATOR_ERROR != 0;
                world.actuator(k, &actuator_record(&a), a.v, error, None, &mut rec);
            }
        }
        cap_hits = a.cap_hits;
        let st = &a.header.stamps;
        round_trip.record(recv_ns.saturating_sub(st.plant_send_ns));
        let marks = [
            st.plant_send_ns,
            st.ctrl_recv_ns,
            st.ctrl_send_ns,
            st.act_recv_ns,
            st.act_send_ns,
            recv_ns,
        ];
        for (h, w) in seg.iter_mut().zip(marks.windows(2)) {
            h.record(w[1].saturating_sub(w[0]));
        }
        if let Err(d) = world.finish(&mut rec) {
            break End::Diverged(d);
        }
        if let Some(e) = rec.error() {
            break End::Failed(NodeError::Record(e.clone()));
        }
    };
    let wall_s = start.elapsed().as_secs_f64();
    ports.shutdown(&end, rec.committed(), n, &waiter);
    let [p2c, cc, c2a, ac, a2p] = seg.map(|h| h.stats());
    let r = LoopResult {
        end,
        wall_s,
        transport,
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
        realtime: None,
    };
    Outcome::finish(r, rec, &world, cfg)
}
