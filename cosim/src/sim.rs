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

/// What [`Simulation::next_row`] hands out: a row lent until the next
/// call (a row is ~500 bytes; lending it instead of moving it is a fifth of
/// a zero-latency step).
#[derive(Debug, Clone, PartialEq)]
pub enum Next<'a> {
    /// The next row of the trace.
    Row(&'a StepRecord),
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
    /// The row lent by [`Simulation::next_row`] (assembler path).
    out: Option<StepRecord>,
    end: Option<Option<Divergence>>,
}

/// The events of one step, when every sample arrives at its own step,
/// written in place into one of two rows: the step being built and the
/// last whole one (a step that diverges half-way leaves the latter intact).
#[derive(Debug, Default)]
struct Direct {
    rows: [StepRecord; 2],
    /// Index of the row being built.
    cur: usize,
    /// Whether `rows[1 - cur]` is a whole row.
    has_last: bool,
}

impl Direct {
    fn begin(&mut self) {
        let r = &mut self.rows[self.cur];
        r.ctrl = None;
        r.act = None;
    }

    fn last(&self) -> Option<&StepRecord> {
        self.has_last.then(|| &self.rows[1 - self.cur])
    }
}

impl Sink for Direct {
    #[inline]
    fn control(&mut self, _j: u64, _arrival_ns: u64, c: &ControlRecord) {
        self.rows[self.cur].ctrl = Some(*c);
    }

    #[inline]
    fn actuator(&mut self, _j: u64, _arrival_ns: u64, a: &ActuatorRecord, _latency_ns: u64) {
        self.rows[self.cur].act = Some(*a);
    }

    #[inline]
    fn missing(&mut self, _j: u64, _what: Missing) {}

    #[inline]
    fn step(&mut self, k: u64, sigma: u32, x: &[f64], dw: f64) {
        let r = &mut self.rows[self.cur];
        r.k = k;
        r.sigma = sigma;
        r.x[..x.len()].copy_from_slice(x);
        r.dw = dw;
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
            out: None,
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
    pub fn next_row(&mut self) -> Next<'_> {
        if let Some(d) = &mut self.direct {
            if self.end.is_none() {
                let dt = self.world.dt();
                d.begin();
                match step_models(&mut self.world, &mut self.ctrl, &mut self.act, d) {
                    Ok(true) => {
                        let i = d.cur;
                        d.cur = 1 - i;
                        d.has_last = true;
                        let r = &mut d.rows[i];
                        r.t = r.k as f64 * dt;
                        return Next::Row(&d.rows[i]);
                    }
                    Ok(false) => self.end = Some(None),
                    Err(e) => self.end = Some(Some(e)),
                }
            }
            return Next::End(self.end.clone().flatten());
        }
        loop {
            if let Some(r) = self.rows.pop() {
                return Next::Row(self.out.insert(r));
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

    /// The last row [`Simulation::next_row`] lent, if any.
    pub fn last_row(&self) -> Option<&StepRecord> {
        match &self.direct {
            Some(d) => d.last(),
            None => self.out.as_ref(),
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
        world.control(k, &c, None, sink);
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
            // The disk was checked to hold the rendering of what was
            // committed: trace.csv keeps it.
            let e = e.clone();
            rec.finish()?;
            return Err(e.into());
        }
    };
    let rendered = rec.finish()?;
    // The run's wall time includes writing the trace.
    let wall_s = start.elapsed().as_secs_f64();
    let summary = rendered.summary(
        s,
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
