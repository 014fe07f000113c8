//! What the Bouc–Wen test files share: the parameter sets they build and
//! the bisection that finds where a marched piece crosses η = 0.
#![allow(dead_code)]

use hysteresis_proc::{BoucWen, BoucWenError, BoucWenParams};

/// [`BoucWenParams::example2_shaped`]: Example 2's actuator with the
/// shape (β, χ, n).
pub fn params(beta: f64, chi: f64, n: f64) -> BoucWenParams {
    BoucWenParams::example2_shaped(beta, chi, n)
}

/// The middle of the last bracket [lo, hi] ⊂ [0, `hp`] with
/// `below(lo)` and not `below(hi)`, halved until it stops shrinking
/// (at most 200 times).
pub fn crossing(hp: f64, below: impl Fn(f64) -> bool) -> f64 {
    let (mut lo, mut hi) = (0.0f64, hp);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if below(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// `bw` after a step to 0.4 refuses a non-finite v, then (after a step to
/// −1e308) a finite v whose Δv overflows, each with `NonFinite` and its
/// state (ς, v_{k−1}) unchanged to the bit; returns it.
pub fn refuses_non_finite(mut bw: BoucWen) -> BoucWen {
    let unchanged = |bw: &BoucWen, (s, vp): (f64, f64)| {
        assert_eq!(bw.varsigma().to_bits(), s.to_bits());
        assert_eq!(bw.v_prev().to_bits(), vp.to_bits());
    };
    bw.step(0.4).expect("a finite step");
    let state = (bw.varsigma(), bw.v_prev());
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        match bw.step(bad) {
            Err(BoucWenError::NonFinite { v }) => assert!(v.is_nan() || v == bad),
            other => panic!("expected NonFinite, got {other:?}"),
        }
        unchanged(&bw, state);
    }
    bw.step(-1e308).expect("a finite step");
    let state = (bw.varsigma(), bw.v_prev());
    assert!(matches!(
        bw.step(1e308),
        Err(BoucWenError::NonFinite { .. })
    ));
    unchanged(&bw, state);
    bw
}
