//! One measured configuration of the benchmark ([`Entry`]), from a run's
//! `summary.json` or from a floor, and the one-line hygiene of a process.
//!
//! The jitter columns read the period between successive u arrivals from
//! `summary.json` where the plant records it (`latency.u_period_after_switch_ns`
//! and `latency.u_period_steady_ns`, each with `p50`, `p99` and `stdev`
//! [ns]); a summary without them leaves the columns empty. Data path:
//! `DIR/summary.json` → [`Summary`] (+ [`Jitter`]) → [`Entry`].

use serde::{Deserialize, Serialize};
use serde_with::skip_serializing_none;
use shared_types::record::hist::HistStats;
use shared_types::record::summary::{Hygiene, HygieneReport, SchedPolicy, Summary};
use std::path::Path;

/// p50, p99, p99.9 and max of a distribution [ns].
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Q4 {
    /// Median.
    pub p50: u64,
    /// 99th percentile.
    pub p99: u64,
    /// 99.9th percentile.
    pub p999: u64,
    /// Largest.
    pub max: u64,
}

impl Q4 {
    /// The figures of `h`, if it holds any value (a run in which no sample
    /// arrived has none to show, not zeros).
    pub(crate) fn of(h: &HistStats) -> Option<Q4> {
        (h.count > 0).then(|| h.into())
    }
}

impl From<&HistStats> for Q4 {
    fn from(h: &HistStats) -> Self {
        Q4 {
            p50: h.p50,
            p99: h.p99,
            p999: h.p999,
            max: h.max,
        }
    }
}

/// The spread of the period between successive u arrivals [ns].
#[skip_serializing_none]
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct PeriodStats {
    /// Median.
    pub p50: u64,
    /// 99th percentile.
    pub p99: u64,
    /// Standard deviation (absent where the summary has none; summary.json
    /// calls it `stddev`, as its every histogram).
    #[serde(alias = "stddev")]
    pub stdev: Option<f64>,
}

/// The jitter of the u arrivals: within the window after a mode switch
/// (`after_switch_window_s` of the summary) and outside it.
#[skip_serializing_none]
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Jitter {
    /// Steps within the window after a switch.
    pub after_switch: Option<PeriodStats>,
    /// The other steps.
    pub steady: Option<PeriodStats>,
}

impl Jitter {
    /// The u-arrival periods of the run in `dir`, if its summary has them.
    pub(crate) fn of_run(dir: &Path) -> Option<Jitter> {
        /// The keys of summary.json the jitter is read from.
        #[derive(Deserialize)]
        struct Keys {
            #[serde(default)]
            latency: Option<Hists>,
        }
        #[derive(Deserialize)]
        struct Hists {
            #[serde(default)]
            u_period_after_switch_ns: Option<PeriodStats>,
            #[serde(default)]
            u_period_steady_ns: Option<PeriodStats>,
        }
        let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
        let h = serde_json::from_str::<Keys>(&text).ok()?.latency?;
        let j = Jitter {
            after_switch: h.u_period_after_switch_ns,
            steady: h.u_period_steady_ns,
        };
        (j.after_switch.is_some() || j.steady.is_some()).then_some(j)
    }
}

/// One configuration of the benchmark, in one round.
#[skip_serializing_none]
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    /// The round (1-based) it was measured in.
    #[serde(default)]
    pub round: usize,
    /// x_k published → u_k received [ns].
    pub loop_latency_ns: Option<Q4>,
    /// The controller's receive → send, its compute per sample [ns].
    pub ctrl_compute_ns: Option<Q4>,
    /// From the scheduled tick [ns].
    pub loop_latency_co_ns: Option<Q4>,
    /// The period between successive u arrivals.
    pub u_period_ns: Option<Jitter>,
    /// Actual − scheduled tick (the floors: the wake-up latency) [ns].
    pub tick_lateness_ns: Option<Q4>,
    /// Lockstep round trip [ns].
    pub round_trip_ns: Option<Q4>,
    /// Deadline misses / steps (missed slots / slots for the floors).
    #[serialize_always]
    pub miss_rate: Option<f64>,
    /// Deadline misses (missed slots).
    pub deadline_misses: Option<u64>,
    /// Steps run (slots).
    pub steps: Option<u64>,
    /// Steps per second of the run's own loop.
    #[serialize_always]
    pub steps_per_s: Option<f64>,
    /// Simulated per wall time.
    pub real_time_factor: Option<f64>,
    /// How the run ended.
    pub ended_by: Option<String>,
    /// The hygiene in force, one line.
    pub hygiene: Option<String>,
    /// The CPUs the loop's processes (or the floor's threads) ran on.
    pub cpus: Option<Vec<usize>>,
    /// The window after a mode switch of the `after_switch` figures [s].
    pub after_switch_window_s: Option<f64>,
}

/// One line for a process's hygiene.
pub(crate) fn hygiene_line(h: &Hygiene) -> String {
    let mut s = if h.policy == SchedPolicy::Fifo {
        format!("FIFO {}", h.priority)
    } else {
        "OTHER".to_string()
    };
    s += &format!(
        " cpu {}",
        h.cpus
            .iter()
            .map(|c| c.to_string())
            .collect::<Vec<_>>()
            .join(",")
    );
    if h.mlockall {
        s += " mlock";
    }
    if h.pm_qos {
        s += " qos";
    }
    if h.timer_slack_ns <= 1 {
        s += " slack1";
    }
    s
}

/// The three processes' hygiene, one line.
pub(crate) fn hygiene_report_line(r: &HygieneReport) -> String {
    format!(
        "plant {} / ctrl {} / act {}",
        hygiene_line(&r.plant),
        hygiene_line(&r.ctrl),
        hygiene_line(&r.act)
    )
}

/// Every CPU any of the three may run on, in order.
pub(crate) fn cpus_used(r: &HygieneReport) -> Vec<usize> {
    let mut c: Vec<usize> = [&r.plant, &r.ctrl, &r.act]
        .iter()
        .flat_map(|h| h.cpus.iter().copied())
        .collect();
    c.sort_unstable();
    c.dedup();
    c
}

impl Entry {
    /// The entry of a run's summary.
    pub(crate) fn of_summary(s: &Summary) -> Entry {
        let steps_per_s = (s.wall_s > 0.0).then(|| s.steps as f64 / s.wall_s);
        let mut e = Entry {
            miss_rate: Some(s.timing.miss_rate),
            deadline_misses: Some(s.timing.deadline_misses),
            steps: Some(s.steps),
            steps_per_s,
            ended_by: Some(format!("{:?}", s.ended_by).to_lowercase()),
            ..Entry::default()
        };
        if let Some(rt) = &s.realtime {
            e.loop_latency_ns = Q4::of(&rt.latency.loop_latency_ns);
            e.loop_latency_co_ns = Q4::of(&rt.latency.loop_latency_co_ns);
            e.ctrl_compute_ns = Q4::of(&rt.latency.ctrl_compute_ns);
            e.tick_lateness_ns = Q4::of(&rt.latency.tick_lateness_ns);
            e.real_time_factor = Some(rt.real_time_factor);
            e.hygiene = Some(hygiene_report_line(&rt.rt));
            e.cpus = Some(cpus_used(&rt.rt));
            e.after_switch_window_s = Some(rt.after_switch_window_s);
        }
        if let Some(l) = &s.lockstep {
            e.round_trip_ns = Some((&l.round_trip_ns).into());
            e.miss_rate = None;
            e.deadline_misses = None;
        }
        e
    }

    /// The entry of the run in `dir`: its summary and, where the summary
    /// has them, its u-arrival periods.
    pub(crate) fn of_run(s: &Summary, dir: &Path) -> Entry {
        Entry {
            u_period_ns: Jitter::of_run(dir),
            ..Entry::of_summary(s)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The jitter is read where summary.json has it and is absent where
    /// it does not (summaries from before the plant recorded it).
    #[test]
    fn jitter_is_read_where_the_summary_has_it() {
        let tmp = tempfile::Builder::new()
            .prefix("cosim-bench-jitter-")
            .tempdir()
            .expect("temp folder");
        let dir = tmp.path();
        let write = |t: &str| std::fs::write(dir.join("summary.json"), t).expect("write");
        write(r#"{"scenario": "s", "latency": {"loop_latency_ns": {"p50": 1}}}"#);
        assert_eq!(Jitter::of_run(dir), None);
        write(
            r#"{"latency": {"u_period_steady_ns": {"p50": 1000000, "p99": 1020000, "p90": 1, "stddev": 4000.5},
                "u_period_after_switch_ns": {"p50": 1000000, "p99": 1100000}}}"#,
        );
        // The key is the plant's own: HistStats as summary.json has it.
        let plant = serde_json::to_value(shared_types::record::hist::HistStats::default())
            .expect("HistStats as JSON");
        assert!(plant.get("stddev").is_some(), "{plant}");
        let j = Jitter::of_run(dir).expect("read");
        assert_eq!(
            j.steady,
            Some(PeriodStats {
                p50: 1_000_000,
                p99: 1_020_000,
                stdev: Some(4000.5)
            })
        );
        assert_eq!(j.after_switch.and_then(|a| a.stdev), None);
        std::fs::remove_file(dir.join("summary.json")).expect("remove");
        assert_eq!(Jitter::of_run(dir), None);
    }
}
