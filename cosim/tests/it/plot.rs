//! `cosim plot`: figures are produced, non-empty, valid SVG and PNG, for an
//! example run and for diverged runs; bad input gives an error, not a panic.

use crate::common::{assert_figure, assert_valid_png, diverging_scenario, scenario, temp_dir};
use cosim::plot;

/// Figure stems every trace of order n gives.
fn stems(n: usize) -> Vec<String> {
    let mut v: Vec<String> = ["y_yd", "z1", "iota", "sigma", "v", "u", "hysteresis"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    for i in 1..=n {
        v.push(format!("x{i}"));
        v.push(format!("theta{i}"));
    }
    v
}

#[test]
fn example_run_gives_valid_figures() {
    let dir = temp_dir("plot-example2");
    let s = scenario("example2", Some(3), Some(2.0));
    let out =
        cosim::run_in_process(&s, &plant_proc::WorldConfig::default(), dir.path()).expect("run");
    assert!(out.divergence.is_none());
    let files = plot::plot_dir(dir.path()).expect("plot");
    assert_eq!(files.len(), 2 * stems(2).len());
    for stem in stems(2) {
        assert_figure(dir.path(), &stem);
    }
    assert_eq!(
        assert_valid_png(&dir.path().join("y_yd.png")),
        plot::FIG_SIZE
    );
    // Titles name scenario, seed and mode.
    let svg = std::fs::read_to_string(dir.path().join("y_yd.svg")).expect("svg");
    assert!(
        svg.contains("example2 · seed 3 · in-process"),
        "title missing"
    );
    assert!(svg.contains("t [s]"), "x axis label missing");
}

#[test]
fn diverged_run_gives_valid_figures() {
    let dir = temp_dir("plot-diverge");
    let src = temp_dir("plot-diverge-src");
    let s = scenario(&diverging_scenario(src.path()), None, None);
    let out =
        cosim::run_in_process(&s, &plant_proc::WorldConfig::default(), dir.path()).expect("run");
    assert!(
        out.divergence.is_some(),
        "the diverge scenario must diverge"
    );
    plot::plot_dir(dir.path()).expect("plot");
    for stem in stems(1) {
        assert_figure(dir.path(), &stem);
    }
    let svg = std::fs::read_to_string(dir.path().join("x1.svg")).expect("svg");
    assert!(svg.contains("DIVERGED"));
}

/// A run that diverged before its first row: a header-only trace.
#[test]
fn zero_and_one_row_traces_give_valid_figures() {
    let dir = temp_dir("plot-rows");
    let s = scenario("example1", None, Some(0.01));
    cosim::run_in_process(&s, &plant_proc::WorldConfig::default(), dir.path()).expect("run");
    let text = std::fs::read_to_string(dir.path().join("trace.csv")).expect("trace");
    let mut lines = text.lines();
    let header = lines.next().expect("header").to_string();
    let first = lines.next().expect("row 0").to_string();
    let summary = std::fs::read_to_string(dir.path().join("summary.json")).expect("summary");
    let summary = summary
        .replace("\"diverged\": false", "\"diverged\": true")
        .replace("\"diverged_at\": null", "\"diverged_at\": 0.0")
        .replace("\"diverged_signal\": null", "\"diverged_signal\": \"x1\"");
    for (tag, body) in [
        ("0", header.clone() + "\n"),
        ("1", format!("{header}\n{first}\n")),
    ] {
        let d = temp_dir(&format!("plot-rows-{tag}"));
        std::fs::write(d.path().join("trace.csv"), body).expect("write");
        std::fs::write(d.path().join("summary.json"), &summary).expect("write");
        plot::plot_dir(d.path()).expect("plot");
        for stem in stems(3) {
            assert_figure(d.path(), &stem);
        }
    }
}

#[test]
fn realtime_hgrm_files_give_percentile_plots() {
    let dir = temp_dir("plot-hgrm");
    let s = scenario("example2", None, Some(0.5));
    cosim::run_in_process(&s, &plant_proc::WorldConfig::default(), dir.path()).expect("run");
    let hgrm = "       Value     Percentile TotalCount 1/(1-Percentile)

       1.000 0.000000000000          1           1.00
       2.000 0.500000000000        500           2.00
       3.000 0.900000000000        900          10.00
      20.000 0.999000000000        999        1000.00
      50.000 1.000000000000       1000
#[Mean    =        2.000, StdDeviation   =        1.000]
#[Max     =       50.000, Total count    =         1000]
#[Buckets =           27, SubBuckets     =         2048]
";
    std::fs::write(dir.path().join("ctrl_latency.hgrm"), hgrm).expect("write");
    std::fs::write(dir.path().join("tick_lateness.hgrm"), hgrm).expect("write");
    let h = plot::read_hgrm(&dir.path().join("ctrl_latency.hgrm")).expect("parse");
    assert_eq!(h.dist.rows.len(), 5);
    assert_eq!(h.dist.max, 50.0);
    assert_eq!(h.unit, "µs");
    plot::plot_dir(dir.path()).expect("plot");
    for stem in ["hgrm_ctrl_latency", "hgrm_tick_lateness", "latency"] {
        assert_figure(dir.path(), stem);
    }
}

#[test]
fn hgrm_files_written_by_the_plant_read_back_through_the_plotting_reader() {
    let dir = temp_dir("plot-hgrm-rt");
    let mut h = shared_types::record::hist::LatencyHist::new();
    for v in 1..=2000u64 {
        h.record(v * 997);
    }
    let p = dir.path().join("loop_latency.hgrm");
    h.write_hgrm(&p).expect("write");
    let back = plot::read_hgrm(&p).expect("read");
    let want = h.hgrm();
    assert_eq!(back.name, "loop_latency");
    assert_eq!(back.dist.rows.len(), want.rows.len());
    for (a, b) in back.dist.rows.iter().zip(&want.rows) {
        assert!(
            (a.value - b.value).abs() <= 5e-4,
            "{} vs {}",
            a.value,
            b.value
        );
        // The text keeps 12 decimals of the percentile.
        assert!((a.percentile - b.percentile).abs() < 1e-12);
        assert_eq!(a.total, b.total);
    }
    assert_eq!(back.dist.count, 2000);
    assert!((back.dist.max - h.stats().max as f64 / 1000.0).abs() < 1e-3);
}

#[test]
fn bad_input_is_an_error() {
    let missing = std::env::temp_dir().join("cosim-test-no-such-dir");
    assert!(plot::plot_dir(&missing).is_err());
    let dir = temp_dir("plot-bad");
    assert!(plot::plot_dir(dir.path()).is_err(), "no trace.csv");
    std::fs::write(dir.path().join("trace.csv"), "a,b,c\n1,2,3\n").expect("write");
    let e = plot::plot_dir(dir.path()).expect_err("bad header");
    assert!(format!("{e:#}").contains("header"));
    let header = shared_types::record::trace::header(1);
    std::fs::write(
        dir.path().join("trace.csv"),
        format!("{header}\n0,0,1,0.5\n"),
    )
    .expect("write");
    let e = plot::plot_dir(dir.path()).expect_err("short row");
    assert!(format!("{e:#}").contains("line 2"), "{e:#}");
    std::fs::write(dir.path().join("trace.csv"), format!("{header}\n")).expect("write");
    std::fs::write(dir.path().join("summary.json"), "{not json").expect("write");
    assert!(
        plot::plot_dir(dir.path()).is_err(),
        "malformed summary.json"
    );
}

#[test]
fn decimation_is_bounded_and_keeps_extremes() {
    let n = 400_000;
    let t: Vec<f64> = (0..n).map(|k| k as f64 * 1e-4).collect();
    let mut y: Vec<f64> = t.iter().map(|t| t.sin()).collect();
    y[123_457] = 50.0; // a one-sample spike
    y[300_001] = -70.0;
    let d = plot::decimate_minmax(&t, &y, plot::MAX_POINTS);
    assert!(d.len() <= plot::MAX_POINTS);
    assert!(d.iter().any(|p| p.1 == 50.0));
    assert!(d.iter().any(|p| p.1 == -70.0));
    assert!(d.windows(2).all(|w| w[0].0 < w[1].0), "time order kept");
    let c = plot::decimate_curve(&y, &t, 5000);
    assert!(c.len() <= 5000);
    assert!(plot::decimate_minmax(&[], &[], 10).is_empty());
}
