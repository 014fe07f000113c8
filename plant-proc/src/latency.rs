//! The latency model of a run (`--latency`): when each sample computed at
//! step j reaches the plant, drawn from the seed's latency stream
//! ([`crate::noise::LATENCY_STREAM`]), or read from a recorded run
//! (`replay:DIR`: its `timing.csv`, checked against its `summary.json`).
//!
//! Draw order, per ActuatorSample j in order: first the loss (if P > 0),
//! then the delay (uniform or hgrm). ControlSamples arrive at their own
//! step unless replayed. Arrivals are ns of simulated time since tick 0.

use crate::noise::{stream_rng, LATENCY_STREAM};
use crate::uniform::uniform_01;
use rand_pcg::Lcg128Xsl64;
use shared_types::latency::{Actuation, Delay, LatencySpec};
use shared_types::record::divergence::Signal;
use shared_types::record::hist::Hgrm;
use shared_types::record::summary::EndedBy;
use shared_types::record::timing::{self, Skipped, TimingRow};
use shared_types::record::Summary;
pub use shared_types::ring::Skip;
use shared_types::text::one_line;
use shared_types::Valid;

#[derive(Debug, Clone)]
enum Kind {
    None,
    Const(u64),
    Uniform(u64, u64),
    /// (percentile, value [ns]) rows of the distribution.
    Hgrm(Vec<(f64, u64)>),
    /// The recorded timing, the actuation the recorded run used and the
    /// signal it diverged on, if it did (its record ends there).
    Replay(Vec<TimingRow>, Actuation, Option<Signal>),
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
    pub(crate) fn none(seed: u64) -> Self {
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
                        one_line(&path.display().to_string())
                    ));
                }
                Kind::Hgrm(rows)
            }
            Delay::Replay(dir) => {
                let (rows, actuation, diverged) = read_replay(dir, s)?;
                Kind::Replay(rows, actuation, diverged)
            }
        };
        Ok(LatencyModel {
            kind,
            loss: spec.loss,
            rng: stream_rng(seed, LATENCY_STREAM),
            text: spec.text().to_string(),
        })
    }

    /// The spec as written (for the summary).
    pub(crate) fn text(&self) -> &str {
        &self.text
    }

    /// Whether this model is zero latency without loss.
    pub(crate) fn is_none(&self) -> bool {
        matches!(self.kind, Kind::None) && self.loss == 0.0
    }

    /// A replay: the steps it covers (it ends there).
    pub(crate) fn replay_steps(&self) -> Option<u64> {
        match &self.kind {
            Kind::Replay(rows, ..) => Some(rows.len() as u64),
            _ => None,
        }
    }

    /// A replay of a run that diverged: the signal it diverged on, at the
    /// step after its last row.
    pub(crate) fn replayed_divergence(&self) -> Option<Signal> {
        match &self.kind {
            Kind::Replay(_, _, d) => *d,
            _ => None,
        }
    }

    /// A replay: the actuation of the run it replays (its bytes depend on it).
    pub(crate) fn replayed_actuation(&self) -> Option<Actuation> {
        match &self.kind {
            Kind::Replay(_, a, _) => Some(*a),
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
            Kind::Replay(rows, ..) => rows
                .iter()
                .flat_map(|r| [r.arrival_ns, r.control_arrival_ns])
                .zip(rows.iter().flat_map(|r| [r.j, r.j]))
                .filter_map(|(a, j)| a.map(|a| a.saturating_sub(j * dt_ns)))
                .max()
                .unwrap_or(0),
        }
    }

    /// The mean of the delay an arriving ActuatorSample is given [ns]
    /// (the loss aside): L for `const`, (MIN + MAX)/2 for `uniform`, the
    /// mean of the distribution the `hgrm` sampler draws from; None for a
    /// replay (its delays are whatever was recorded).
    pub fn mean_delay_ns(&self) -> Option<f64> {
        match &self.kind {
            Kind::None => Some(0.0),
            Kind::Const(ns) => Some(*ns as f64),
            Kind::Uniform(a, b) => Some((*a as f64 + *b as f64) / 2.0),
            Kind::Hgrm(rows) => {
                // The sampler takes the first row whose percentile reaches
                // u ~ U[0, 1): row i carries p_i − p_{i−1}, the last row
                // also whatever lies above its percentile.
                let mut mean = 0.0;
                let mut below = 0.0;
                for (i, &(p, v)) in rows.iter().enumerate() {
                    let top = if i + 1 == rows.len() { 1.0 } else { p };
                    mean += (top - below).max(0.0) * v as f64;
                    below = below.max(top);
                }
                Some(mean)
            }
            Kind::Replay(..) => None,
        }
    }

    /// What the replayed run's peers did with sample j.
    pub(crate) fn skip(&self, j: u64) -> Skip {
        match &self.kind {
            Kind::Replay(rows, ..) => match rows.get(j as usize).and_then(|r| r.skipped) {
                Some(Skipped::Ctrl) => Skip::Ctrl,
                Some(Skipped::Act) => Skip::Act,
                _ => Skip::None,
            },
            _ => Skip::None,
        }
    }

    /// When ActuatorSample j, computed at `t_ns` = j·dt, reaches the plant
    /// (None: never).
    pub(crate) fn actuator_arrival(&mut self, j: u64, t_ns: u64) -> Option<u64> {
        if let Kind::Replay(rows, ..) = &self.kind {
            return rows.get(j as usize).and_then(|r| r.arrival_ns);
        }
        if self.loss > 0.0 && uniform_01(&mut self.rng) < self.loss {
            return None;
        }
        let delay = match &self.kind {
            Kind::None | Kind::Replay(..) => 0,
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
    pub(crate) fn control_arrival(&self, j: u64, t_ns: u64) -> Option<u64> {
        match &self.kind {
            Kind::Replay(rows, ..) => rows.get(j as usize).and_then(|r| r.control_arrival_ns),
            _ => Some(t_ns),
        }
    }
}

/// The timing of a recorded run, its actuation and the signal it diverged
/// on (if it did), if it is a record of this scenario and seed.
fn read_replay(
    dir: &std::path::Path,
    s: &Valid,
) -> Result<(Vec<TimingRow>, Actuation, Option<Signal>), String> {
    let shown = one_line(&dir.display().to_string()).into_owned();
    let sum = Summary::read(dir).map_err(|e| format!("--latency replay: {e}"))?;
    let ours = format!("{:016x}", s.fingerprint());
    if sum.scenario_fingerprint != ours || sum.seed != s.sim.seed {
        return Err(format!(
            "--latency replay: {} is a run of `{}` seed {} (fingerprint {}), this run is `{}` seed {} (fingerprint {ours}); leave out --scenario/--seed/--duration/--noise-scale/--switching/--actuation: a replay takes them from the run folder",
            shown,
            one_line(&sum.scenario),
            sum.seed,
            one_line(&sum.scenario_fingerprint),
            s.name,
            s.sim.seed
        ));
    }
    let rows =
        timing::read(&dir.join("timing.csv")).map_err(|e| format!("--latency replay: {e}"))?;
    if rows.len() as u64 != sum.steps {
        return Err(format!(
            "--latency replay: {} has {} timing rows but its summary says {} steps",
            shown,
            rows.len(),
            sum.steps
        ));
    }
    if rows.iter().any(|r| r.skipped == Some(Skipped::Unknown)) {
        return Err(format!(
            "--latency replay: {} has samples whose fate the plant could not tell (skipped_by = unknown); it cannot be replayed exactly",
            shown
        ));
    }
    let diverged = match sum.ended_by {
        EndedBy::Diverged => sum.diverged_signal,
        _ => None,
    };
    Ok((rows, sum.timing.actuation, diverged))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A temporary folder named `prefix…`, removed on drop.
    fn scratch(prefix: &str) -> tempfile::TempDir {
        tempfile::Builder::new()
            .prefix(prefix)
            .tempdir()
            .expect("temp dir")
    }

    fn model(spec: &str) -> Result<LatencyModel, String> {
        let s = shared_types::scenario::load("example2", &Default::default())
            .unwrap_or_else(|e| panic!("example2: {e}"));
        LatencyModel::new(&spec.parse()?, &s)
    }

    #[test]
    fn mean_delays() {
        let mean = |spec: &str| model(spec).ok().and_then(|m| m.mean_delay_ns());
        assert_eq!(mean("none"), Some(0.0));
        assert_eq!(mean("const:2ms,loss:0.5"), Some(2e6));
        assert_eq!(mean("uniform:100us:300us"), Some(2e5));
        let tmp = scratch("latency-mean-");
        let dir = tmp.path();
        let f = dir.join("l.hgrm");
        // Half the mass at 10 µs, half at 30 µs: mean 20 µs.
        let text = "       Value     Percentile TotalCount 1/(1-Percentile)\n\n      10.000 0.500000000000          5           2.00\n      30.000 1.000000000000         10\n#[Mean    =       20.000, StdDeviation   =       10.000]\n#[Max     =       30.000, Total count    =           10]\n#[Buckets =           20, SubBuckets     =         2048]\n";
        std::fs::write(&f, text).expect("write hgrm");
        let m = mean(&format!("hgrm:{}", f.display())).expect("hgrm model");
        assert!((m - 20_000.0).abs() < 1e-6, "{m}");
    }

    #[test]
    fn missing_or_malformed_hgrm_is_one_line() {
        let tmp = scratch("latency-bad-");
        let dir = tmp.path();
        let bad = dir.join("bad.hgrm");
        std::fs::write(&bad, "hello\n").expect("write");
        for spec in [
            format!("hgrm:{}", dir.join("absent.hgrm").display()),
            format!("hgrm:{}", bad.display()),
        ] {
            let e = model(&spec).expect_err(&spec);
            assert!(e.starts_with("--latency hgrm") && !e.contains('\n'), "{e}");
        }
    }
}
