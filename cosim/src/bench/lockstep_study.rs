//! `cosim bench --lockstep-study`: lockstep throughput of the wait
//! strategies, CPU placements and scheduling policies side by side. Every
//! configuration runs the same lockstep scenario `repeats` times, the
//! configurations interleaved round by round (so the machine's drift spreads
//! over all of them); each run's typed `summary.json` gives steps / wall_s.
//! Writes `lockstep_study.json` ([`Study`]) and prints the table.

use super::{launch_with, strings, workload, BenchError, Placement};
use crate::launch::Bins;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One configuration: a name, the launch flags, the supervisor's placement.
#[derive(Debug, Clone)]
pub(crate) struct Config {
    /// Key in the table.
    pub key: &'static str,
    /// Flags after the common ones.
    pub flags: Vec<&'static str>,
    /// CPUs (and priorities) of plant, controller, actuator.
    pub place: Placement,
}

/// The configurations measured: the default first.
pub(crate) fn configs() -> Vec<Config> {
    let c = |key, flags: &[&'static str], pin: Option<[usize; 3]>| Config {
        key,
        flags: flags.to_vec(),
        place: pin.map(Placement::pinned).unwrap_or_default(),
    };
    vec![
        c("default", &[], None),
        c("block", &["--wait", "block"], None),
        c("spin-block", &["--wait", "spin:2000,block"], None),
        c("yield-pin-0:1:1", &["--wait", "yield"], Some([0, 1, 1])),
        c("yield-pin-0:0:0", &["--wait", "yield"], Some([0, 0, 0])),
        c("block-pin-0:0:0", &["--wait", "block"], Some([0, 0, 0])),
        c("block-pin-0:1:1", &["--wait", "block"], Some([0, 1, 1])),
        c(
            "spin-block-fifo",
            &["--wait", "spin:2000,block", "--fifo", "10"],
            None,
        ),
        c(
            "block-fifo-pin-0:0:0",
            &["--wait", "block", "--fifo", "10"],
            Some([0, 0, 0]),
        ),
        c("default-uds", &["--transport", "uds"], None),
        c(
            "block-pin-0:0:0-uds",
            &["--wait", "block", "--transport", "uds"],
            Some([0, 0, 0]),
        ),
    ]
}

/// The figures of one configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Key of the configuration.
    pub key: String,
    /// Its flags.
    pub flags: String,
    /// Steps per second of each repeat, in run order.
    pub steps_per_s: Vec<f64>,
    /// Their median.
    pub median: f64,
}

/// `lockstep_study.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Study {
    /// Simulated seconds per run (example2, dt = 1 ms).
    pub duration_s: f64,
    /// Repeats per configuration.
    pub repeats: usize,
    /// One row per configuration, in `configs` order.
    pub rows: Vec<Row>,
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    match s.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => s[n / 2],
        n => 0.5 * (s[n / 2 - 1] + s[n / 2]),
    }
}

/// Run the study into `out`.
pub fn run(bins: &Bins, out: &Path, repeats: usize, duration_s: f64) -> Result<Study, BenchError> {
    std::fs::create_dir_all(out).map_err(|source| BenchError::CreateDir {
        path: out.to_path_buf(),
        source,
    })?;
    let cfgs = configs();
    let mut rates: Vec<Vec<f64>> = vec![Vec::new(); cfgs.len()];
    for r in 0..repeats {
        for (i, c) in cfgs.iter().enumerate() {
            let mut a = workload("lockstep", duration_s);
            a.extend(strings(&c.flags));
            let dir = out.join(format!("{}-{}", c.key, r + 1));
            let s = launch_with(bins, &dir, &a, &c.place, None)?;
            let rate = s.steps as f64 / s.wall_s;
            eprintln!(
                "cosim bench: lockstep {} #{}: {rate:.0} steps/s",
                c.key,
                r + 1
            );
            rates[i].push(rate);
            let _ = std::fs::remove_file(dir.join("trace.csv"));
        }
    }
    let rows = cfgs
        .iter()
        .zip(rates)
        .map(|(c, v)| Row {
            key: c.key.to_string(),
            flags: flags_text(c),
            median: median(&v),
            steps_per_s: v,
        })
        .collect();
    let study = Study {
        duration_s,
        repeats,
        rows,
    };
    let text = serde_json::to_string_pretty(&study).map_err(|source| BenchError::Serialise {
        what: "lockstep_study.json",
        source,
    })? + "\n";
    let path = out.join("lockstep_study.json");
    std::fs::write(&path, text).map_err(|source| BenchError::Write { path, source })?;
    Ok(study)
}

fn flags_text(c: &Config) -> String {
    let f = format!("{} {}", c.flags.join(" "), c.place.flags());
    if f.trim().is_empty() {
        "(defaults)".into()
    } else {
        f.trim().to_string()
    }
}

/// The study as a Markdown table.
pub fn table(s: &Study) -> String {
    let mut t = format!(
        "| configuration | flags | median steps/s | runs ({} × {} s simulated) |\n|---|---|---:|---|\n",
        s.repeats, s.duration_s
    );
    for r in &s.rows {
        let runs: Vec<String> = r.steps_per_s.iter().map(|v| format!("{v:.0}")).collect();
        t += &format!(
            "| {} | `{}` | {:.0} | {} |\n",
            r.key,
            r.flags,
            r.median,
            runs.join(", ")
        );
    }
    t
}
