//! The in-process run: the one engine (`plant_proc::engine`) with the
//! controller and the actuator stages called in place of their processes
//! ([`InProcess`]) and virtual time, recording through the same
//! [`Recorder`]. The lockstep run is the same loop with peers over a
//! transport, so the two are equal bit for bit by construction.
//!
//! Data path: [`Simulation::step_into`] drives one engine step into any
//! record sink: the crash-safe [`Recorder`] for `cosim sim`
//! ([`run_in_process`]), or the in-memory row assembler behind
//! [`Simulation::next_row`] for the Monte Carlo and the tests.

use ctrl_proc::CtrlStage;
use hysteresis_proc::{ActStage, BoucWen};
use plant_proc::engine::{self, InProcess, Stop, Virtual};
use plant_proc::{World, WorldConfig, WorldError};
use shared_types::record::summary::{EndedBy, RunFacts};
use shared_types::record::{
    ActuatorRecord, ControlRecord, Divergence, LogMeta, Missing, RecordError, Recorder,
    RowAssembler, RunMode, Sink, StepRecord, Summary,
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

/// The ring of the in-process run.
type Ring = InProcess<CtrlStage, ActStage>;

/// The composed models and their state.
#[derive(Debug)]
pub struct Simulation {
    world: World,
    ring: Ring,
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
            ring: InProcess::new(
                CtrlStage::from_scenario(s),
                ActStage::from_scenario(s),
                s.order(),
            ),
            end: None,
        })
    }

    /// One engine step into `sink`: begin, controller, actuator, finish.
    /// Ok(false) when every step is done.
    #[inline]
    pub fn step_into<S: Sink>(&mut self, sink: &mut S) -> Result<bool, Stop<RecordError>> {
        engine::step(&mut self.world, &mut self.ring, &mut Virtual, sink)
    }

    /// The next row, in order (a late sample holds its row back until it
    /// arrives), then the end.
    pub fn next_row(&mut self) -> Next<'_> {
        if let Some(d) = &mut self.direct {
            if self.end.is_none() {
                let dt = self.world.dt();
                d.begin();
                match engine::step(&mut self.world, &mut self.ring, &mut Virtual, d) {
                    Ok(true) => {
                        let i = d.cur;
                        d.cur = 1 - i;
                        d.has_last = true;
                        let r = &mut d.rows[i];
                        r.t = r.k as f64 * dt;
                        return Next::Row(&d.rows[i]);
                    }
                    Ok(false) | Err(Stop::Failed(_)) => self.end = Some(None),
                    Err(Stop::Diverged(e)) => self.end = Some(Some(e)),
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
            let r = engine::step(
                &mut self.world,
                &mut self.ring,
                &mut Virtual,
                &mut self.rows,
            );
            match r {
                Ok(true) => {}
                Ok(false) | Err(Stop::Failed(_)) => {
                    self.rows.finish();
                    self.end = Some(None);
                }
                Err(Stop::Diverged(d)) => {
                    self.rows.finish();
                    self.end = Some(Some(d));
                }
            }
        }
    }

    /// The last row [`Simulation::next_row`] lent, if any.
    pub(crate) fn last_row(&self) -> Option<&StepRecord> {
        match &self.direct {
            Some(d) => d.last(),
            None => self.out.as_ref(),
        }
    }

    /// Steps this run makes (an in-process run always has an end).
    pub fn steps(&self) -> u64 {
        self.world.steps().planned()
    }

    /// The world.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The actuator model (its piece counts, its state).
    pub(crate) fn actuator(&self) -> &BoucWen {
        &self.ring.act().0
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

/// Run the whole scenario in-process into `out` (record, then `trace.csv`,
/// `timing.csv`, `summary.json`, mode "in-process").
pub fn run_in_process(s: &Valid, cfg: &WorldConfig, out: &Path) -> anyhow::Result<RunOutcome> {
    let mut sim = Simulation::with_config(s, cfg)?;
    let meta = LogMeta::of(s, sim.steps(), RunMode::InProcess, 1.0, 0);
    let start = Instant::now();
    let mut rec = Recorder::create(out, &meta)?;
    s.write_to_run(out).map_err(anyhow::Error::msg)?;
    // Render on the second CPU while the models run, a row once no sample
    // can still arrive for it.
    // If the files cannot be started now, the end tries again (and says why).
    let _ = rec.follow(sim.world().max_lag_steps() + 1);
    let divergence = loop {
        match sim.step_into(&mut rec) {
            Ok(true) => {}
            Ok(false) => break None,
            Err(Stop::Diverged(d)) => break Some(d),
            Err(Stop::Failed(e)) => {
                // A full disk was checked to leave room for the rendering
                // of what was committed: trace.csv keeps it.
                rec.finish()?;
                return Err(e.into());
            }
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
            actuation: sim.world().actuation(),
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
