//! Checks of the closed-form Bouc–Wen increments ([`Method::Exact`], n = 1
//! and n = 2) against a converged RK4 integration split at the zero
//! crossing, and their structural properties (docs/MODEL.md §6).
#![allow(clippy::unwrap_used)]

use crate::common::{crossing, params, refuses_non_finite};
use hysteresis_proc::{
    exact_increment, integrate_increment, BoucWen, BoucWenError, BoucWenParams, Method,
};
use std::collections::BTreeMap;

/// (β, χ): Example 2 (β > χ, c₋ < 0), Example 1 (β < χ, c₋ > 0), β = χ
/// (c₋ = 0).
const SHAPES: [(f64, f64); 3] = [(2.0, 1.0), (1.0, 2.0), (1.0, 1.0)];

/// The right-hand side of the η < 0 branch, dη/dw = 1 − c₋|η|^n, written as
/// the polynomial that continues it smoothly across η = 0.
fn f_neg(p: &BoucWenParams, eta: f64) -> f64 {
    let cm = p.chi - p.beta;
    if p.n == 1.0 {
        1.0 + cm * eta
    } else {
        1.0 - cm * eta * eta
    }
}

/// One classic RK4 step of length `h` on the η < 0 branch polynomial.
fn rk4_neg(p: &BoucWenParams, eta: f64, h: f64) -> f64 {
    let k1 = f_neg(p, eta);
    let k2 = f_neg(p, eta + 0.5 * h * k1);
    let k3 = f_neg(p, eta + 0.5 * h * k2);
    let k4 = f_neg(p, eta + h * k3);
    eta + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
}

/// From η₀ < 0, march the η < 0 branch in RK4 pieces of at most `h` for at
/// most `w`. Returns (η at the end, None) when η stays < 0, or (0, Some(w*))
/// with the crossing distance w*, found by bisection on the length of the
/// last (smooth) piece.
fn march_negative(p: &BoucWenParams, eta0: f64, w: f64, h: f64) -> (f64, Option<f64>) {
    let pieces = (w / h).ceil().max(1.0);
    let hp = w / pieces;
    let mut eta = eta0;
    let mut k = 0.0;
    while k < pieces {
        let next = rk4_neg(p, eta, hp);
        if next >= 0.0 {
            let at = crossing(hp, |h| rk4_neg(p, eta, h) < 0.0);
            return (0.0, Some(k * hp + at));
        }
        eta = next;
        k += 1.0;
    }
    (eta, None)
}

/// Where an increment goes, for the per-branch error table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Path {
    /// η₀ ≥ 0: the η ≥ 0 branch only.
    Positive,
    /// η₀ < 0, the increment ends before η = 0.
    NegativeOnly,
    /// η₀ < 0, the increment crosses η = 0.
    Crossing,
}

/// Converged ς after `dv` from `s0`, with pieces of at most `frac`·bound:
/// the η < 0 part by [`march_negative`] (split at the zero crossing, where
/// |ς| has a kink), the η ≥ 0 part by [`integrate_increment`].
fn reference(s0: f64, dv: f64, p: &BoucWenParams, frac: f64) -> (f64, Path) {
    let h = frac * p.bound();
    let sgn = if dv > 0.0 { 1.0 } else { -1.0 };
    let w = dv.abs();
    let positive = |eta0: f64, w: f64| {
        if w == 0.0 {
            sgn * eta0
        } else {
            let pieces = (w / h).ceil().max(1.0) as u32;
            integrate_increment(sgn * eta0, sgn * w, p, pieces)
        }
    };
    let eta0 = sgn * s0;
    if eta0 < 0.0 {
        match march_negative(p, eta0, w, h) {
            (eta, None) => (sgn * eta, Path::NegativeOnly),
            (_, Some(w_star)) => (positive(0.0, w - w_star), Path::Crossing),
        }
    } else {
        (positive(eta0, w), Path::Positive)
    }
}

/// The right-hand side of the η ≥ 0 branch, dη/dw = 1 − c₊ η^n.
fn f_pos(p: &BoucWenParams, eta: f64) -> f64 {
    let cp = p.beta + p.chi;
    if p.n == 1.0 {
        1.0 - cp * eta
    } else {
        1.0 - cp * eta * eta
    }
}

/// One classic RK4 step of length `h` on `f` from η = `eta`, accumulated
/// with Kahan compensation `comp`: returns the new (η, compensation).
fn rk4_kahan(f: impl Fn(f64) -> f64, eta: f64, comp: f64, h: f64) -> (f64, f64) {
    let k1 = f(eta);
    let k2 = f(eta + 0.5 * h * k1);
    let k3 = f(eta + 0.5 * h * k2);
    let k4 = f(eta + h * k3);
    let y = h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4) - comp;
    let t = eta + y;
    (t, (t - eta) - y)
}

/// A second, tighter converged ς after `dv` from `s0`: compensated RK4 in
/// pieces of at most `frac`·bound on each branch's own polynomial, split at
/// the zero crossing (bisection on the last piece's length). Plain RK4 with
/// many pieces stalls where h·dη/dw drops below half an ulp of η (≈ 3e-13
/// below the bound for pieces of 1e-4·bound); the compensation removes that
/// floor. On the η ≥ 0 branch the march stops once dη/dw ≤ 1e-15, which
/// leaves at most bound·1e-15 to go (bound − η ≤ bound·dη/dw there).
fn compensated(s0: f64, dv: f64, p: &BoucWenParams, frac: f64) -> f64 {
    let h = frac * p.bound();
    let sgn = if dv > 0.0 { 1.0 } else { -1.0 };
    let w = dv.abs();
    let mut eta = sgn * s0;
    let mut comp = 0.0;
    let mut rest = w;
    if eta < 0.0 {
        let pieces = (w / h).ceil().max(1.0);
        let hp = w / pieces;
        let mut k = 0.0;
        let mut crossed = false;
        while k < pieces {
            let (next, next_comp) = rk4_kahan(|e| f_neg(p, e), eta, comp, hp);
            if next >= 0.0 {
                let at = crossing(hp, |h| rk4_kahan(|e| f_neg(p, e), eta, comp, h).0 < 0.0);
                rest = w - (k * hp + at);
                crossed = true;
                break;
            }
            (eta, comp) = (next, next_comp);
            k += 1.0;
        }
        if !crossed {
            return sgn * (eta - comp);
        }
        eta = 0.0;
        comp = 0.0;
    }
    if rest > 0.0 {
        let pieces = (rest / h).ceil().max(1.0);
        let hp = rest / pieces;
        let mut k = 0.0;
        while k < pieces && f_pos(p, eta) > 1e-15 {
            (eta, comp) = rk4_kahan(|e| f_pos(p, e), eta, comp, hp);
            k += 1.0;
        }
    }
    sgn * (eta - comp)
}

/// Starting ς, as fractions of the bound (on, next to and far from the
/// bound, around 0); both signs of Δv are used with each.
const START_FRACTIONS: [f64; 13] = [
    1.0,
    1.0 - 1e-12,
    1.0 - 1e-6,
    0.99,
    0.5,
    1e-9,
    0.0,
    -1e-9,
    -0.5,
    -0.99,
    -(1.0 - 1e-6),
    -(1.0 - 1e-12),
    -1.0,
];

const DV_MAGNITUDES: [f64; 15] = [
    1e-9, 1e-7, 1e-5, 1e-3, 0.01, 0.1, 0.3, 0.5, 0.7, 1.0, 2.0, 5.0, 10.0, 100.0, 1e3,
];

// the acceptance bound against RK4 with many pieces
const TOL: f64 = 1e-12;
// against the compensated reference: a few roundings
const TOL_TIGHT: f64 = 1e-15;
// pieces of 1e-4·bound; the references' own convergence is checked
// against pieces of 2e-4·bound
const FRAC: f64 = 1e-4;

/// What the comparison of one exponent n found.
#[derive(Default)]
struct Sweep {
    /// branch → (worst vs plain RK4, worst vs compensated RK4, cases)
    table: BTreeMap<String, (f64, f64, usize)>,
    /// The references' own convergence (plain, compensated).
    self_plain: f64,
    self_comp: f64,
    cases: usize,
}

/// Every shape, start and increment of exponent `n` against the two
/// references (asserting each case).
fn sweep(n: f64) -> Sweep {
    let mut w = Sweep::default();
    let (table, self_plain, self_comp, cases) = (
        &mut w.table,
        &mut w.self_plain,
        &mut w.self_comp,
        &mut w.cases,
    );
    for (beta, chi) in SHAPES {
        let p = params(beta, chi, n);
        let b = p.bound();
        let c_class = if chi > beta {
            "c- > 0"
        } else if chi < beta {
            "c- < 0"
        } else {
            "c- = 0"
        };
        let mut starts: Vec<f64> = START_FRACTIONS.iter().map(|f| f * b).collect();
        // one ulp inside the bound
        starts.push(f64::from_bits(b.to_bits() - 1));
        starts.push(-f64::from_bits(b.to_bits() - 1));
        for &s0 in &starts {
            for sgn in [1.0, -1.0] {
                let mut dvs: Vec<f64> = DV_MAGNITUDES.to_vec();
                // just short of and just past the zero crossing
                if sgn * s0 < 0.0 {
                    if let (_, Some(w_star)) = march_negative(&p, sgn * s0, 1e3, FRAC * b) {
                        for f in [1.0 - 1e-3, 1.0 - 1e-9, 1.0 + 1e-9, 1.0 + 1e-3] {
                            dvs.push(f * w_star);
                        }
                    }
                }
                for mag in dvs {
                    let dv = sgn * mag;
                    let (plain, path) = reference(s0, dv, &p, FRAC);
                    let tight = compensated(s0, dv, &p, FRAC);
                    let got = exact_increment(s0, dv, &p).unwrap();
                    let err = (got - plain).abs();
                    let err_tight = (got - tight).abs();
                    let what =
                        format!("n {n} beta {beta} chi {chi} s0 {s0:e} dv {dv:e} ({path:?})");
                    assert!(got.abs() <= b, "{what}: {got} out of bound {b}");
                    assert!(
                        err <= TOL,
                        "{what}: exact {got} vs converged {plain} (error {err:e})"
                    );
                    assert!(
                        err_tight <= TOL_TIGHT,
                        "{what}: exact {got} vs compensated {tight} (error {err_tight:e})"
                    );
                    let coarse = reference(s0, dv, &p, 2.0 * FRAC).0;
                    *self_plain = self_plain.max((coarse - plain).abs());
                    let coarse = compensated(s0, dv, &p, 2.0 * FRAC);
                    *self_comp = self_comp.max((coarse - tight).abs());
                    *cases += 1;
                    let mut keys = vec![format!("n = {n}, {c_class}, {path:?}")];
                    let eta0 = sgn * s0;
                    if eta0 == b {
                        keys.push(format!("n = {n}, {c_class}, start on +bound"));
                    }
                    if eta0 == -b {
                        keys.push(format!("n = {n}, {c_class}, start on -bound"));
                    }
                    if mag <= 1e-6 {
                        keys.push(format!("n = {n}, {c_class}, |dv| <= 1e-6"));
                    }
                    if mag >= 100.0 {
                        keys.push(format!("n = {n}, {c_class}, |dv| >= 100"));
                    }
                    for key in keys {
                        let e = table.entry(key).or_insert((0.0, 0.0, 0));
                        e.0 = e.0.max(err);
                        e.1 = e.1.max(err_tight);
                        e.2 += 1;
                    }
                }
            }
        }
    }
    w
}

/// The exact increment against converged RK4 and compensated RK4 for
/// both exponents (one thread each), every branch exercised.
#[test]
fn exact_matches_converged_integration() {
    let parts: Vec<Sweep> = std::thread::scope(|sc| {
        let h: Vec<_> = [1.0, 2.0].map(|n| sc.spawn(move || sweep(n))).into();
        h.into_iter().map(|h| h.join().expect("a sweep")).collect()
    });
    let mut table = BTreeMap::new();
    let (mut self_plain, mut self_comp, mut cases) = (0.0f64, 0.0f64, 0usize);
    for p in parts {
        table.extend(p.table);
        self_plain = self_plain.max(p.self_plain);
        self_comp = self_comp.max(p.self_comp);
        cases += p.cases;
    }
    eprintln!(
        "{cases} increments; largest |exact − converged| per branch (vs RK4, vs compensated):"
    );
    for (key, (worst, worst_tight, count)) in &table {
        eprintln!("  {key:<34} {worst:.2e}  {worst_tight:.2e}  ({count} cases)");
    }
    eprintln!(
        "references, pieces 1e-4 vs 2e-4 bound: RK4 {self_plain:.2e}, compensated {self_comp:.2e}"
    );
    // every branch was exercised: 2 exponents × 3 signs of c₋ × (3 paths,
    // both bounds, tiny and huge Δv)
    assert_eq!(table.len(), 2 * 3 * 7, "{:?}", table.keys());
    assert!(
        self_plain <= TOL,
        "RK4 reference not converged: {self_plain:e}"
    );
    assert!(
        self_comp <= TOL_TIGHT,
        "compensated reference not converged: {self_comp:e}"
    );
}

#[test]
fn method_is_reported() {
    for (beta, chi, n, want) in [
        (2.0, 1.0, 2.0, Method::Exact),
        (1.0, 2.0, 2.0, Method::Exact),
        (1.0, 1.0, 1.0, Method::Exact),
        (0.0, 1.0, 2.0, Method::Exact),
        (2.0, -1.0, 1.0, Method::Exact),
        (1.0, 0.5, 3.5, Method::Rk4),
        (1.0, 0.5, 3.0, Method::Rk4),
        (1.0, 0.5, 2.000_000_1, Method::Rk4),
        (-0.5, 1.5, 2.0, Method::Rk4),
        (-0.5, 1.5, 1.0, Method::Rk4),
    ] {
        let p = params(beta, chi, n);
        assert_eq!(Method::for_params(&p), want, "beta {beta} chi {chi} n {n}");
        assert_eq!(BoucWen::new(p).method(), want);
        assert_eq!(
            BoucWen::with_method(p, Method::Rk4).unwrap().method(),
            Method::Rk4
        );
        assert_eq!(
            exact_increment(0.1, 0.5, &p).is_some(),
            want == Method::Exact
        );
        match BoucWen::with_method(p, Method::Exact) {
            Ok(bw) => {
                assert_eq!(want, Method::Exact);
                assert_eq!(bw.method(), Method::Exact);
            }
            Err(BoucWenError::InvalidParam { name, .. }) => {
                assert_eq!(want, Method::Rk4);
                assert_eq!(name, if beta < 0.0 { "beta" } else { "n" });
            }
            Err(e) => panic!("{e}"),
        }
    }
}

#[test]
fn exact_step_uses_no_pieces_and_matches_exact_increment() {
    for n in [1.0, 2.0] {
        for (beta, chi) in SHAPES {
            // a cap of 1 piece would be hit by every RK4 sample here
            let p = BoucWenParams {
                max_pieces: 1,
                ..params(beta, chi, n)
            };
            let mut bw = BoucWen::new(p);
            assert_eq!(bw.method(), Method::Exact);
            let mut s = 0.0;
            let mut v_prev = 0.0;
            for (k, v) in [0.3, 0.31, -2.0, 150.0, 150.0, -149.0, -149.0 + 1e-9, 1.0]
                .into_iter()
                .enumerate()
            {
                let expect = exact_increment(s, v - v_prev, &p).unwrap();
                let out = bw.step(v).unwrap();
                assert_eq!(out.varsigma.to_bits(), expect.to_bits(), "n {n} sample {k}");
                assert_eq!(out.u, p.mu1 * v + p.mu2 * out.varsigma);
                assert_eq!(bw.last_pieces(), 0);
                s = expect;
                v_prev = v;
            }
            assert_eq!(bw.cap_hits(), 0);
        }
    }
}

#[test]
fn exact_is_odd_monotone_and_composes() {
    for n in [1.0, 2.0] {
        for (beta, chi) in SHAPES.into_iter().chain([(2.0, -1.0), (0.5, 3.0)]) {
            let p = params(beta, chi, n);
            let b = p.bound();
            for frac in [-1.0, -0.7, -0.2, 0.0, 0.3, 0.9, 1.0] {
                let s0 = frac * b;
                for dv in [1e-8, 1e-3, 0.2, 0.9, 4.0, 60.0] {
                    // ς(−ς₀, −Δv) = −ς(ς₀, Δv), bit for bit
                    let up = exact_increment(s0, dv, &p).unwrap();
                    let down = exact_increment(-s0, -dv, &p).unwrap();
                    assert_eq!(up.to_bits(), (-down).to_bits(), "n {n} s0 {s0} dv {dv}");
                    // splitting an increment in two changes only roundings
                    for split in [0.1, 0.5, 0.93] {
                        let mid = exact_increment(s0, split * dv, &p).unwrap();
                        let two = exact_increment(mid, (1.0 - split) * dv, &p).unwrap();
                        assert!(
                            (two - up).abs() <= 1e-14,
                            "n {n} beta {beta} chi {chi} s0 {s0} dv {dv} split {split}: {two} vs {up}"
                        );
                    }
                }
            }
            // many tiny increments of one sign: ς never decreases, and ends
            // where one increment of the sum goes
            let mut s = -b;
            let mut steps = 0.0;
            for _ in 0..100_000 {
                let next = exact_increment(s, 2e-5, &p).unwrap();
                assert!(next >= s, "n {n} beta {beta} chi {chi}: {next} < {s}");
                s = next;
                steps += 2e-5;
            }
            let once = exact_increment(-b, steps, &p).unwrap();
            assert!((s - once).abs() < 1e-11, "n {n}: {s} vs {once}");
        }
    }
}

#[test]
fn exact_edge_cases() {
    for n in [1.0, 2.0] {
        // β = 0: −bound is a fixed point of the η < 0 branch
        let p = params(0.0, 1.0, n);
        let b = p.bound();
        for dv in [1e-9, 1.0, 1e3, 1e300] {
            assert_eq!(exact_increment(-b, dv, &p).unwrap(), -b, "n {n} dv {dv}");
            assert_eq!(exact_increment(b, -dv, &p).unwrap(), b, "n {n} dv {dv}");
        }
        for (beta, chi) in SHAPES {
            let p = params(beta, chi, n);
            let b = p.bound();
            for s0 in [-b, -0.3 * b, 0.0, -0.0, 0.6 * b, b] {
                // Δv = 0 changes nothing; the bound is kept exactly
                assert_eq!(
                    exact_increment(s0, 0.0, &p).unwrap().to_bits(),
                    s0.to_bits()
                );
                for dv in [1e-300, 1e-9, 1e3, 1e300, f64::MAX] {
                    let up = exact_increment(s0, dv, &p).unwrap();
                    assert!(
                        up.is_finite() && up.abs() <= b,
                        "n {n} s0 {s0} dv {dv}: {up}"
                    );
                    assert!(up >= s0);
                }
                let huge = exact_increment(s0, 1e300, &p).unwrap();
                assert_eq!(huge, b, "n {n} beta {beta} chi {chi} s0 {s0}");
            }
            assert_eq!(exact_increment(b, 1e-9, &p).unwrap(), b);
            assert_eq!(exact_increment(b, 5.0, &p).unwrap(), b);
        }
    }
}

#[test]
fn exact_non_finite_refused_state_unchanged() {
    for n in [1.0, 2.0] {
        let bw = refuses_non_finite(BoucWen::new(params(2.0, 1.0, n)));
        // the step to −1e308 ended on the bound
        assert_eq!(bw.varsigma(), -bw.bound());
    }
}

#[test]
fn exact_tracks_rk4_on_a_long_run() {
    // the same v sequence through both methods: the default RK4 pieces
    // (0.05·bound) stay within their own error of the exact path
    for n in [1.0, 2.0] {
        for (beta, chi) in SHAPES {
            let p = params(beta, chi, n);
            let mut exact = BoucWen::new(p);
            let mut rk4 = BoucWen::with_method(p, Method::Rk4).unwrap();
            let mut worst = 0.0f64;
            for k in 0..20_000 {
                let t = f64::from(k) * 1e-3;
                let v = 1.3 * (7.0 * t).sin() + 0.4 * (31.0 * t).cos();
                let a = exact.step(v).unwrap();
                let r = rk4.step(v).unwrap();
                worst = worst.max((a.varsigma - r.varsigma).abs());
            }
            let tol = if n == 1.0 { 1e-4 } else { 1e-6 };
            assert!(worst < tol, "n {n} beta {beta} chi {chi}: {worst:e}");
        }
    }
}

#[test]
fn exact_bit_reproducible() {
    for n in [1.0, 2.0] {
        let run = || {
            let mut bw = BoucWen::new(params(1.0, 2.0, n));
            let mut x = 0x2545_F491_4F6C_DD1Du64;
            let mut v = 0.0;
            (0..5000)
                .map(|_| {
                    x ^= x << 13;
                    x ^= x >> 7;
                    x ^= x << 17;
                    let unit = (x >> 11) as f64 / (1u64 << 53) as f64;
                    v += (unit - 0.5) * 4.0;
                    let out = bw.step(v).unwrap();
                    (out.u.to_bits(), out.varsigma.to_bits())
                })
                .collect::<Vec<_>>()
        };
        assert_eq!(run(), run());
    }
}
