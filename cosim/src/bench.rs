//! `cosim bench`: the latency benchmark, and the typed figures it reads
//! and writes (`bench.json`, the timer floor's JSON).

use serde::{Deserialize, Serialize};
use shared_types::record::hist::HistStats;
use shared_types::record::summary::Hygiene;
use std::path::Path;

/// What `timer-floor --json` writes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TimerFloor {
    /// Tick rate [Hz].
    pub rate_hz: f64,
    /// Ticks run.
    pub ticks: u64,
    /// Spin before each deadline [µs].
    pub spin_us: u64,
    /// Actual − scheduled wake [ns] (coordinated-omission corrected).
    pub tick_lateness_ns: HistStats,
    /// Between consecutive wakes [ns].
    pub period_ns: HistStats,
    /// Missed slots / ticks.
    pub miss_rate: f64,
    /// Wake-ups a whole period late.
    pub missed_slots: u64,
    /// The hygiene in force (the plant's).
    pub hygiene: Hygiene,
}

impl TimerFloor {
    /// Write it as JSON.
    pub fn write(&self, p: &Path) -> std::io::Result<()> {
        let t = serde_json::to_string_pretty(self).map_err(std::io::Error::other)?;
        std::fs::write(p, t + "\n")
    }

    /// Read it back.
    pub fn read(p: &Path) -> Result<Self, String> {
        let t = std::fs::read_to_string(p).map_err(|e| format!("cannot read {}: {e}", p.display()))?;
        serde_json::from_str(&t).map_err(|e| format!("{}: {e}", p.display()))
    }
}
