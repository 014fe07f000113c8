//! The real-time histograms (pre-sized, never allocating), their `.hgrm`
//! files, the summary section, and the table printed after a run.

use shared_types::record::hist::{HistStats, LatencyHist};
use shared_types::record::summary::{Latencies, RealtimeStats, Summary};
use std::path::Path;

/// One histogram per figure of a real-time run.
#[derive(Debug, Default)]
pub(crate) struct Hists {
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
    /// Between the arrivals of u_{k−1} and u_k, near a mode switch.
    pub u_period_after_switch: LatencyHist,
    /// The same, steady steps.
    pub u_period_steady: LatencyHist,
}

impl Hists {
    /// (file stem, histogram), in the order of the table.
    pub(crate) fn named(&self) -> [(&'static str, &LatencyHist); 16] {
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
            ("u_period_after_switch", &self.u_period_after_switch),
            ("u_period_steady", &self.u_period_steady),
        ]
    }

    /// The summary's histogram section.
    pub(crate) fn latencies(&self) -> Latencies {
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
            u_period_after_switch_ns: self.u_period_after_switch.stats(),
            u_period_steady_ns: self.u_period_steady.stats(),
        }
    }

    /// Write `dir/<name>.hgrm` for each; a failure is a warning line.
    pub(crate) fn write_hgrms(&self, dir: &Path) {
        for (name, h) in self.named() {
            let p = dir.join(format!("{name}.hgrm"));
            if let Err(e) = h.write_hgrm(&p) {
                eprintln!("plant-proc: warning: cannot write {}: {e}", p.display());
            }
        }
    }
}

/// The rows of the table: (short plain name, what it measures, figure).
fn rows(l: &Latencies) -> [(&'static str, &'static str, &HistStats); 16] {
    [
        ("loop", "x_k sent -> u_k received, every sample that came", &l.loop_latency_ns),
        ("loop from tick", "tick k due -> u_k received, with the samples a stalled loop did not take counted (coordinated omission)", &l.loop_latency_co_ns),
        ("loop near a switch", "loop, steps within the window after a mode switch", &l.loop_latency_after_switch_ns),
        ("loop steady", "loop, the other steps", &l.loop_latency_steady_ns),
        ("plant -> ctrl", "x_k sent -> received by the controller", &l.plant_to_ctrl_ns),
        ("ctrl compute", "the controller's step", &l.ctrl_compute_ns),
        ("ctrl -> act", "v_k sent -> received by the actuator", &l.ctrl_to_act_ns),
        ("act compute", "the Bouc-Wen step", &l.act_compute_ns),
        ("act -> plant", "u_k sent -> received by the plant", &l.act_to_plant_ns),
        ("ctrl in/out", "the controller's receive -> send", &l.ctrl_residence_ns),
        ("act in/out", "the actuator's receive -> send", &l.act_residence_ns),
        ("plant compute", "the plant's step and record", &l.plant_compute_ns),
        ("tick late", "the plant's wake-up after its tick was due", &l.tick_lateness_ns),
        ("tick period", "between two ticks", &l.tick_period_ns),
        ("u period near a switch", "between the arrivals of u_k-1 and u_k, near a switch", &l.u_period_after_switch_ns),
        ("u period steady", "the same, the other steps", &l.u_period_steady_ns),
    ]
}

/// The table printed after the summary (µs), with a legend.
pub fn table(rt: &RealtimeStats, s: &Summary) -> String {
    let us = |v: u64| v as f64 / 1000.0;
    let mut t = format!(
        "{:<24} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>8}\n",
        "[µs]", "p50", "p90", "p99", "p99.9", "max", "stddev", "p99-p50", "count"
    );
    let rows = rows(&rt.latency);
    for (name, _, h) in &rows {
        t += &format!(
            "{name:<24} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>8}\n",
            us(h.p50),
            us(h.p90),
            us(h.p99),
            us(h.p999),
            us(h.max),
            h.stddev / 1000.0,
            us(h.p99.saturating_sub(h.p50)),
            h.count
        );
    }
    t += "legend:\n";
    for (name, what, _) in &rows {
        t += &format!("  {name:<24} {what}\n");
    }
    t += "  counts differ: the hops and the splits count u_k that arrived in time for their own step; \"loop\" counts late ones too; \"loop from tick\" adds the samples a stall skipped\n";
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
    let tm = &s.timing;
    t += &format!(
        "rate {:.1} Hz   real-time factor {:.4}\n",
        rt.rate_hz, rt.real_time_factor
    );
    t += &format!(
        "deadline misses {} of {} steps ({:.4} %): {} u_k arrived late, {} never arrived\n",
        tm.deadline_misses,
        s.steps,
        tm.miss_rate * 100.0,
        tm.late_samples,
        tm.never_arrived
    );
    let transport = s
        .process
        .as_ref()
        .map_or("iceoryx2", |p| p.transport.as_str());
    t += &match rt.alloc {
        Some(a) => format!(
            "allocations after warm-up (tick {}, {} ticks): ours {}; {transport} {} ({})\n",
            a.after_tick,
            a.ticks,
            a.ours,
            a.ipc,
            shared_types::runtime::alloc_count::transport_note(transport)
        ),
        None => "allocations after warm-up: n/a (the run was shorter than the warm-up)\n".into(),
    };
    t += &format!(
        "hygiene: plant-proc {} | ctrl-proc {} | hysteresis-proc {}",
        hy(&rt.rt.plant),
        hy(&rt.rt.ctrl),
        hy(&rt.rt.act)
    );
    t
}
