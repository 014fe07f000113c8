//! The `ctrl-proc` node: the controller as the middle stage of the ring.
//! For each PlantSample k it computes v_k (and z, θ̂, ι, v̄ for the record)
//! and publishes ControlSample k to the actuator and the plant; the
//! receive → step → publish loop is the runtime's stage loop
//! ([`shared_types::runtime::stage`]), this file supplies the model step.

use crate::{ControlOut, Controller};
use shared_types::runtime::process::{Context, Finish};
use shared_types::runtime::stage::{self, Stage};
use shared_types::runtime::{CommonArgs, NodeError, PeerArgs};
use shared_types::services::{Link, Role, LINKS};
use shared_types::wire::{flags, ControlSample, Header, PlantSample, Stamps};

/// The process: load the scenario, build the controller, serve.
pub fn main(c: &CommonArgs, p: &PeerArgs, ctx: &Context) -> Result<Finish, NodeError> {
    let s = c.scenario.load()?;
    let ctrl = Controller::from_scenario(&s);
    stage::serve(
        c,
        p,
        ctx,
        &s,
        CtrlStage { ctrl, n: s.order() },
        "plant samples",
    )
}

/// The controller as the middle stage of the ring: PlantSample k in,
/// ControlSample k out (to the actuator and the plant).
#[derive(Debug)]
pub struct CtrlStage {
    /// The model.
    pub ctrl: Controller,
    /// The order n.
    pub n: usize,
}

impl Stage for CtrlStage {
    type In = PlantSample;
    type Out = ControlSample;
    type Step = ControlOut;
    const ROLE: Role = Role::Ctrl;
    const UPSTREAM: Role = Role::Plant;
    const INPUT: &'static Link = &LINKS[0];
    const OUTPUT: &'static Link = &LINKS[1];
    const IN_NAME: &'static str = "PlantSample";
    const SKIP: u32 = flags::SKIP_CTRL;
    const PASS: u32 = flags::SKIP_ACT;

    #[inline]
    fn step(&mut self, p: &PlantSample) -> ControlOut {
        self.ctrl.step(p.header.t, &p.x[..self.n])
    }

    #[inline]
    fn fill(c: &ControlOut, o: &mut ControlSample) {
        o.v = c.v;
        o.yd = c.yd;
        o.iota = c.iota;
        o.vbar = c.vbar;
        o.z = c.z;
        o.theta = c.theta;
    }

    #[inline]
    fn hop(st: &mut Stamps) -> (&mut u64, &mut u64, &mut u64) {
        (
            &mut st.ctrl_recv_ns,
            &mut st.ctrl_compute_ns,
            &mut st.ctrl_send_ns,
        )
    }

    #[inline]
    fn prev(h: &mut Header) -> &mut u64 {
        &mut h.ctrl_prev
    }
}
