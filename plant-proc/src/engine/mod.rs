//! The one engine: the step loop of every mode, written once. What
//! differs between `cosim sim`, lockstep and real time is only how the
//! ring is closed ([`Peers`]: the stages called in place, or a transport)
//! and what time is ([`Clock`]: virtual, or the real-time pacer); both are
//! parameters of [`step`] and [`run`]. So "lockstep equals in-process"
//! holds by construction: the same loop runs both, and only the peers
//! differ.
//!
//! Data path of step k: [`Clock::tick`] → [`World::begin`] (σ_k, the check
//! of x_k) → [`Peers::exchange`] (x_k out, the answers delivered to the
//! world with `Round::deliver` or with their measured arrival times) →
//! [`World::finish`] (the window, ΔW_k, the record, x_{k+1}) → the sink's
//! health ([`Sink::error`]) → [`Peers::stepped`].

mod in_process;

pub use in_process::InProcess;

use crate::world::{Begun, World};
use shared_types::record::{Divergence, RecordError, Sink};
use shared_types::ring;
use shared_types::wire::{ActuatorSample, ControlSample, PlantSample};

/// What time it is for step k.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Tick {
    /// When tick k was due [ns, monotonic] (0 in virtual time).
    pub scheduled_ns: u64,
    /// When tick k+1 is due: the deadline of step k's samples [ns,
    /// monotonic] (0 in virtual time: no deadline).
    pub deadline_ns: u64,
}

/// What time is: virtual ([`Virtual`]) or a real-time pacer.
pub trait Clock {
    /// Wait for tick k (real time) or not at all (virtual time).
    fn tick(&mut self, k: u64) -> Tick;
}

/// Virtual time: every step is due at once (in-process, lockstep).
#[derive(Debug, Clone, Copy, Default)]
pub struct Virtual;

impl Clock for Virtual {
    #[inline]
    fn tick(&mut self, _k: u64) -> Tick {
        Tick::default()
    }
}

/// Step k as the peers close it: the begun step and its tick, and the
/// world that takes the answers (recording into the sink).
#[derive(Debug)]
pub struct Round<'a, S> {
    /// The begun step: k, t_k, σ_k, x_k and the skip flags.
    pub b: &'a Begun,
    /// What time it is for step k.
    pub tick: Tick,
    /// The world that takes the answers.
    pub world: &'a mut World,
    /// Where the world records them.
    pub sink: &'a mut S,
}

impl<S: Sink> Round<'_, S> {
    /// The step, k.
    #[inline]
    pub fn k(&self) -> u64 {
        self.b.k
    }

    /// The answers to PlantSample k that came back together (in-process
    /// and lockstep), handed to the world by the ring's rules: a sample
    /// the controller skipped means the actuator skipped it too;
    /// otherwise v_k, then u_k (or the actuator's refusal, or its skip).
    /// Their arrival times are the latency model's.
    #[inline]
    pub(crate) fn deliver(&mut self, c: &ControlSample, a: &ActuatorSample) {
        use shared_types::record::Missing;
        let (k, world, sink) = (self.b.k, &mut *self.world, &mut *self.sink);
        if ring::skipped(&c.header) {
            world.missing(k, Missing::CtrlSkipped, sink);
            return;
        }
        world.control(k, &ring::control_record(c), None, sink);
        if ring::skipped(&a.header) {
            world.missing(k, Missing::ActSkipped, sink);
        } else {
            let error = ring::actuator_failed(a);
            world.actuator(k, &ring::actuator_record(a), a.v, error, None, sink);
        }
    }
}

/// How the ring is closed for step k.
pub trait Peers {
    /// Why the ring could not be closed (a peer, a signal, the record).
    type Error: From<RecordError>;

    /// Publish x_k of the round's step and hand every sample that comes
    /// back before the deadline of its tick to its world.
    fn exchange<S: Sink>(&mut self, round: &mut Round<'_, S>) -> Result<(), Self::Error>;

    /// Step k is finished (its record committed).
    #[inline]
    fn stepped(&mut self, _k: u64) {}
}

/// How the step loop ended.
#[derive(Debug, Clone, Default)]
pub enum End<E> {
    /// Every step done.
    #[default]
    Completed,
    /// A signal left its bound (rows 0..k−1 kept).
    Diverged(Divergence),
    /// The run could not go on.
    Failed(E),
}

/// Why one step did not complete.
#[derive(Debug)]
pub enum Stop<E> {
    /// A signal left its bound.
    Diverged(Divergence),
    /// The peers or the record failed.
    Failed(E),
}

impl<E> From<Divergence> for Stop<E> {
    fn from(d: Divergence) -> Self {
        Stop::Diverged(d)
    }
}

/// One step: tick, begin, exchange, finish. `Ok(false)` when every step
/// is done.
#[inline]
pub fn step<P: Peers, C: Clock, S: Sink>(
    world: &mut World,
    peers: &mut P,
    clock: &mut C,
    sink: &mut S,
) -> Result<bool, Stop<P::Error>> {
    if world.done()? {
        return Ok(false);
    }
    let tick = clock.tick(world.k());
    let Some(b) = world.begin()? else {
        return Ok(false);
    };
    let mut round = Round {
        b: &b,
        tick,
        world: &mut *world,
        sink: &mut *sink,
    };
    peers.exchange(&mut round).map_err(Stop::Failed)?;
    world.finish(sink)?;
    if let Some(e) = sink.error() {
        return Err(Stop::Failed(e.clone().into()));
    }
    peers.stepped(b.k);
    Ok(true)
}

/// Step until done, diverged or failed.
pub fn run<P: Peers, C: Clock, S: Sink>(
    world: &mut World,
    peers: &mut P,
    clock: &mut C,
    sink: &mut S,
) -> End<P::Error> {
    loop {
        match step(world, peers, clock, sink) {
            Ok(true) => {}
            Ok(false) => return End::Completed,
            Err(Stop::Diverged(d)) => return End::Diverged(d),
            Err(Stop::Failed(e)) => return End::Failed(e),
        }
    }
}

/// x_k of step `b` into a zeroed PlantSample of an n-th order plant: the
/// one place the ring's first sample is written, for every kind of
/// [`Peers`] (the sender stamps `plant_send_ns` itself, at the send).
#[inline]
pub(crate) fn write_x(b: &Begun, n: u32, p: &mut PlantSample) {
    p.header.k = b.k;
    p.header.t = b.t;
    p.header.n = n;
    p.header.set_flags(b.skip.flags());
    p.sigma = b.sigma;
    p.x = b.x;
}
