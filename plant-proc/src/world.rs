//! One co-simulation step, written once (docs/MODEL.md §8): the
//! world — plant, noise, switching, clock and actuation — that `cosim sim`,
//! the lockstep loop and the real-time loop all drive the same way:
//!
//! 1. [`World::begin`]: σ_k, check x_k; the caller publishes x_k;
//! 2. the caller delivers the samples that come back ([`World::control`],
//!    [`World::actuator`]) with their measured arrival times (real time) or
//!    none (the latency model gives them: zero by default);
//! 3. [`World::finish`]: every arrival of step k's window [t_k, t_{k+1}) in
//!    arrival order — check v, the actuator's refusal, u; record; the input
//!    in force changes to the newest sample — then ΔW_k, record the step,
//!    and x_{k+1} by the plant's integrator with the input pieces of the
//!    window (`arrival`) or u_k over the whole step (`ideal`).
//!
//! The input in force at time t is the newest sample (highest j) that has
//! arrived by t; an older sample arriving after a newer one is ignored;
//! before any sample u = 0. With zero latency and ideal actuation this is
//! exactly the classic step: u_k over [t_k, t_{k+1}).

use crate::latency::{LatencyModel, Skip};
use crate::noise::NoiseStream;
use crate::plant::{Plant, PlantError};
use crate::switching::Switching;
use shared_types::latency::{Actuation, LatencySpec};
use shared_types::record::divergence::{check, check_state, Divergence, Signal};
use shared_types::record::{ActuatorRecord, ControlRecord, Missing, Sink};
use shared_types::wire::NONE;
use shared_types::{Valid, MAX_ORDER};
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// Most input pieces in one step (a burst of more arrivals folds into the last).
pub const MAX_PIECES: usize = 32;

/// How the world times its inputs.
#[derive(Debug, Clone)]
pub struct WorldConfig {
    /// Ideal or on-arrival actuation.
    pub actuation: Actuation,
    /// The latency model (real time measures instead; its model is none).
    pub latency: LatencySpec,
}

impl Default for WorldConfig {
    fn default() -> Self {
        WorldConfig {
            actuation: Actuation::Ideal,
            latency: LatencySpec::default(),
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

/// An ActuatorSample on its way: it arrives at `at` [ns].
#[derive(Debug, Clone, Copy)]
struct Arrival {
    at: u64,
    seq: u64,
    j: u64,
    rec: ActuatorRecord,
    v: f64,
    error: bool,
    latency_ns: u64,
}

/// A ControlSample that arrives after the window of the step begun.
#[derive(Debug, Clone, Copy)]
struct LateControl {
    at: u64,
    seq: u64,
    j: u64,
    rec: ControlRecord,
}

/// Earliest first, FIFO among equal arrival times (a min-heap on (at, seq)).
macro_rules! earliest_first {
    ($t:ty) => {
        impl PartialEq for $t {
            fn eq(&self, o: &Self) -> bool {
                (self.at, self.seq) == (o.at, o.seq)
            }
        }
        impl Eq for $t {}
        impl PartialOrd for $t {
            fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
                Some(self.cmp(o))
            }
        }
        impl Ord for $t {
            fn cmp(&self, o: &Self) -> Ordering {
                (o.at, o.seq).cmp(&(self.at, self.seq))
            }
        }
    };
}
earliest_first!(Arrival);
earliest_first!(LateControl);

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
    steps: u64,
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
        let steps = latency
            .replay_steps()
            .map_or(s.steps(), |r| r.min(s.steps()));
        Ok(World {
            plant: Plant::from_scenario(s)?,
            noise: NoiseStream::new(s.sim.seed, s.sim.dt),
            switching: Switching::new(&s.switching, s.modes(), s.sim.seed, s.sim.dt),
            latency,
            actuation: cfg.actuation,
            x,
            n,
            k: 0,
            steps,
            dt: s.sim.dt,
            dt_ns: s.dt_ns().max(1),
            limit: s.sim.divergence_limit,
            sigma: None,
            in_force: (NONE, 0.0),
            window: Vec::with_capacity(64),
            pending: BinaryHeap::with_capacity(256),
            late_controls: BinaryHeap::with_capacity(64),
            seq: 0,
            misses: 0,
        })
    }

    /// Plant order n.
    pub fn order(&self) -> usize {
        self.n
    }

    /// Steps this run makes (K, or a replay's recorded steps).
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The next step index k.
    pub fn k(&self) -> u64 {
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

    /// Step 1: σ_k and the check of x_k; `None` when every step is done.
    #[inline]
    pub fn begin(&mut self) -> Result<Option<Begun>, Divergence> {
        if self.k >= self.steps {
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

    /// The earliest time an arrival can have: the start of the step
    /// being played (nothing arrives before it).
    fn floor(&self, at: u64) -> u64 {
        at.max(self.k * self.dt_ns)
    }

    /// ControlSample j reached the plant at `measured` [ns] (real time), or
    /// when the latency model says.
    #[inline]
    pub fn control<S: Sink>(
        &mut self,
        j: u64,
        rec: &ControlRecord,
        measured: Option<u64>,
        sink: &mut S,
    ) {
        let at = match measured {
            Some(a) => Some(a),
            None => self.latency.control_arrival(j, j * self.dt_ns),
        };
        match at.map(|a| self.floor(a)) {
            Some(a) if a < (self.k + 1) * self.dt_ns => sink.control(j, a, rec),
            Some(a) => {
                self.seq += 1;
                self.late_controls.push(LateControl {
                    at: a,
                    seq: self.seq,
                    j,
                    rec: *rec,
                });
            }
            None => sink.missing(j, Missing::Control),
        }
    }

    /// ActuatorSample j (u_j, ς_j, the v_j it stepped on, whether it
    /// refused v_j) reached the plant at `measured` = (arrival [ns], loop
    /// latency [ns]) in real time, or when the latency model says.
    #[inline]
    pub fn actuator<S: Sink>(
        &mut self,
        j: u64,
        rec: &ActuatorRecord,
        v: f64,
        error: bool,
        measured: Option<(u64, u64)>,
        sink: &mut S,
    ) {
        let (at, latency_ns) = match measured {
            Some((a, l)) => (Some(a), l),
            None => (self.latency.actuator_arrival(j, j * self.dt_ns), 0),
        };
        match at.map(|a| self.floor(a)) {
            Some(at) => {
                self.seq += 1;
                let a = Arrival {
                    at,
                    seq: self.seq,
                    j,
                    rec: *rec,
                    v,
                    error,
                    latency_ns,
                };
                if at < (self.k + 1) * self.dt_ns {
                    self.window.push(a);
                } else {
                    self.pending.push(a);
                }
            }
            None => sink.missing(j, Missing::Actuator),
        }
    }

    /// What the plant learned about sample j's fate (a skip, a loss).
    pub fn missing<S: Sink>(&mut self, j: u64, what: Missing, sink: &mut S) {
        sink.missing(j, what);
        if matches!(what, Missing::CtrlSkipped) {
            sink.missing(j, Missing::Control);
        }
    }

    /// Whether ActuatorSample k (the current step's) is among the
    /// arrivals of this step's window so far.
    pub fn own_input_arrived(&self) -> bool {
        self.window.iter().any(|a| a.j == self.k)
    }

    /// Step 3: the window's arrivals, ΔW_k, the record of step k and x_{k+1}.
    #[inline]
    pub fn finish<S: Sink>(&mut self, sink: &mut S) -> Result<(), Divergence> {
        let Some(sigma) = self.sigma.take() else {
            return Ok(());
        };
        let (k, n) = (self.k, self.n);
        let t = k as f64 * self.dt;
        let start = k * self.dt_ns;
        let end = start + self.dt_ns;
        let u_start = self.in_force.1;
        // Piece boundaries: (time [ns], input from then on).
        let mut bounds = [(0u64, 0.0f64); MAX_PIECES];
        bounds[0] = (start, u_start);
        let mut nb = 1;
        let mut own: Option<f64> = None;
        while self.late_controls.peek().is_some_and(|c| c.at < end) {
            if let Some(c) = self.late_controls.pop() {
                sink.control(c.j, c.at, &c.rec);
            }
        }
        while self.pending.peek().is_some_and(|a| a.at < end) {
            if let Some(a) = self.pending.pop() {
                self.window.push(a);
            }
        }
        if self.window.len() > 1 {
            // Arrival order; (at, seq) is unique, so unstable is exact.
            self.window.sort_unstable_by_key(|a| (a.at, a.seq));
        }
        for i in 0..self.window.len() {
            let Arrival {
                at,
                j,
                rec,
                v,
                error,
                latency_ns,
                ..
            } = self.window[i];
            let actuator_error = if error {
                Err(Divergence {
                    k,
                    t,
                    signal: Signal::V,
                    value: v,
                })
            } else {
                Ok(())
            };
            let checked = check(k, t, Signal::V, v, self.limit)
                .and(actuator_error)
                .and_then(|()| check(k, t, Signal::U, rec.u, self.limit));
            if let Err(d) = checked {
                self.window.clear();
                return Err(d);
            }
            sink.actuator(j, at, &rec, latency_ns);
            if self.in_force.0 == NONE || j > self.in_force.0 {
                self.in_force = (j, rec.u);
                if j == k {
                    own = Some(rec.u);
                }
                if bounds[nb - 1].0 == at {
                    bounds[nb - 1].1 = rec.u;
                } else if nb < MAX_PIECES {
                    bounds[nb] = (at, rec.u);
                    nb += 1;
                } else {
                    bounds[nb - 1].1 = rec.u;
                }
            }
        }
        self.window.clear();
        if own.is_none() {
            self.misses += 1;
        }
        let dw = self.noise.next_dw();
        sink.step(k, sigma, &self.x[..n], dw);
        let x = &mut self.x[..n];
        match self.actuation {
            Actuation::Ideal => {
                let u = own.unwrap_or(u_start);
                self.plant.step(x, u, sigma, dw);
            }
            Actuation::Arrival if nb == 1 => {
                // One piece over the whole step: exactly dt.
                self.plant.step(x, bounds[0].1, sigma, dw);
            }
            Actuation::Arrival => {
                let mut pieces = [(0.0f64, 0.0f64); MAX_PIECES];
                for p in 0..nb {
                    let to = if p + 1 < nb { bounds[p + 1].0 } else { end };
                    pieces[p] = (bounds[p].1, (to - bounds[p].0) as f64 / 1e9);
                }
                self.plant.step_pieces(x, &pieces[..nb], sigma, dw);
            }
        }
        self.k += 1;
        Ok(())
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
