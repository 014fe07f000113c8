//! `cosim mc`: thread-count independence, path i = `cosim sim --seed S+i`,
//! the diverged fraction on a stable and on a diverging scenario, and
//! sharded runs merged (`--shard I/N`, `cosim mc-merge`) byte for byte equal
//! to the single run, with one-line errors for bad shard sets.

use crate::common::{
    assert_figure, cosim, cosim_ok, diverging_scenario, s, scenario, summary_number, temp_dir,
};
use cosim::mc::{self, Ensemble, McConfig, Shard};
use std::path::{Path, PathBuf};

fn config(
    name: &str,
    seed: Option<u64>,
    duration: Option<f64>,
    paths: u64,
    threads: usize,
) -> McConfig {
    McConfig {
        scenario: scenario(name, seed, duration),
        world: plant_proc::WorldConfig::default(),
        ensemble: Ensemble {
            paths,
            grid: None,
            threads: Some(threads),
        },
        progress: false,
    }
}

fn read(p: &std::path::Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn results_do_not_depend_on_thread_count() {
    let (d1, d2) = (temp_dir("mc-t1"), temp_dir("mc-t2"));
    let r1 = mc::run(&config("example2", Some(11), Some(1.0), 7, 1)).expect("mc 1 thread");
    let r2 = mc::run(&config("example2", Some(11), Some(1.0), 7, 2)).expect("mc 2 threads");
    mc::write(&r1, d1.path()).expect("write");
    mc::write(&r2, d2.path()).expect("write");
    for f in ["mc.json", "mc_timecourse.csv", "mc_paths.csv"] {
        assert_eq!(
            read(&d1.path().join(f)),
            read(&d2.path().join(f)),
            "{f} differs"
        );
    }
    assert_figure(d1.path(), "mc");
    // `cosim plot` on a Monte Carlo folder redraws the figure.
    std::fs::remove_file(d1.path().join("mc.png")).expect("rm");
    cosim_ok(&["plot", s(d1.path())]);
    assert_figure(d1.path(), "mc");
    // The run-folder plotter names a Monte Carlo folder instead of drawing it.
    let e = cosim::plot::plot_dir(d1.path()).expect_err("not a run folder");
    assert!(format!("{e:#}").contains("Monte Carlo folder"), "{e:#}");
    let j: serde_json::Value =
        serde_json::from_slice(&read(&d1.path().join("mc.json"))).expect("json");
    assert_eq!(j["paths"], 7);
    assert_eq!(j["seed_first"], 11);
    assert_eq!(j["seed_last"], 17);
    assert!(
        j.get("wall_s").is_none(),
        "wall time must stay out of mc.json"
    );
    // Read back through the type it was written with.
    let typed = mc::report::read_mc_json(d1.path()).expect("typed mc.json");
    assert_eq!(typed, r1.json);
    let tc = std::fs::read_to_string(d1.path().join("mc_timecourse.csv")).expect("csv");
    assert!(tc.starts_with("t,alive,e_sum_z4,z1_mean,z1_std,z1_q05,z1_q50,z1_q95\n"));
    assert_eq!(tc.lines().count(), 1 + 10, "grid 0.0..0.9 s every 0.1 s");
}

/// Path i of `cosim mc --seed S` is `cosim sim --seed S+i`: same trace hash,
/// same summary numbers, through the binary.
#[test]
fn path_i_equals_cosim_sim_with_seed_s_plus_i() {
    let dir = temp_dir("mc-paths");
    let mc_dir = dir.path().join("mc");
    cosim_ok(&[
        "mc",
        "--scenario",
        "example2",
        "--paths",
        "3",
        "--seed",
        "40",
        "--duration",
        "1",
        "--threads",
        "2",
        "--quiet",
        "--out",
        s(&mc_dir),
    ]);
    let paths = std::fs::read_to_string(mc_dir.join("mc_paths.csv")).expect("paths");
    let rows: Vec<Vec<String>> = paths
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    assert_eq!(rows.len(), 3);
    for (i, row) in rows.iter().enumerate() {
        let seed = 40 + i as u64;
        assert_eq!(row[0], i.to_string());
        assert_eq!(row[1], seed.to_string());
        let sim_dir = dir.path().join(format!("sim{i}"));
        cosim_ok(&[
            "sim",
            "--scenario",
            "example2",
            "--duration",
            "1",
            "--seed",
            &seed.to_string(),
            "--out",
            s(&sim_dir),
        ]);
        let hash = mc::hash_trace_csv(&sim_dir.join("trace.csv")).expect("hash");
        assert_eq!(row[6], format!("{hash:016x}"), "trace hash of path {i}");
        let s = std::fs::read_to_string(sim_dir.join("summary.json")).expect("summary");
        for (col, key) in [
            (2, "steps"),
            (7, "z1_rms"),
            (8, "z1_max_abs"),
            (9, "max_abs_u"),
            (10, "max_abs_v"),
        ] {
            let a: f64 = row[col].parse().expect("number");
            assert_eq!(Some(a), summary_number(&s, key), "{key} of path {i}");
        }
    }
}

/// The same check in-process, on a diverging scenario (the hash covers the
/// rows written before the divergence).
#[test]
fn path_i_equals_run_in_process_when_diverging() {
    let dir = temp_dir("mc-paths-div");
    let name = diverging_scenario(dir.path());
    let r = mc::run(&config(&name, Some(5), None, 2, 2)).expect("mc");
    assert_eq!(r.json.diverged.count, 2);
    let rows: Vec<&str> = r.paths_csv.lines().skip(1).collect();
    for (i, row) in rows.iter().enumerate() {
        let f: Vec<&str> = row.split(',').collect();
        let s = scenario(&name, Some(5 + i as u64), None);
        let d = dir.path().join(format!("p{i}"));
        let out = cosim::run_in_process(&s, &plant_proc::WorldConfig::default(), &d).expect("run");
        let hash = mc::hash_trace_csv(&d.join("trace.csv")).expect("hash");
        assert_eq!(f[6], format!("{hash:016x}"));
        assert_eq!(f[3], out.summary.diverged.to_string());
        assert_eq!(f[2], out.summary.steps.to_string());
    }
}

#[test]
fn stable_noise_free_scenario_never_diverges() {
    let r = mc::run(&config("linear1", None, None, 8, 2)).expect("mc");
    assert_eq!(r.json.diverged.count, 0);
    assert_eq!(r.json.diverged.fraction, 0.0);
    assert_eq!(r.json.survivors, 8);
    // Noise-free: every path is the same, so the quantile band is one bin.
    let last = r.timecourse.last().expect("grid");
    assert_eq!(last.alive, 8);
    assert_eq!(last.z1_q05, last.z1_q95);
}

#[test]
fn diverging_scenario_always_diverges() {
    let dir = temp_dir("mc-div");
    let name = diverging_scenario(dir.path());
    let r = mc::run(&config(&name, None, None, 8, 2)).expect("mc");
    assert_eq!(r.json.diverged.count, 8);
    assert_eq!(r.json.diverged.fraction, 1.0);
    assert_eq!(r.json.diverged.time.count, 8);
    mc::write(&r, dir.path()).expect("write");
    assert_figure(dir.path(), "mc");
}

#[test]
fn bad_arguments_are_errors() {
    assert!(
        mc::run(&config("linear1", None, None, 0, 1)).is_err(),
        "0 paths"
    );
    let mut c = config("linear1", None, None, 2, 1);
    c.ensemble.grid = Some(0.00015);
    assert!(mc::run(&c).is_err(), "grid not a multiple of dt");
    let c = config("linear1", Some(u64::MAX), None, 2, 1);
    assert!(mc::run(&c).is_err(), "seed overflow");
}

#[test]
fn histogram_quantiles_are_close() {
    let mut h = vec![0u32; mc::HIST_BINS];
    let vals: Vec<f64> = (0..1000).map(|i| -1.0 + 2.0 * i as f64 / 999.0).collect();
    for v in &vals {
        h[mc::hist_bin(*v)] += 1;
    }
    for (q, want) in [(0.05, -0.9), (0.5, 0.0), (0.95, 0.9)] {
        let got = mc::hist_quantile(&h, 1000, q).expect("quantile");
        assert!((got - want).abs() < 0.01, "q{q}: {got} vs {want}");
    }
    assert_eq!(mc::hist_quantile(&h, 0, 0.5), None);
    assert_eq!(mc::sorted_quantile(&[1.0, 2.0, 3.0, 4.0], 0.5), Some(2.5));
}

/// The files a merge must reproduce byte for byte.
const MERGED: [&str; 3] = ["mc.json", "mc_timecourse.csv", "mc_paths.csv"];

/// Through the binary: 9 paths of example2 (1 s) split into N shards, run
/// with 1 or 2 threads, merged in reverse order, equal the single run for
/// N = 1, 3, 7 and 12 (three shards with no path).
#[test]
fn sharded_runs_merge_to_the_single_run() {
    let dir = temp_dir("mc-shards");
    let run = [
        "mc",
        "--scenario",
        "example2",
        "--duration",
        "1",
        "--seed",
        "11",
    ];
    let run = |extra: &[&str]| {
        let mut a: Vec<&str> = run.to_vec();
        a.extend_from_slice(&["--paths", "9", "--quiet"]);
        a.extend_from_slice(extra);
        cosim_ok(&a);
    };
    let single = dir.path().join("single");
    run(&["--threads", "2", "--out", s(&single)]);
    for n in [1u64, 3, 7, 12] {
        let mut shards: Vec<PathBuf> = Vec::new();
        for i in 1..=n {
            let d = dir.path().join(format!("n{n}-shard{i}"));
            let threads = if i % 2 == 0 { "2" } else { "1" };
            let spec = format!("{i}/{n}");
            run(&["--threads", threads, "--shard", &spec, "--out", s(&d)]);
            assert!(d.join("mc_partial.json").is_file());
            assert!(!d.join("mc.json").exists(), "a shard writes no report");
            shards.push(d);
        }
        shards.reverse();
        let merged = dir.path().join(format!("merged{n}"));
        let mut a = vec!["mc-merge"];
        a.extend(shards.iter().map(|p| s(p)));
        a.extend(["--out", s(&merged)]);
        let out = cosim_ok(&a);
        assert!(out.contains("merged from"), "{out}");
        for f in MERGED {
            assert_eq!(
                read(&single.join(f)),
                read(&merged.join(f)),
                "{f} of {n} shards differs from the single run"
            );
        }
        assert_figure(&merged, "mc");
    }
}

/// In-process, on a scenario where every path diverges: divergence times
/// and signals merge too.
#[test]
fn sharded_diverging_runs_merge_to_the_single_run() {
    let dir = temp_dir("mc-shards-div");
    let name = diverging_scenario(dir.path());
    let cfg = config(&name, Some(3), None, 5, 2);
    let single = dir.path().join("single");
    mc::write(&mc::run(&cfg).expect("mc"), &single).expect("write");
    let mut shards = Vec::new();
    for i in 1..=3 {
        let d = dir.path().join(format!("shard{i}"));
        let r = mc::run_shard(&cfg, Shard::new(i, 3).expect("shard")).expect("shard run");
        r.write(&d).expect("write shard");
        shards.push(d);
    }
    let merged = mc::merge(&shards).expect("merge");
    assert_eq!(merged.json.diverged.count, 5);
    let out = dir.path().join("merged");
    mc::write(&merged, &out).expect("write");
    for f in MERGED {
        assert_eq!(read(&single.join(f)), read(&out.join(f)), "{f} differs");
    }
}

/// Shards of 4 paths of example2 (0.3 s) with `seed` and `noise`, in
/// `dir/tag-shardI`.
fn make_shards(dir: &Path, tag: &str, seed: u64, noise: f64, count: u64) -> Vec<PathBuf> {
    let mut cfg = config("example2", Some(seed), Some(0.3), 4, 1);
    cfg.scenario = cosim::load_scenario(
        "example2",
        &shared_types::Overrides {
            seed: Some(seed),
            duration: Some(0.3),
            noise_scale: Some(noise),
            ..Default::default()
        },
    )
    .expect("scenario");
    (1..=count)
        .map(|i| {
            let d = dir.join(format!("{tag}-shard{i}"));
            let r = mc::run_shard(&cfg, Shard::new(i, count).expect("shard")).expect("shard run");
            r.write(&d).expect("write shard");
            d
        })
        .collect()
}

/// The error of merging `dirs`, checked to be one line.
fn merge_error(dirs: &[PathBuf]) -> String {
    let e = match mc::merge(dirs) {
        Ok(_) => panic!("merge of {dirs:?} succeeded"),
        Err(e) => format!("{e:#}"),
    };
    assert!(!e.contains('\n'), "not one line: {e}");
    e
}

#[test]
fn merge_refuses_bad_shard_sets() {
    let dir = temp_dir("mc-merge-bad");
    let a = make_shards(dir.path(), "a", 7, 1.0, 2);
    let b = make_shards(dir.path(), "seed8", 8, 1.0, 2);
    let c = make_shards(dir.path(), "noise", 7, 0.5, 2);
    let d = make_shards(dir.path(), "three", 7, 1.0, 3);
    assert!(mc::merge(&a).is_ok());

    let e = merge_error(&a[..1]);
    assert!(e.contains("missing 1 of 2 shards: 2"), "{e}");
    let e = merge_error(&[a[0].clone(), a[0].clone(), a[1].clone()]);
    assert!(e.contains("shard 1 given twice"), "{e}");
    let e = merge_error(&[a[0].clone(), b[1].clone()]);
    assert!(e.contains("different seeds"), "{e}");
    let e = merge_error(&[a[0].clone(), c[1].clone()]);
    assert!(e.contains("different scenarios"), "{e}");
    let e = merge_error(&[a[0].clone(), d[1].clone(), d[2].clone()]);
    assert!(e.contains("different shard counts"), "{e}");
    let e = merge_error(&[a[0].clone(), dir.path().to_path_buf()]);
    assert!(e.contains("mc_partial.json not found"), "{e}");
    let e = merge_error(&[]);
    assert!(e.contains("no shard folders"), "{e}");

    // Malformed files: cut short, not JSON, and well-formed JSON whose
    // numbers disagree with each other.
    let partial = a[1].join("mc_partial.json");
    let text = std::fs::read_to_string(&partial).expect("read");
    let bad = dir.path().join("bad");
    std::fs::create_dir_all(&bad).expect("mkdir");
    let bad_file = bad.join("mc_partial.json");
    let pair = [a[0].clone(), bad.clone()];
    std::fs::write(&bad_file, &text[..text.len() / 2]).expect("write");
    assert!(merge_error(&pair).contains("malformed partial file"));
    std::fs::write(&bad_file, "not json").expect("write");
    assert!(merge_error(&pair).contains("malformed partial file"));
    std::fs::write(
        &bad_file,
        text.replacen("\"alive\":[2,", "\"alive\":[1,", 1),
    )
    .expect("write");
    let e = merge_error(&pair);
    assert!(e.contains("z1_hist[0] counts 2 values"), "{e}");
    std::fs::write(&bad_file, text.replacen("\"index\":2", "\"index\":3", 1)).expect("write");
    let e = merge_error(&pair);
    assert!(e.contains("shard 3/2"), "{e}");

    // Through the binary: a non-zero exit and one line on stderr, no panic.
    let (code, _, err) = cosim(&[
        "mc-merge",
        s(&a[0]),
        s(&bad),
        "--out",
        s(&dir.path().join("m")),
    ]);
    assert_ne!(code, Some(0));
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.starts_with("cosim: ") && !err.contains("panicked"),
        "{err}"
    );
    let (code, _, err) = cosim(&["mc", "--paths", "2", "--shard", "3/2", "--quiet"]);
    assert!(code != Some(0) && err.contains("1 ≤ I ≤ N"), "{err}");
}

#[test]
fn shard_ranges_cover_the_paths_once() {
    for paths in [1u64, 2, 9, 10, 1000] {
        for count in [1u64, 2, 3, 7, 12] {
            let mut next = 0;
            for i in 1..=count {
                let (first, end) = Shard::new(i, count).expect("shard").range(paths);
                assert_eq!(first, next, "{i}/{count} of {paths}");
                assert!(end >= first);
                next = end;
            }
            assert_eq!(next, paths);
        }
    }
    for bad in ["0/3", "4/3", "1/0", "a/b", "3", ""] {
        assert!(bad.parse::<Shard>().is_err(), "{bad}");
    }
    assert_eq!(
        "2/8".parse::<Shard>().expect("2/8"),
        Shard::new(2, 8).expect("2/8")
    );
}

/// Exact sums: the same value whatever the order and grouping, and the
/// stored expansion adds back to the same value.
#[test]
fn exact_sums_do_not_depend_on_order_or_grouping() {
    use mc::stats::ExactSum;
    let values: Vec<f64> = (0..2000)
        .map(|i| {
            let x = ((i * 7919) % 1009) as f64 / 1009.0 - 0.5;
            x * 10f64.powi((i % 37) - 18)
        })
        .collect();
    let sum = |vals: &mut dyn Iterator<Item = f64>| {
        let mut s = ExactSum::default();
        vals.for_each(|v| s.add(v));
        s
    };
    let forward = sum(&mut values.iter().copied()).value();
    let backward = sum(&mut values.iter().rev().copied()).value();
    assert_eq!(forward.to_bits(), backward.to_bits());
    let mut merged = ExactSum::default();
    for chunk in values.chunks(333) {
        merged.absorb(&sum(&mut chunk.iter().copied()).state());
    }
    assert_eq!(merged.value().to_bits(), forward.to_bits());
    // 1e16 + 1 − 1e16 is 1, not 0.
    let s = sum(&mut [1e16, 1.0, -1e16].into_iter());
    assert_eq!(s.value(), 1.0);
    let s = sum(&mut [1.0, f64::INFINITY, 2.0].into_iter());
    assert_eq!(s.value(), f64::INFINITY);
    let s = sum(&mut [f64::INFINITY, f64::NEG_INFINITY].into_iter());
    assert!(s.value().is_nan());
    assert_eq!(ExactSum::default().value().to_bits(), 0.0f64.to_bits());
}

/// A PD has no θ̂, ι or z2: the terminal summary of `cosim mc` says n/a
/// for E[Σ z_j⁴] and leaves those finals out, with no NaN on the screen;
/// `cosim sweep` says n/a in its E[Σz⁴] column.
#[test]
fn a_pd_ensemble_prints_no_nan() {
    let dir = temp_dir("mc-pd");
    let base = [
        "--scenario",
        "example2-pd",
        "--paths",
        "2",
        "--duration",
        "0.05",
    ];
    let mc_out = dir.path().join("mc");
    let mut a = vec!["mc"];
    a.extend(base);
    a.extend(["--quiet", "--out", s(&mc_out)]);
    let out = cosim_ok(&a);
    assert!(out.contains("E[Σ z_j^4] = n/a"), "{out}");
    assert!(!out.contains("NaN") && !out.contains("theta1"), "{out}");
    assert!(out.contains("z1_rms_second_half"), "{out}");
    let sweep_out = dir.path().join("sweep");
    let mut a = vec!["sweep"];
    a.extend(base);
    a.extend(["--latency", "none", "--quiet", "--out", s(&sweep_out)]);
    let out = cosim_ok(&a);
    assert!(!out.contains("NaN"), "{out}");
    assert!(
        out.lines()
            .any(|l| l.starts_with("none ") && l.ends_with("n/a")),
        "{out}"
    );
}
