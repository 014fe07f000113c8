//! `cosim sweep`: sweep.json byte-equal for any thread count and read back
//! through its type, each point equal to `cosim mc` at that latency,
//! deadline misses counted as the record counts them, statistics in memory
//! that does not grow with the paths, measured run folders read, and bad
//! input refused in one line with a non-zero exit.

use crate::common::{assert_figure, cosim, cosim_ok, s, scenario, temp_dir};
use cosim::mc::{self, Ensemble, McConfig, PathFold};
use cosim::sweep::stats::PointStats;
use plant_proc::WorldConfig;
use shared_types::record::hist::HistStats;
use shared_types::record::summary::{HygieneReport, Latencies, RealtimeStats};
use shared_types::record::{RunMode, Summary};
use std::path::Path;

/// A real-time run folder as `cosim launch --mode realtime` leaves it, as
/// far as the sweep reads it: an in-process run of example2 whose summary
/// is given the real-time statistics of a 10 kHz loop (p50 30 µs, p99
/// 80 µs, 5 % misses).
fn fake_realtime_run(dir: &Path) {
    cosim_ok(&["sim", "--duration", "0.05", "--out", s(dir)]);
    let mut sum = Summary::read(dir).expect("summary");
    sum.mode = RunMode::Realtime;
    sum.timing.deadline_misses = sum.steps / 20;
    sum.timing.miss_rate = sum.timing.deadline_misses as f64 / sum.steps as f64;
    sum.realtime = Some(RealtimeStats {
        latency: Latencies {
            loop_latency_ns: HistStats {
                p50: 30_000,
                p99: 80_000,
                count: sum.steps,
                ..HistStats::default()
            },
            ..Latencies::default()
        },
        period_ns: 100_000,
        rate_hz: 10_000.0,
        rate_scale: 10.0,
        spin_us: 0,
        real_time_factor: 10.0,
        after_switch_window_s: 0.005,
        alloc: None,
        rt: HygieneReport::default(),
    });
    sum.write(dir).expect("write summary");
}

const SPECS: [&str; 4] = [
    "none",
    "const:1500us",
    "uniform:200us:600us",
    "none,loss:0.3",
];

fn sweep_args<'a>(out: &'a str, threads: &'a str, measured: &'a str) -> Vec<&'a str> {
    let mut a = vec![
        "sweep",
        "--scenario",
        "example2",
        "--paths",
        "5",
        "--seed",
        "3",
        "--duration",
        "0.6",
        "--threads",
        threads,
        "--quiet",
        "--measured",
        measured,
        "--out",
        out,
    ];
    for l in SPECS {
        a.extend(["--latency", l]);
    }
    a
}

#[test]
fn sweep_json_does_not_depend_on_thread_count() {
    let dir = temp_dir("sweep-threads");
    let rt = dir.path().join("rt");
    fake_realtime_run(&rt);
    let (d1, d2) = (dir.path().join("t1"), dir.path().join("t2"));
    for (d, t) in [(&d1, "1"), (&d2, "2")] {
        let out = cosim_ok(&sweep_args(s(d), t, s(&rt)));
        assert!(out.contains("const:1500us"), "{out}");
    }
    let a = std::fs::read(d1.join("sweep.json")).expect("sweep.json");
    let b = std::fs::read(d2.join("sweep.json")).expect("sweep.json");
    assert!(a == b, "sweep.json differs between 1 and 2 threads");
    assert_figure(&d1, "sweep");
    let j = cosim::sweep::read_sweep_json(&d1).expect("typed sweep.json");
    assert_eq!(j.points.len(), SPECS.len());
    assert_eq!(
        (j.paths, j.seed_base, j.actuation.name()),
        (5, 3, "arrival")
    );
    // Written and read through the same type: the same bytes again.
    let again = serde_json::to_string_pretty(&j).expect("serialise") + "\n";
    assert_eq!(again.as_bytes(), &a[..]);
    let m = &j.measured[0];
    assert_eq!((m.rate_label().as_str(), m.period_ns), ("10 kHz", 100_000));
    assert!((m.loop_latency_p50_periods - 0.3).abs() < 1e-12);
    assert!((m.loop_latency_p99_periods - 0.8).abs() < 1e-12);
    // Points as the models say: no misses below a period, every step
    // missed at 1.5 dt, about 30 % with 30 % loss.
    let rate = |i: usize| j.points[i].misses.rate;
    assert_eq!((rate(0), rate(1), rate(2)), (0.0, 1.0, 0.0));
    assert!((rate(3) - 0.3).abs() < 0.05, "{}", rate(3));
    assert_eq!(j.points[2].delay_mean_dt, 0.4);
    // `cosim plot` redraws a sweep folder from sweep.json.
    std::fs::remove_file(d1.join("sweep.png")).expect("rm");
    cosim_ok(&["plot", s(&d1)]);
    assert_figure(&d1, "sweep");
}

/// Each point is the Monte Carlo at its latency: the same paths, the same
/// exact sums.
#[test]
fn a_point_equals_cosim_mc_at_its_latency() {
    let sc = scenario("example2", Some(7), Some(0.5));
    let spec: shared_types::latency::LatencySpec = "const:2ms,loss:0.1".parse().expect("spec");
    let cfg = cosim::sweep::SweepConfig {
        scenario: sc.clone(),
        actuation: shared_types::latency::Actuation::Arrival,
        latencies: vec![spec.clone()],
        ensemble: Ensemble {
            paths: 4,
            grid: None,
            threads: Some(2),
        },
        measured: Vec::new(),
        progress: false,
    };
    let sw = cosim::sweep::run(&cfg).expect("sweep");
    let p = &sw.json.points[0];
    let m = mc::run(&McConfig {
        scenario: sc,
        world: WorldConfig {
            actuation: Some(shared_types::latency::Actuation::Arrival),
            latency: spec,
        },
        ensemble: Ensemble {
            threads: Some(1),
            ..cfg.ensemble
        },
        progress: false,
    })
    .expect("mc");
    assert_eq!(p.diverged.count, m.json.diverged.count);
    let (a, b) = (
        p.z1_rms_second_half.summary.as_ref().expect("sweep z1"),
        m.json
            .finals
            .z1_rms_second_half
            .summary
            .as_ref()
            .expect("mc z1"),
    );
    assert_eq!((a.mean, a.min, a.max), (b.mean, b.min, b.max));
    // The sweep's std is from streamed sums, the Monte Carlo's two-pass.
    let (sa, sb) = (a.std.expect("std"), b.std.expect("std"));
    assert!((sa - sb).abs() <= 1e-12 * sb, "{sa} vs {sb}");
    assert_eq!(p.e_sum_z4.max, m.json.timecourse.e_sum_z4_max);
    assert_eq!(
        p.e_sum_z4.mean_second_half,
        m.json.timecourse.e_sum_z4_mean_second_half
    );
    assert_eq!(
        p.e_sum_z4.last,
        m.json.timecourse.last.as_ref().and_then(|r| r.e_sum_z4)
    );
    assert_eq!(p.misses.per_path.count, 4);
}

/// A path's deadline misses are the `deadline_misses` of its recorded run.
#[test]
fn misses_are_counted_as_the_record_counts_them() {
    let dir = temp_dir("sweep-misses");
    for (i, spec) in ["none,loss:0.25", "uniform:500us:1500us", "const:3ms"]
        .iter()
        .enumerate()
    {
        let sc = scenario("example2", Some(5), Some(0.3));
        let world = WorldConfig {
            actuation: Some(shared_types::latency::Actuation::Arrival),
            latency: spec.parse().expect("spec"),
        };
        let p = mc::run_path(&sc, &world, 0, 100).expect("path");
        let out = dir.path().join(format!("run{i}"));
        let r = cosim::run_in_process(&sc, &world, &out).expect("run");
        assert_eq!(p.misses, r.summary.timing.deadline_misses, "{spec}");
        assert!(p.misses > 0, "{spec}");
    }
}

/// The accumulator keeps no per-path value: its size is set by the grid
/// when it is made and stays the same after 1 or 20,000 paths.
#[test]
fn point_statistics_do_not_grow_with_paths() {
    let sc = scenario("example2", Some(1), Some(0.2));
    let world = WorldConfig {
        actuation: Some(shared_types::latency::Actuation::Arrival),
        latency: "const:1500us,loss:0.2".parse().expect("spec"),
    };
    let p = mc::run_path(&sc, &world, 0, 10).expect("path");
    let mut diverged = p.clone();
    diverged.divergence = Some(shared_types::Divergence {
        k: 100,
        t: 0.1,
        signal: shared_types::record::Signal::V,
        value: Some(1e7),
    });
    let mut st = PointStats::new(21);
    let empty = st.heap_bytes();
    st.fold(&p);
    let one = st.heap_bytes();
    for i in 0..20_000 {
        st.fold(if i % 3 == 0 { &diverged } else { &p });
    }
    assert_eq!(st.paths(), 20_001);
    assert_eq!((empty, one), (st.heap_bytes(), st.heap_bytes()));
    assert!(st.heap_bytes() < 100_000, "{} bytes", st.heap_bytes());
    assert_eq!(
        PointStats::new(21).heap_bytes(),
        empty,
        "fixed by the grid alone"
    );
}

/// One line on stderr, exit 1, no panic.
fn assert_one_line_error(args: &[&str], what: &str) -> String {
    let (code, _, err) = cosim(args);
    assert_eq!(code, Some(1), "{what}: exit {code:?}, stderr {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{what}: {err}");
    assert!(err.starts_with("cosim: "), "{what}: {err}");
    assert!(!err.contains("panicked"), "{what}: {err}");
    err
}

#[test]
fn bad_input_is_one_line_and_non_zero() {
    let dir = temp_dir("sweep-bad");
    let out = dir.path().join("out");
    let bad_hgrm = dir.path().join("bad.hgrm");
    std::fs::write(&bad_hgrm, "not a histogram\n").expect("write");
    let no_summary = dir.path().join("empty");
    std::fs::create_dir_all(&no_summary).expect("mkdir");
    let bad_summary = dir.path().join("bad-summary");
    std::fs::create_dir_all(&bad_summary).expect("mkdir");
    std::fs::write(bad_summary.join("summary.json"), "{\"scenario\": 3}\n").expect("write");
    let in_process = dir.path().join("in-process");
    cosim_ok(&[
        "sim",
        "--duration",
        "0.05",
        "--seed",
        "1",
        "--out",
        s(&in_process),
    ]);
    let hgrm_missing = format!("hgrm:{}", dir.path().join("absent.hgrm").display());
    let hgrm_bad = format!("hgrm:{}", bad_hgrm.display());
    let replay = format!("replay:{}", in_process.display());
    let base = [
        "sweep",
        "--duration",
        "0.05",
        "--paths",
        "2",
        "--quiet",
        "--out",
        s(&out),
    ];
    let with = |extra: &[&str]| -> Vec<String> {
        base.iter()
            .chain(extra)
            .map(|x| x.to_string())
            .collect::<Vec<_>>()
    };
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            with(&["--latency", "const:-1us"]),
            "must be a finite number",
        ),
        (with(&["--latency", "uniform:5:1"]), "needs a unit"),
        (with(&["--latency", "uniform:5us:1us"]), "above MAX"),
        (with(&["--latency", "const:1ms,loss:1.5"]), "probability"),
        (
            with(&["--latency", "none", "--latency", "sometimes"]),
            "expected none",
        ),
        (with(&["--latency", &hgrm_missing]), "cannot read"),
        (with(&["--latency", &hgrm_bad]), "not an hgrm row"),
        (
            with(&["--latency", &replay]),
            "a replay is one recorded run",
        ),
        (
            with(&["--latency", "none", "--measured", s(&no_summary)]),
            "cannot read",
        ),
        (
            with(&["--latency", "none", "--measured", s(&bad_summary)]),
            "is not a summary",
        ),
        (
            with(&["--latency", "none", "--measured", s(&in_process)]),
            "not a real-time one",
        ),
        (
            with(&["--latency", "none", "--actuation", "soon"]),
            "--actuation",
        ),
        (with(&["--latency", "none", "--threads", "0"]), "--threads"),
    ];
    for (args, want) in &cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let err = assert_one_line_error(&args, want);
        assert!(err.contains(want), "{want}: {err}");
    }
    let mut zero = with(&["--latency", "none"]);
    zero[4] = "0".into();
    let zero: Vec<&str> = zero.iter().map(String::as_str).collect();
    assert_one_line_error(&zero, "--paths 0");
    assert!(!out.exists(), "nothing written for bad input");
    // A replay of another seed or scenario is refused where replays run.
    for (flag, value) in [("--seed", "2"), ("--scenario", "linear1")] {
        let args = [
            "sim",
            "--duration",
            "0.05",
            flag,
            value,
            "--latency",
            &replay,
            "--out",
            s(&out),
        ];
        let err = assert_one_line_error(&args, flag);
        assert!(
            err.contains("a replay takes them from the run folder"),
            "{err}"
        );
    }
}
