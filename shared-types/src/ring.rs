//! The rules of the ring, written once for every way of closing it: the
//! in-process run (`cosim sim`, `cosim mc`, `cosim sweep`), lockstep and
//! real time all pass each sample through the functions here, so the three
//! agree by construction and only the way samples travel differs.
//!
//! Data path of step k: the plant publishes `PlantSample` k (with a
//! replayed skip's flag, [`Skip::flags`]); each middle [`Stage`] answers it
//! through [`respond`] (skip rules, header, the stage's own
//! [`Stage::process`]); the plant turns the answers into record events
//! with [`control_record`], [`actuator_record`] and [`actuator_failed`].
//! The stage loop of the two middle processes (`runtime::stage`) adds only
//! the transport, the wait and the stamps ([`stamp`]).

use crate::record::{ActuatorRecord, ControlRecord};
use crate::services::{Link, Role, LINKS};
use crate::wire::{ActuatorSample, ControlSample, Flags, HasHeader, Header, Pod, Stamps};

/// What a replay says the peers did with sample j.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Skip {
    /// Both stepped on it.
    #[default]
    None,
    /// The controller did not (so neither did the actuator).
    Ctrl,
    /// The actuator did not.
    Act,
}

impl Skip {
    /// The PlantSample flag that asks the peers to skip.
    #[inline]
    pub fn flags(self) -> Flags {
        match self {
            Skip::None => Flags::empty(),
            Skip::Ctrl => Flags::SKIP_CTRL,
            Skip::Act => Flags::SKIP_ACT,
        }
    }
}

/// A middle stage of the ring (the controller, the actuator): one sample
/// in, one sample out, like a copper task. The stage is the model step
/// and nothing else; [`respond`] applies the ring's rules around it and
/// the runtime stamps the header.
pub trait Stage {
    /// The sample received from upstream.
    type In: Pod + HasHeader;
    /// The sample published downstream.
    type Out: Pod + HasHeader;
    /// Our place in the ring (a middle role: [`Role::Ctrl`] or
    /// [`Role::Actuator`]).
    const ROLE: Role;

    /// Step the model on `input` (sample k) and write its values into
    /// `out`, a zeroed sample. The stage writes the payload and, if any,
    /// its own flags ([`Flags::ACTUATOR_ERROR`]); the rest of the header is
    /// the ring's.
    fn process(&mut self, input: &Self::In, out: &mut Self::Out);
}

/// Where a middle role sits in the ring.
#[derive(Debug, Clone, Copy)]
pub struct Hop {
    /// The link we subscribe to (its publisher and our input's name are
    /// those of [`Stage::In`]'s [`HasHeader`]).
    pub input: &'static Link,
    /// The link we publish on.
    pub output: &'static Link,
    /// The input flag of a sample we must not step on (a replayed skip).
    pub skip: Flags,
    /// Input flags we pass downstream unchanged.
    pub pass: Flags,
}

/// The hop of a middle role (the plant is no hop: it owns the ring).
pub(crate) const fn hop(role: Role) -> Hop {
    match role {
        Role::Actuator => Hop {
            input: &LINKS[1],
            output: &LINKS[2],
            skip: Flags::SKIP_ACT,
            pass: Flags::empty(),
        },
        Role::Ctrl | Role::Plant => Hop {
            input: &LINKS[0],
            output: &LINKS[1],
            skip: Flags::SKIP_CTRL,
            pass: Flags::SKIP_ACT,
        },
    }
}

/// The header of `role`'s answer to the sample with header `h`: its step,
/// time, order, stamps and the peers' previous steps carried over, our
/// previous step `last` ([`crate::wire::NONE`] if none), and `flags`.
#[inline]
pub(crate) fn answer_header(
    role: Role,
    h: &Header,
    flags: Flags,
    stamps: Stamps,
    last: u64,
) -> Header {
    let mut o = Header {
        k: h.k,
        t: h.t,
        flags: flags.bits(),
        n: h.n,
        stamps,
        ctrl_prev: h.ctrl_prev,
        act_prev: h.act_prev,
    };
    match role {
        Role::Actuator => o.act_prev = last,
        Role::Ctrl | Role::Plant => o.ctrl_prev = last,
    }
    o
}

/// Answer data sample k (not a ping, not an END) into the zeroed `out`: a
/// replayed skip (our skip flag, or SKIPPED from upstream) gets a
/// header-only SKIPPED sample and no step; any other sample is stepped on
/// by the stage. `last` is the step the stage stepped on last ([`NONE`]
/// before the first), carried in the answer's header, and becomes k when it
/// steps. Returns whether the stage stepped.
///
/// [`NONE`]: crate::wire::NONE
#[inline]
pub fn respond<S: Stage>(stage: &mut S, input: &S::In, last: &mut u64, out: &mut S::Out) -> bool {
    let h = *input.header();
    let prev = *last;
    let hop = hop(S::ROLE);
    let carried = h.flags() & hop.pass;
    if h.flags().intersects(hop.skip | Flags::SKIPPED) {
        *out.header_mut() = answer_header(S::ROLE, &h, Flags::SKIPPED | carried, h.stamps, prev);
        return false;
    }
    stage.process(input, out);
    let own = out.header().flags();
    *out.header_mut() = answer_header(S::ROLE, &h, own | carried, h.stamps, prev);
    *last = h.k;
    true
}

/// Our three stamps of one hop: receive, model step, send [ns].
#[inline]
pub fn stamp(role: Role, st: &mut Stamps, recv_ns: u64, compute_ns: u64, send_ns: u64) {
    match role {
        Role::Actuator => {
            st.act_recv_ns = recv_ns;
            st.act_compute_ns = compute_ns;
            st.act_send_ns = send_ns;
        }
        Role::Ctrl | Role::Plant => {
            st.ctrl_recv_ns = recv_ns;
            st.ctrl_compute_ns = compute_ns;
            st.ctrl_send_ns = send_ns;
        }
    }
}

/// An actuator that could not step (a non-finite v_k): u and ς are NaN
/// and the sample says so; the plant's check of v_k then stops the run,
/// in every mode alike.
#[inline]
pub fn actuator_error(out: &mut ActuatorSample) {
    out.u = f64::NAN;
    out.varsigma = f64::NAN;
    let f = out.header.flags() | Flags::ACTUATOR_ERROR;
    out.header.set_flags(f);
}

/// Whether the actuator could not step on this sample.
#[inline]
pub fn actuator_failed(a: &ActuatorSample) -> bool {
    a.header.flags().contains(Flags::ACTUATOR_ERROR)
}

/// Whether the sender did not step on this sample (a replayed skip).
#[inline]
pub fn skipped(h: &Header) -> bool {
    h.flags().contains(Flags::SKIPPED)
}

/// The record of a ControlSample.
#[inline]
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
#[inline]
pub fn actuator_record(a: &ActuatorSample) -> ActuatorRecord {
    ActuatorRecord {
        u: a.u,
        varsigma: a.varsigma,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::{PlantSample, Zeroed, NONE};

    /// A stage that doubles x1 into v.
    struct Double;
    impl Stage for Double {
        type In = PlantSample;
        type Out = ControlSample;
        const ROLE: Role = Role::Ctrl;
        fn process(&mut self, p: &PlantSample, o: &mut ControlSample) {
            o.v = 2.0 * p.x[0];
        }
    }

    fn plant(k: u64, flags: Flags) -> PlantSample {
        let mut p = PlantSample::zeroed();
        p.header.k = k;
        p.header.t = k as f64 * 1e-3;
        p.header.n = 2;
        p.header.set_flags(flags);
        p.header.ctrl_prev = NONE;
        p.header.act_prev = NONE;
        p.x[0] = 1.5;
        p
    }

    #[test]
    fn a_stage_steps_and_the_ring_fills_the_header() {
        let (mut out, mut last) = (ControlSample::zeroed(), 6);
        assert!(respond(
            &mut Double,
            &plant(7, Flags::SKIP_ACT),
            &mut last,
            &mut out
        ));
        assert_eq!(last, 7, "the step it stepped on");
        assert_eq!(out.v, 3.0);
        assert_eq!(
            (out.header.k, out.header.n, out.header.ctrl_prev),
            (7, 2, 6)
        );
        assert_eq!(out.header.flags(), Flags::SKIP_ACT, "SKIP_ACT is passed on");
    }

    #[test]
    fn a_replayed_skip_is_answered_without_a_step() {
        let (mut out, mut last) = (ControlSample::zeroed(), 2);
        assert!(!respond(
            &mut Double,
            &plant(3, Flags::SKIP_CTRL),
            &mut last,
            &mut out
        ));
        assert_eq!(last, 2, "no step: the last stays");
        assert_eq!(out.v, 0.0, "no values");
        assert_eq!(out.header.flags(), Flags::SKIPPED);
        assert_eq!(out.header.ctrl_prev, 2);
    }

    #[test]
    fn the_fault_role_round_trips() {
        let f = (Flags::END | Flags::ABORT).with_fault(Role::Actuator);
        assert_eq!(f.fault(), Some(Role::Actuator));
        assert!(f.contains(Flags::END | Flags::ABORT));
        assert_eq!(Flags::END.fault(), None);
    }
}
