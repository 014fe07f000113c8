//! Checks of the Bouc–Wen actuator model (docs/MODEL.md §6) through
//! its public API, for both methods: the closed form (n = 1, 2 with β ≥ 0,
//! the default there) and RK4 (other n, β < 0, or chosen with
//! [`BoucWen::with_method`]). The closed form's accuracy per branch is
//! checked in `bouc_wen_exact.rs`.
#![allow(clippy::unwrap_used)]

use crate::common::{params, refuses_non_finite};
use hysteresis_proc::{integrate_increment, BoucWen, BoucWenError, BoucWenParams, Method};
use rand::{RngExt, SeedableRng};
use rand_pcg::Lcg128Xsl64;

/// The parameter sets exercised: Example 2, Example 1 (β < χ), n = 1, a
/// negative χ (all closed form), a non-integer n, a negative β (both RK4).
fn param_sets() -> Vec<BoucWenParams> {
    vec![
        params(2.0, 1.0, 2.0),
        params(1.0, 2.0, 2.0),
        params(1.0, 0.5, 1.0),
        params(2.0, -1.0, 2.0),
        params(1.0, 0.5, 3.5),
        params(-0.5, 1.5, 2.0),
    ]
}

/// Models for `p`: its default method, and RK4 when that is not the default.
fn models(p: BoucWenParams) -> Vec<BoucWen> {
    let mut out = vec![BoucWen::new(p)];
    if out[0].method() != Method::Rk4 {
        out.push(BoucWen::with_method(p, Method::Rk4).unwrap());
    }
    out
}

/// A converged integration: RK4 pieces of 1e-3·bound (at least 1000).
fn converged(s0: f64, dv: f64, p: &BoucWenParams) -> f64 {
    let b = p.bound();
    let pieces = ((dv.abs() / (1e-3 * b)).ceil() as u32).max(1000);
    integrate_increment(s0, dv, p, pieces)
}

#[test]
fn bound_respected_for_any_input() {
    for (idx, base) in param_sets().into_iter().enumerate() {
        for (max_pieces, mut bw) in [100_000u32, 3].into_iter().flat_map(|max_pieces| {
            models(BoucWenParams { max_pieces, ..base })
                .into_iter()
                .map(move |bw| (max_pieces, bw))
        }) {
            let p = *bw.params();
            let method = bw.method();
            let b = bw.bound();
            let mut rng = Lcg128Xsl64::seed_from_u64(42 + idx as u64);
            let mut v = 0.0f64;
            for k in 0..20_000 {
                // log-uniform magnitude 1e-9 .. 1e3, sometimes far larger
                let mag = if k % 997 == 0 {
                    10f64.powf(3.0 + 9.0 * rng.random::<f64>())
                } else {
                    10f64.powf(-9.0 + 12.0 * rng.random::<f64>())
                };
                let dv = if rng.random::<f64>() < 0.5 { -mag } else { mag };
                // keep v moderate so Δv stays finite
                v = if (v + dv).abs() > 1e13 { 0.0 } else { v + dv };
                let out = bw.step(v).unwrap();
                assert!(
                    out.varsigma.is_finite() && out.varsigma.abs() <= b,
                    "set {idx} {method:?}, cap {max_pieces}, step {k}: varsigma {} bound {b}",
                    out.varsigma
                );
                assert!(out.u.is_finite());
                assert_eq!(out.u, p.mu1 * v + p.mu2 * out.varsigma);
            }
            match method {
                Method::Rk4 if max_pieces == 3 => {
                    assert!(bw.cap_hits() > 0, "cap 3 must be hit");
                }
                Method::Rk4 => {}
                Method::Exact => assert_eq!(bw.cap_hits(), 0, "no cap for the closed form"),
            }
        }
    }
}

#[test]
fn cap_hits_counted() {
    // RK4 by default (n = 3, β < 0) and by choice (n = 2)
    let rk4 = |p: BoucWenParams| {
        let p = BoucWenParams {
            max_pieces: 10,
            ..p
        };
        BoucWen::with_method(p, Method::Rk4).unwrap()
    };
    for mut bw in [
        rk4(params(2.0, 1.0, 3.0)),
        rk4(params(-0.5, 1.5, 2.0)),
        rk4(params(2.0, 1.0, 2.0)),
    ] {
        let b = bw.bound();
        // 10 pieces of 0.05·b cover 0.5·b: a Δv of 0.4·b is not capped
        bw.step(0.4 * b).unwrap();
        assert_eq!(bw.cap_hits(), 0);
        assert_eq!(bw.last_pieces(), 8);
        bw.step(0.4 * b + 300.0).unwrap();
        assert_eq!(bw.cap_hits(), 1);
        assert_eq!(bw.last_pieces(), 10);
    }
    // the closed form has no pieces, hence no cap
    let mut bw = BoucWen::new(BoucWenParams {
        max_pieces: 10,
        ..params(2.0, 1.0, 2.0)
    });
    assert_eq!(bw.method(), Method::Exact);
    bw.step(0.4 * bw.bound()).unwrap();
    bw.step(300.0).unwrap();
    assert_eq!((bw.cap_hits(), bw.last_pieces()), (0, 0));
}

#[test]
fn slow_sinusoid_traces_a_closed_loop() {
    for mut bw in param_sets().into_iter().flat_map(models) {
        let period = 2000usize;
        let amp = 5.0;
        let w = 2.0 * std::f64::consts::PI / period as f64;
        let mut vs = Vec::new();
        let mut us = Vec::new();
        for k in 0..4 * period {
            let v = amp * (w * k as f64).sin();
            let out = bw.step(v).unwrap();
            vs.push(out.varsigma);
            us.push(out.u);
        }
        // the loop must actually be hysteretic: at v = 0 (k = P/2 and P) the
        // ascending and descending branches differ. Not for β < 0: there
        // c₋ = χ − β > β + χ, so on reversal dς/dv pushes ς further out at
        // the bound and the clamp holds ς there (ς is constant once
        // saturated; only the periodicity below is checked).
        let gap = (vs[2 * period + period / 2] - vs[3 * period]).abs();
        let p = bw.params();
        let what = format!("beta {} chi {} n {} {:?}", p.beta, p.chi, p.n, bw.method());
        assert!(gap > 0.1 || p.beta < 0.0, "{what}: gap {gap}");
        for j in 0..period {
            let (a, b) = (vs[2 * period + j], vs[3 * period + j]);
            assert!(
                (a - b).abs() < 1e-9,
                "{what} phase {j}: varsigma {a} vs {b}"
            );
            let (a, b) = (us[2 * period + j], us[3 * period + j]);
            assert!((a - b).abs() < 1e-9, "{what} phase {j}: u {a} vs {b}");
        }
    }
}

#[test]
fn step_matches_rk4_with_its_piece_count() {
    for p in [
        params(1.0, 2.0, 2.0),
        params(1.0, 0.5, 1.0),
        params(1.0, 2.0, 3.5),
        params(-0.5, 1.5, 2.0),
    ] {
        let mut bw = BoucWen::with_method(p, Method::Rk4).unwrap();
        let b = bw.bound();
        let mut s = 0.0;
        let mut v_prev = 0.0;
        for (k, v) in [0.3, 0.31, -2.0, 150.0, 150.0, -149.0]
            .into_iter()
            .enumerate()
        {
            let dv: f64 = v - v_prev;
            let pieces = (dv.abs() / (0.05 * b)).ceil() as u32;
            let expect = integrate_increment(s, dv, &p, pieces);
            let out = bw.step(v).unwrap();
            assert_eq!(
                out.varsigma.to_bits(),
                expect.to_bits(),
                "n {} sample {k}",
                p.n
            );
            assert_eq!(bw.last_pieces(), pieces);
            s = expect;
            v_prev = v;
        }
    }
}

#[test]
fn increment_integration_converges() {
    let dvs = [
        1e-6, -1e-6, 1e-4, 1e-3, -0.01, 0.03, 0.1, -0.5, 1.0, 3.0, -10.0, 50.0, -100.0, 300.0,
        -300.0,
    ];
    for mut bw in param_sets().into_iter().flat_map(models) {
        let p = *bw.params();
        let b = bw.bound();
        let mut worst = 0.0f64;
        for frac in [-1.0, -0.9, -0.3, 0.0, 0.5, 0.99, 1.0] {
            let s0 = frac * b;
            for dv in dvs {
                bw.set_state(s0, 0.0).unwrap();
                let got = bw.step(dv).unwrap().varsigma;
                let reference = converged(s0, dv, &p);
                worst = worst.max((got - reference).abs());
                assert!(
                    (got - reference).abs() < 1e-5,
                    "beta {} chi {} n {} {:?} s0 {s0} dv {dv}: {got} vs {reference}",
                    p.beta,
                    p.chi,
                    p.n,
                    bw.method()
                );
            }
        }
        eprintln!(
            "beta {} chi {} n {} {:?}: worst per-sample error {worst:.2e}",
            p.beta,
            p.chi,
            p.n,
            bw.method()
        );
    }
}

#[test]
fn error_decreases_as_pieces_grow() {
    for p in param_sets() {
        let b = p.bound();
        for (s0, dv) in [(-0.9 * b, 1.0), (0.0, 3.0 * b), (0.8 * b, -2.0)] {
            let reference = converged(s0, dv, &p);
            // start at pieces of at most 0.5·bound (wider pieces overshoot
            // into the clamp, where the error is not a power of the width)
            let first = (dv.abs() / (0.5 * b)).ceil() as u32;
            // For n = 1 the right-hand side has a kink at ς = 0 (|ς|): a path
            // crossing zero converges only at first order in the width and
            // not monotonically (the kink's position on the grid matters),
            // so allow a 10 % wobble there; smooth cases must strictly drop.
            let slack = if p.n == 1.0 { 1.1 } else { 1.0 };
            let coarse = (integrate_increment(s0, dv, &p, first) - reference).abs();
            let mut last = f64::INFINITY;
            for pieces in (0..8).map(|j| first << j) {
                let err = (integrate_increment(s0, dv, &p, pieces) - reference).abs();
                if last > 1e-10 {
                    assert!(
                        err < slack * last,
                        "n {} s0 {s0} dv {dv}: pieces {pieces} err {err} >= {last}",
                        p.n
                    );
                }
                last = err;
            }
            assert!(last < 1e-5, "{} pieces: error {last}", first << 7);
            assert!(last < 1e-2 * coarse || last < 1e-10, "{coarse} -> {last}");
        }
    }
}

#[test]
fn analytic_tanh_solution_n2() {
    // n = 2, ς ≥ 0 and Δv > 0: dς/dv = 1 − (β+χ)ς², so
    // ς(Δv) = tanh(√c Δv + atanh(√c ς0)) / √c, c = β + χ.
    // The closed form (addition formula) agrees to rounding, RK4 to its
    // piece error.
    for (beta, chi) in [(2.0, 1.0), (1.0, 2.0), (1.0, 0.5)] {
        let p = params(beta, chi, 2.0);
        let rc: f64 = (beta + chi).sqrt();
        for mut bw in models(p) {
            let tol = match bw.method() {
                Method::Exact => 1e-15,
                Method::Rk4 => 1e-6,
            };
            for s0 in [0.0, 0.2 / rc, 0.7 / rc] {
                for dv in [1e-6, 1e-3, 0.05, 0.5, 2.0, 30.0, 300.0] {
                    bw.set_state(s0, 0.0).unwrap();
                    let got = bw.step(dv).unwrap().varsigma;
                    let exact = (rc * dv + (rc * s0).atanh()).tanh() / rc;
                    assert!(
                        (got - exact).abs() < tol,
                        "beta {beta} chi {chi} {:?} s0 {s0} dv {dv}: {got} vs {exact}",
                        bw.method()
                    );
                }
            }
        }
    }
}

#[test]
fn zero_increment_leaves_state() {
    for mut bw in models(params(2.0, 1.0, 2.0)) {
        let a = bw.step(0.7).unwrap();
        let b = bw.step(0.7).unwrap();
        assert_eq!(a, b);
        assert_eq!(bw.last_pieces(), 0);
    }
    // the very first sample at v = v_init
    let mut bw = BoucWen::new(params(2.0, 1.0, 2.0));
    let out = bw.step(0.0).unwrap();
    assert_eq!(out.varsigma, 0.0);
    assert_eq!(out.u, 0.0);
}

#[test]
fn non_finite_refused_state_unchanged() {
    let bw = BoucWen::with_method(params(2.0, 1.0, 2.0), Method::Rk4).unwrap();
    refuses_non_finite(bw);
    // the error message names the value
    let msg = BoucWenError::NonFinite { v: f64::NAN }.to_string();
    assert!(msg.contains("NaN"), "{msg}");
}

#[test]
fn exponent_one_keeps_the_bound() {
    let mut bw = BoucWen::new(params(1.0, 0.5, 1.0));
    assert_eq!(bw.bound(), 1.0 / 1.5);
    for v in [0.5, 3.0, -4.0] {
        assert!(bw.step(v).unwrap().varsigma.abs() <= bw.bound());
    }
}

#[test]
fn bit_reproducible() {
    for (p, method) in [
        (params(1.0, 2.0, 3.5), Method::Rk4),
        (params(1.0, 2.0, 2.0), Method::Rk4),
        (params(1.0, 2.0, 2.0), Method::Exact),
        (params(2.0, 1.0, 1.0), Method::Exact),
    ] {
        let run = || {
            let mut bw = BoucWen::with_method(p, method).unwrap();
            let mut rng = Lcg128Xsl64::seed_from_u64(7);
            let mut bits = Vec::new();
            let mut v = 0.0;
            for _ in 0..5000 {
                v += (rng.random::<f64>() - 0.5) * 10f64.powf(-6.0 + 8.0 * rng.random::<f64>());
                let out = bw.step(v).unwrap();
                bits.push((out.u.to_bits(), out.varsigma.to_bits()));
            }
            bits
        };
        assert_eq!(run(), run(), "n {} {method:?}", p.n);
    }
}

#[test]
fn from_scenario_example2() {
    let s = shared_types::scenario::load("example2", &Default::default()).unwrap();
    let bw = BoucWen::from_scenario(&s);
    let p = bw.params();
    assert_eq!(
        (p.mu1, p.mu2, p.beta, p.chi, p.n),
        (1.0, 2.0, 2.0, 1.0, 2.0)
    );
    assert!((bw.bound() - (1.0f64 / 3.0).sqrt()).abs() < 1e-15);
    assert_eq!(bw.method(), Method::Exact);
}
