//! The controller as the middle stage of the ring: PlantSample k in,
//! ControlSample k out (to the actuator and the plant). The stage is the
//! model step only; the ring's rules (`shared_types::ring`) and, in a
//! process, the stage loop (`shared_types::runtime::stage`) do the rest.
//! `cosim sim` calls the same stage in place of the process. The model is
//! the scenario's choice ([`Model`]: the paper's controller or the PID).

use crate::Model;
use shared_types::ring::Stage;
use shared_types::services::Role;
use shared_types::wire::{ControlSample, PlantSample};
use shared_types::Valid;

/// The controller stage.
#[derive(Debug)]
pub struct CtrlStage {
    /// The model.
    pub ctrl: Model,
    /// The order n (entries of x used).
    pub n: usize,
}

impl CtrlStage {
    /// The stage of a validated scenario.
    pub fn from_scenario(s: &Valid) -> Self {
        CtrlStage {
            ctrl: Model::from_scenario(s),
            n: s.order(),
        }
    }
}

impl Stage for CtrlStage {
    type In = PlantSample;
    type Out = ControlSample;
    const ROLE: Role = Role::Ctrl;

    #[inline]
    fn process(&mut self, p: &PlantSample, o: &mut ControlSample) {
        let c = self.ctrl.step(p.header.t, &p.x[..self.n]);
        o.v = c.v;
        o.yd = c.yd;
        o.iota = c.iota;
        o.vbar = c.vbar;
        o.z = c.z;
        o.theta = c.theta;
    }
}
