//! `summary.json`: what a run was and how it went, as typed structs that
//! are written and read through the same types (the plant and `cosim sim`
//! write it; `cosim plot`, `cosim launch`, `cosim bench`, the replay and the
//! tests read it).
//!
//! Every run has the common fields; a run of the three processes adds
//! [`ProcessInfo`] (and [`LockstepStats`] or [`RealtimeStats`]); all are
//! flattened into one JSON object, so the keys stay top-level.

use super::divergence::{Divergence, Signal};
use super::hist::HistStats;
use super::trace::StepRecord;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// How the run was driven.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RunMode {
    /// `cosim sim`: the three models in one loop, no IPC.
    InProcess,
    /// Three processes, each step waits for the whole ring.
    Lockstep,
    /// Three processes, the plant ticks every dt of wall time.
    Realtime,
}

impl RunMode {
    /// `in-process`, `lockstep`, `realtime`.
    pub(crate) fn name(self) -> &'static str {
        match self {
            RunMode::InProcess => "in-process",
            RunMode::Lockstep => "lockstep",
            RunMode::Realtime => "realtime",
        }
    }
}

impl std::fmt::Display for RunMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// How the run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EndedBy {
    /// All K steps done.
    Completed,
    /// A signal left its bound.
    Diverged,
    /// SIGINT/SIGTERM (here or in a peer).
    Interrupted,
    /// A failure (a peer, the record, the input).
    Error,
    /// The plant died; the record was recovered afterwards.
    Killed,
}

/// `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// [`crate::Scenario::fingerprint`] of the effective scenario, hex.
    pub scenario_fingerprint: String,
    /// Seed of the run.
    pub seed: u64,
    /// How it was driven.
    pub mode: RunMode,
    /// Rows in trace.csv.
    pub steps: u64,
    /// Whether the run stopped on a non-finite or runaway signal.
    pub diverged: bool,
    /// t at which it did [s].
    pub diverged_at: Option<f64>,
    /// Which signal.
    pub diverged_signal: Option<Signal>,
    /// RMS of z1 over the second half of the planned run.
    pub z1_rms: Option<f64>,
    /// max |z1| over the second half of the planned run.
    pub z1_max_abs: Option<f64>,
    /// max |u| over the recorded actuator samples.
    pub max_abs_u: f64,
    /// max |v| over the recorded controller samples.
    pub max_abs_v: f64,
    /// Wall-clock time of the step loop [s].
    pub wall_s: f64,
    /// Samples whose Bouc–Wen increment hit the RK4 piece cap.
    pub actuator_cap_hits: u64,
    /// How it ended.
    pub ended_by: EndedBy,
    /// The failure, one line, if it ended by one.
    pub error: Option<String>,
    /// When the actuator's samples acted.
    pub timing: TimingSummary,
    /// The three processes' wiring (absent for `cosim sim`).
    #[serde(flatten, default, skip_serializing_if = "Option::is_none")]
    pub process: Option<ProcessInfo>,
    /// Lockstep latencies.
    #[serde(flatten, default, skip_serializing_if = "Option::is_none")]
    pub lockstep: Option<LockstepStats>,
    /// Real-time statistics.
    #[serde(flatten, default, skip_serializing_if = "Option::is_none")]
    pub realtime: Option<RealtimeStats>,
}

/// Actuation timing of the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TimingSummary {
    /// When u acted (`ideal` or `arrival` in JSON).
    pub actuation: crate::latency::Actuation,
    /// The latency model (`none`, `const:300us`, `replay:DIR`, ...; `measured` in real time).
    pub latency: String,
    /// Steps k whose u_k had not arrived by t_{k+1}.
    pub deadline_misses: u64,
    /// deadline_misses / steps.
    pub miss_rate: f64,
    /// The first missed step indices (the count is exact).
    pub missed_steps: Vec<u64>,
    /// Whether `missed_steps` was cut short.
    pub missed_steps_truncated: bool,
    /// Actuator samples that arrived after t_{k+1} of their own step.
    pub late_samples: u64,
    /// Actuator samples of recorded steps that never arrived.
    pub never_arrived: u64,
    /// Samples the controller never stepped on (real time: overwritten).
    pub ctrl_skipped: u64,
    /// Samples the actuator never stepped on.
    pub act_skipped: u64,
    /// Samples whose fate the plant could not tell (a replay of them is not exact).
    pub unknown_fate: u64,
}

/// How the three processes were wired.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProcessInfo {
    /// `iceoryx2`, `uds` or `memory`.
    pub transport: String,
    /// The plant's wait strategy.
    pub wait: String,
    /// The domain.
    pub domain: String,
}

/// Lockstep latencies.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LockstepStats {
    /// x_k published → u_k received [ns].
    pub round_trip_ns: HistStats,
    /// The hops of the round trip [ns].
    pub segments_ns: Segments,
}

/// The five segments of a lockstep round trip [ns].
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Segments {
    /// Plant publish → controller receive.
    pub plant_to_ctrl: HistStats,
    /// Controller receive → send (its compute and its own overhead).
    pub ctrl_compute: HistStats,
    /// Controller send → actuator receive.
    pub ctrl_to_act: HistStats,
    /// Actuator receive → send.
    pub act_compute: HistStats,
    /// Actuator send → plant receive.
    pub act_to_plant: HistStats,
}

/// Real-time statistics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RealtimeStats {
    /// The histograms [ns].
    pub latency: Latencies,
    /// Wall period of one step [ns].
    pub period_ns: u64,
    /// 1e9 / period [Hz].
    pub rate_hz: f64,
    /// Simulated time per wall time.
    pub rate_scale: f64,
    /// The plant's spin before each tick [µs].
    pub spin_us: u64,
    /// Simulated seconds per wall second over the run.
    pub real_time_factor: f64,
    /// Window after a mode switch of the `after_switch` split [s].
    pub after_switch_window_s: f64,
    /// The plant loop's allocations after warm-up.
    pub alloc: Option<AllocReport>,
    /// The real-time hygiene in force in each process.
    pub rt: HygieneReport,
}

/// The real-time histograms, by name (also the `.hgrm` file names).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Latencies {
    /// x_k published → u_k received (late samples included).
    pub loop_latency_ns: HistStats,
    /// Scheduled tick k → u_k received (coordinated-omission corrected).
    pub loop_latency_co_ns: HistStats,
    /// Loop latency within the window after a mode switch.
    pub loop_latency_after_switch_ns: HistStats,
    /// Loop latency outside it.
    pub loop_latency_steady_ns: HistStats,
    /// Plant publish → controller receive.
    pub plant_to_ctrl_ns: HistStats,
    /// The controller model step.
    pub ctrl_compute_ns: HistStats,
    /// Controller send → actuator receive.
    pub ctrl_to_act_ns: HistStats,
    /// The Bouc–Wen step.
    pub act_compute_ns: HistStats,
    /// Actuator send → plant receive.
    pub act_to_plant_ns: HistStats,
    /// Controller receive → send.
    pub ctrl_residence_ns: HistStats,
    /// Actuator receive → send.
    pub act_residence_ns: HistStats,
    /// The plant's own step (record + integrate).
    pub plant_compute_ns: HistStats,
    /// Actual − scheduled wake of the plant's tick.
    pub tick_lateness_ns: HistStats,
    /// Wall time between consecutive ticks.
    pub tick_period_ns: HistStats,
    /// Wall time between the arrivals of u_{k−1} and u_k, for steps k
    /// within the window after a mode switch (the jitter of the input).
    #[serde(default)]
    pub u_period_after_switch_ns: HistStats,
    /// The same for the other steps.
    #[serde(default)]
    pub u_period_steady_ns: HistStats,
}

/// Allocations of a loop after its warm-up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct AllocReport {
    /// Ours (must be 0).
    pub ours: u64,
    /// iceoryx2's own (0.10 allocates per loan).
    pub ipc: u64,
    /// Ticks of warm-up before counting.
    pub after_tick: u64,
    /// Ticks counted.
    pub ticks: u64,
}

/// The real-time hygiene of the three processes.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct HygieneReport {
    /// plant-proc.
    pub plant: Hygiene,
    /// ctrl-proc.
    pub ctrl: Hygiene,
    /// hysteresis-proc.
    pub act: Hygiene,
}

/// A process's scheduling policy, named in `summary.json` as the kernel
/// names it (`SCHED_FIFO`, `SCHED_RR`, `SCHED_OTHER`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum SchedPolicy {
    /// Real-time, first in first out at a priority (1..=99).
    #[serde(rename = "SCHED_FIFO")]
    Fifo,
    /// Real-time, round robin at a priority.
    #[serde(rename = "SCHED_RR")]
    RoundRobin,
    /// The time-sharing default (and every other non-real-time policy).
    #[default]
    #[serde(rename = "SCHED_OTHER")]
    Other,
}

impl SchedPolicy {
    /// `SCHED_FIFO`, `SCHED_RR` or `SCHED_OTHER`.
    pub(crate) fn name(self) -> &'static str {
        match self {
            SchedPolicy::Fifo => "SCHED_FIFO",
            SchedPolicy::RoundRobin => "SCHED_RR",
            SchedPolicy::Other => "SCHED_OTHER",
        }
    }

    /// The Hello's `fifo` field: 1 for SCHED_FIFO, 0 otherwise.
    pub fn hello_flag(self) -> u32 {
        u32::from(self == SchedPolicy::Fifo)
    }

    /// The policy a Hello's `fifo` field announces.
    pub fn from_hello_flag(fifo: u32) -> SchedPolicy {
        if fifo == 1 {
            SchedPolicy::Fifo
        } else {
            SchedPolicy::Other
        }
    }
}

impl std::fmt::Display for SchedPolicy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Compared with its name (`policy == "SCHED_FIFO"`), as when it was text.
impl PartialEq<&str> for SchedPolicy {
    fn eq(&self, other: &&str) -> bool {
        self.name() == *other
    }
}

/// What one process had in force.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Hygiene {
    /// The scheduling policy.
    pub policy: SchedPolicy,
    /// FIFO priority (0 for SCHED_OTHER).
    pub priority: i32,
    /// CPUs it may run on.
    pub cpus: Vec<usize>,
    /// Pages locked (mlockall).
    pub mlockall: bool,
    /// A PM QoS request (/dev/cpu_dma_latency = 0) held for the run.
    pub pm_qos: bool,
    /// Timer slack [ns] (the kernel default is 50,000).
    pub timer_slack_ns: u64,
}

/// What names a run in its summary: the scenario, its fingerprint and the
/// seed, from the scenario itself (`RunId::of`) or, after a crash, from
/// the record's header ([`crate::record::log::LogMeta::id`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunId {
    /// The scenario's name.
    pub scenario: String,
    /// [`crate::Scenario::fingerprint`].
    pub fingerprint: u64,
    /// The run's seed.
    pub seed: u64,
}

impl RunId {
    /// The id of a run of `s`.
    pub(crate) fn of(s: &crate::Scenario) -> Self {
        RunId {
            scenario: s.name.clone(),
            fingerprint: s.fingerprint(),
            seed: s.sim.seed,
        }
    }
}

/// The facts of a run that the record does not hold.
#[derive(Debug, Clone)]
pub struct RunFacts<'a> {
    /// How it was driven.
    pub mode: RunMode,
    /// Wall time of the loop [s].
    pub wall_s: f64,
    /// Bouc–Wen piece-cap hits.
    pub cap_hits: u64,
    /// How it ended.
    pub ended_by: EndedBy,
    /// The failure, if any.
    pub error: Option<String>,
    /// When u acted.
    pub actuation: crate::latency::Actuation,
    /// The latency model's spec (`measured` in real time).
    pub latency: &'a str,
}

impl Summary {
    /// The summary of the record of run `id`, from the statistics of its
    /// rows and its timing (the record's own `Rendered::summary` gives
    /// both): the one builder of every summary (`cosim sim`, the plant
    /// process, `cosim recover`).
    pub(crate) fn assemble(
        id: &RunId,
        stats: &TraceStats,
        timing: TimingSummary,
        divergence: Option<&Divergence>,
        f: RunFacts<'_>,
    ) -> Summary {
        let mut sum = Summary {
            scenario: id.scenario.clone(),
            scenario_fingerprint: format!("{:016x}", id.fingerprint),
            seed: id.seed,
            mode: f.mode,
            steps: 0,
            diverged: false,
            diverged_at: None,
            diverged_signal: None,
            z1_rms: None,
            z1_max_abs: None,
            max_abs_u: 0.0,
            max_abs_v: 0.0,
            wall_s: f.wall_s,
            actuator_cap_hits: f.cap_hits,
            ended_by: f.ended_by,
            error: f.error,
            timing,
            process: None,
            lockstep: None,
            realtime: None,
        };
        stats.fill(&mut sum, divergence);
        sum
    }

    /// Write `dir/summary.json`.
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
        let text = serde_json::to_string_pretty(self).map_err(std::io::Error::other)?;
        std::fs::write(dir.join("summary.json"), text + "\n")
    }

    /// Read `dir/summary.json` (one-line errors).
    pub fn read(dir: &Path) -> Result<Summary, String> {
        let p = dir.join("summary.json");
        let shown = crate::text::path(&p);
        let text = std::fs::read_to_string(&p).map_err(|e| format!("cannot read {shown}: {e}"))?;
        serde_json::from_str(&text).map_err(|e| {
            format!(
                "{shown} is not a summary: {}",
                crate::text::one_line(&e.to_string())
            )
        })
    }

    /// A few human lines.
    pub fn human(&self) -> String {
        let opt = |v: Option<f64>| v.map_or("n/a".to_string(), |v| format!("{v:.4}"));
        let mut s = format!(
            "scenario {} seed {} ({}): {} steps in {:.3} s wall\n",
            self.scenario, self.seed, self.mode, self.steps, self.wall_s
        );
        if let (Some(t), Some(sig)) = (self.diverged_at, &self.diverged_signal) {
            s += &format!("DIVERGED at t = {t} s ({sig})\n");
        }
        s += &format!(
            "z1 rms (2nd half) {}   max|z1| (2nd half) {}   max|u| {:.4}   max|v| {:.4}",
            opt(self.z1_rms),
            opt(self.z1_max_abs),
            self.max_abs_u,
            self.max_abs_v
        );
        s
    }
}

/// Running statistics over the rows of a trace, for `summary.json`.
#[derive(Debug, Clone)]
pub struct TraceStats {
    half_t: f64,
    z1_sq: f64,
    z1_count: u64,
    z1_max_abs: f64,
    max_abs_u: f64,
    max_abs_v: f64,
    steps: u64,
    last: Option<StepRecord>,
}

impl TraceStats {
    /// `duration` is the planned run length: z1 statistics cover t ≥ duration/2.
    pub fn new(duration: f64) -> Self {
        TraceStats {
            half_t: duration / 2.0,
            z1_sq: 0.0,
            z1_count: 0,
            z1_max_abs: 0.0,
            max_abs_u: 0.0,
            max_abs_v: 0.0,
            steps: 0,
            last: None,
        }
    }

    /// Account for one row.
    #[inline]
    pub fn add(&mut self, r: &StepRecord) {
        self.steps += 1;
        if let Some(c) = &r.ctrl {
            if r.t >= self.half_t && c.z[0].is_finite() {
                let z1 = c.z[0];
                self.z1_sq += z1 * z1;
                self.z1_count += 1;
                self.z1_max_abs = self.z1_max_abs.max(z1.abs());
            }
            if c.v.is_finite() {
                self.max_abs_v = self.max_abs_v.max(c.v.abs());
            }
        }
        // Only finite values (a run stops before recording others; a
        // damaged record may hold them): JSON has no ∞, and summary.json
        // must read back.
        if let Some(a) = r.act.filter(|a| a.u.is_finite()) {
            self.max_abs_u = self.max_abs_u.max(a.u.abs());
        }
        self.last = Some(*r);
    }

    /// Rows accounted for.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The last row.
    pub fn last(&self) -> Option<&StepRecord> {
        self.last.as_ref()
    }

    /// RMS of z1 over the second half (None if the run never got there).
    pub fn z1_rms(&self) -> Option<f64> {
        (self.z1_count > 0).then(|| (self.z1_sq / self.z1_count as f64).sqrt())
    }

    /// max |z1| over the second half.
    pub fn z1_max_abs(&self) -> Option<f64> {
        (self.z1_count > 0).then_some(self.z1_max_abs)
    }

    /// max |u|.
    pub fn max_abs_u(&self) -> f64 {
        self.max_abs_u
    }

    /// max |v|.
    pub fn max_abs_v(&self) -> f64 {
        self.max_abs_v
    }

    /// Fill the statistics fields of a summary.
    pub(crate) fn fill(&self, s: &mut Summary, divergence: Option<&Divergence>) {
        s.steps = self.steps;
        s.diverged = divergence.is_some();
        s.diverged_at = divergence.map(|d| d.t);
        s.diverged_signal = divergence.map(|d| d.signal);
        s.z1_rms = self.z1_rms();
        s.z1_max_abs = self.z1_max_abs();
        s.max_abs_u = self.max_abs_u;
        s.max_abs_v = self.max_abs_v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::trace::{ActuatorRecord, ControlRecord};
    use crate::scenario::MAX_ORDER;

    /// The policy is written as the kernel names it, as when it was text,
    /// so summary.json keeps its bytes; and it reads back.
    #[test]
    fn policies_keep_their_names_in_summary_json() {
        for (p, name) in [
            (SchedPolicy::Fifo, "SCHED_FIFO"),
            (SchedPolicy::RoundRobin, "SCHED_RR"),
            (SchedPolicy::Other, "SCHED_OTHER"),
        ] {
            let h = Hygiene {
                policy: p,
                priority: 80,
                cpus: vec![0],
                mlockall: true,
                pm_qos: true,
                timer_slack_ns: 1,
            };
            let text = serde_json::to_string(&h).expect("serialises");
            assert!(
                text.starts_with(&format!("{{\"policy\":\"{name}\",")),
                "{text}"
            );
            let back: Hygiene = serde_json::from_str(&text).expect("reads back");
            assert_eq!(back, h);
            assert_eq!((p.to_string(), p == name), (name.to_string(), true));
            assert_eq!(
                SchedPolicy::from_hello_flag(p.hello_flag()) == SchedPolicy::Fifo,
                p == SchedPolicy::Fifo
            );
        }
    }

    /// A damaged record can hold u = ∞; the summary `cosim recover` wrote
    /// from it had `max_abs_u: null` and did not read back (found by the
    /// fuzzing). Non-finite values are left out of the maxima.
    #[test]
    fn non_finite_samples_leave_the_summary_readable() {
        let mut st = TraceStats::new(0.0);
        let mut z = [0.0; MAX_ORDER];
        z[0] = 1e200;
        st.add(&StepRecord {
            k: 0,
            t: 0.0,
            sigma: 1,
            x: [0.0; MAX_ORDER],
            dw: 0.0,
            ctrl: Some(ControlRecord {
                yd: 0.0,
                z,
                theta: [0.0; MAX_ORDER],
                iota: 0.0,
                vbar: 0.0,
                v: f64::NEG_INFINITY,
            }),
            act: Some(ActuatorRecord {
                u: f64::INFINITY,
                varsigma: f64::NAN,
            }),
        });
        let json = serde_json::json!({
            "scenario": "s", "scenario_fingerprint": "0", "seed": 1, "mode": "in-process",
            "steps": 0, "diverged": false, "diverged_at": null, "diverged_signal": null,
            "z1_rms": null, "z1_max_abs": null, "max_abs_u": 0.0, "max_abs_v": 0.0,
            "wall_s": 0.0, "actuator_cap_hits": 0, "ended_by": "killed", "error": null,
            "timing": {"actuation": "ideal", "latency": "none", "deadline_misses": 0,
                "miss_rate": 0.0, "missed_steps": [], "missed_steps_truncated": false,
                "late_samples": 0, "never_arrived": 0, "ctrl_skipped": 0, "act_skipped": 0,
                "unknown_fate": 0}
        });
        let mut s: Summary = serde_json::from_value(json).expect("summary");
        st.fill(&mut s, None);
        assert_eq!((s.max_abs_u, s.max_abs_v), (0.0, 0.0));
        let text = serde_json::to_string(&s).expect("serialises");
        let back: Summary = serde_json::from_str(&text).expect("reads back");
        assert_eq!(back.steps, 1);
    }
}
