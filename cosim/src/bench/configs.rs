//! The benchmark's configurations and how one is launched: the workload
//! (example2 under random switching), the real-time configurations (the
//! defaults at 1 and 10 kHz over both transports, the old defaults,
//! polling peers, and the layout study: the split layouts and, for each
//! CPU, the ring layout — all three on that CPU at priorities rising along
//! the ring, plant < controller < actuator), and [`launch_with`], which
//! runs one through the supervisor and reads its `summary.json`.

use super::BenchError;
use crate::launch::{Bins, ProcessFlags};
use shared_types::record::Summary;
use std::path::Path;

/// The ring layout's priorities: plant < controller < actuator, so each
/// hop's receiver preempts its sender at once on their one CPU (the
/// default layout's).
pub(crate) use shared_types::runtime::args::defaults::RING_PRIO;

/// The split layout (the defaults before 2026-12-18): equal FIFO 80, the
/// plant alone on CPU 0, the peers on CPU 1.
fn split(prio: [i32; 3]) -> Placement {
    Placement {
        pin: Some([vec![0], vec![1], vec![1]]),
        prio: Some(prio),
    }
}

/// Where the supervisor puts the three and at which priorities (None:
/// the mode's defaults).
#[derive(Debug, Clone, Default)]
pub struct Placement {
    /// CPUs of plant, controller, actuator.
    pub pin: Option<[Vec<usize>; 3]>,
    /// SCHED_FIFO priorities of plant, controller, actuator.
    pub prio: Option<[i32; 3]>,
}

impl Placement {
    /// As `cosim launch` flags (`--pin P:C:A --prio P:C:A`; empty for the defaults).
    pub(crate) fn flags(&self) -> String {
        let mut f = Vec::new();
        if let Some(pin) = &self.pin {
            let cpus = pin.each_ref().map(|v| {
                v.iter()
                    .map(ToString::to_string)
                    .collect::<Vec<_>>()
                    .join(",")
            });
            f.push(format!("--pin {}", cpus.join(":")));
        }
        if let Some([p, c, a]) = self.prio {
            f.push(format!("--prio {p}:{c}:{a}"));
        }
        f.join(" ")
    }

    /// Pinned to one CPU each (plant, controller, actuator).
    pub(crate) fn pinned([p, c, a]: [usize; 3]) -> Self {
        Placement {
            pin: Some([vec![p], vec![c], vec![a]]),
            prio: None,
        }
    }

    /// The same CPUs, all three at SCHED_FIFO `prio`.
    pub(crate) fn equal(self, prio: i32) -> Self {
        Placement {
            prio: Some([prio; 3]),
            ..self
        }
    }

    /// All three on `cpu`, priorities rising along the ring ([`RING_PRIO`]).
    pub(crate) fn ring(cpu: usize) -> Self {
        Placement {
            pin: Some([vec![cpu], vec![cpu], vec![cpu]]),
            prio: Some(RING_PRIO),
        }
    }
}

/// One real-time configuration.
#[derive(Debug, Clone)]
pub(crate) struct RtRun {
    /// Key in bench.json.
    pub key: String,
    /// Launch flags after the workload's.
    pub flags: Vec<&'static str>,
    /// Simulated seconds per wall second of `--seconds` (the rate scale).
    pub factor: f64,
    /// The supervisor's placement.
    pub place: Placement,
    /// Its row in the layout study (what the layout is), if it has one.
    pub layout: Option<String>,
    /// A foreign controller in the controller's role (`--ctrl-cmd`).
    pub ctrl_cmd: Option<String>,
}

impl RtRun {
    /// The rate of its loop [Hz] (example2: dt = 1 ms).
    pub(crate) fn rate_hz(&self) -> u64 {
        (1000.0 * self.factor).round() as u64
    }

    /// Its flags as `cosim launch` takes them (`(defaults)` if none).
    pub(crate) fn flags_text(&self) -> String {
        let mut f = format!("{} {}", self.flags.join(" "), self.place.flags());
        if let Some(c) = &self.ctrl_cmd {
            f += &format!(" --ctrl-cmd \"{c}\"");
        }
        match f.trim() {
            "" => "(defaults)".into(),
            t => t.to_string(),
        }
    }
}

/// The configurations: the defaults at 1 and 10 kHz over both transports,
/// the old defaults, the layouts the defaults are chosen from (split
/// layouts and, for each of `cpus`, the ring layout), and polling peers.
pub(crate) fn realtime_runs(cpus: &[usize]) -> Vec<RtRun> {
    let run = |key: &str, flags: &[&'static str], factor, place, layout: Option<&str>| RtRun {
        key: key.to_string(),
        flags: flags.to_vec(),
        factor,
        place,
        layout: layout.map(String::from),
        ctrl_cmd: None,
    };
    let old = [
        "--no-fifo",
        "--no-pm-qos",
        "--no-pin",
        "--no-timer-slack",
        "--wait",
        "block",
    ];
    // Polling peers: SCHED_OTHER (a FIFO poller would starve its CPU), the
    // plant alone on CPU 0, the peers yielding on CPU 1.
    let polling = ["--no-fifo", "--spin-us", "100000", "--wait", "yield"];
    let polling_10k = [&polling[..], &["--rate-scale", "10"]].concat();
    let polling_10k_uds = [&polling_10k[..], &["--transport", "uds"]].concat();
    let d = Placement::default;
    const DEFAULTS: &str = "defaults: all on the quietest CPU, FIFO 70 < 75 < 80 along the ring";
    let k10 = ["--rate-scale", "10"];
    let mut v = vec![
        run("iceoryx2-1khz", &[], 1.0, d(), Some(DEFAULTS)),
        run(
            "iceoryx2-1khz-split",
            &[],
            1.0,
            split([80, 80, 80]),
            Some("split: equal FIFO 80, plant alone on CPU 0, peers on CPU 1"),
        ),
        run("uds-1khz", &["--transport", "uds"], 1.0, d(), None),
        run(
            "iceoryx2-1khz-old-defaults",
            &old,
            1.0,
            d(),
            Some("old defaults: SCHED_OTHER, unpinned, no QoS"),
        ),
        run(
            "iceoryx2-1khz-plant-above",
            &[],
            1.0,
            split([81, 80, 80]),
            Some("split, plant above"),
        ),
        run(
            "iceoryx2-1khz-plant-below",
            &[],
            1.0,
            split([79, 80, 80]),
            Some("split, plant below"),
        ),
        run(
            "iceoryx2-1khz-pin-0:0:0",
            &[],
            1.0,
            Placement::pinned([0, 0, 0]).equal(80),
            Some("all on CPU 0, equal FIFO 80"),
        ),
        run(
            "iceoryx2-1khz-pin-0:0:1",
            &[],
            1.0,
            Placement::pinned([0, 0, 1]).equal(80),
            Some("plant and controller on CPU 0, equal FIFO 80"),
        ),
    ];
    let [rp, rc, ra] = RING_PRIO;
    let ring_layout = |c: usize| format!("ring on CPU {c}: FIFO {rp} < {rc} < {ra} along the ring");
    for &c in cpus {
        v.push(run(
            &format!("iceoryx2-1khz-ring-cpu{c}"),
            &[],
            1.0,
            Placement::ring(c),
            Some(&ring_layout(c)),
        ));
    }
    v.extend([
        run("iceoryx2-10khz", &k10, 10.0, d(), Some(DEFAULTS)),
        run(
            "iceoryx2-10khz-split",
            &k10,
            10.0,
            split([80, 80, 80]),
            Some("split: equal FIFO 80, plant alone on CPU 0, peers on CPU 1"),
        ),
        run(
            "uds-10khz",
            &["--rate-scale", "10", "--transport", "uds"],
            10.0,
            d(),
            None,
        ),
        run(
            "iceoryx2-10khz-pin-0:0:0",
            &k10,
            10.0,
            Placement::pinned([0, 0, 0]).equal(80),
            Some("all on CPU 0, equal FIFO 80"),
        ),
    ]);
    for &c in cpus {
        v.push(run(
            &format!("iceoryx2-10khz-ring-cpu{c}"),
            &k10,
            10.0,
            Placement::ring(c),
            Some(&ring_layout(c)),
        ));
    }
    v.extend([
        run(
            "iceoryx2-10khz-pinned",
            &polling_10k,
            10.0,
            Placement::pinned([0, 1, 1]),
            None,
        ),
        run(
            "uds-10khz-pinned",
            &polling_10k_uds,
            10.0,
            Placement::pinned([0, 1, 1]),
            None,
        ),
    ]);
    v
}

/// The Python controllers of the controller table: (key, script under
/// clients/python/, its arguments). The PID has the gains of example2-pd.
pub(crate) const PYTHON_CONTROLLERS: [(&str, &str, &str); 2] = [
    ("python-pid-1khz", "examples/pid.py", " --kp 40 --kd 5"),
    ("python-paper-1khz", "examples/paper.py", ""),
];

/// The controller table's rows beside ctrl-proc's ring layout on `cpu`:
/// each Python controller of [`PYTHON_CONTROLLERS`] run by `python` from
/// `client` (the clients/python folder) in the controller's role, in the
/// same layout: on `cpu`, at the controller's FIFO priority of
/// [`RING_PRIO`], where the supervisor places a foreign command (docs/WIRE.md
/// §7).
pub(crate) fn python_runs(cpu: usize, python: &Path, client: &Path) -> Vec<RtRun> {
    PYTHON_CONTROLLERS
        .iter()
        .map(|(key, script, args)| RtRun {
            key: key.to_string(),
            flags: Vec::new(),
            factor: 1.0,
            place: Placement::ring(cpu),
            layout: None,
            ctrl_cmd: Some(format!(
                "{} {}{args}",
                python.display(),
                client.join(script).display()
            )),
        })
        .collect()
}

/// The benchmark's workload: example2 under random switching (rate 0.05 /s).
pub(crate) const WORKLOAD: [&str; 4] = ["--scenario", "example2", "--switching", "random:0.05"];

/// The launch flags of the workload in `mode` for `duration_s` simulated seconds.
pub(crate) fn workload(mode: &str, duration_s: f64) -> Vec<String> {
    let mut a = strings(&WORKLOAD);
    a.extend(["--mode", mode, "--duration"].map(String::from));
    a.push(duration_s.to_string());
    a
}

/// `a` as owned strings.
pub(crate) fn strings(a: &[&str]) -> Vec<String> {
    a.iter().map(|s| s.to_string()).collect()
}

/// One launch of `args` into `out` with the supervisor's placement; the
/// run's summary.
pub(crate) fn launch_with(
    bins: &Bins,
    out: &Path,
    args: &[String],
    place: &Placement,
    ctrl_cmd: Option<&str>,
) -> Result<Summary, BenchError> {
    let mut v = args.to_vec();
    v.extend(["--domain".into(), crate::launch::unique_domain()]);
    v.extend(["--out".into(), out.display().to_string()]);
    let mut spec = ProcessFlags::from_args(&v)?.into_spec();
    spec.pin = place.pin.clone();
    spec.prio = place.prio;
    spec.foreign = crate::launch::Foreign::parse(ctrl_cmd, None)?;
    let o = spec.spawn(bins)?.wait();
    if let Some(f) = &o.fault {
        eprintln!("cosim bench: {f}");
    }
    Summary::read(out).map_err(BenchError::Summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The layout study has, beside the split defaults, a ring layout on
    /// each CPU at 1 and 10 kHz: all three on that CPU, priorities rising
    /// plant < controller < actuator.
    #[test]
    fn a_ring_layout_on_each_cpu_at_both_rates() {
        let runs = realtime_runs(&[0, 1]);
        let get = |key: &str| runs.iter().find(|r| r.key == key).expect(key);
        for rate in [1000, 10_000] {
            let khz = rate / 1000;
            assert!(get(&format!("iceoryx2-{khz}khz")).layout.is_some());
            for cpu in [0, 1] {
                let r = get(&format!("iceoryx2-{khz}khz-ring-cpu{cpu}"));
                assert_eq!(r.rate_hz(), rate);
                assert!(
                    r.flags_text()
                        .ends_with(&format!("--pin {cpu}:{cpu}:{cpu} --prio 70:75:80")),
                    "{}",
                    r.flags_text()
                );
                assert!(r.layout.is_some());
            }
        }
        let [p, c, a] = RING_PRIO;
        assert!(p < c && c < a);
    }
}
