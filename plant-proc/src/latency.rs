//! The latency model of a run (`--latency`): when each sample computed at
//! step j reaches the plant, drawn from the seed's latency stream
//! ([`crate::noise::LATENCY_STREAM`]), or read from a recorded run
//! (`replay:DIR`: its `timing.csv`, checked against its `summary.json`).
//!
//! Draw order, per ActuatorSample j in order: first the loss (if P > 0),
//! then the delay (uniform or hgrm). ControlSamples arrive at their own
//! step unless replayed. Arrivals are ns of simulated time since tick 0.

use crate::noise::{stream_rng, uniform_01, LATENCY_STREAM};
use rand_pcg::Lcg128Xsl64;
use shared_types::latency::{Delay, LatencySpec};
use shared_types::record::hist::Hgrm;
use shared_types::record::timing::{self, Skipped, TimingRow};
use shared_types::record::Summary;
use shared_types::Valid;

/// What a replay says a peer did with sample j.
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

#[derive(Debug, Clone)]
enum Kind {
    None,
    Const(u64),
    Uniform(u64, u64),
    /// (percentile, value [ns]) rows of the distribution.
    Hgrm(Vec<(f64, u64)>),
    Replay(Vec<TimingRow>),
}

/// The latency model of a run.
#[derive(Debug, Clone)]
pub struct LatencyModel {
    kind: Kind,
    loss: f64,
    rng: Lcg128Xsl64,
    text: String,
}

impl LatencyModel {
    /// Zero latency, no loss.
    pub fn none(seed: u64) -> Self {
        LatencyModel {
            kind: Kind::None,
            loss: 0.0,
            rng: stream_rng(seed, LATENCY_STREAM),
            text: "none".into(),
        }
    }

    /// The model of `spec` for scenario `s` (its seed seeds the stream; a
    /// replay must be of the same scenario and seed). One-line errors.
    pub fn new(spec: &LatencySpec, s: &Valid) -> Result<Self, String> {
        let seed = s.sim.seed;
        let kind = match &spec.delay {
            Delay::None => Kind::None,
            Delay::Const(ns) => Kind::Const(*ns),
            Delay::Uniform(a, b) => Kind::Uniform(*a, *b),
            Delay::Hgrm(path) => {
                let h = Hgrm::read(path).map_err(|e| format!("--latency hgrm: {e}"))?;
                let rows: Vec<(f64, u64)> = h
                    .rows
                    .iter()
                    .map(|r| (r.percentile, (r.value * 1000.0).round() as u64))
                    .collect();
                if rows.is_empty() {
                    return Err(format!(
                        "--latency hgrm: {} holds no values (an empty histogram)",
                        path.display()
                    ));
                }
                Kind::Hgrm(rows)
            }
            Delay::Replay(dir) => Kind::Replay(read_replay(dir, s)?),
        };
        Ok(LatencyModel {
            kind,
            loss: spec.loss,
            rng: stream_rng(seed, LATENCY_STREAM),
            text: spec.text().to_string(),
        })
    }

    /// The spec as written (for the summary).
    pub fn text(&self) -> &str {
        &self.text
    }

    /// Whether this model is zero latency without loss.
    pub fn is_none(&self) -> bool {
        matches!(self.kind, Kind::None) && self.loss == 0.0
    }

    /// A replay: the steps it covers (it ends there).
    pub fn replay_steps(&self) -> Option<u64> {
        match &self.kind {
            Kind::Replay(rows) => Some(rows.len() as u64),
            _ => None,
        }
    }

    /// The longest delay a sample can have [ns] (for a follower that must
    /// not render a row before its samples arrived).
    pub fn max_delay_ns(&self, dt_ns: u64) -> u64 {
        match &self.kind {
            Kind::None => 0,
            Kind::Const(ns) => *ns,
            Kind::Uniform(_, b) => *b,
            Kind::Hgrm(rows) => rows.iter().map(|r| r.1).max().unwrap_or(0),
            Kind::Replay(rows) => rows
                .iter()
                .flat_map(|r| [r.arrival_ns, r.control_arrival_ns])
                .zip(rows.iter().flat_map(|r| [r.j, r.j]))
                .filter_map(|(a, j)| a.map(|a| a.saturating_sub(j * dt_ns)))
                .max()
                .unwrap_or(0),
        }
    }

    /// What the replayed run's peers did with sample j.
    pub fn skip(&self, j: u64) -> Skip {
        match &self.kind {
            Kind::Replay(rows) => match rows.get(j as usize).and_then(|r| r.skipped) {
                Some(Skipped::Ctrl) => Skip::Ctrl,
                Some(Skipped::Act) => Skip::Act,
                _ => Skip::None,
            },
            _ => Skip::None,
        }
    }

    /// When ActuatorSample j, computed at `t_ns` = j·dt, reaches the plant
    /// (None: never).
    pub fn actuator_arrival(&mut self, j: u64, t_ns: u64) -> Option<u64> {
        if let Kind::Replay(rows) = &self.kind {
            return rows.get(j as usize).and_then(|r| r.arrival_ns);
        }
        if self.loss > 0.0 && uniform_01(&mut self.rng) < self.loss {
            return None;
        }
        let delay = match &self.kind {
            Kind::None | Kind::Replay(_) => 0,
            Kind::Const(ns) => *ns,
            Kind::Uniform(a, b) => {
                let u = uniform_01(&mut self.rng);
                a + ((b - a) as f64 * u).round() as u64
            }
            Kind::Hgrm(rows) => {
                let u = uniform_01(&mut self.rng);
                rows.iter()
                    .find(|r| r.0 >= u)
                    .or(rows.last())
                    .map_or(0, |r| r.1)
            }
        };
        Some(t_ns.saturating_add(delay))
    }

    /// When ControlSample j, computed at `t_ns`, reaches the plant (None:
    /// never). Outside a replay, at its own step.
    pub fn control_arrival(&self, j: u64, t_ns: u64) -> Option<u64> {
        match &self.kind {
            Kind::Replay(rows) => rows.get(j as usize).and_then(|r| r.control_arrival_ns),
            _ => Some(t_ns),
        }
    }
}

/// The timing of a recorded run, if it is a record of this scenario and seed.
fn read_replay(dir: &std::path::Path, s: &Valid) -> Result<Vec<TimingRow>, String> {
    let sum = Summary::read(dir).map_err(|e| format!("--latency replay: {e}"))?;
    let ours = format!("{:016x}", s.fingerprint());
    if sum.scenario_fingerprint != ours || sum.seed != s.sim.seed {
        return Err(format!(
            "--latency replay: {} is a run of `{}` seed {} (fingerprint {}), this run is `{}` seed {} (fingerprint {ours}); replay it with the same --scenario/--seed/--duration/--noise-scale/--switching",
            dir.display(),
            sum.scenario,
            sum.seed,
            sum.scenario_fingerprint,
            s.name,
            s.sim.seed
        ));
    }
    let rows =
        timing::read(&dir.join("timing.csv")).map_err(|e| format!("--latency replay: {e}"))?;
    if rows.len() as u64 != sum.steps {
        return Err(format!(
            "--latency replay: {} has {} timing rows but its summary says {} steps",
            dir.display(),
            rows.len(),
            sum.steps
        ));
    }
    if rows.iter().any(|r| r.skipped == Some(Skipped::Unknown)) {
        return Err(format!(
            "--latency replay: {} has samples whose fate the plant could not tell (skipped_by = unknown); it cannot be replayed exactly",
            dir.display()
        ));
    }
    Ok(rows)
}
