//! How a plant run ended, and what it leaves: the record rendered into
//! `trace.csv` and `timing.csv`, `summary.json` written through the typed
//! [`Summary`], and the lines the user reads (one for a failure, naming the
//! process at fault and the steps kept).

use super::PlantConfig;
use crate::world::World;
use shared_types::record::log::Rendered;
use shared_types::record::summary::{EndedBy, LockstepStats, ProcessInfo, RealtimeStats, RunFacts};
use shared_types::record::{Recorder, RunMode, Summary};
use shared_types::runtime::process::Finish;
use shared_types::runtime::Mode;
use shared_types::runtime::NodeError;
use shared_types::services::Role;

/// How the plant's loop ended: the engine's end, failed by a peer, a
/// signal or the record.
pub(crate) type End = crate::engine::End<NodeError>;

impl LoopResult {
    /// A loop that could not start.
    pub(crate) fn failed(e: NodeError, transport: &'static str) -> Self {
        LoopResult {
            end: End::Failed(e),
            transport,
            ..LoopResult::default()
        }
    }
}

impl End {
    /// The summary's `ended_by`.
    pub(crate) fn ended_by(&self) -> EndedBy {
        match self {
            End::Completed => EndedBy::Completed,
            End::Diverged(_) => EndedBy::Diverged,
            End::Failed(e) if e.is_interrupt() => EndedBy::Interrupted,
            End::Failed(_) => EndedBy::Error,
        }
    }
}

/// What a loop hands over when it is done.
#[derive(Debug, Default)]
pub(crate) struct LoopResult {
    /// How it ended.
    pub end: End,
    /// Wall time of the loop [s].
    pub wall_s: f64,
    /// Transport name.
    pub transport: &'static str,
    /// Bouc–Wen piece-cap hits reported by the actuator.
    pub cap_hits: u64,
    /// Lockstep latencies.
    pub lockstep: Option<LockstepStats>,
    /// Real-time statistics.
    pub realtime: Option<RealtimeStats>,
}

/// The finished run.
#[derive(Debug)]
pub struct Outcome {
    /// How the loop ended.
    pub end: End,
    /// The summary written (None if the record could not be rendered).
    pub summary: Option<Summary>,
    /// Why rendering failed, if it did (the binary log is kept).
    pub render_error: Option<String>,
}

impl Outcome {
    /// Render the record and write the summary.
    pub(crate) fn finish(
        mut r: LoopResult,
        rec: Recorder,
        world: &World,
        cfg: &PlantConfig,
    ) -> Outcome {
        let mut end = std::mem::take(&mut r.end);
        if let (End::Completed, Some(e)) = (&end, rec.error()) {
            end = End::Failed(NodeError::Record(e.clone()));
        }
        let dir = rec.dir().to_path_buf();
        match rec.finish() {
            Ok(rendered) => {
                let s = summary(&end, &rendered, world, cfg, &r);
                let write = s.write(&dir).map_err(|e| {
                    format!("cannot write {}: {e}", dir.join("summary.json").display())
                });
                Outcome {
                    end,
                    summary: Some(s),
                    render_error: write.err(),
                }
            }
            Err(e) => Outcome {
                end,
                summary: None,
                render_error: Some(e.to_string()),
            },
        }
    }

    /// Print what the user reads and turn the end into the exit status.
    pub(crate) fn report(&self, cfg: &PlantConfig) -> Finish {
        let out = cfg.out.display();
        if let Some(s) = &self.summary {
            println!("{}", s.human());
            if let Some(rt) = &s.realtime {
                println!("{}", super::realtime::stats::table(rt, s));
            }
            println!("wrote {out}/trace.csv, timing.csv and summary.json");
        }
        if let Some(e) = &self.render_error {
            eprintln!("plant-proc: {e}");
        }
        let steps = self.summary.as_ref().map_or(0, |s| s.steps);
        match &self.end {
            End::Completed if self.render_error.is_none() => Finish::Completed,
            End::Completed => Finish::Failed,
            End::Diverged(d) => {
                eprintln!("plant-proc: {d}");
                Finish::Diverged
            }
            End::Failed(e) => {
                if steps > 0 {
                    eprintln!("plant-proc: {e}; trace.csv keeps the {steps} completed steps");
                } else {
                    eprintln!("plant-proc: {e}");
                }
                if e.is_interrupt() {
                    Finish::Interrupted
                } else {
                    Finish::Failed
                }
            }
        }
    }
}

fn summary(
    end: &End,
    rendered: &Rendered,
    world: &World,
    cfg: &PlantConfig,
    r: &LoopResult,
) -> Summary {
    let realtime = cfg.mode == Mode::Realtime;
    let mut sum = rendered.summary(
        &cfg.scenario,
        match end {
            End::Diverged(d) => Some(d),
            _ => None,
        },
        RunFacts {
            mode: if realtime {
                RunMode::Realtime
            } else {
                RunMode::Lockstep
            },
            wall_s: r.wall_s,
            cap_hits: r.cap_hits,
            ended_by: end.ended_by(),
            error: match end {
                End::Failed(e) => Some(e.to_string()),
                _ => None,
            },
            actuation: world.actuation(),
            latency: if realtime {
                "measured"
            } else {
                world.latency_text()
            },
        },
    );
    sum.process = Some(ProcessInfo {
        transport: r.transport.to_string(),
        wait: cfg.wait.to_string(),
        domain: cfg.domain.clone(),
    });
    sum.lockstep = r.lockstep.clone();
    sum.realtime = r.realtime.clone();
    sum
}

/// The role at fault in a failed run, if any.
pub(crate) fn fault(end: &End) -> Option<Role> {
    match end {
        End::Failed(e) => Some(e.fault(Role::Plant)),
        _ => None,
    }
}
