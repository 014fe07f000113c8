//! `linear-pd` (scenarios/linear-pd.toml, docs/MODEL.md §11.3): the double
//! integrator under a discrete PD keeps its closed-form latency margin.
//! `cosim sim --latency const:L` without noise: below the margin the
//! oscillation decays, above it grows. The continuous-time margin is
//! L* = atan(kd·w_c/kp)/w_c with w_c² = (kd² + √(kd⁴ + 4kp²))/2; the sampled
//! loop (input held over a step, derivative one step late) keeps it to
//! 1.5 steps: stable at 354 ms, unstable at 355 ms.

use crate::common::{cosim_ok, s, temp_dir};
use shared_types::record::trace::read_trace;

/// kp, kd of scenarios/linear-pd.toml.
const KP: f64 = 4.0;
const KD: f64 = 2.0;

/// L* [s]: the largest constant latency of the continuous loop
/// s² + (kd s + kp) e^{−sL} = 0.
fn margin() -> f64 {
    let wc = ((KD * KD + (KD.powi(4) + 4.0 * KP * KP).sqrt()) / 2.0).sqrt();
    (KD * wc / KP).atan() / wc
}

/// max |x1| over the last 10 s of a 60 s noise-free run at latency
/// `ms`, over max |x1| over the 10 s before: < 1 decays, > 1 grows.
fn growth(ms: u32) -> f64 {
    let dir = temp_dir(&format!("linear-pd-{ms}"));
    let latency = format!("const:{ms}ms");
    cosim_ok(&[
        "sim",
        "--scenario",
        "linear-pd",
        "--noise-scale",
        "0",
        "--latency",
        &latency,
        "--out",
        s(dir.path()),
    ]);
    let trace = read_trace(&dir.path().join("trace.csv")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(trace.rows.len(), 60_000, "{ms} ms: the whole run");
    let peak = |from: f64, to: f64| {
        trace
            .rows
            .iter()
            .filter(|r| r.t >= from && r.t < to)
            .map(|r| r.x[0].abs())
            .fold(0.0, f64::max)
    };
    peak(50.0, 60.0) / peak(40.0, 50.0)
}

#[test]
fn the_closed_form_margin_is_the_documented_one() {
    let l = margin();
    assert!((l - 0.3556).abs() < 5e-5, "L* = {l}");
}

#[test]
fn below_the_latency_margin_the_loop_is_stable_and_above_it_is_not() {
    let l_ms = margin() * 1e3;
    let below = growth((0.9 * l_ms).round() as u32);
    let above = growth((1.1 * l_ms).round() as u32);
    assert!(below < 0.5, "0.9 L*: growth {below}");
    assert!(above > 2.0, "1.1 L*: growth {above}");
}

#[test]
fn the_sampled_loop_loses_one_and_a_half_steps_of_the_margin() {
    let stable = growth(354);
    let unstable = growth(355);
    assert!(stable < 1.0, "354 ms: growth {stable}");
    assert!(unstable > 1.0, "355 ms: growth {unstable}");
}

/// A PD has none of the paper's diagnostics: its z2, θ̂, ι and v̄ columns
/// are empty in trace.csv (read back as NaN), yd, z1 and v are numbers,
/// and `cosim plot` draws no θ̂ or ι figure for it.
#[test]
fn a_pd_leaves_the_diagnostic_columns_empty_and_gets_no_figures_for_them() {
    let dir = temp_dir("pd-columns");
    cosim_ok(&[
        "sim",
        "--scenario",
        "example2-pd",
        "--duration",
        "0.05",
        "--plot",
        "--out",
        s(dir.path()),
    ]);
    let text = std::fs::read_to_string(dir.path().join("trace.csv")).expect("trace.csv");
    let mut lines = text.lines();
    let names: Vec<&str> = lines.next().expect("header").split(',').collect();
    let row: Vec<&str> = lines.nth(3).expect("row 3").split(',').collect();
    let cell = |name: &str| row[names.iter().position(|n| *n == name).expect(name)];
    for empty in ["z2", "theta1", "theta2", "iota", "vbar"] {
        assert_eq!(cell(empty), "", "{empty}: {row:?}");
    }
    for number in ["yd", "z1", "v", "u"] {
        assert!(
            cell(number).parse::<f64>().is_ok_and(f64::is_finite),
            "{number}: {row:?}"
        );
    }
    let tr = read_trace(&dir.path().join("trace.csv")).expect("reads back");
    let c = tr.rows[3].ctrl.expect("the controller's sample arrived");
    assert!(c.theta[0].is_nan() && c.iota.is_nan() && c.z[0].is_finite());
    for absent in ["theta1.svg", "theta2.svg", "iota.svg"] {
        assert!(!dir.path().join(absent).exists(), "{absent} drawn");
    }
    for drawn in ["v.svg", "z1.svg", "u.svg"] {
        assert!(dir.path().join(drawn).exists(), "{drawn} missing");
    }
}
