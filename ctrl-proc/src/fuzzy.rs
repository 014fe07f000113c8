//! The fuzzy basis Y(X) of docs/MODEL.md §7.3, evaluated in the log domain.

use shared_types::scenario::MAX_RULES;

/// Fuzzy basis with N rules: rule l uses μ_l(s) = exp(−(s − c_l)²/w) on every
/// input, and
///
/// ```text
/// ξ_l(X) = Π_j μ_l(X_j) / Σ_r Π_j μ_r(X_j) = exp(L_l − max L) / Σ_r exp(L_r − max L),
/// L_l = −Σ_j (X_j − c_l)² / w   (evaluated as −(Σ_j (X_j − c_l)²)·(1/w)).
/// ```
///
/// The raw product of many Gaussians underflows to 0/0; the softmax of L does
/// not. Far from the centres the rules cannot be told apart in floating
/// point: once |X_j| ≳ 1e16, X_j − c_l rounds to X_j for every rule and the
/// softmax is uniform; beyond |X_j| ≈ 1e154 (X_j − c_l)² overflows, every
/// L_l is −∞, and the basis is set to the same uniform 1/N. So the basis is
/// finite and sums to one for every non-NaN input (±∞ included); a NaN input
/// gives a NaN basis.
#[derive(Debug, Clone, PartialEq)]
pub struct FuzzyBasis {
    /// c_l, l = 1..N (entries beyond N are zero).
    centres: [f64; MAX_RULES],
    /// N: number of rules.
    rules: usize,
    /// w > 0: width.
    width: f64,
    /// 1/w.
    inv_width: f64,
}

impl FuzzyBasis {
    /// `centres`: c_l, 1..=[`MAX_RULES`] finite values (more panic);
    /// `width`: w > 0. Values are not checked here (the scenario validator
    /// does).
    pub fn new(centres: &[f64], width: f64) -> Self {
        let mut c = [0.0; MAX_RULES];
        c[..centres.len()].copy_from_slice(centres);
        FuzzyBasis {
            centres: c,
            rules: centres.len(),
            width,
            inv_width: 1.0 / width,
        }
    }

    /// N: number of rules.
    pub fn rules(&self) -> usize {
        self.rules
    }

    /// c_l, l = 1..N.
    pub fn centres(&self) -> &[f64] {
        &self.centres[..self.rules]
    }

    /// w.
    pub fn width(&self) -> f64 {
        self.width
    }

    /// ξ(X): writes ξ_l into `out[l]` for l < min(N, out.len()).
    ///
    /// `x`: the fuzzy input X (any length, e.g. 3i for step i).
    pub fn basis(&self, x: &[f64], out: &mut [f64]) {
        let mut e = [0.0; MAX_RULES];
        let sum = self.weights(x, &mut e);
        for (o, v) in out.iter_mut().zip(&e[..self.rules]) {
            *o = *v / sum;
        }
    }

    /// S = Y(X)ᵀY(X) = Σ_l ξ_l(X)², evaluated as (Σ_l e_l²)/(Σ_l e_l)² with
    /// e_l = exp(L_l − max L) (one division instead of N).
    pub fn s_value(&self, x: &[f64]) -> f64 {
        let mut e = [0.0; MAX_RULES];
        let sum = self.weights(x, &mut e);
        let mut sq = 0.0;
        for v in &e[..self.rules] {
            sq += v * v;
        }
        sq / (sum * sum)
    }

    /// Unnormalised weights e_l = exp(L_l − max L) into the first N entries
    /// of `e`, returning Σ_l e_l (≥ 1: the largest weight is 1). Fixed
    /// arithmetic order. Uniform (all 1, sum N) when every L_l is −∞; NaN
    /// when an input is NaN.
    fn weights(&self, x: &[f64], e: &mut [f64; MAX_RULES]) -> f64 {
        let n = self.rules;
        let c = &self.centres[..n];
        let l = &mut e[..n];
        // L_l = −(Σ_j (X_j − c_l)²)·(1/w), and its maximum (first of equals)
        let mut max = f64::NEG_INFINITY;
        for (lv, cl) in l.iter_mut().zip(c) {
            let mut acc = 0.0;
            for xj in x {
                let d = xj - cl;
                acc += d * d;
            }
            let v = -acc * self.inv_width;
            *lv = v;
            if v > max {
                max = v;
            }
        }
        if !max.is_finite() {
            // every L_l is −∞ (overflow) or NaN (NaN input)
            if x.iter().any(|v| v.is_nan()) {
                l.fill(f64::NAN);
                return f64::NAN;
            }
            l.fill(1.0);
            return n as f64;
        }
        let mut sum = 0.0;
        for lv in l.iter_mut() {
            let w = libm::exp(*lv - max);
            *lv = w;
            sum += w;
        }
        sum
    }
}
