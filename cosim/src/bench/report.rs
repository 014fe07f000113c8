//! The benchmark's report: the table of every configuration (medians over
//! the rounds), the layout study at each rate (every round's figures side
//! by side), the targets as ratios against the floor of the CPUs used, and
//! `BENCHMARKS.md` (those, under a header saying how they were measured,
//! above the hand-written notes it keeps). Data path: [`Bench`] → Markdown
//! text.

use super::{Bench, BenchConfig, BenchError, Entry};
use std::path::Path;
use std::process::Command;

/// The median of `v` (None if empty).
fn median(mut v: Vec<f64>) -> Option<f64> {
    v.retain(|x| !x.is_nan());
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => None,
        n if n % 2 == 1 => Some(v[n / 2]),
        n => Some(0.5 * (v[n / 2 - 1] + v[n / 2])),
    }
}

/// The median over `es` of the figure `f` gives (None where it has none).
fn med(es: &[Entry], f: impl Fn(&Entry) -> Option<f64>) -> Option<f64> {
    median(es.iter().filter_map(f).collect())
}

/// ns as µs with one decimal (empty if none).
fn us(v: Option<f64>) -> String {
    v.map_or(String::new(), |v| format!("{:.1}", v / 1000.0))
}

/// `a / b` of two optional figures, each as [`us`] (empty if both none).
fn pair_us(a: Option<f64>, b: Option<f64>) -> String {
    if a.is_none() && b.is_none() {
        return String::new();
    }
    let s = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{:.1}", v / 1000.0));
    format!("{} / {}", s(a), s(b))
}

/// Every round's value of `f` for `key`, in round order, `a / b / c`.
fn per_round(b: &Bench, key: &str, f: impl Fn(&Entry) -> Option<String>) -> String {
    (1..=b.rounds)
        .map(|r| b.in_round(key, r).and_then(&f).unwrap_or("–".into()))
        .collect::<Vec<_>>()
        .join(" / ")
}

/// The floor's miss rate of the CPUs `e` used (its rate from its config).
fn floor_miss(b: &Bench, key: &str, e: &Entry) -> Option<f64> {
    let rate = b.config(key)?.rate_hz;
    b.floor_of(e, rate)?.miss_rate
}

/// The table of the figures: one row per configuration, each figure the
/// median over the rounds.
pub fn table(b: &Bench) -> String {
    let mut t = String::from(
        "| configuration | rounds | loop p50 | loop p99 | loop p99.9 | loop max | u period sd (switch / steady) | u period p99−p50 (switch / steady) | tick p50 | tick p99 | tick max | miss rate | floor of its CPUs | steps/s | hygiene |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|\n",
    );
    for c in &b.configs {
        let es = b.entries(&c.key);
        if es.is_empty() {
            continue;
        }
        let q = |f: fn(&super::Q4) -> u64, which: fn(&Entry) -> Option<super::Q4>| {
            med(es, |e| which(e).map(|x| f(&x) as f64))
        };
        let l = |e: &Entry| e.loop_latency_ns;
        let tk = |e: &Entry| e.tick_lateness_ns;
        let jit = |sd: bool, after: bool| {
            med(es, |e| {
                let j = e.u_period_ns?;
                let p = if after { j.after_switch } else { j.steady }?;
                if sd {
                    p.stdev
                } else {
                    Some(p.p99.saturating_sub(p.p50) as f64)
                }
            })
        };
        let floor = med(es, |e| floor_miss(b, &c.key, e));
        t += &format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            c.key,
            es.len(),
            us(q(|x| x.p50, l)),
            us(q(|x| x.p99, l)),
            us(q(|x| x.p999, l)),
            us(q(|x| x.max, l)),
            pair_us(jit(true, true), jit(true, false)),
            pair_us(jit(false, true), jit(false, false)),
            us(q(|x| x.p50, tk)),
            us(q(|x| x.p99, tk)),
            us(q(|x| x.max, tk)),
            med(es, |e| e.miss_rate).map_or("-".to_string(), |m| format!("{m:.6}")),
            floor.map_or(String::new(), |m| format!("{m:.6}")),
            med(es, |e| e.steps_per_s).map_or(String::new(), |s| format!("{s:.0}")),
            es.last()
                .and_then(|e| e.hygiene.clone())
                .unwrap_or_default()
        );
    }
    t
}

/// The controllers side by side at 1 kHz, in one layout (all on the last
/// CPU, FIFO along the ring): ctrl-proc and each Python controller that
/// ran, each figure the median over the rounds.
pub(crate) fn controller_table(b: &Bench) -> String {
    let mut t = String::from(
        "| controller | configuration | rounds | loop p50 | loop p99 | compute p50 | compute p99 | miss rate |\n|---|---|---:|---:|---:|---:|---:|---:|\n",
    );
    let ring = b
        .configs
        .iter()
        .filter(|c| c.rate_hz == 1000 && c.key.starts_with("iceoryx2-1khz-ring-cpu"))
        .map(|c| c.key.clone())
        .next_back();
    let rows = ring.map(|k| ("ctrl-proc (Rust)", k)).into_iter().chain(
        super::configs::PYTHON_CONTROLLERS
            .iter()
            .map(|(k, script, _)| (*script, k.to_string())),
    );
    for (name, key) in rows {
        let es = b.entries(&key);
        if es.is_empty() {
            continue;
        }
        let q = |f: fn(&super::Q4) -> u64, which: fn(&Entry) -> Option<super::Q4>| {
            us(med(es, |e| which(e).map(|x| f(&x) as f64)))
        };
        let l = |e: &Entry| e.loop_latency_ns;
        let c = |e: &Entry| e.ctrl_compute_ns;
        t += &format!(
            "| {name} | {key} | {} | {} | {} | {} | {} | {} |\n",
            es.len(),
            q(|x| x.p50, l),
            q(|x| x.p99, l),
            q(|x| x.p50, c),
            q(|x| x.p99, c),
            med(es, |e| e.miss_rate).map_or("-".to_string(), |m| format!("{m:.6}")),
        );
    }
    t
}

/// The layout study at `rate_hz`: every round's miss rate, the floor of
/// the CPUs each layout used, their ratio, and the loop latency.
pub fn layout_table(b: &Bench, rate_hz: u64) -> String {
    let mut t = String::from(
        "| layout | flags | CPUs | miss rate (each round) | floor of its CPUs (each round) | miss / floor (median) | loop p50 µs | loop p99 µs | loop max µs |\n|---|---|---|---|---|---:|---|---|---|\n",
    );
    for c in b
        .configs
        .iter()
        .filter(|c| c.rate_hz == rate_hz && c.layout.is_some())
    {
        let es = b.entries(&c.key);
        let cpus = es
            .iter()
            .find_map(|e| e.cpus.as_ref())
            .map_or(String::new(), |v| super::floor::cpu_list(v));
        let ratio = median(
            es.iter()
                .filter_map(|e| match (e.miss_rate, floor_miss(b, &c.key, e)) {
                    (Some(m), Some(f)) if f > 0.0 => Some(m / f),
                    _ => None,
                })
                .collect(),
        );
        let loop_us = |f: fn(&super::Q4) -> u64| {
            per_round(b, &c.key, |e| {
                e.loop_latency_ns
                    .map(|q| format!("{:.1}", f(&q) as f64 / 1000.0))
            })
        };
        t += &format!(
            "| {} | `{}` | {cpus} | {} | {} | {} | {} | {} | {} |\n",
            c.layout.as_deref().unwrap_or(""),
            c.flags,
            per_round(b, &c.key, |e| e
                .miss_rate
                .map(|m| format!("{:.3} %", 100.0 * m))),
            per_round(b, &c.key, |e| floor_miss(b, &c.key, e)
                .map(|m| format!("{:.3} %", 100.0 * m))),
            ratio.map_or("n/a".into(), |r| format!("{r:.2} ×")),
            loop_us(|q| q.p50),
            loop_us(|q| q.p99),
            loop_us(|q| q.max),
        );
    }
    t
}

/// One target: a ratio per round and its limit.
struct Target {
    name: &'static str,
    /// Per round: the ratio (None: a figure missing; infinite: floor 0).
    ratios: Vec<Option<f64>>,
    limit: f64,
}

/// `a / b` where both exist; infinite where only the floor is 0.
fn ratio(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(a), Some(b)) if b > 0.0 => Some(a / b),
        (Some(a), Some(_)) if a > 0.0 => Some(f64::INFINITY),
        (Some(_), Some(_)) => Some(1.0),
        _ => None,
    }
}

/// The two figures of a ratio: of a run's entry and of its floor's.
type Pair = dyn Fn(&Entry, &Entry) -> (Option<f64>, Option<f64>);

/// The targets, per round: the defaults' miss rate against the floor of
/// the CPUs they use, their loop latency against cyclictest's wake-up
/// latency on those CPUs, and the polling peers' transports.
fn target_rows(b: &Bench) -> Vec<Target> {
    let per = |key: &str, rate: u64, f: &Pair| {
        (1..=b.rounds)
            .map(|r| {
                let e = b.in_round(key, r)?;
                let fl = b.floor_of(e, rate)?;
                let (x, y) = f(e, fl);
                ratio(x, y)
            })
            .collect::<Vec<_>>()
    };
    let miss = |e: &Entry, f: &Entry| (e.miss_rate, f.miss_rate);
    let p50 = |e: &Entry, f: &Entry| {
        (
            e.loop_latency_ns.map(|q| q.p50 as f64),
            f.tick_lateness_ns.map(|q| q.p50 as f64),
        )
    };
    let p999 = |e: &Entry, f: &Entry| {
        (
            e.loop_latency_ns.map(|q| q.p999 as f64),
            f.tick_lateness_ns.map(|q| q.p999 as f64),
        )
    };
    let p50_of = |k: &str, r: usize| {
        b.in_round(k, r)
            .and_then(|e| e.loop_latency_ns)
            .map(|q| q.p50 as f64)
    };
    // (target, configuration, its rate [Hz], the figures, limit), a row a line.
    #[rustfmt::skip]
    let against_floor = [
        ("1 kHz, defaults: miss rate ≤ 1.5 × the floor of the CPUs used", "iceoryx2-1khz", 1000, &miss as &Pair, 1.5),
        ("1 kHz, defaults: loop p50 ≤ 1.2 × cyclictest's p50 on those CPUs", "iceoryx2-1khz", 1000, &p50, 1.2),
        ("1 kHz, defaults: loop p99.9 ≤ 2 × cyclictest's p99.9 on those CPUs", "iceoryx2-1khz", 1000, &p999, 2.0),
        ("10 kHz, defaults: miss rate ≤ 2 × the floor of the CPUs used", "iceoryx2-10khz", 10_000, &miss, 2.0),
    ];
    let mut rows: Vec<Target> = against_floor
        .into_iter()
        .map(|(name, key, rate, f, limit)| Target {
            name,
            ratios: per(key, rate, f),
            limit,
        })
        .collect();
    rows.push(Target {
        name: "polling peers (pinned): iceoryx2 loop p50 ≤ 0.6 × the Unix-socket loop p50",
        ratios: (1..=b.rounds)
            .map(|r| {
                ratio(
                    p50_of("iceoryx2-10khz-pinned", r),
                    p50_of("uds-10khz-pinned", r),
                )
            })
            .collect(),
        limit: 0.6,
    });
    rows
}

/// The targets as ratios: the median over the rounds, each round's, and
/// the verdict on the median.
pub fn targets(b: &Bench) -> String {
    let mut t =
        String::from("| target | measured (median) | each round | verdict |\n|---|---:|---|---|\n");
    let show = |r: f64| {
        if r.is_infinite() {
            "∞ (floor 0)".to_string()
        } else {
            format!("{r:.2} ×")
        }
    };
    for row in target_rows(b) {
        let each = row
            .ratios
            .iter()
            .map(|r| r.map_or("n/a".into(), show))
            .collect::<Vec<_>>()
            .join(" / ");
        let m = median(row.ratios.iter().flatten().copied().collect());
        let (m, v) = match m {
            None => ("n/a".to_string(), "n/a".to_string()),
            Some(r) if r.is_infinite() => (show(r), "n/a (floor 0)".into()),
            Some(r) if r <= row.limit => (show(r), "met".into()),
            Some(r) => (show(r), format!("MISSED ({:.2}× the limit)", r / row.limit)),
        };
        t += &format!("| {} | {m} | {each} | {v} |\n", row.name);
    }
    t
}

/// Write `BENCHMARKS.md`: the header, the table, the layout study, the
/// targets, and the hand-written notes kept below the marker of the
/// existing file.
pub fn write_markdown(
    path: &Path,
    b: &Bench,
    cfg: &BenchConfig,
    load: (&str, &str),
) -> Result<(), BenchError> {
    const MARKER: &str = "<!-- notes: kept by cosim bench -->";
    let old = std::fs::read_to_string(path).unwrap_or_default();
    let notes = old
        .split_once(MARKER)
        .map(|(_, n)| n.to_string())
        .unwrap_or_default();
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|c| {
            c.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let ncpu = crate::launch::cpu_count();
    let date = Command::new("date")
        .args(["-u", "+%Y-%m-%d %H:%M UTC"])
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    let md = format!(
        "# Benchmarks\n\n\
Real-time loop latency and jitter of the three-process co-simulation under random switching (mean dwell 50 ms), with the Unix-socket baseline, the layout study, the floors (cyclictest on the CPUs a loop uses, and the plant's timer loop alone), and the lockstep and in-process rates.\n\n\
- Command: `{}` ({} s per real-time run, {} interleaved rounds: every configuration, then the floors, in each)\n\
- Date: {date}\n\
- Machine: {ncpu} CPUs, {cpu}\n\
- Load average before / after: {} / {}\n\
- Raw figures: `bench.json` and every run's `summary.json` and `*.hgrm` in `{}`\n\n\
Loop latency = x_k published → u_k received by the plant; u period = time between successive u arrivals at the plant, its standard deviation and p99 − p50, for steps within {} after a mode switch and for the others; tick = actual − scheduled wake of the plant's tick (cyclictest: its wake-up latency); µs; each figure the median over the rounds. A miss is a u_k that did not arrive by tick k+1. \
The floor of a CPU set: cyclictest with one thread on each CPU (FIFO 80, aligned start, `-v` for every wake-up), the fraction of periods in which any of the set's threads woke a whole period late or more, counted as the plant counts (a stall of L makes ⌊L/T⌋ periods late; cyclictest itself skips them and counts one); its latency is the later of the set's wake-ups in each period. timer-floor counts alike and agrees with cyclictest on its CPU within noise. \
Hygiene per process: FIFO prio / OTHER, CPUs, mlock = mlockall, qos = a PM QoS request holding /dev/cpu_dma_latency at 0, slack1 = 1 ns timer slack.\n\n\
{}\n\
## Layout study, 1 kHz\n\n{}\n\
## Layout study, 10 kHz\n\n{}\n\
## Controllers, 1 kHz (ctrl-proc and the Python clients in its role, one layout)\n\n{}\n\
## Targets (ratios to the floor, per round of this run)\n\n{}\n\
{MARKER}{notes}",
        cfg.command,
        cfg.seconds,
        b.rounds,
        load.0,
        load.1,
        cfg.out.display(),
        b.runs
            .values()
            .flatten()
            .find_map(|e| e.after_switch_window_s)
            .map_or("the window".to_string(), |w| format!("{} ms", 1e3 * w)),
        table(b),
        layout_table(b, 1000),
        layout_table(b, 10_000),
        controller_table(b),
        targets(b),
    );
    std::fs::write(path, md).map_err(|source| BenchError::Write {
        path: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::{floor_key, Config, Q4};

    /// A bench of `rounds` rounds of 1 s with 1 kHz configurations
    /// `(key, flags, layout)`, and no entries yet.
    fn bench(rounds: usize, configs: &[(&str, &str, Option<&str>)]) -> Bench {
        Bench {
            rounds,
            seconds: 1.0,
            configs: configs
                .iter()
                .map(|(key, flags, layout)| Config {
                    key: key.to_string(),
                    rate_hz: 1000,
                    flags: flags.to_string(),
                    layout: layout.map(str::to_string),
                })
                .collect(),
            ..Bench::default()
        }
    }

    fn entry(round: usize, miss: f64, p50: u64, cpus: &[usize]) -> Entry {
        Entry {
            round,
            miss_rate: Some(miss),
            loop_latency_ns: Some(Q4 {
                p50,
                p99: 2 * p50,
                p999: 4 * p50,
                max: 8 * p50,
            }),
            tick_lateness_ns: Some(Q4 {
                p50,
                p99: 2 * p50,
                p999: 4 * p50,
                max: 8 * p50,
            }),
            cpus: Some(cpus.to_vec()),
            ..Entry::default()
        }
    }

    /// The controller table: ctrl-proc's ring layout on the last CPU, then
    /// each Python controller that ran, with its compute time.
    #[test]
    fn the_controller_table_puts_python_beside_ctrl_proc() {
        let mut b = bench(
            1,
            &[
                ("iceoryx2-1khz-ring-cpu0", "", None),
                ("iceoryx2-1khz-ring-cpu1", "", None),
                ("python-pid-1khz", "", None),
            ],
        );
        let compute = |p50| Q4 {
            p50,
            p99: 3 * p50,
            p999: 4 * p50,
            max: 5 * p50,
        };
        b.push(
            "iceoryx2-1khz-ring-cpu1",
            Entry {
                ctrl_compute_ns: Some(compute(2_000)),
                ..entry(1, 0.001, 20_000, &[1])
            },
        );
        b.push(
            "python-pid-1khz",
            Entry {
                ctrl_compute_ns: Some(compute(40_000)),
                ..entry(1, 0.002, 90_000, &[1])
            },
        );
        let t = controller_table(&b);
        let rows: Vec<&str> = t.lines().skip(2).collect();
        assert_eq!(
            rows,
            [
                "| ctrl-proc (Rust) | iceoryx2-1khz-ring-cpu1 | 1 | 20.0 | 40.0 | 2.0 | 6.0 | 0.001000 |",
                "| examples/pid.py | python-pid-1khz | 1 | 90.0 | 180.0 | 40.0 | 120.0 | 0.002000 |",
            ],
            "{t}"
        );
    }

    /// The targets divide each round's figure by the floor of that round on
    /// the CPUs the run used; the verdict is on the median.
    #[test]
    fn targets_are_ratios_to_the_floor_of_the_cpus_used() {
        let fk = floor_key(1000, &[0, 1]);
        let mut b = bench(
            2,
            &[
                ("iceoryx2-1khz", "(defaults)", Some("defaults")),
                (&fk, "cyclictest", None),
            ],
        );
        b.push("iceoryx2-1khz", entry(1, 0.003, 24_000, &[0, 1]));
        b.push("iceoryx2-1khz", entry(2, 0.004, 30_000, &[0, 1]));
        b.push(&fk, entry(1, 0.002, 20_000, &[0, 1]));
        b.push(&fk, entry(2, 0.004, 20_000, &[0, 1]));
        b.push(&floor_key(1000, &[0]), entry(1, 0.0001, 1, &[0]));
        let rows = target_rows(&b);
        assert_eq!(rows[0].ratios, vec![Some(1.5), Some(1.0)]);
        assert_eq!(rows[1].ratios, vec![Some(1.2), Some(1.5)]);
        let t = targets(&b);
        assert!(
            t.contains("| 1 kHz, defaults: miss rate ≤ 1.5 × the floor of the CPUs used | 1.25 × | 1.50 × / 1.00 × | met |"),
            "{t}"
        );
        assert!(t.contains("10 kHz, defaults: miss rate ≤ 2 × the floor of the CPUs used | n/a |"));
        let l = layout_table(&b, 1000);
        assert!(
            l.contains("| defaults | `(defaults)` | 0,1 | 0.300 % / 0.400 % | 0.200 % / 0.400 % | 1.25 × | 24.0 / 30.0 |"),
            "{l}"
        );
        assert_eq!(ratio(Some(0.001), Some(0.0)), Some(f64::INFINITY));
        assert_eq!(ratio(Some(0.0), Some(0.0)), Some(1.0));
    }

    /// The jitter columns: the u-arrival period's standard deviation and
    /// p99 − p50, near a switch / steady; empty for a run whose summary
    /// has none.
    #[test]
    fn jitter_columns_show_what_the_summary_has() {
        use crate::bench::entry::{Jitter, PeriodStats};
        let mut b = bench(1, &[("with", "", None), ("without", "", None)]);
        let steady = PeriodStats {
            p50: 1_000_000,
            p99: 1_020_000,
            stdev: Some(4_000.0),
        };
        b.push(
            "with",
            Entry {
                u_period_ns: Some(Jitter {
                    after_switch: None,
                    steady: Some(steady),
                }),
                ..entry(1, 0.0, 20_000, &[0])
            },
        );
        b.push("without", entry(1, 0.0, 20_000, &[0]));
        let t = table(&b);
        let row = |k: &str| {
            t.lines()
                .find(|l| l.starts_with(&format!("| {k} |")))
                .unwrap_or_default()
                .to_string()
        };
        assert!(row("with").contains("| – / 4.0 | – / 20.0 |"), "{t}");
        assert!(row("without").contains("| 160.0 |  |  | 20.0 |"), "{t}");
    }
}
