//! The ring closed in place: the controller and the actuator stages are
//! called directly, in the order the processes run them, on the same wire
//! samples, through the same ring rules (`cosim sim`, `cosim mc`,
//! `cosim sweep`). No IPC, no clock: the latency model says when each
//! answer arrives.

use super::{write_x, Peers, Round};
use shared_types::record::{RecordError, Sink};
use shared_types::ring::{self, Stage};
use shared_types::wire::{ActuatorSample, ControlSample, PlantSample, Zeroed, NONE};

/// The two middle stages, called in place of their processes.
#[derive(Debug)]
pub struct InProcess<C, A> {
    ctrl: C,
    act: A,
    plant: PlantSample,
    control: ControlSample,
    actuator: ActuatorSample,
    /// The step each stage stepped on last ([`NONE`] before the first).
    ctrl_last: u64,
    act_last: u64,
    n: u32,
}

impl<C, A> InProcess<C, A>
where
    C: Stage<In = PlantSample, Out = ControlSample>,
    A: Stage<In = ControlSample, Out = ActuatorSample>,
{
    /// The ring of these two stages for a plant of order `n`.
    pub fn new(ctrl: C, act: A, n: usize) -> Self {
        InProcess {
            ctrl,
            act,
            plant: PlantSample::zeroed(),
            control: ControlSample::zeroed(),
            actuator: ActuatorSample::zeroed(),
            ctrl_last: NONE,
            act_last: NONE,
            n: n as u32,
        }
    }

    /// The controller stage.
    pub fn ctrl(&self) -> &C {
        &self.ctrl
    }

    /// The actuator stage.
    pub fn act(&self) -> &A {
        &self.act
    }
}

impl<C, A> Peers for InProcess<C, A>
where
    C: Stage<In = PlantSample, Out = ControlSample>,
    A: Stage<In = ControlSample, Out = ActuatorSample>,
{
    type Error = RecordError;

    #[inline]
    fn exchange<S: Sink>(&mut self, round: &mut Round<'_, S>) -> Result<(), RecordError> {
        self.plant = PlantSample::zeroed();
        write_x(round.b, self.n, &mut self.plant);
        self.control = ControlSample::zeroed();
        ring::respond(
            &mut self.ctrl,
            &self.plant,
            &mut self.ctrl_last,
            &mut self.control,
        );
        self.actuator = ActuatorSample::zeroed();
        ring::respond(
            &mut self.act,
            &self.control,
            &mut self.act_last,
            &mut self.actuator,
        );
        round.deliver(&self.control, &self.actuator);
        Ok(())
    }
}
