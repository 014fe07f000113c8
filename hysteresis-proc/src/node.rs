//! The `hysteresis-proc` node: the Bouc–Wen actuator as the last middle
//! stage of the ring. For each ControlSample k it steps ς along
//! v_k − v_{k−1} and publishes ActuatorSample{k, u, ς, v} to the plant; a
//! non-finite v_k is reported with [`flags::ACTUATOR_ERROR`] (the plant's
//! check of v_k stops the run, as in the in-process run). The loop is the
//! runtime's stage loop; this file supplies the model step.

use crate::{ActuatorOut, BoucWen};
use shared_types::runtime::process::{Context, Finish};
use shared_types::runtime::stage::{self, Stage};
use shared_types::runtime::{CommonArgs, NodeError, PeerArgs};
use shared_types::services::{Link, Role, LINKS};
use shared_types::wire::{flags, ActuatorSample, ControlSample, Header, Stamps};

/// The process: load the scenario, build the actuator, serve.
pub fn main(c: &CommonArgs, p: &PeerArgs, ctx: &Context) -> Result<Finish, NodeError> {
    let s = c.scenario.load()?;
    let act = BoucWen::from_scenario(&s);
    stage::serve(c, p, ctx, &s, ActStage(act), "control samples")
}

/// The actuator as the last middle stage of the ring: ControlSample k in,
/// ActuatorSample k out (to the plant).
#[derive(Debug)]
pub struct ActStage(pub BoucWen);

/// One actuator step: the output, the sample's flags (0, or
/// [`flags::ACTUATOR_ERROR`] for a non-finite v_k), the cap-hit count.
#[derive(Debug)]
pub struct ActStep {
    out: ActuatorOut,
    flags: u32,
    cap_hits: u64,
    v: f64,
}

impl Stage for ActStage {
    type In = ControlSample;
    type Out = ActuatorSample;
    type Step = ActStep;
    const ROLE: Role = Role::Actuator;
    const UPSTREAM: Role = Role::Ctrl;
    const INPUT: &'static Link = &LINKS[1];
    const OUTPUT: &'static Link = &LINKS[2];
    const IN_NAME: &'static str = "ControlSample";
    const SKIP: u32 = flags::SKIP_ACT;
    const PASS: u32 = 0;

    #[inline]
    fn step(&mut self, c: &ControlSample) -> ActStep {
        let v = c.v;
        let (out, flags) = match self.0.step(c.v) {
            Ok(o) => (o, 0),
            Err(_) => (
                ActuatorOut {
                    u: f64::NAN,
                    varsigma: f64::NAN,
                },
                flags::ACTUATOR_ERROR,
            ),
        };
        ActStep {
            out,
            flags,
            cap_hits: self.0.cap_hits(),
            v,
        }
    }

    #[inline]
    fn fill(st: &ActStep, a: &mut ActuatorSample) {
        a.header.flags = st.flags;
        a.u = st.out.u;
        a.varsigma = st.out.varsigma;
        a.cap_hits = st.cap_hits;
        a.v = st.v;
    }

    #[inline]
    fn hop(st: &mut Stamps) -> (&mut u64, &mut u64, &mut u64) {
        (
            &mut st.act_recv_ns,
            &mut st.act_compute_ns,
            &mut st.act_send_ns,
        )
    }

    #[inline]
    fn prev(h: &mut Header) -> &mut u64 {
        &mut h.act_prev
    }
}
