//! What the Bouc–Wen test files share: the parameter sets they build and
//! the bisection that finds where a marched piece crosses η = 0.
#![allow(dead_code)]

use hysteresis_proc::BoucWenParams;

/// μ1 = 1, μ2 = 2, an RK4 cap of 100,000 pieces, v_{−1} = 0, and the
/// shape (β, χ, n) of docs/MODEL.md §6.
pub fn params(beta: f64, chi: f64, n: f64) -> BoucWenParams {
    BoucWenParams {
        mu1: 1.0,
        mu2: 2.0,
        beta,
        chi,
        n,
        max_pieces: 100_000,
        v_init: 0.0,
    }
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
