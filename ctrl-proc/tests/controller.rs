//! Checks of the controller model (docs/MODEL.md §7): fuzzy basis, reference,
//! Nussbaum function, and the control law against values computed by hand.
#![allow(clippy::unwrap_used)]

use ctrl_proc::{
    nussbaum, Controller, ControllerParams, FuzzyBasis, Reference, SineTerm, MAX_RULES,
};
use shared_types::scenario::{load, ControllerSpec, Overrides};
use shared_types::Valid;

fn valid(name: &str) -> Valid {
    load(name, &Overrides::default()).expect("built-in scenario")
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + b.abs())
}

macro_rules! assert_close {
    ($a:expr, $b:expr) => {
        assert_close!($a, $b, 1e-14)
    };
    ($a:expr, $b:expr, $tol:expr) => {{
        let (a, b): (f64, f64) = ($a, $b);
        assert!(
            close(a, b, $tol),
            "{} = {a:e} but {} = {b:e} (diff {:e})",
            stringify!($a),
            stringify!($b),
            a - b
        );
    }};
}

fn sine(amp: f64, freq: f64, phase: f64) -> SineTerm {
    SineTerm { amp, freq, phase }
}

const PAPER_CENTRES: [f64; 7] = [-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5];

// ---------------------------------------------------------------- fuzzy basis

#[test]
fn basis_matches_product_formula_for_moderate_inputs() {
    let fb = FuzzyBasis::new(&PAPER_CENTRES, 2.0);
    let x = [0.3, -0.7, 1.1];
    // direct: ξ_l = Π_j μ_l(X_j) / Σ_r Π_j μ_r(X_j), μ_l(s) = exp(−(s − c_l)²/w)
    let prods: Vec<f64> = PAPER_CENTRES
        .iter()
        .map(|c| x.iter().map(|s| (-(s - c) * (s - c) / 2.0).exp()).product())
        .collect();
    let total: f64 = prods.iter().sum();
    let mut xi = [0.0; 7];
    fb.basis(&x, &mut xi);
    let mut s = 0.0;
    for l in 0..7 {
        assert_close!(xi[l], prods[l] / total, 1e-13);
        s += (prods[l] / total).powi(2);
    }
    assert_close!(fb.s_value(&x), s, 1e-13);
    // S = Σ ξ² lies in [1/N, 1]
    assert!(fb.s_value(&x) >= 1.0 / 7.0 - 1e-15 && fb.s_value(&x) <= 1.0);
}

#[test]
fn basis_sums_to_one_without_nan_far_from_centres() {
    let fb = FuzzyBasis::new(&PAPER_CENTRES, 2.0);
    let mut cases: Vec<[f64; 9]> = Vec::new();
    for m in [
        0.0,
        1.0,
        1e3,
        1e10,
        1e100,
        1e150,
        1e154,
        1e155,
        1e200,
        1e300,
        1e307,
        f64::MAX,
    ] {
        cases.push([m; 9]);
        cases.push([-m; 9]);
        cases.push([m, -m, m, -m, m, -m, m, -m, 0.5]);
        cases.push([m, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    }
    cases.push([f64::INFINITY; 9]);
    cases.push([f64::NEG_INFINITY; 9]);
    cases.push([f64::INFINITY, f64::NEG_INFINITY, 0., 0., 0., 0., 0., 0., 0.]);
    for x in &cases {
        let mut xi = [0.0; 7];
        fb.basis(x, &mut xi);
        assert!(
            xi.iter().all(|v| v.is_finite() && *v >= 0.0),
            "{x:?}: {xi:?}"
        );
        let sum: f64 = xi.iter().sum();
        assert!((sum - 1.0).abs() < 1e-12, "{x:?}: sum {sum}");
        let s = fb.s_value(x);
        assert!(s.is_finite() && s > 0.0 && s <= 1.0 + 1e-12, "{x:?}: S {s}");
    }
    // far in the + direction the rule with the largest centre wins ...
    for m in [1e3, 1e10] {
        let mut xi = [0.0; 7];
        fb.basis(&[m; 9], &mut xi);
        assert!((xi[6] - 1.0).abs() < 1e-12, "{m}: {xi:?}");
        fb.basis(&[-m; 9], &mut xi);
        assert!((xi[0] - 1.0).abs() < 1e-12, "-{m}: {xi:?}");
    }
    // ... until X − c rounds to X (|X| ≳ 1e16) or (X − c)² overflows: there
    // the rules are indistinguishable and the basis is uniform
    for m in [1e17, 1e100, 1e200, f64::INFINITY] {
        let mut xi = [0.0; 7];
        fb.basis(&[m; 9], &mut xi);
        assert!(xi.iter().all(|v| *v == 1.0 / 7.0), "{m}: {xi:?}");
    }
}

#[test]
fn basis_nan_input_gives_nan() {
    let fb = FuzzyBasis::new(&PAPER_CENTRES, 2.0);
    assert!(fb.s_value(&[0.0, f64::NAN, 1.0]).is_nan());
}

#[test]
fn basis_of_one_and_of_most_rules() {
    assert_eq!(FuzzyBasis::new(&[0.0; MAX_RULES], 2.0).rules(), MAX_RULES);
    let one = FuzzyBasis::new(&[0.0], 1.0);
    assert_eq!(one.s_value(&[5.0, -3.0]), 1.0, "a single rule gives S = 1");
}

// ---------------------------------------------------------------- reference

#[test]
fn reference_exact_derivatives_of_a_sine() {
    let r = Reference::new(0.0, vec![sine(1.0, 2.0, 0.0)]);
    let mut d = [0.0; 7];
    r.derivatives(0.0, &mut d);
    // sin(2t) at 0: 0, 2, 0, −8, 0, 32, 0
    assert_eq!(d, [0.0, 2.0, 0.0, -8.0, 0.0, 32.0, 0.0]);
    assert_eq!(r.value(0.0), 0.0);
}

#[test]
fn reference_derivatives_against_finite_differences() {
    let r = Reference::new(
        0.2,
        vec![
            sine(1.0, 0.5, 0.0),
            sine(1.0, 1.5, 0.0),
            sine(0.3, 3.0, 0.7),
        ],
    );
    let eps = 1e-5;
    for t in [0.0, 0.37, 2.0, 11.3, 100.0] {
        let mut d = [0.0; 8];
        let mut dp = [0.0; 8];
        let mut dm = [0.0; 8];
        r.derivatives(t, &mut d);
        r.derivatives(t + eps, &mut dp);
        r.derivatives(t - eps, &mut dm);
        // value against the closed form
        let y = 0.2 + (0.5 * t).sin() + (1.5 * t).sin() + 0.3 * (3.0 * t + 0.7).sin();
        assert_close!(d[0], y, 1e-14);
        for j in 1..8 {
            let fd = (dp[j - 1] - dm[j - 1]) / (2.0 * eps);
            // scale of y^(j): Σ amp ω^j
            let scale = 0.5f64.powi(j as i32) + 1.5f64.powi(j as i32) + 0.3 * 3f64.powi(j as i32);
            assert!(
                (fd - d[j]).abs() < 1e-7 * scale,
                "t {t} j {j}: analytic {} fd {fd}",
                d[j]
            );
        }
    }
}

#[test]
fn constant_reference_has_zero_derivatives() {
    let flat = Reference::new(1.5, vec![]);
    let mut d = [9.0; 3];
    flat.derivatives(4.0, &mut d);
    assert_eq!(d, [1.5, 0.0, 0.0]);
}

// ---------------------------------------------------------------- Nussbaum

#[test]
fn nussbaum_values() {
    use std::f64::consts::PI;
    assert_eq!(nussbaum(0.0), 0.0);
    assert_close!(nussbaum(1.0), 1.0f64.cos());
    assert_close!(nussbaum(PI), -PI * PI);
    assert_close!(nussbaum(2.0 * PI), 4.0 * PI * PI);
    assert!(nussbaum(PI / 2.0).abs() < 1e-15);
    assert_close!(nussbaum(3.0), 9.0 * 3.0f64.cos());
    for x in [0.3, 1.7, 4.0, 25.0] {
        assert_eq!(nussbaum(-x), nussbaum(x), "N is even");
    }
}

// ---------------------------------------------------------------- controller

/// n = 1 with one fuzzy rule (centre 0), so S = 1 for every input.
fn params_n1(substeps: u32) -> ControllerParams {
    ControllerParams {
        gains: ControllerSpec {
            k: vec![2.0],
            a: vec![1.0],
            lambda: vec![1.0],
            gamma_i: vec![0.5],
            gamma: 1.0,
            theta0: vec![0.5],
            iota0: 1.0,
            x0_next: vec![],
            v0: 0.0,
            centres: vec![0.0],
            width: 1.0,
            substeps,
        },
        dt: 0.1,
        reference: Reference::new(0.0, vec![sine(1.0, 1.0, 0.0)]),
    }
}

#[test]
fn n1_by_hand() {
    let mut c = Controller::new(params_n1(1));

    // step 0: t = 0, x1 = 0.5; y_d = sin 0 = 0
    let o = c.step(0.0, &[0.5]);
    assert_eq!(o.yd, 0.0);
    assert_eq!(o.z[0], 0.5); // z1 = 0.5 − 0
    assert_eq!(o.theta[0], 0.5);
    assert_eq!(o.iota, 1.0);
    // v̄ = −k z − θ̂ z³ S/(2a²) = −2·0.5 − 0.5·0.125·1/2 = −1 − 0.03125
    assert_eq!(o.vbar, -1.03125);
    // v = N(1)·v̄ + v₀ = cos(1)·(−1.03125)
    assert_close!(o.v, 1.0f64.cos() * -1.03125);
    // θ̂1 = 0.5 + 0.1·(−0.5·0.5 + 1·0.5⁶·1/2) = 0.5 + 0.1·(−0.25 + 0.0078125)
    let th1 = 0.5 + 0.1 * (-0.25 + 0.0078125);
    assert_close!(c.theta()[0], th1);
    assert_close!(th1, 0.47578125);
    // ι1 = 1 + 0.1·1·(−1.03125)·0.125 = 1 − 0.012890625
    let io1 = 1.0 + 0.1 * (-1.03125 * 0.125);
    assert_close!(c.iota(), io1);
    assert_close!(io1, 0.987109375);

    // step 1: t = 0.1, x1 = 0.3
    let o = c.step(0.1, &[0.3]);
    let yd = 0.1f64.sin();
    let z = 0.3 - yd;
    assert_close!(o.yd, yd);
    assert_close!(o.z[0], z);
    assert_close!(o.theta[0], th1);
    assert_close!(o.iota, io1);
    let vbar = -2.0 * z - th1 * z.powi(3) / 2.0;
    assert_close!(o.vbar, vbar);
    assert_close!(o.v, io1 * io1 * io1.cos() * vbar);
    let th2 = th1 + 0.1 * (-0.5 * th1 + z.powi(6) / 2.0);
    let io2 = io1 + 0.1 * vbar * z.powi(3);
    assert_close!(c.theta()[0], th2);
    assert_close!(c.iota(), io2);

    // step 2: t = 0.2, x1 = −0.2
    let o = c.step(0.2, &[-0.2]);
    let z = -0.2 - 0.2f64.sin();
    assert_close!(o.z[0], z);
    let vbar = -2.0 * z - th2 * z.powi(3) / 2.0;
    assert_close!(o.vbar, vbar);
    assert_close!(o.v, io2 * io2 * io2.cos() * vbar);
    assert_close!(c.theta()[0], th2 + 0.1 * (-0.5 * th2 + z.powi(6) / 2.0));
    assert_close!(c.iota(), io2 + 0.1 * vbar * z.powi(3));
    // entries beyond n stay zero
    assert!(o.z[1..].iter().all(|v| *v == 0.0));
    assert!(o.theta[1..].iter().all(|v| *v == 0.0));
}

#[test]
fn n1_substeps_by_hand() {
    let mut c = Controller::new(params_n1(2));
    let o = c.step(0.0, &[0.5]);
    // the record is the same as with one sub-step
    assert_eq!(o.vbar, -1.03125);
    let (h, z3, d) = (0.05, 0.125, 0.0078125);
    // sub-step 1 with θ̂ = 0.5, ι = 1, v̄ = −1.03125
    let io_a = 1.0 + h * (-1.03125 * z3);
    let th_a = 0.5 + h * (-0.5 * 0.5 + d);
    // sub-step 2: v̄ recomputed from θ̂_a, z and S frozen
    let vb = -2.0 * 0.5 - th_a * z3 / 2.0;
    let io_b = io_a + h * (vb * z3);
    let th_b = th_a + h * (-0.5 * th_a + d);
    assert_close!(c.iota(), io_b);
    assert_close!(c.theta()[0], th_b);
}

/// n = 2, one fuzzy rule (S = 1), every other parameter non-trivial.
fn params_n2() -> ControllerParams {
    ControllerParams {
        gains: ControllerSpec {
            k: vec![2.0, 3.0],
            a: vec![1.0, 2.0],
            lambda: vec![1.0, 2.0],
            gamma_i: vec![0.5, 0.25],
            gamma: 2.0,
            theta0: vec![0.5, 1.0],
            iota0: 1.0,
            x0_next: vec![0.1],
            v0: 0.2,
            centres: vec![0.0],
            width: 1.0,
            substeps: 1,
        },
        dt: 0.01,
        reference: Reference::new(0.5, vec![sine(1.0, 2.0, 0.0)]),
    }
}

#[test]
fn n2_by_hand() {
    let mut c = Controller::new(params_n2());
    // 2a² = (2, 8)

    // step 0: t = 0, x = (1, −0.5); y_d = 0.5 + sin 0 = 0.5
    let o = c.step(0.0, &[1.0, -0.5]);
    assert_eq!(o.yd, 0.5);
    let z1 = 0.5; // 1 − 0.5
    assert_eq!(o.z[0], z1);
    // α1 = −2·0.5 − 0.5·0.125·1/2 + 0.1 = −1 − 0.03125 + 0.1
    let alpha1 = -1.0 - 0.03125 + 0.1;
    assert_close!(alpha1, -0.93125);
    let z2 = -0.5 - alpha1; // 0.43125
    assert_close!(o.z[1], z2);
    // v̄ = −3 z2 − 1·z2³·1/8
    let vbar = -3.0 * z2 - z2.powi(3) / 8.0;
    assert_close!(o.vbar, vbar);
    // v = N(1) v̄ + 0.2
    assert_close!(o.v, 1.0f64.cos() * vbar + 0.2);
    // θ̂1 = 0.5 + 0.01(−0.5·0.5 + 1·z1⁶/2), θ̂2 = 1 + 0.01(−0.25·1 + 2·z2⁶/8)
    let th1 = [
        0.5 + 0.01 * (-0.25 + z1.powi(6) / 2.0),
        1.0 + 0.01 * (-0.25 + 2.0 * z2.powi(6) / 8.0),
    ];
    assert_close!(c.theta()[0], th1[0]);
    assert_close!(c.theta()[1], th1[1]);
    // ι1 = 1 + 0.01·2·v̄·z2³
    let io1 = 1.0 + 0.01 * 2.0 * vbar * z2.powi(3);
    assert_close!(c.iota(), io1);

    // step 1: t = 0.01, x = (0.9, −0.4); y_d = 0.5 + sin 0.02
    let o = c.step(0.01, &[0.9, -0.4]);
    let yd = 0.5 + 0.02f64.sin();
    let z1 = 0.9 - yd;
    let alpha1 = -2.0 * z1 - th1[0] * z1.powi(3) / 2.0 + 0.1;
    let z2 = -0.4 - alpha1;
    let vbar = -3.0 * z2 - th1[1] * z2.powi(3) / 8.0;
    assert_close!(o.yd, yd);
    assert_close!(o.z[0], z1);
    assert_close!(o.z[1], z2);
    assert_close!(o.theta[0], th1[0]);
    assert_close!(o.theta[1], th1[1]);
    assert_close!(o.iota, io1);
    assert_close!(o.vbar, vbar);
    assert_close!(o.v, io1 * io1 * io1.cos() * vbar + 0.2);
    let th2 = [
        th1[0] + 0.01 * (-0.5 * th1[0] + z1.powi(6) / 2.0),
        th1[1] + 0.01 * (-0.25 * th1[1] + 2.0 * z2.powi(6) / 8.0),
    ];
    assert_close!(c.theta()[0], th2[0]);
    assert_close!(c.theta()[1], th2[1]);
    assert_close!(c.iota(), io1 + 0.01 * 2.0 * vbar * z2.powi(3));
}

#[test]
fn n2_fuzzy_inputs_are_used() {
    // with the paper's 7 rules, S_1 depends on X_1 = [x1, y_d, y_d'] and S_2
    // on X_2 = [x1, x2, θ̂1, y_d, y_d', y_d'']: check α1 and v̄ against the
    // basis evaluated by hand on those vectors
    let mut p = params_n2();
    p.gains.centres = PAPER_CENTRES.to_vec();
    p.gains.width = 2.0;
    let fb = FuzzyBasis::new(&PAPER_CENTRES, 2.0);
    let mut c = Controller::new(p);
    let t = 0.3;
    let x = [0.8, -0.2];
    let o = c.step(t, &x);
    let (yd, yd1, yd2) = (
        0.5 + (2.0 * t).sin(),
        2.0 * (2.0 * t).cos(),
        -4.0 * (2.0 * t).sin(),
    );
    let z1 = x[0] - yd;
    let s1 = fb.s_value(&[x[0], yd, yd1]);
    let alpha1 = -2.0 * z1 - 0.5 * z1.powi(3) * s1 / 2.0 + 0.1;
    let z2 = x[1] - alpha1;
    let s2 = fb.s_value(&[x[0], x[1], 0.5, yd, yd1, yd2]);
    let vbar = -3.0 * z2 - 1.0 * z2.powi(3) * s2 / 8.0;
    assert_close!(o.z[0], z1);
    assert_close!(o.z[1], z2);
    assert_close!(o.vbar, vbar);
    assert_close!(
        c.theta()[1],
        1.0 + 0.01 * (-0.25 + 2.0 * z2.powi(6) * s2 / 8.0)
    );
}

#[test]
fn n3_example1_runs_without_nan() {
    // Example 1, mode 1, noise off, u = v (no actuator), dt = 1e-4, 2 s
    let s = valid("example1");
    let mut c = Controller::from_scenario(&s).expect("a fuzzy backstepping scenario");
    assert_eq!(c.order(), 3);
    let dt = s.sim.dt;
    let mut x = s.plant.x0.clone();
    for k in 0..20_000u32 {
        let t = f64::from(k) * dt;
        let o = c.step(t, &x);
        assert!(
            o.v.is_finite() && o.vbar.is_finite() && o.iota.is_finite(),
            "step {k}: {o:?}"
        );
        assert!(o.z[..3].iter().chain(&o.theta[..3]).all(|v| v.is_finite()));
        let u = o.v;
        let (x1, x2, x3) = (x[0], x[1], x[2]);
        let f = [
            x2 - x1 * (1.0 + x1 * x1) + x1.sin(),
            x3 + x2 + 0.1 * x1 * x1,
            (1.0 + x3 * x3) * u - x1 * x1 * x3 + x3 * x3 * x2.sin(),
        ];
        for i in 0..3 {
            x[i] += dt * f[i];
        }
        assert!(x.iter().all(|v| v.is_finite()), "plant diverged at {k}");
    }
}

#[test]
fn from_scenario_example2() {
    let s = valid("example2");
    let p = ControllerParams::from_scenario(&s).expect("a fuzzy backstepping scenario");
    assert_eq!(p.order(), 2);
    assert_eq!(p.dt, s.sim.dt);
    assert_eq!(p.gains.theta0, vec![0.2, 0.3]);
    let mut c = Controller::new(p);
    assert_eq!(c.basis().rules(), 7);
    let o = c.step(0.0, &s.plant.x0);
    // y_d(0) = sin 0 + sin 0 = 0, z1 = x1(0) = 0
    assert_eq!(o.yd, 0.0);
    assert_eq!(o.z[0], 0.0);
    // ι(0) = 0 so N = 0 and v = v₀ = 0
    assert_eq!(o.v, 0.0);
    // linear1 too (x0_next omitted = zeros)
    let s = valid("linear1");
    assert_eq!(
        Controller::from_scenario(&s)
            .expect("a fuzzy backstepping scenario")
            .order(),
        1
    );
}

#[test]
fn short_state_gives_nan_not_panic() {
    let mut c = Controller::new(params_n2());
    let o = c.step(0.0, &[1.0]);
    assert!(o.v.is_nan());
}

#[test]
fn bit_reproducible_and_reset() {
    let s = valid("example2");
    let run = |c: &mut Controller| {
        let mut bits = Vec::new();
        for k in 0..3000u32 {
            let t = f64::from(k) * 1e-3;
            let x = [0.3 * (2.1 * t).sin(), 0.2 * (0.7 * t).cos() + 0.1];
            let o = c.step(t, &x);
            bits.push((o.v.to_bits(), o.iota.to_bits(), o.theta[1].to_bits()));
        }
        bits
    };
    let mut a = Controller::from_scenario(&s).expect("a fuzzy backstepping scenario");
    let mut b = Controller::from_scenario(&s).expect("a fuzzy backstepping scenario");
    let ra = run(&mut a);
    assert_eq!(ra, run(&mut b));
    a.reset();
    assert_eq!(ra, run(&mut a));
}
