//! The measured points of a sweep (`--measured RUN_DIR`): what a real-time
//! run of the three processes on this machine saw, read from its
//! `summary.json` through the record's own type, to be marked on the
//! figure beside the simulated latencies.
//!
//! Data path: `RUN_DIR/summary.json` → [`Summary`] → [`MeasuredPoint`]
//! (in `sweep.json`). Latencies are also given in periods of the run (loop
//! latency / wall period): a sample that takes a fraction f of the period
//! on a loop at that rate is a latency of f·dt for any scenario run at that
//! rate, which is how the figure places it on its latency axis (in dt).

use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};
use shared_types::record::{RunMode, Summary};
use std::path::Path;

/// One real-time run, as the sweep uses it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasuredPoint {
    /// The run folder, as given.
    pub run: String,
    /// Its scenario name.
    pub scenario: String,
    /// Its loop rate [Hz] (1e9 / period).
    pub rate_hz: f64,
    /// Its wall period [ns].
    pub period_ns: u64,
    /// Simulated time per wall time of the plant's clock (dt / period).
    pub rate_scale: f64,
    /// Rows recorded.
    pub steps: u64,
    /// Loop latency (x_k published → u_k received, late samples included),
    /// median [ns].
    pub loop_latency_p50_ns: u64,
    /// 99th percentile [ns].
    pub loop_latency_p99_ns: u64,
    /// p50 / period [–] (a latency of this many dt at that rate).
    pub loop_latency_p50_periods: f64,
    /// p99 / period [–].
    pub loop_latency_p99_periods: f64,
    /// Steps whose u_k had not arrived by t_{k+1}.
    pub deadline_misses: u64,
    /// deadline_misses / steps, in [0, 1].
    pub miss_rate: f64,
}

impl MeasuredPoint {
    /// "1 kHz", "10 kHz", "500 Hz".
    pub fn rate_label(&self) -> String {
        let r = self.rate_hz;
        if r >= 1e3 {
            format!("{} kHz", round_sig(r / 1e3))
        } else {
            format!("{} Hz", round_sig(r))
        }
    }
}

/// `x` to 3 significant digits, without trailing zeros.
fn round_sig(x: f64) -> String {
    let s = format!("{x:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

/// Read the measured point of the real-time run folder `dir` (one-line
/// errors: a missing or malformed `summary.json`, a run that was not real
/// time, or one with no loop-latency samples).
pub(crate) fn read(dir: &Path) -> Result<MeasuredPoint> {
    let s = Summary::read(dir).map_err(|e| anyhow::anyhow!("--measured: {e}"))?;
    let Some(rt) = &s.realtime else {
        bail!(
            "--measured {}: a {} run, not a real-time one (make one with `cosim launch --mode realtime`)",
            dir.display(),
            s.mode
        );
    };
    if s.mode != RunMode::Realtime {
        bail!(
            "--measured {}: mode {} with real-time statistics: not a summary cosim writes",
            dir.display(),
            s.mode
        );
    }
    let l = &rt.latency.loop_latency_ns;
    if l.count == 0 || rt.period_ns == 0 || s.steps == 0 {
        bail!(
            "--measured {}: the run recorded no loop latencies ({} steps)",
            dir.display(),
            s.steps
        );
    }
    let period = rt.period_ns as f64;
    Ok(MeasuredPoint {
        run: dir.display().to_string(),
        scenario: s.scenario.clone(),
        rate_hz: rt.rate_hz,
        period_ns: rt.period_ns,
        rate_scale: rt.rate_scale,
        steps: s.steps,
        loop_latency_p50_ns: l.p50,
        loop_latency_p99_ns: l.p99,
        loop_latency_p50_periods: l.p50 as f64 / period,
        loop_latency_p99_periods: l.p99 as f64 / period,
        deadline_misses: s.timing.deadline_misses,
        miss_rate: s.timing.miss_rate,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_labels() {
        let mut p = MeasuredPoint {
            run: String::new(),
            scenario: String::new(),
            rate_hz: 1000.0,
            period_ns: 1_000_000,
            rate_scale: 1.0,
            steps: 1,
            loop_latency_p50_ns: 0,
            loop_latency_p99_ns: 0,
            loop_latency_p50_periods: 0.0,
            loop_latency_p99_periods: 0.0,
            deadline_misses: 0,
            miss_rate: 0.0,
        };
        assert_eq!(p.rate_label(), "1 kHz");
        p.rate_hz = 10_000.0;
        assert_eq!(p.rate_label(), "10 kHz");
        p.rate_hz = 500.0;
        assert_eq!(p.rate_label(), "500 Hz");
        p.rate_hz = 2500.0;
        assert_eq!(p.rate_label(), "2.5 kHz");
    }
}
