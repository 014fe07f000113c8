//! The Bouc–Wen actuator as the last middle stage of the ring:
//! ControlSample k in, ActuatorSample{k, u, ς, v} out (to the plant). It
//! steps ς along v_k − v_{k−1}; a v_k it cannot step on (non-finite) is
//! answered by the ring's actuator-error rule
//! ([`shared_types::ring::actuator_error`]), and the plant's check of v_k
//! stops the run, in every mode alike. `cosim sim` calls the same stage in
//! place of the process.

use crate::BoucWen;
use shared_types::ring::{self, Stage};
use shared_types::services::Role;
use shared_types::wire::{ActuatorSample, ControlSample};
use shared_types::Valid;

/// The actuator stage.
#[derive(Debug)]
pub struct ActStage(pub BoucWen);

impl ActStage {
    /// The stage of a validated scenario.
    pub fn from_scenario(s: &Valid) -> Self {
        ActStage(BoucWen::from_scenario(s))
    }
}

impl Stage for ActStage {
    type In = ControlSample;
    type Out = ActuatorSample;
    const ROLE: Role = Role::Actuator;

    #[inline]
    fn process(&mut self, c: &ControlSample, a: &mut ActuatorSample) {
        match self.0.step(c.v) {
            Ok(o) => {
                a.u = o.u;
                a.varsigma = o.varsigma;
            }
            Err(_) => ring::actuator_error(a),
        }
        a.cap_hits = self.0.cap_hits();
        a.v = c.v;
    }
}
