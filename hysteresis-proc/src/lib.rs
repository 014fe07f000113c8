//! Bouc–Wen hysteresis actuator (SPEC §2) as a pure model.
//!
//! u = H(v) = μ1 v + μ2 ς,  dς = dv − β|ς|^{n−1}ς|dv| − χ|ς|^n dv,  ς(0) = 0,
//! |ς| ≤ (1/(β+χ))^{1/n}.
//!
//! The model is rate-independent: each sample integrates ς along the input
//! increment Δv = v_k − v_{k−1} (v_{−1} = `v_init`), never through a
//! finite-difference v̇. Within one sample sgn(Δv) is fixed, so along the
//! increment
//!
//! ```text
//! dς/dv = 1 − β sgn(Δv) |ς|^{n−1} ς − χ |ς|^n
//! ```
//!
//! is a smooth ODE in v. It is integrated with classic RK4 in equal pieces of
//! at most [`PIECE_FRACTION`] × bound; the piece count is
//! ceil(|Δv| / (0.05·bound)), capped at `max_pieces` (each capped sample is
//! counted in [`BoucWen::cap_hits`]); ς is clamped to ±bound after each piece.
//!
//! Reproducibility: the arithmetic is written in one fixed order, there is no
//! data-dependent choice other than the piece count (itself a pure function of
//! Δv), no FMA intrinsics and no allocation in [`BoucWen::step`]: the same
//! inputs give the same bits.

#[cfg(feature = "process")]
pub mod node;

use shared_types::Scenario;

/// Largest RK4 piece, as a fraction of the bound (1/(β+χ))^{1/n}.
pub const PIECE_FRACTION: f64 = 0.05;

/// Parameters (symbols of SPEC §2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoucWenParams {
    /// μ1: linear gain on v.
    pub mu1: f64,
    /// μ2: gain on ς.
    pub mu2: f64,
    /// β: shape parameter of the |dv| term.
    pub beta: f64,
    /// χ: shape parameter of the dv term.
    pub chi: f64,
    /// n ≥ 1: exponent.
    pub n: f64,
    /// Cap on RK4 pieces per sample increment.
    pub max_pieces: u32,
    /// v_{−1}: the input before the first sample (= v₀ of the controller).
    pub v_init: f64,
}

impl BoucWenParams {
    /// From `[actuator]` (and `controller.v0` for v_{−1}).
    pub fn from_scenario(s: &Scenario) -> Self {
        let a = &s.actuator;
        BoucWenParams {
            mu1: a.mu1,
            mu2: a.mu2,
            beta: a.beta,
            chi: a.chi,
            n: a.n,
            max_pieces: a.max_pieces,
            v_init: s.controller.v0,
        }
    }

    /// Check the parameters: all finite, β + χ > 0, n ≥ 1, max_pieces ≥ 1.
    pub fn validate(&self) -> Result<(), BoucWenError> {
        for (name, value) in [
            ("mu1", self.mu1),
            ("mu2", self.mu2),
            ("beta", self.beta),
            ("chi", self.chi),
            ("n", self.n),
            ("v_init", self.v_init),
        ] {
            if !value.is_finite() {
                return Err(BoucWenError::InvalidParam {
                    name,
                    value,
                    why: "must be a finite number",
                });
            }
        }
        if self.beta + self.chi <= 0.0 {
            return Err(BoucWenError::InvalidParam {
                name: "beta + chi",
                value: self.beta + self.chi,
                why: "must be > 0 (the bound (1/(beta+chi))^(1/n) must exist)",
            });
        }
        if self.n < 1.0 {
            return Err(BoucWenError::InvalidParam {
                name: "n",
                value: self.n,
                why: "the Bouc-Wen exponent must be >= 1",
            });
        }
        if self.max_pieces == 0 {
            return Err(BoucWenError::InvalidParam {
                name: "max_pieces",
                value: 0.0,
                why: "must be >= 1",
            });
        }
        Ok(())
    }

    /// The bound (1/(β+χ))^{1/n} on |ς| (meaningful only for valid params).
    pub fn bound(&self) -> f64 {
        (1.0 / (self.beta + self.chi)).powf(1.0 / self.n)
    }
}

/// Output of one sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ActuatorOut {
    /// u_k = μ1 v_k + μ2 ς_k.
    pub u: f64,
    /// ς_k.
    pub varsigma: f64,
}

/// Errors of the actuator model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BoucWenError {
    /// A parameter is out of range.
    #[error("Bouc-Wen parameter {name} = {value}: {why}")]
    InvalidParam {
        /// Parameter name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is wrong.
        why: &'static str,
    },
    /// v_k (hence Δv) is NaN or infinite.
    #[error("Bouc-Wen input v = {v} is not finite")]
    NonFinite {
        /// The offending input.
        v: f64,
    },
}

/// The right-hand side dς/dv along an increment of fixed sign.
///
/// `sgn_beta` = β·sgn(Δv), `chi` = χ. `Shape` picks the exponent evaluation:
/// n = 2 by multiplications, any other n by one `powf`.
#[derive(Debug, Clone, Copy)]
enum Shape {
    /// n = 2: |ς|^{1}ς = |ς|ς, |ς|^2 = ς·ς.
    Two,
    /// n = 1: |ς|^0 ς = ς, |ς|^1 = |ς|.
    One,
    /// General n: p = |ς|^{n−1} (powf), then p·ς and p·|ς|.
    General {
        /// n − 1.
        n_minus_1: f64,
    },
}

impl Shape {
    fn of(n: f64) -> Self {
        if n == 2.0 {
            Shape::Two
        } else if n == 1.0 {
            Shape::One
        } else {
            Shape::General { n_minus_1: n - 1.0 }
        }
    }
}

/// dς/dv = 1 − β sgn(Δv)|ς|^{n−1}ς − χ|ς|^n, written in one fixed order.
#[inline(always)]
fn rhs(shape: Shape, sgn_beta: f64, chi: f64, s: f64) -> f64 {
    let a = s.abs();
    let (odd, even) = match shape {
        // |ς|^{n−1} ς and |ς|^n
        Shape::Two => (a * s, s * s),
        Shape::One => (s, a),
        Shape::General { n_minus_1 } => {
            let p = a.powf(n_minus_1);
            (p * s, p * a)
        }
    };
    1.0 - sgn_beta * odd - chi * even
}

/// `pieces` classic RK4 pieces of width `h` (signed, = Δv/pieces) from `s0`,
/// clamping to ±`bound` after each piece. A piece that overflows (only
/// possible when the piece cap forces pieces far wider than 0.05·bound) is
/// replaced by sgn(Δv)·bound, the state a very large increment drives ς to.
#[inline(always)]
fn rk4_pieces(shape: Shape, beta: f64, chi: f64, bound: f64, s0: f64, dv: f64, pieces: u32) -> f64 {
    let sgn = if dv > 0.0 { 1.0 } else { -1.0 };
    let sgn_beta = sgn * beta;
    let h = dv / f64::from(pieces);
    let half = 0.5 * h;
    let sixth = h / 6.0;
    let mut s = s0;
    for _ in 0..pieces {
        let k1 = rhs(shape, sgn_beta, chi, s);
        let k2 = rhs(shape, sgn_beta, chi, s + half * k1);
        let k3 = rhs(shape, sgn_beta, chi, s + half * k2);
        let k4 = rhs(shape, sgn_beta, chi, s + h * k3);
        let next = s + sixth * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        let next = if next.is_nan() {
            sgn * bound
        } else {
            next.clamp(-bound, bound)
        };
        // Every piece applies the same map to ς (same h): once ς is a fixed
        // point of it (typically the bound, reached by a large |Δv|), the
        // remaining pieces cannot change a bit, so stop here.
        if next.to_bits() == s.to_bits() {
            break;
        }
        s = next;
    }
    s
}

/// Reference integration for tests and checks: ς after the increment `dv`
/// from `varsigma0`, with exactly `pieces` equal RK4 pieces (no cap, no
/// minimum width), clamped to ±bound after each piece. `dv == 0` or
/// `pieces == 0` returns `varsigma0`. [`BoucWen::step`] is this function with
/// pieces = min(ceil(|Δv|/(0.05·bound)), max_pieces).
pub fn integrate_increment(varsigma0: f64, dv: f64, p: &BoucWenParams, pieces: u32) -> f64 {
    if dv == 0.0 || pieces == 0 {
        return varsigma0;
    }
    rk4_pieces(
        Shape::of(p.n),
        p.beta,
        p.chi,
        p.bound(),
        varsigma0,
        dv,
        pieces,
    )
}

/// The Bouc–Wen model state.
#[derive(Debug, Clone)]
pub struct BoucWen {
    p: BoucWenParams,
    varsigma: f64,
    v_prev: f64,
    bound: f64,
    /// Largest piece width 0.05·bound.
    max_h: f64,
    shape: Shape,
    cap_hits: u64,
    last_pieces: u32,
}

impl BoucWen {
    /// New model with ς = 0 and v_{−1} = `p.v_init`. Rejects invalid
    /// parameters (see [`BoucWenParams::validate`]).
    pub fn new(p: BoucWenParams) -> Result<Self, BoucWenError> {
        p.validate()?;
        let bound = p.bound();
        if !bound.is_finite() || bound <= 0.0 {
            return Err(BoucWenError::InvalidParam {
                name: "bound (1/(beta+chi))^(1/n)",
                value: bound,
                why: "must be finite and > 0",
            });
        }
        Ok(BoucWen {
            p,
            varsigma: 0.0,
            v_prev: p.v_init,
            bound,
            max_h: PIECE_FRACTION * bound,
            shape: Shape::of(p.n),
            cap_hits: 0,
            last_pieces: 0,
        })
    }

    /// Build from a validated scenario (`[actuator]` and `controller.v0`).
    pub fn from_scenario(s: &Scenario) -> Result<Self, BoucWenError> {
        Self::new(BoucWenParams::from_scenario(s))
    }

    /// One sample: integrate ς along Δv = v − v_prev, return u and ς.
    ///
    /// `v`: v_k, the controller output. A non-finite v_k, or a Δv that
    /// overflows, is refused with [`BoucWenError::NonFinite`] and leaves the
    /// state unchanged. Δv = 0 leaves ς unchanged.
    pub fn step(&mut self, v: f64) -> Result<ActuatorOut, BoucWenError> {
        if !v.is_finite() {
            return Err(BoucWenError::NonFinite { v });
        }
        let dv = v - self.v_prev;
        if !dv.is_finite() {
            return Err(BoucWenError::NonFinite { v });
        }
        let pieces = if dv == 0.0 {
            0
        } else {
            let want = (dv.abs() / self.max_h).ceil();
            if want > f64::from(self.p.max_pieces) {
                self.cap_hits += 1;
                self.p.max_pieces
            } else {
                // 1 <= want <= max_pieces: exact conversion
                (want as u32).max(1)
            }
        };
        if pieces > 0 {
            self.varsigma = rk4_pieces(
                self.shape,
                self.p.beta,
                self.p.chi,
                self.bound,
                self.varsigma,
                dv,
                pieces,
            );
        }
        self.last_pieces = pieces;
        self.v_prev = v;
        Ok(ActuatorOut {
            u: self.p.mu1 * v + self.p.mu2 * self.varsigma,
            varsigma: self.varsigma,
        })
    }

    /// Set the state (ς_{k−1}, v_{k−1}), e.g. to restore a checkpoint.
    /// `varsigma` must be finite with |ς| ≤ bound, `v_prev` finite; on error
    /// the state is unchanged.
    pub fn set_state(&mut self, varsigma: f64, v_prev: f64) -> Result<(), BoucWenError> {
        if !varsigma.is_finite() || varsigma.abs() > self.bound {
            return Err(BoucWenError::InvalidParam {
                name: "varsigma",
                value: varsigma,
                why: "must be finite with |varsigma| <= bound",
            });
        }
        if !v_prev.is_finite() {
            return Err(BoucWenError::NonFinite { v: v_prev });
        }
        self.varsigma = varsigma;
        self.v_prev = v_prev;
        Ok(())
    }

    /// The bound (1/(β+χ))^{1/n} on |ς|.
    pub fn bound(&self) -> f64 {
        self.bound
    }

    /// How many samples hit the piece cap.
    pub fn cap_hits(&self) -> u64 {
        self.cap_hits
    }

    /// Current ς.
    pub fn varsigma(&self) -> f64 {
        self.varsigma
    }

    /// v_{k−1}: the last accepted input (v_init before the first sample).
    pub fn v_prev(&self) -> f64 {
        self.v_prev
    }

    /// RK4 pieces used by the last accepted sample (0 when Δv = 0).
    pub fn last_pieces(&self) -> u32 {
        self.last_pieces
    }

    /// The parameters.
    pub fn params(&self) -> &BoucWenParams {
        &self.p
    }
}
