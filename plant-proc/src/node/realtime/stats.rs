//! The real-time histograms (pre-sized, never allocating), their `.hgrm`
//! files, the summary section, and the table printed after a run.

use shared_types::record::hist::LatencyHist;
use shared_types::record::summary::{Latencies, RealtimeStats, Summary};
use std::path::Path;

/// One histogram per figure of a real-time run.
#[derive(Debug, Default)]
pub struct Hists {
    /// x_k published → u_k received (late samples included).
    pub loop_latency: LatencyHist,
    /// Scheduled tick k → u_k received, coordinated-omission corrected.
    pub loop_latency_co: LatencyHist,
    /// Loop latency within the window after a mode switch.
    pub after_switch: LatencyHist,
    /// Loop latency outside it.
    pub steady: LatencyHist,
    /// Plant publish → controller receive.
    pub plant_to_ctrl: LatencyHist,
    /// The controller's model step.
    pub ctrl_compute: LatencyHist,
    /// Controller send → actuator receive.
    pub ctrl_to_act: LatencyHist,
    /// The Bouc–Wen step.
    pub act_compute: LatencyHist,
    /// Actuator send → plant receive.
    pub act_to_plant: LatencyHist,
    /// Controller receive → send.
    pub ctrl_residence: LatencyHist,
    /// Actuator receive → send.
    pub act_residence: LatencyHist,
    /// The plant's own step.
    pub plant_compute: LatencyHist,
    /// Actual − scheduled tick.
    pub tick_lateness: LatencyHist,
    /// Between consecutive ticks.
    pub tick_period: LatencyHist,
}

impl Hists {
    /// (file stem, histogram), in the order of the table.
    pub fn named(&self) -> [(&'static str, &LatencyHist); 14] {
        [
            ("loop_latency", &self.loop_latency),
            ("loop_latency_co", &self.loop_latency_co),
            ("loop_latency_after_switch", &self.after_switch),
            ("loop_latency_steady", &self.steady),
            ("plant_to_ctrl", &self.plant_to_ctrl),
            ("ctrl_compute", &self.ctrl_compute),
            ("ctrl_to_act", &self.ctrl_to_act),
            ("act_compute", &self.act_compute),
            ("act_to_plant", &self.act_to_plant),
            ("ctrl_residence", &self.ctrl_residence),
            ("act_residence", &self.act_residence),
            ("plant_compute", &self.plant_compute),
            ("tick_lateness", &self.tick_lateness),
            ("tick_period", &self.tick_period),
        ]
    }

    /// The summary's histogram section.
    pub fn latencies(&self) -> Latencies {
        Latencies {
            loop_latency_ns: self.loop_latency.stats(),
            loop_latency_co_ns: self.loop_latency_co.stats(),
            loop_latency_after_switch_ns: self.after_switch.stats(),
            loop_latency_steady_ns: self.steady.stats(),
            plant_to_ctrl_ns: self.plant_to_ctrl.stats(),
            ctrl_compute_ns: self.ctrl_compute.stats(),
            ctrl_to_act_ns: self.ctrl_to_act.stats(),
            act_compute_ns: self.act_compute.stats(),
            act_to_plant_ns: self.act_to_plant.stats(),
            ctrl_residence_ns: self.ctrl_residence.stats(),
            act_residence_ns: self.act_residence.stats(),
            plant_compute_ns: self.plant_compute.stats(),
            tick_lateness_ns: self.tick_lateness.stats(),
            tick_period_ns: self.tick_period.stats(),
        }
    }

    /// Write `dir/<name>.hgrm` for each; a failure is a warning line.
    pub fn write_hgrms(&self, dir: &Path) {
        for (name, h) in self.named() {
            let p = dir.join(format!("{name}.hgrm"));
            if let Err(e) = h.write_hgrm(&p) {
                eprintln!("plant-proc: warning: cannot write {}: {e}", p.display());
            }
        }
    }
}

/// The table printed after the summary (µs).
pub fn table(rt: &RealtimeStats, s: &Summary) -> String {
    let l = &rt.latency;
    let rows = [
        ("loop_latency", &l.loop_latency_ns),
        ("loop_latency_co", &l.loop_latency_co_ns),
        ("loop_latency_after_switch", &l.loop_latency_after_switch_ns),
        ("loop_latency_steady", &l.loop_latency_steady_ns),
        ("plant_to_ctrl", &l.plant_to_ctrl_ns),
        ("ctrl_compute", &l.ctrl_compute_ns),
        ("ctrl_to_act", &l.ctrl_to_act_ns),
        ("act_compute", &l.act_compute_ns),
        ("act_to_plant", &l.act_to_plant_ns),
        ("ctrl_residence", &l.ctrl_residence_ns),
        ("act_residence", &l.act_residence_ns),
        ("plant_compute", &l.plant_compute_ns),
        ("tick_lateness", &l.tick_lateness_ns),
        ("tick_period", &l.tick_period_ns),
    ];
    let us = |v: u64| v as f64 / 1000.0;
    let mut t = format!(
        "{:<26} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10}\n",
        "histogram [µs]", "p50", "p90", "p99", "p99.9", "p99.99", "max", "count"
    );
    for (name, h) in rows {
        t += &format!(
            "{name:<26} {:>10.2} {:>10.2} {:>10.2} {:>10.2} {:>10.2} {:>10.2} {:>10}\n",
            us(h.p50),
            us(h.p90),
            us(h.p99),
            us(h.p999),
            us(h.p9999),
            us(h.max),
            h.count
        );
    }
    let hy = |h: &shared_types::record::summary::Hygiene| {
        format!(
            "{}{} cpus {:?}{}{}",
            h.policy,
            if h.priority > 0 {
                format!(" {}", h.priority)
            } else {
                String::new()
            },
            h.cpus,
            if h.mlockall { " mlock" } else { "" },
            if h.pm_qos { " pm-qos" } else { "" }
        )
    };
    t += &format!(
        "rate {:.1} Hz   deadline misses {} (rate {:.6})   late samples {}   real-time factor {:.4}   allocations after warm-up {}\n",
        rt.rate_hz,
        s.timing.deadline_misses,
        s.timing.miss_rate,
        s.timing.late_samples,
        rt.real_time_factor,
        rt.alloc.map_or("n/a".to_string(), |a| format!("ours {}, iceoryx2 {}", a.ours, a.ipc))
    );
    t += &format!(
        "hygiene: plant-proc {} | ctrl-proc {} | hysteresis-proc {}",
        hy(&rt.rt.plant),
        hy(&rt.rt.ctrl),
        hy(&rt.rt.act)
    );
    t
}
