//! The reference y_d(t) = offset + Σ_j amp_j sin(ω_j t + φ_j) with analytic
//! derivatives (docs/MODEL.md §7.1).

use shared_types::scenario::{ReferenceSpec, SineTerm};

/// y_d(t) = offset + Σ_j amp_j sin(ω_j t + φ_j).
///
/// Derivatives are analytic, from one sin and one cos per term:
/// d^j/dt^j sin(ωt+φ) = ω^j·{sin, cos, −sin, −cos}[j mod 4](ωt+φ).
/// The terms are held in a `Vec` built once; evaluation never allocates.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    /// Constant offset of y_d.
    offset: f64,
    /// The sinusoids (amp, ω, φ), summed in this order.
    terms: Vec<SineTerm>,
}

impl Reference {
    /// A reference from its offset and terms (finite values; the scenario
    /// validator checks them).
    pub fn new(offset: f64, terms: Vec<SineTerm>) -> Self {
        Reference { offset, terms }
    }

    /// From the scenario's `[reference]`.
    pub fn from_spec(spec: &ReferenceSpec) -> Self {
        Self::new(spec.offset, spec.terms.clone())
    }

    /// The constant offset.
    pub fn offset(&self) -> f64 {
        self.offset
    }

    /// The sinusoids.
    pub fn terms(&self) -> &[SineTerm] {
        &self.terms
    }

    /// y_d(t).
    pub fn value(&self, t: f64) -> f64 {
        let mut y = [0.0; 1];
        self.derivatives(t, &mut y);
        y[0]
    }

    /// `out[j]` = y_d^(j)(t) for j = 0..out.len() (out[0] = y_d(t)).
    ///
    /// Arithmetic order (fixed): `out[0]` starts at the offset, `out[j>0]` at 0;
    /// the terms are added in their order; ω^j is built by repeated
    /// multiplication.
    pub fn derivatives(&self, t: f64, out: &mut [f64]) {
        for (j, o) in out.iter_mut().enumerate() {
            *o = if j == 0 { self.offset } else { 0.0 };
        }
        for term in &self.terms {
            let arg = term.freq * t + term.phase;
            let s = libm::sin(arg);
            let c = libm::cos(arg);
            let cycle = [s, c, -s, -c];
            let mut wj = 1.0;
            for (j, o) in out.iter_mut().enumerate() {
                *o += term.amp * wj * cycle[j & 3];
                wj *= term.freq;
            }
        }
    }
}
