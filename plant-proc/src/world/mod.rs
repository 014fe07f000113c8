//! One co-simulation step, written once (docs/MODEL.md §8): the
//! world — plant, noise, switching, clock and actuation — that the one
//! engine ([`crate::engine`]) steps the same way in every mode:
//!
//! 1. [`World::begin`] (here): σ_k, check x_k; the engine publishes x_k;
//! 2. the samples that come back are delivered (`arrivals`:
//!    `World::control`, [`World::actuator`], `World::missing`) with
//!    their measured arrival times (real time) or none (the latency model
//!    gives them: zero by default);
//! 3. [`World::finish`] (`finish`), by phase: every arrival due in step
//!    k's window [t_k, t_{k+1}) in arrival order — check v, the actuator's
//!    refusal, u; record; the input in force changes to the newest sample
//!    — then ΔW_k, record the step, and x_{k+1} by the plant's integrator
//!    with the input pieces of the window (`arrival`) or u_k over the whole
//!    step (`ideal`).
//!
//! The input in force at time t is the newest sample (highest j) that has
//! arrived by t; an older sample arriving after a newer one is ignored;
//! before any sample u = 0. With zero latency this is exactly the classic
//! step: u_k over [t_k, t_{k+1}).

mod arrivals;
mod finish;

use crate::latency::{LatencyModel, Skip};
use crate::noise::NoiseStream;
use crate::plant::{Plant, PlantError};
use crate::switching::Switching;
use arrivals::{Arrival, LateControl};
use shared_types::latency::{Actuation, LatencySpec};
use shared_types::record::divergence::{check_state, Divergence};
use shared_types::record::LogMeta;
use shared_types::wire::NONE;
use shared_types::{Valid, MAX_ORDER};
use std::collections::BinaryHeap;

/// Most input pieces in one step (a burst of more arrivals folds into the last).
pub(crate) const MAX_PIECES: usize = 32;

/// Samples of each kind the world holds without allocating: the capacity
/// of its arrival window and of its two heaps of later arrivals. In real
/// time a plant that was stalled catches up on every tick it missed (the
/// pacer never skips one), and each of those ticks adds one ControlSample
/// and one ActuatorSample stamped with the time of the catch-up, so due
/// together at a later step: a stall of L holds about L/T of each. 1,024
/// ticks are 1.02 s at 1 kHz and 102 ms at 10 kHz; a longer stall grows
/// them once (an allocation, counted in the loop's report).
const IN_FLIGHT: usize = 1024;

/// How many steps a run makes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Steps {
    /// K steps: the scenario's duration / dt, or the rows of the run a
    /// replay replays.
    Finite(u64),
    /// Until the run is stopped (a real-time `--duration inf`).
    UntilStopped,
}

impl Steps {
    /// Whether step `k` is past the end (never, until stopped).
    #[inline]
    pub(crate) fn done(self, k: u64) -> bool {
        match self {
            Steps::Finite(steps) => k >= steps,
            Steps::UntilStopped => false,
        }
    }

    /// The record header's planned steps: K, or
    /// [`LogMeta::UNTIL_STOPPED`] (a log that grows with the run).
    pub fn planned(self) -> u64 {
        match self {
            Steps::Finite(steps) => steps,
            Steps::UntilStopped => LogMeta::UNTIL_STOPPED,
        }
    }
}

/// How the world times its inputs.
#[derive(Debug, Clone, Default)]
pub struct WorldConfig {
    /// `--actuation`, if given; otherwise the one rule of [`Actuation`]:
    /// a replay's own, else `arrival`.
    pub actuation: Option<Actuation>,
    /// The latency model (real time measures instead; its model is none).
    pub latency: LatencySpec,
}

impl WorldConfig {
    /// The actuation in force for the latency model `latency`: a replay
    /// takes the actuation of the run it replays (a different
    /// `--actuation` is refused in one line), anything else `--actuation`
    /// or the default.
    fn actuation(&self, latency: &LatencyModel) -> Result<Actuation, WorldError> {
        match (self.actuation, latency.replayed_actuation()) {
            (Some(a), Some(r)) if a != r => Err(WorldError::Latency(format!(
                "--actuation {a} conflicts with `{}`: that run used {r} actuation, and a replay takes it from the run (leave --actuation out)",
                latency.text()
            ))),
            (_, Some(r)) => Ok(r),
            (Some(a), None) => Ok(a),
            (None, None) => Ok(Actuation::default()),
        }
    }
}

/// What step k publishes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Begun {
    /// Step index k.
    pub k: u64,
    /// t_k = k·dt [s].
    pub t: f64,
    /// σ_k, 1-based.
    pub sigma: u32,
    /// x_k (first n entries).
    pub x: [f64; MAX_ORDER],
    /// Whether the peers must skip this sample (a replayed skip).
    pub skip: Skip,
    /// Whether σ changed at this step.
    pub switched: bool,
}

/// The world of the co-simulation (see the module doc).
#[derive(Debug)]
pub struct World {
    plant: Plant,
    noise: NoiseStream,
    switching: Switching,
    latency: LatencyModel,
    actuation: Actuation,
    x: [f64; MAX_ORDER],
    n: usize,
    k: u64,
    steps: Steps,
    dt: f64,
    dt_ns: u64,
    limit: f64,
    /// σ of the step begun, if one is.
    sigma: Option<u32>,
    /// The input in force: (j, u_j); j = NONE before any sample.
    in_force: (u64, f64),
    /// ActuatorSamples arriving within the window of the step begun.
    window: Vec<Arrival>,
    /// ActuatorSamples arriving in later windows, earliest first.
    pending: BinaryHeap<Arrival>,
    /// ControlSamples arriving in later windows (those of the current
    /// window go to the record at once: it is keyed by the sample).
    late_controls: BinaryHeap<LateControl>,
    seq: u64,
    /// Steps k finished without u_k having arrived by t_{k+1}.
    misses: u64,
}

impl World {
    /// The world of a validated scenario.
    pub fn new(s: &Valid, cfg: &WorldConfig) -> Result<World, WorldError> {
        let n = s.order();
        let mut x = [0.0; MAX_ORDER];
        x[..n].copy_from_slice(&s.plant.x0);
        let latency = if cfg.latency.is_none() {
            LatencyModel::none(s.sim.seed)
        } else {
            LatencyModel::new(&cfg.latency, s).map_err(WorldError::Latency)?
        };
        // A replay makes the steps the run it replays committed: all of
        // them, also those of a run that went until it was stopped (past
        // its scenario's duration) or one interrupted before it.
        let steps = Steps::Finite(latency.replay_steps().unwrap_or(s.steps()));
        let actuation = cfg.actuation(&latency)?;
        Ok(World {
            plant: Plant::from_scenario(s)?,
            noise: NoiseStream::new(s.sim.seed, s.sim.dt),
            switching: Switching::new(&s.switching, s.modes(), s.sim.seed, s.sim.dt),
            latency,
            actuation,
            x,
            n,
            k: 0,
            steps,
            dt: s.sim.dt,
            dt_ns: s.dt_ns().max(1),
            limit: s.sim.divergence_limit,
            sigma: None,
            in_force: (NONE, 0.0),
            window: Vec::with_capacity(IN_FLIGHT),
            pending: BinaryHeap::with_capacity(IN_FLIGHT),
            late_controls: BinaryHeap::with_capacity(IN_FLIGHT),
            seq: 0,
            misses: 0,
        })
    }

    /// Plant order n.
    pub fn order(&self) -> usize {
        self.n
    }

    /// Steps this run makes (K, a replay's recorded steps, or until stopped).
    pub fn steps(&self) -> Steps {
        self.steps
    }

    /// Go until stopped instead of K steps (the plant of a real-time
    /// `--duration inf` run); a replay keeps the steps it replays.
    pub fn until_stopped(&mut self) {
        if self.latency.replay_steps().is_none() {
            self.steps = Steps::UntilStopped;
        }
    }

    /// The next step index k.
    pub(crate) fn k(&self) -> u64 {
        self.k
    }

    /// dt [s].
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// dt [ns]: the grid of arrival times.
    pub fn dt_ns(&self) -> u64 {
        self.dt_ns
    }

    /// How many steps a sample can arrive after its own.
    pub fn max_lag_steps(&self) -> u64 {
        self.latency.max_delay_ns(self.dt_ns) / self.dt_ns + 1
    }

    /// Whether every sample arrives at its own step (no latency model).
    pub fn zero_latency(&self) -> bool {
        self.latency.is_none()
    }

    /// The latency model's spec.
    pub fn latency_text(&self) -> &str {
        self.latency.text()
    }

    /// The actuation rule.
    pub fn actuation(&self) -> Actuation {
        self.actuation
    }

    /// Deadline misses so far: finished steps k whose u_k had not arrived
    /// by t_{k+1} (late or never), as the record's `deadline_misses`
    /// counts them; 0..=k.
    pub fn deadline_misses(&self) -> u64 {
        self.misses
    }

    /// Whether every step is done. A replay of a run that diverged ends as
    /// that run did, at the step after its last row: x_k is checked as
    /// step 1 checks it, else the divergence its record ends with is
    /// returned, without a value ([`Divergence::value`]).
    #[inline]
    pub fn done(&self) -> Result<bool, Divergence> {
        if !self.steps.done(self.k) {
            return Ok(false);
        }
        let Some(signal) = self.latency.replayed_divergence() else {
            return Ok(true);
        };
        let (k, n) = (self.k, self.n);
        let t = k as f64 * self.dt;
        check_state(k, t, &self.x[..n], self.limit)?;
        Err(Divergence {
            k,
            t,
            signal,
            value: None,
        })
    }

    /// Step 1: σ_k and the check of x_k; `None` when every step is done
    /// (a replay's end as [`World::done`] gives it).
    #[inline]
    pub fn begin(&mut self) -> Result<Option<Begun>, Divergence> {
        if self.done()? {
            return Ok(None);
        }
        let (k, n) = (self.k, self.n);
        let t = k as f64 * self.dt;
        let sigma = self.switching.mode(k);
        check_state(k, t, &self.x[..n], self.limit)?;
        self.sigma = Some(sigma);
        Ok(Some(Begun {
            k,
            t,
            sigma,
            x: self.x,
            skip: self.latency.skip(k),
            switched: self.switching.switched(),
        }))
    }
}

/// The world could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WorldError {
    /// The plant's expressions.
    #[error(transparent)]
    Plant(#[from] PlantError),
    /// The latency model (a file, a replay folder).
    #[error("{0}")]
    Latency(String),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_until_stopped_has_no_last_step() {
        assert!(!Steps::Finite(3).done(2) && Steps::Finite(3).done(3));
        assert!(!Steps::UntilStopped.done(u64::MAX - 1));
        assert_eq!(Steps::Finite(3).planned(), 3);
        assert_eq!(Steps::UntilStopped.planned(), LogMeta::UNTIL_STOPPED);
        let s = shared_types::scenario::load("example2", &Default::default())
            .unwrap_or_else(|e| panic!("example2: {e}"));
        let mut w = World::new(&s, &WorldConfig::default()).expect("world");
        assert_eq!(w.steps(), Steps::Finite(s.steps()));
        w.until_stopped();
        assert_eq!(w.steps(), Steps::UntilStopped);
    }
}
