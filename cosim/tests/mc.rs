//! `cosim mc`: thread-count independence, path i = `cosim sim --seed S+i`,
//! and the diverged fraction on a stable and on a diverging scenario.

mod common;

use common::{assert_figure, diverging_scenario, scenario, summary_number, TempDir};
use cosim::mc::{self, McConfig};
use std::process::Command;

fn config(
    name: &str,
    seed: Option<u64>,
    duration: Option<f64>,
    paths: u64,
    threads: usize,
) -> McConfig {
    McConfig {
        scenario: scenario(name, seed, duration),
        paths,
        grid: None,
        threads: Some(threads),
        progress: false,
    }
}

fn read(p: &std::path::Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn results_do_not_depend_on_thread_count() {
    let (d1, d2) = (TempDir::new("mc-t1"), TempDir::new("mc-t2"));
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
    cosim::plot::plot_dir(d1.path()).expect("replot");
    assert_figure(d1.path(), "mc");
    let j: serde_json::Value =
        serde_json::from_slice(&read(&d1.path().join("mc.json"))).expect("json");
    assert_eq!(j["paths"], 7);
    assert_eq!(j["seed_first"], 11);
    assert_eq!(j["seed_last"], 17);
    assert!(
        j.get("wall_s").is_none(),
        "wall time must stay out of mc.json"
    );
    let tc = std::fs::read_to_string(d1.path().join("mc_timecourse.csv")).expect("csv");
    assert!(tc.starts_with("t,alive,e_sum_z4,z1_mean,z1_std,z1_q05,z1_q50,z1_q95\n"));
    assert_eq!(tc.lines().count(), 1 + 10, "grid 0.0..0.9 s every 0.1 s");
}

/// Path i of `cosim mc --seed S` is `cosim sim --seed S+i`: same trace hash,
/// same summary numbers, through the binary.
#[test]
fn path_i_equals_cosim_sim_with_seed_s_plus_i() {
    let exe = env!("CARGO_BIN_EXE_cosim");
    let dir = TempDir::new("mc-paths");
    let mc_dir = dir.path().join("mc");
    let st = Command::new(exe)
        .args([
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
        ])
        .arg(&mc_dir)
        .status()
        .expect("run cosim mc");
    assert!(st.success());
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
        let st = Command::new(exe)
            .args([
                "sim",
                "--scenario",
                "example2",
                "--duration",
                "1",
                "--seed",
                &seed.to_string(),
                "--out",
            ])
            .arg(&sim_dir)
            .status()
            .expect("run cosim sim");
        assert!(st.success());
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
    let dir = TempDir::new("mc-paths-div");
    let name = diverging_scenario(dir.path());
    let r = mc::run(&config(&name, Some(5), None, 2, 2)).expect("mc");
    assert_eq!(r.diverged, 2);
    let rows: Vec<&str> = r.paths_csv.lines().skip(1).collect();
    for (i, row) in rows.iter().enumerate() {
        let f: Vec<&str> = row.split(',').collect();
        let s = scenario(&name, Some(5 + i as u64), None);
        let d = dir.path().join(format!("p{i}"));
        let out = cosim::run_in_process(&s, &d).expect("run");
        let hash = mc::hash_trace_csv(&d.join("trace.csv")).expect("hash");
        assert_eq!(f[6], format!("{hash:016x}"));
        assert_eq!(f[3], out.summary.diverged.to_string());
        assert_eq!(f[2], out.summary.steps.to_string());
    }
}

#[test]
fn stable_noise_free_scenario_never_diverges() {
    let r = mc::run(&config("linear1", None, None, 8, 2)).expect("mc");
    assert_eq!(r.diverged, 0);
    assert_eq!(r.json["diverged"]["fraction"], 0.0);
    assert_eq!(r.json["survivors"], 8);
    // Noise-free: every path is the same, so the quantile band is one bin.
    let last = r.timecourse.last().expect("grid");
    assert_eq!(last.alive, 8);
    assert_eq!(last.z1_q05, last.z1_q95);
}

#[test]
fn diverging_scenario_always_diverges() {
    let dir = TempDir::new("mc-div");
    let name = diverging_scenario(dir.path());
    let r = mc::run(&config(&name, None, None, 8, 2)).expect("mc");
    assert_eq!(r.diverged, 8);
    assert_eq!(r.json["diverged"]["fraction"], 1.0);
    assert_eq!(r.json["diverged"]["time"]["count"], 8);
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
    c.grid = Some(0.00015);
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
