//! The in-process run: the world step of `plant_proc::world` with the
//! controller and the actuator called in place of the two processes, in the
//! same order, with no IPC, recording through the same [`Recorder`]. The
//! three-process co-simulation must reproduce it bit for bit, so equality
//! between the two is a property of the transport alone.
//!
//! Data path: [`Simulation::step_into`] drives one step into any record
//! sink: the crash-safe [`Recorder`] for `cosim sim` ([`run_in_process`]),
//! or the in-memory row assembler behind [`Simulation::next_row`] for the
//! Monte Carlo and the tests.

use ctrl_proc::Controller;
use hysteresis_proc::BoucWen;
use plant_proc::{Skip, World, WorldConfig, WorldError};
use shared_types::record::summary::{EndedBy, RunFacts};
use shared_types::record::{
    ActuatorRecord, ControlRecord, Divergence, LogMeta, Missing, Recorder, RowAssembler, RunMode,
    Sink, StepRecord, Summary,
};
use shared_types::Valid;
use std::path::Path;
use std::time::Instant;

/// What [`Simulation::next_row`] hands out.
#[derive(Debug, Clone, PartialEq)]
#[allow(clippy::large_enum_variant)]
pub enum Next {
    /// The next row of the trace.
    Row(StepRecord),
    /// No more rows: the run completed (None) or diverged.
    End(Option<Divergence>),
}

/// The composed models and their state.
#[derive(Debug)]
pub struct Simulation {
    world: World,
    ctrl: Controller,
    act: BoucWen,
    rows: RowAssembler,
    /// Zero latency: each row is whole at its own step, so it is taken
    /// straight from the step's events instead of the assembler.
    direct: Option<Direct>,
    end: Option<Option<Divergence>>,
}

/// The events of one step, when every sample arrives at its own step.
#[derive(Debug, Default)]
struct Direct {
    ctrl: Option<ControlRecord>,
    act: Option<ActuatorRecord>,
    row: Option<StepRecord>,
}

impl Sink for Direct {
    #[inline]
    fn control(&mut self, _j: u64, _arrival_ns: u64, c: &ControlRecord) {
        self.ctrl = Some(*c);
    }

    #[inline]
    fn actuator(&mut self, _j: u64, _arrival_ns: u64, a: &ActuatorRecord, _latency_ns: u64) {
        self.act = Some(*a);
    }

    #[inline]
    fn missing(&mut self, _j: u64, _what: Missing) {}

    #[inline]
    fn step(&mut self, k: u64, sigma: u32, x: &[f64], dw: f64) {
        let mut xs = [0.0; shared_types::MAX_ORDER];
        xs[..x.len()].copy_from_slice(x);
        self.row = Some(StepRecord {
            k,
            t: 0.0,
            sigma,
            x: xs,
            dw,
            ctrl: self.ctrl.take(),
            act: self.act.take(),
        });
    }
}

impl Simulation {
    /// The three models of a validated scenario, zero latency, ideal actuation.
    pub fn new(s: &Valid) -> Result<Self, WorldError> {
        Self::with_config(s, &WorldConfig::default())
    }

    /// The three models with an actuation rule and a latency model.
    pub fn with_config(s: &Valid, cfg: &WorldConfig) -> Result<Self, WorldError> {
        let world = World::new(s, cfg)?;
        Ok(Simulation {
            rows: RowAssembler::new(s.order(), s.sim.dt, world.dt_ns()),
            direct: world.zero_latency().then(Direct::default),
            world,
            ctrl: Controller::from_scenario(s),
            act: BoucWen::from_scenario(s),
            end: None,
        })
    }

    /// One step into `sink`: begin, controller, actuator, finish. Ok(false)
    /// when every step is done.
    #[inline]
    pub fn step_into<S: Sink>(&mut self, sink: &mut S) -> Result<bool, Divergence> {
        step_models(&mut self.world, &mut self.ctrl, &mut self.act, sink)
    }

    /// The next row, in order (a late sample holds its row back until it
    /// arrives), then the end.
    pub fn next_row(&mut self) -> Next {
        if let Some(d) = &mut self.direct {
            if self.end.is_none() {
                let dt = self.world.dt();
                match step_models(&mut self.world, &mut self.ctrl, &mut self.act, d) {
                    Ok(true) => {
                        if let Some(mut r) = d.row.take() {
                            r.t = r.k as f64 * dt;
                            return Next::Row(r);
                        }
                    }
                    Ok(false) => self.end = Some(None),
                    Err(e) => self.end = Some(Some(e)),
                }
            }
            return Next::End(self.end.clone().flatten());
        }
        loop {
            if let Some(r) = self.rows.pop() {
                return Next::Row(r);
            }
            if let Some(end) = &self.end {
                return Next::End(end.clone());
            }
            let r = step_models(
                &mut self.world,
                &mut self.ctrl,
                &mut self.act,
                &mut self.rows,
            );
            match r {
                Ok(true) => {}
                Ok(false) => {
                    self.rows.finish();
                    self.end = Some(None);
                }
                Err(d) => {
                    self.rows.finish();
                    self.end = Some(Some(d));
                }
            }
        }
    }

    /// Steps this run makes.
    pub fn steps(&self) -> u64 {
        self.world.steps()
    }

    /// The world.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The actuator model (its piece counts, its state).
    pub fn actuator(&self) -> &BoucWen {
        &self.act
    }
}

/// One step of the three models into `sink` (see [`Simulation::step_into`]).
#[inline]
fn step_models<S: Sink>(
    world: &mut World,
    ctrl: &mut Controller,
    act: &mut BoucWen,
    sink: &mut S,
) -> Result<bool, Divergence> {
    let Some(b) = world.begin()? else {
        return Ok(false);
    };
    let (k, n) = (b.k, world.order());
    if b.skip == Skip::Ctrl {
        world.missing(k, Missing::CtrlSkipped, sink);
    } else {
        let c = ctrl.step(b.t, &b.x[..n]);
        let rec = ControlRecord {
            yd: c.yd,
            z: c.z,
            theta: c.theta,
            iota: c.iota,
            vbar: c.vbar,
            v: c.v,
        };
        world.control(k, &rec, None, sink);
        if b.skip == Skip::Act {
            world.missing(k, Missing::ActSkipped, sink);
        } else {
            let (a, error) = match act.step(c.v) {
                Ok(a) => (
                    ActuatorRecord {
                        u: a.u,
                        varsigma: a.varsigma,
                    },
                    false,
                ),
                Err(_) => (
                    ActuatorRecord {
                        u: f64::NAN,
                        varsigma: f64::NAN,
                    },
                    true,
                ),
            };
            world.actuator(k, &a, c.v, error, None, sink);
        }
    }
    world.finish(sink)?;
    Ok(true)
}

/// The result of a recorded run.
#[derive(Debug, Clone)]
pub struct RunOutcome {
    /// What was written to `summary.json`.
    pub summary: Summary,
    /// Why the run stopped early, if it did.
    pub divergence: Option<Divergence>,
}

/// Run the whole scenario in-process into `out` (record, then `trace.csv`,
/// `timing.csv`, `summary.json`, mode "in-process").
pub fn run_in_process(s: &Valid, cfg: &WorldConfig, out: &Path) -> anyhow::Result<RunOutcome> {
    let mut sim = Simulation::with_config(s, cfg)?;
    let meta = LogMeta {
        n: s.order(),
        steps: sim.steps(),
        dt: s.sim.dt,
        dt_ns: s.dt_ns(),
        seed: s.sim.seed,
        fingerprint: s.fingerprint(),
        scenario: s.name.clone(),
        mode: RunMode::InProcess,
        rate_scale: 1.0,
        period_ns: 0,
    };
    let start = Instant::now();
    let mut rec = Recorder::create(out, &meta)?;
    // Render on the second CPU while the models run, a row once no sample
    // can still arrive for it.
    // If the files cannot be started now, the end tries again (and says why).
    let _ = rec.follow(sim.world().max_lag_steps() + 1);
    let divergence = loop {
        match sim.step_into(&mut rec) {
            Ok(true) => {}
            Ok(false) => break None,
            Err(d) => break Some(d),
        }
        if let Some(e) = rec.error() {
            return Err(e.clone().into());
        }
    };
    let rendered = rec.finish()?;
    // The run's wall time includes writing the trace.
    let wall_s = start.elapsed().as_secs_f64();
    let summary = Summary::assemble(
        s,
        &rendered,
        divergence.as_ref(),
        RunFacts {
            mode: RunMode::InProcess,
            wall_s,
            cap_hits: sim.actuator().cap_hits(),
            ended_by: if divergence.is_some() {
                EndedBy::Diverged
            } else {
                EndedBy::Completed
            },
            error: None,
            actuation: sim.world().actuation().name(),
            latency: sim.world().latency_text(),
        },
    );
    summary
        .write(out)
        .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", out.join("summary.json").display()))?;
    Ok(RunOutcome {
        summary,
        divergence,
    })
}
