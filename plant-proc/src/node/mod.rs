//! The `plant-proc` node: the world of the co-simulation as a process. It
//! owns time, the noise and the switching signal, steps the plant, and
//! records the run in its run folder (`record.bin` while it runs; then
//! `trace.csv`, `timing.csv`, `summary.json`, and in real time the
//! `.hgrm` histograms).
//!
//! Data path: [`main`] turns the flags into a [`PlantConfig`], creates the
//! [`Recorder`] (a run that cannot create its record stops here, before
//! any peer is waited for), opens the transport and runs `run`:
//! `ports` connects, the engine ([`crate::engine`]) loops with the
//! `lockstep` or the `realtime` peers, `ports` shuts down, and
//! [`outcome`] renders the record, writes the summary and says how it
//! ended. Tests drive `run` over the in-memory transport.

mod lockstep;
pub mod outcome;
pub(crate) mod ports;
pub(crate) mod realtime;

use crate::world::{Steps, World, WorldConfig};
use outcome::{LoopResult, Outcome};
use shared_types::latency::{Actuation, LatencySpec};
use shared_types::record::{LogMeta, Recorder, RunMode};
use shared_types::runtime::args::{CommonArgs, Mode, PlantArgs, TransportKind};
use shared_types::runtime::handshake::hello_for;
use shared_types::runtime::process::{Context, Finish};
use shared_types::runtime::transport::{iox::Iox, uds::Uds, Transport, TransportOptions};
use shared_types::runtime::wait::{WaitStrategy, Waiter};
use shared_types::runtime::NodeError;
use shared_types::services::Role;
use shared_types::wire::Hello;
use shared_types::Valid;
use std::path::PathBuf;
use std::time::Duration;

/// Everything a plant run needs, from the flags (or a test).
#[derive(Debug, Clone)]
pub struct PlantConfig {
    /// The scenario.
    pub scenario: Valid,
    /// Lockstep or real time.
    pub mode: Mode,
    /// The run folder.
    pub out: PathBuf,
    /// Actuation and latency model.
    pub world: WorldConfig,
    /// How the plant waits for its samples.
    pub wait: WaitStrategy,
    /// Timeout per sample and for the start-up.
    pub timeout: Duration,
    /// Real time: silence after which the silent peer is named [s].
    pub grace: f64,
    /// Real time: spin before each tick [ns].
    pub spin_ns: u64,
    /// Real time: wall period of one step [ns].
    pub period_ns: u64,
    /// Real time: simulated time per wall time.
    pub rate_scale: f64,
    /// Our Hello (scenario, protocol, hygiene).
    pub hello: Hello,
    /// The hygiene in force here.
    pub hygiene: shared_types::record::summary::Hygiene,
    /// The domain (for the summary).
    pub domain: String,
    /// Keep `record.bin` after rendering.
    pub keep_log: bool,
    /// Real time, `--duration inf`: go until stopped.
    pub until_stopped: bool,
}

impl PlantConfig {
    /// The config of the flags.
    pub fn from_args(c: &CommonArgs, p: &PlantArgs, ctx: &Context) -> Result<Self, NodeError> {
        let timeout = c.check()?;
        let mut scenario = c.scenario.clone();
        scenario.replaying(p.latency.as_deref());
        let s = scenario.load()?;
        let bad = |flag: &'static str, message: String| NodeError::Flag { flag, message };
        let actuation = match &p.actuation {
            Some(a) => Some(a.parse::<Actuation>().map_err(|e| bad("--actuation", e))?),
            None => None,
        };
        let latency = match &p.latency {
            Some(l) => l.parse::<LatencySpec>().map_err(NodeError::Input)?,
            None => LatencySpec::default(),
        };
        if c.mode == Mode::Realtime && !latency.is_none() {
            return Err(bad(
                "--latency",
                "real time measures its latency; a latency model is for lockstep (and cosim sim)"
                    .into(),
            ));
        }
        if !(p.grace.is_finite() && p.grace > 0.0 && p.grace <= 86_400.0) {
            return Err(bad(
                "--grace",
                format!("{} must be a number of seconds in (0, 86400]", p.grace),
            ));
        }
        if p.spin_us > 1_000_000 {
            return Err(bad(
                "--spin-us",
                format!("{} must be at most 1000000", p.spin_us),
            ));
        }
        let period_ns = c.period_ns(s.sim.dt);
        if c.mode == Mode::Realtime && period_ns as u128 >= timeout.as_nanos() {
            return Err(bad(
                "--rate-scale",
                format!(
                    "a wall period of {:.3} s is not shorter than --timeout {:?}",
                    period_ns as f64 * 1e-9,
                    timeout
                ),
            ));
        }
        let out = p.out.clone().unwrap_or_else(|| {
            PathBuf::from(format!("runs/{}-seed{}-{}", s.name, s.sim.seed, c.mode))
        });
        let mut hello = hello_for(Role::Plant, &s);
        if let Some(v) = c.protocol {
            hello.protocol = v;
        }
        ctx.stamp_hello(&mut hello);
        Ok(PlantConfig {
            mode: c.mode,
            out,
            world: WorldConfig { actuation, latency },
            wait: ctx.wait,
            timeout,
            grace: p.grace,
            spin_ns: p.spin_us * 1000,
            period_ns,
            rate_scale: c.rate_scale,
            hello,
            hygiene: ctx.hygiene.report.clone(),
            domain: c.domain.clone(),
            keep_log: p.keep_log,
            until_stopped: c.scenario.until_stopped(),
            scenario: s,
        })
    }

    /// The record's header facts.
    pub(crate) fn log_meta(&self, steps: Steps) -> LogMeta {
        let mode = match self.mode {
            Mode::Lockstep => RunMode::Lockstep,
            Mode::Realtime => RunMode::Realtime,
        };
        LogMeta::of(
            &self.scenario,
            steps.planned(),
            mode,
            self.rate_scale,
            self.period_ns,
        )
    }
}

/// The process: flags → config → record → transport → run → summary.
pub fn main(c: &CommonArgs, p: &PlantArgs, ctx: &Context) -> Result<Finish, NodeError> {
    let cfg = PlantConfig::from_args(c, p, ctx)?;
    let opts = c.transport_options(Role::Plant, cfg.wait)?;
    let outcome = match c.transport {
        TransportKind::Iceoryx2 => run_opened(Iox::open(&opts), &cfg),
        TransportKind::Uds => run_opened(Uds::open(&opts), &cfg),
        TransportKind::Zenoh => run_opened(
            shared_types::runtime::transport::zenoh::Zenoh::open(&opts),
            &cfg,
        ),
    }?;
    Ok(outcome.report(&cfg))
}

fn run_opened<Tr: Transport>(
    tr: Result<Tr, NodeError>,
    cfg: &PlantConfig,
) -> Result<Outcome, NodeError> {
    // The record first: a run folder that cannot hold it fails at once.
    let mut world =
        World::new(&cfg.scenario, &cfg.world).map_err(|e| NodeError::Input(e.to_string()))?;
    if cfg.until_stopped {
        world.until_stopped();
    }
    let gone = shared_types::record::folder::claim(&cfg.out, cfg.world.latency.replayed())?;
    if let Some(note) = shared_types::record::folder::replaced_note(&cfg.out, &gone) {
        eprintln!("plant-proc: {note}");
    }
    let mut rec = Recorder::create(&cfg.out, &cfg.log_meta(world.steps()))?;
    rec.keep_log(cfg.keep_log);
    cfg.scenario
        .write_to_run(&cfg.out)
        .map_err(NodeError::Input)?;
    match tr {
        Ok(tr) => Ok(run(tr, cfg, world, rec)),
        Err(e) => Ok(Outcome::finish(
            LoopResult::failed(e, "-"),
            rec,
            &world,
            cfg,
        )),
    }
}

/// Run the plant over `tr` with a ready world and record: connect to the
/// two peers, run the mode's loop (which shuts the ring down), and render
/// the outcome.
pub(crate) fn run<Tr: Transport>(
    mut tr: Tr,
    cfg: &PlantConfig,
    mut world: World,
    mut rec: Recorder,
) -> Outcome {
    let transport = tr.name();
    let mut ports = match ports::connect(&mut tr, &cfg.hello, cfg.timeout) {
        Ok(p) => p,
        Err(e) => return Outcome::finish(LoopResult::failed(e, transport), rec, &world, cfg),
    };
    let waiter = Waiter::new(cfg.wait, cfg.timeout);
    let r = match cfg.mode {
        Mode::Lockstep => lockstep::run(&mut ports, &waiter, &mut world, &mut rec),
        Mode::Realtime => realtime::run(&mut ports, &waiter, cfg, &mut world, &mut rec),
    };
    Outcome::finish(LoopResult { transport, ..r }, rec, &world, cfg)
}

/// `run_opened` for tests: the in-memory transport. A hook of the
/// protocol tests (`cosim-tests`), not an API: hidden from the docs.
#[doc(hidden)]
pub fn run_with<Tr: Transport>(tr: Tr, cfg: &PlantConfig) -> Result<Outcome, NodeError> {
    run_opened(Ok(tr), cfg)
}

/// Options for the in-memory transport of a test (a hook, as
/// [`run_with`]).
#[doc(hidden)]
pub fn mem_options(cfg: &PlantConfig) -> TransportOptions {
    TransportOptions {
        role: Role::Plant,
        domain: cfg.domain.clone(),
        timeout: cfg.timeout,
        mode: cfg.mode,
        blocking: cfg.wait.block,
        zenoh: Default::default(),
    }
}
