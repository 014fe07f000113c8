//! The in-process reference run: the three models composed in the order of
//! SPEC §4 with no IPC. The three-process co-simulation must reproduce it bit
//! for bit, so this loop is the contract of the data flow.

use ctrl_proc::{Controller, CtrlError};
use hysteresis_proc::{BoucWen, BoucWenError, BoucWenParams};
use plant_proc::{NoiseStream, Plant, PlantError, Switching};
use shared_types::trace::{check_actuator, check_control, check_state};
use shared_types::{Divergence, Recorder, Scenario, StepRecord, Summary, MAX_ORDER};
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

/// A model could not be built from the scenario.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    /// The scenario itself is invalid.
    #[error(transparent)]
    Scenario(#[from] shared_types::ScenarioError),
    /// The plant expressions do not compile.
    #[error(transparent)]
    Plant(#[from] PlantError),
    /// Controller parameters are out of range.
    #[error(transparent)]
    Ctrl(#[from] CtrlError),
    /// Actuator parameters are out of range.
    #[error(transparent)]
    Actuator(#[from] BoucWenError),
}

/// What ended one step.
// Row is the hot path and returned by value: boxing it would allocate per step.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum StepEnd {
    /// Row k is complete.
    Row(StepRecord),
    /// All K steps are done.
    Done,
    /// The run diverged at this step (no row for it).
    Diverged(Divergence),
}

/// The composed models and their state: one `step` is one row of the trace.
#[derive(Debug)]
pub struct Simulation {
    plant: Plant,
    ctrl: Controller,
    act: BoucWen,
    noise: NoiseStream,
    switching: Switching,
    x: [f64; MAX_ORDER],
    n: usize,
    k: u64,
    steps: u64,
    dt: f64,
    limit: f64,
}

impl Simulation {
    /// Build the three models from a scenario (validated here).
    pub fn new(s: &Scenario) -> Result<Self, BuildError> {
        s.validate()?;
        let n = s.order();
        let mut x = [0.0; MAX_ORDER];
        x[..n].copy_from_slice(&s.plant.x0);
        Ok(Simulation {
            plant: Plant::from_scenario(s)?,
            ctrl: Controller::from_scenario(s)?,
            act: BoucWen::new(BoucWenParams::from_scenario(s))?,
            noise: NoiseStream::new(s.sim.seed, s.sim.dt),
            switching: Switching::new(&s.switching, s.modes(), s.sim.seed, s.sim.dt),
            x,
            n,
            k: 0,
            steps: s.steps(),
            dt: s.sim.dt,
            limit: s.sim.divergence_limit,
        })
    }

    /// Step k (SPEC §4): σ_k, check x_k, controller, check v_k, actuator,
    /// check u_k, ΔW_k, record, then x_{k+1}.
    #[inline]
    pub fn step(&mut self) -> StepEnd {
        if self.k >= self.steps {
            return StepEnd::Done;
        }
        let (k, n, limit) = (self.k, self.n, self.limit);
        let t = k as f64 * self.dt;
        let sigma = self.switching.mode(k);
        if let Err(d) = check_state(k, t, &self.x[..n], limit) {
            return StepEnd::Diverged(d);
        }
        let c = self.ctrl.step(t, &self.x[..n]);
        if let Err(d) = check_control(k, t, c.v, limit) {
            return StepEnd::Diverged(d);
        }
        let a = match self.act.step(c.v) {
            Ok(a) => a,
            Err(_) => {
                return StepEnd::Diverged(Divergence {
                    k,
                    t,
                    signal: "v".into(),
                    value: c.v,
                })
            }
        };
        if let Err(d) = check_actuator(k, t, a.u, limit) {
            return StepEnd::Diverged(d);
        }
        let dw = self.noise.next_dw();
        let row = StepRecord {
            k,
            t,
            sigma,
            x: self.x,
            yd: c.yd,
            z: c.z,
            theta: c.theta,
            iota: c.iota,
            vbar: c.vbar,
            v: c.v,
            varsigma: a.varsigma,
            u: a.u,
            dw,
        };
        self.plant.step(&mut self.x[..n], a.u, sigma, dw);
        self.k += 1;
        StepEnd::Row(row)
    }

    /// Planned number of steps K.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The actuator model (its piece counts, its state).
    pub fn actuator(&self) -> &BoucWen {
        &self.act
    }

    /// Samples whose Bouc–Wen increment hit the piece cap.
    pub fn actuator_cap_hits(&self) -> u64 {
        self.act.cap_hits()
    }
}

/// The result of a recorded run.
#[derive(Debug, Clone)]
pub struct RunOutcome {
    /// What was written to `summary.json`.
    pub summary: Summary,
    /// Why the run stopped early, if it did.
    pub divergence: Option<Divergence>,
}

/// Run the whole scenario in-process and write `out/trace.csv` and
/// `out/summary.json` (mode "in-process").
pub fn run_in_process(s: &Scenario, out: &Path) -> anyhow::Result<RunOutcome> {
    use anyhow::Context;
    let mut sim = Simulation::new(s)?;
    let mut rec = Recorder::create(out, s)
        .with_context(|| format!("cannot create trace in {}", out.display()))?;
    let start = Instant::now();
    let divergence = loop {
        match sim.step() {
            StepEnd::Row(r) => rec
                .record(&r)
                .with_context(|| format!("cannot write trace in {}", out.display()))?,
            StepEnd::Done => break None,
            StepEnd::Diverged(d) => break Some(d),
        }
    };
    let wall = start.elapsed().as_secs_f64();
    let mut extra = BTreeMap::new();
    extra.insert(
        "actuator_cap_hits".to_string(),
        serde_json::json!(sim.actuator_cap_hits()),
    );
    let summary = rec
        .finish(s, "in-process", divergence.as_ref(), wall, extra)
        .with_context(|| format!("cannot write summary in {}", out.display()))?;
    Ok(RunOutcome {
        summary,
        divergence,
    })
}
