//! The real-time clock of the engine: tick k is due at t0 + k·period of
//! wall time (absolute deadlines: sleep, then spin the last `--spin-us`,
//! [`Pacer`]); each tick's lateness and the period between ticks go into
//! their histograms, and the allocation count starts at the warm-up tick.

use crate::engine::{Clock, Tick};
use shared_types::record::hist::LatencyHist;
use shared_types::runtime::alloc_count::{AllocSnapshot, WARMUP};
use shared_types::runtime::clock::Pacer;

/// The pacer and what it measures.
#[derive(Debug)]
pub(super) struct RtClock {
    pacer: Pacer,
    /// Actual − scheduled tick.
    pub(super) lateness: LatencyHist,
    /// Between consecutive ticks.
    pub(super) period: LatencyHist,
    prev_actual: Option<u64>,
    /// The allocation counts at tick [`WARMUP`].
    pub(super) warm: Option<AllocSnapshot>,
}

impl RtClock {
    /// Tick 0 due at `t0` [ns, monotonic], one tick every `period_ns`.
    pub(super) fn new(t0: u64, period_ns: u64, spin_ns: u64) -> Self {
        RtClock {
            pacer: Pacer::new(t0, period_ns, spin_ns),
            lateness: LatencyHist::new(),
            period: LatencyHist::new(),
            prev_actual: None,
            warm: None,
        }
    }
}

impl Clock for RtClock {
    #[inline]
    fn tick(&mut self, k: u64) -> Tick {
        if k == WARMUP {
            self.warm = Some(AllocSnapshot::now());
        }
        let t = self.pacer.wait();
        self.lateness.record(t.lateness_ns());
        if let Some(prev) = self.prev_actual {
            self.period.record(t.actual_ns.saturating_sub(prev));
        }
        self.prev_actual = Some(t.actual_ns);
        Tick {
            scheduled_ns: t.scheduled_ns,
            deadline_ns: self.pacer.deadline(k + 1),
        }
    }
}
