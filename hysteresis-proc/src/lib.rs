//! Bouc–Wen hysteresis actuator as a pure model (docs/MODEL.md §6).
//!
//! Data path: [`BoucWen::step`] takes the controller output v_k, moves the
//! internal state ς along the increment Δv = v_k − v_{k−1} (v_{−1} =
//! `v_init`) and returns u_k = μ1 v_k + μ2 ς_k (with ς_k) for the plant; v_k
//! becomes v_{k−1} of the next sample. The model is
//!
//! ```text
//! u = H(v) = μ1 v + μ2 ς
//! dς = dv − β |ς|^{n−1} ς |dv| − χ |ς|^n dv,   ς(0) = 0,   n ≥ 1
//! |ς| ≤ bound = (1/(β+χ))^{1/n}
//! ```
//!
//! It is rate-independent: ς depends on the path of v, never on a
//! finite-difference v̇. Within one sample sgn(Δv) is fixed, so with
//! η = sgn(Δv)·ς (ς oriented along the motion) and w ∈ [0, |Δv|] the
//! distance travelled along the increment,
//!
//! ```text
//! dη/dw = 1 − c |η|^n,   c = c₊ = β + χ while η ≥ 0,   c = c₋ = χ − β while η < 0
//! ```
//!
//! and ς_k = sgn(Δv)·η(|Δv|). Two methods advance η ([`Method`]):
//!
//! - [`Method::Exact`] (n = 1 or n = 2, β ≥ 0): the closed-form solution of
//!   each branch. While η < 0, η only increases, so an increment crosses
//!   η = 0 at most once, after the distance w* of the η < 0 branch; the rest
//!   of the increment continues from η = 0 on the η ≥ 0 branch. With
//!   b = √|c| of the branch and x = b·η₀, the forms used are
//!
//!   ```text
//!   n = 2, η ≥ 0:  η = η₀ + (bound − η₀)·T(1 + x)/(1 + T x),   T = tanh(b w)
//!   n = 2, η < 0, c₋ > 0:  η = η₀ + T(1 − x)(1 + x)/((1 + T x)·b)
//!   n = 2, η < 0, c₋ < 0:  η = η₀ + t(1 + x²)/((1 − t x)·b),   t = tan(b w)
//!   n = 1, η ≥ 0:  η = η₀ + (bound − η₀)·(−expm1(−c₊ w))
//!   n = 1, η < 0:  η = η₀ + (1 + c₋ η₀)·expm1(c₋ w)/c₋
//!   c₋ = 0, η < 0: η = η₀ + w
//!   w* = atanh(−x)/b (n = 2, c₋ > 0),  atan(−x)/b (n = 2, c₋ < 0),
//!        −ln_1p(c₋ η₀)/c₋ (n = 1, c₋ ≠ 0),  −η₀ (c₋ = 0)
//!   ```
//!
//!   These are the tanh and tan addition formulas (tanh(A + B) with
//!   tanh B = x: no atanh of the state, no infinity at η₀ = bound) and
//!   `exp_m1`/`ln_1p` for n = 1. Each is η₀ plus a non-negative increment
//!   computed without cancellation, so a small Δv loses no digits and η
//!   never decreases along the motion; on the η ≥ 0 branch the increment is
//!   a fraction in [0, 1] of the distance to the bound, and when that
//!   fraction rounds to 1 (b w ≳ 19, c₊ w ≳ 37) η is the bound itself.
//!   There are no pieces and no cap.
//! - [`Method::Rk4`] (every other n, or β < 0): classic RK4 on dς/dv in equal
//!   pieces of at most `PIECE_FRACTION` × bound; the piece count is
//!   ceil(|Δv| / (0.05·bound)), capped at `max_pieces` (each capped sample is
//!   counted in [`BoucWen::cap_hits`]); ς is clamped to ±bound after each
//!   piece. [`integrate_increment`] is this integrator with a given piece
//!   count, the cross-check of both methods.
//!
//! The exact result is clamped to ±bound once at the end; this only trims
//! the last roundings of η₀ + (bound − η₀)·g (a couple of ulps at most; the
//! closed forms stay within the bound mathematically, and the η < 0 forms
//! never pass −bound since their increments are ≥ 0).
//!
//! Reproducibility: the arithmetic is written in one fixed order, with no FMA
//! intrinsics and no allocation in [`BoucWen::step`]; the only data-dependent
//! choices are the branch (sign of η₀, whether the increment reaches η = 0)
//! and the RK4 piece count, all pure functions of the inputs. The same inputs
//! give the same bits, on every host: `tanh`, `tan`, `atanh`, `atan`,
//! `expm1`, `log1p` and `pow` are the pure-Rust `libm` crate's, not the
//! platform's C library (docs/MODEL.md, "The math library").

#[cfg(feature = "process")]
pub mod node;
mod stage;

pub use stage::ActStage;

use shared_types::Valid;

/// Largest RK4 piece, as a fraction of the bound (1/(β+χ))^{1/n}.
pub(crate) const PIECE_FRACTION: f64 = 0.05;

/// Parameters (symbols of docs/MODEL.md §6).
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
    /// Cap on RK4 pieces per sample increment (≥ 1; unused by
    /// [`Method::Exact`]).
    pub max_pieces: u32,
    /// v_{−1}: the input before the first sample (= v₀ of the controller).
    pub v_init: f64,
}

impl BoucWenParams {
    /// Example 2's actuator (μ1 = 1, μ2 = 2, the default RK4 cap of 100,000
    /// pieces, v_{−1} = 0) with the shape (β, χ, n) of docs/MODEL.md §6;
    /// Example 2 itself is `example2_shaped(2.0, 1.0, 2.0)`.
    pub fn example2_shaped(beta: f64, chi: f64, n: f64) -> Self {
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

    /// From a validated scenario's `[actuator]` (and `controller.v0` for
    /// v_{−1}).
    pub(crate) fn from_scenario(s: &Valid) -> Self {
        let a = &s.actuator;
        BoucWenParams {
            mu1: a.mu1,
            mu2: a.mu2,
            beta: a.beta,
            chi: a.chi,
            n: a.n,
            max_pieces: a.max_pieces,
            v_init: s.controller.v0(),
        }
    }

    /// The bound (1/(β+χ))^{1/n} on |ς| (meaningful only for valid params).
    pub fn bound(&self) -> f64 {
        libm::pow(1.0 / (self.beta + self.chi), 1.0 / self.n)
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
/// n = 2 by multiplications, any other n by one `libm::pow`.
#[derive(Debug, Clone, Copy)]
enum Shape {
    /// n = 2: |ς|^{1}ς = |ς|ς, |ς|^2 = ς·ς.
    Two,
    /// n = 1: |ς|^0 ς = ς, |ς|^1 = |ς|.
    One,
    /// General n: p = |ς|^{n−1} (`libm::pow`), then p·ς and p·|ς|.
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
            let p = libm::pow(a, n_minus_1);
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
/// `pieces == 0` returns `varsigma0`. [`BoucWen::step`] with [`Method::Rk4`]
/// is this function with pieces = min(ceil(|Δv|/(0.05·bound)), max_pieces).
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

/// How [`BoucWen::step`] advances ς along an increment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Method {
    /// Closed-form solution of each branch (n = 1 or n = 2, β ≥ 0): no RK4
    /// pieces, no piece cap.
    Exact,
    /// Classic RK4 in pieces of at most `PIECE_FRACTION` × bound, capped at
    /// `max_pieces`.
    Rk4,
}

impl Method {
    /// The method [`BoucWen::new`] picks: [`Method::Exact`] when n = 1 or
    /// n = 2 and β ≥ 0, [`Method::Rk4`] otherwise.
    pub fn for_params(p: &BoucWenParams) -> Method {
        if Closed::of(p).is_some() {
            Method::Exact
        } else {
            Method::Rk4
        }
    }
}

/// Constants of the closed-form solution (c₊ = β + χ > 0, c₋ = χ − β).
#[derive(Debug, Clone, Copy)]
enum Closed {
    /// n = 1.
    One {
        /// 1/c₊, as [`BoucWenParams::bound`].
        bound: f64,
        /// c₊.
        cp: f64,
        /// c₋.
        cm: f64,
    },
    /// n = 2.
    Two {
        /// (1/c₊)^{1/2}, as [`BoucWenParams::bound`].
        bound: f64,
        /// √c₊ (= 1/bound).
        bp: f64,
        /// c₋ (only its sign and zero-ness are used besides `bm`).
        cm: f64,
        /// √|c₋|.
        bm: f64,
    },
}

impl Closed {
    /// The constants for `p`, or `None` when no closed form is used (n ∉
    /// {1, 2} or β < 0 or β NaN).
    fn of(p: &BoucWenParams) -> Option<Self> {
        if p.beta.is_nan() || p.beta < 0.0 {
            return None;
        }
        let cp = p.beta + p.chi;
        let cm = p.chi - p.beta;
        if p.n == 1.0 {
            Some(Closed::One {
                bound: p.bound(),
                cp,
                cm,
            })
        } else if p.n == 2.0 {
            Some(Closed::Two {
                bound: p.bound(),
                bp: cp.sqrt(),
                cm,
                bm: cm.abs().sqrt(),
            })
        } else {
            None
        }
    }

    /// η after the distance `w` ≥ 0 along the motion from `eta0` (|η₀| ≤
    /// bound): the η < 0 branch up to η = 0 (distance w*), then the η ≥ 0
    /// branch for the rest.
    #[inline(always)]
    fn advance(self, eta0: f64, w: f64) -> f64 {
        if eta0 < 0.0 {
            let w_star = self.to_zero(eta0);
            if w <= w_star {
                return self.negative(eta0, w);
            }
            self.positive_from_zero(w - w_star)
        } else {
            self.positive(eta0, w)
        }
    }

    /// η ≥ 0 branch, dη/dw = 1 − c₊ η^n, from `eta0` ∈ [0, bound]: η₀ plus
    /// a fraction g ∈ [0, 1] of the distance to the bound. When g rounds to
    /// 1 the remaining distance is below one rounding and η is the bound.
    #[inline(always)]
    fn positive(self, eta0: f64, w: f64) -> f64 {
        match self {
            // η = 1/c₊ + (η₀ − 1/c₊) e^{−c₊ w}: g = 1 − e^{−c₊ w}
            Closed::One { bound, cp, .. } => {
                let g = -libm::expm1(-(cp * w));
                if g == 1.0 {
                    bound
                } else {
                    eta0 + (bound - eta0) * g
                }
            }
            // η = tanh(b w + atanh(x))/b, x = b η₀ ∈ [0, 1], by the addition
            // formula: η − η₀ = T (1 − x²)/((1 + T x) b) with T = tanh(b w),
            // and (1 − x)/b = bound − η₀: g = T (1 + x)/(1 + T x)
            Closed::Two { bound, bp, .. } => {
                let t = libm::tanh(bp * w);
                if t == 1.0 {
                    bound
                } else {
                    let x = bp * eta0;
                    eta0 + (bound - eta0) * (t * (1.0 + x) / (1.0 + t * x))
                }
            }
        }
    }

    /// [`Closed::positive`] from η₀ = 0, bit for bit (g·bound), without the
    /// terms that vanish there.
    #[inline(always)]
    fn positive_from_zero(self, w: f64) -> f64 {
        let (bound, g) = match self {
            Closed::One { bound, cp, .. } => (bound, -libm::expm1(-(cp * w))),
            Closed::Two { bound, bp, .. } => (bound, libm::tanh(bp * w)),
        };
        if g == 1.0 {
            bound
        } else {
            bound * g
        }
    }

    /// Distance from `eta0` < 0 to η = 0 on the η < 0 branch (+∞ when η₀
    /// is a fixed point there: β = 0 with η₀ = −bound).
    #[inline(always)]
    fn to_zero(self, eta0: f64) -> f64 {
        match self {
            Closed::One { cm, .. } => {
                if cm == 0.0 {
                    -eta0
                } else {
                    // 1 + c₋ η₀ > 0 inside the bound when β > 0
                    let a = cm * eta0;
                    if a <= -1.0 {
                        f64::INFINITY
                    } else {
                        -libm::log1p(a) / cm
                    }
                }
            }
            Closed::Two { cm, bm, .. } => {
                // −x = b |η₀| > 0
                let y = bm * -eta0;
                if cm > 0.0 {
                    // y < 1 inside the bound when β > 0; atanh(1) = +∞
                    libm::atanh(y.min(1.0)) / bm
                } else if cm < 0.0 {
                    libm::atan(y) / bm
                } else {
                    -eta0
                }
            }
        }
    }

    /// η < 0 branch, dη/dw = 1 − c₋ |η|^n, from `eta0` < 0 for a distance
    /// `w` ≤ [`Closed::to_zero`]`(eta0)` (so the result is ≤ 0 up to the
    /// last rounding).
    #[inline(always)]
    fn negative(self, eta0: f64, w: f64) -> f64 {
        match self {
            Closed::One { cm, .. } => {
                if cm == 0.0 {
                    eta0 + w
                } else {
                    // dη/dw = 1 + c₋ η: η − η₀ = (1 + c₋ η₀) (e^{c₋ w} − 1)/c₋,
                    // both factors ≥ 0 whatever the sign of c₋
                    let f = 1.0 + cm * eta0;
                    if f <= 0.0 {
                        eta0
                    } else {
                        eta0 + f * (libm::expm1(cm * w) / cm)
                    }
                }
            }
            Closed::Two { cm, bm, .. } => {
                let x = bm * eta0;
                if cm > 0.0 {
                    // η = tanh(b w + atanh(x))/b, x ∈ [−1, 0); x = −1 is a
                    // fixed point (β = 0 on −bound)
                    if x <= -1.0 {
                        return eta0;
                    }
                    let t = libm::tanh(bm * w);
                    eta0 + t * ((1.0 - x) * (1.0 + x)) / ((1.0 + t * x) * bm)
                } else if cm < 0.0 {
                    // η = tan(b w + atan(x))/b with b w ≤ atan(−x) < π/2:
                    // η − η₀ = t (1 + x²) / ((1 − t x) b), t = tan(b w)
                    let t = libm::tan(bm * w);
                    eta0 + t * (1.0 + x * x) / ((1.0 - t * x) * bm)
                } else {
                    eta0 + w
                }
            }
        }
    }
}

/// The closed-form ς after the increment `dv` from `varsigma0`, as
/// [`BoucWen::step`] computes it for [`Method::Exact`].
#[inline(always)]
fn closed_increment(k: Closed, bound: f64, varsigma0: f64, dv: f64) -> f64 {
    let sgn = if dv > 0.0 { 1.0 } else { -1.0 };
    let eta = k.advance(sgn * varsigma0, dv.abs());
    (sgn * eta).clamp(-bound, bound)
}

/// Closed-form ς after the increment `dv` (finite) from `varsigma0` (|ς₀| ≤
/// bound), bit for bit what [`BoucWen::step`] computes for
/// [`Method::Exact`]. `None` when `p` has no closed form (n ∉ {1, 2} or
/// β < 0); `dv == 0` returns `varsigma0`.
pub fn exact_increment(varsigma0: f64, dv: f64, p: &BoucWenParams) -> Option<f64> {
    let k = Closed::of(p)?;
    if dv == 0.0 {
        return Some(varsigma0);
    }
    Some(closed_increment(k, p.bound(), varsigma0, dv))
}

/// The integrator a model uses, with its constants.
#[derive(Debug, Clone, Copy)]
enum Kernel {
    Exact(Closed),
    Rk4 {
        shape: Shape,
        /// Largest piece width 0.05·bound.
        max_h: f64,
    },
}

impl Kernel {
    fn rk4(p: &BoucWenParams) -> Kernel {
        Kernel::Rk4 {
            shape: Shape::of(p.n),
            max_h: PIECE_FRACTION * p.bound(),
        }
    }
}

/// The Bouc–Wen model state.
#[derive(Debug, Clone)]
pub struct BoucWen {
    p: BoucWenParams,
    varsigma: f64,
    v_prev: f64,
    bound: f64,
    kernel: Kernel,
    cap_hits: u64,
    last_pieces: u32,
}

impl BoucWen {
    /// New model with ς = 0 and v_{−1} = `p.v_init`, using
    /// [`Method::for_params`]. `p` is not checked here: its ranges are
    /// those of each field's doc (finite, β + χ > 0 with a finite bound,
    /// n ≥ 1, max_pieces ≥ 1), which the scenario validator enforces.
    pub fn new(p: BoucWenParams) -> Self {
        let kernel = Closed::of(&p).map_or_else(|| Kernel::rk4(&p), Kernel::Exact);
        Self::with_kernel(p, kernel)
    }

    /// As [`BoucWen::new`] with the method chosen by the caller, e.g.
    /// [`Method::Rk4`] for n = 2 to compare both. [`Method::Exact`] for
    /// parameters without a closed form is refused.
    pub fn with_method(p: BoucWenParams, method: Method) -> Result<Self, BoucWenError> {
        let kernel = match (method, Closed::of(&p)) {
            (Method::Rk4, _) => Kernel::rk4(&p),
            (Method::Exact, Some(k)) => Kernel::Exact(k),
            (Method::Exact, None) if p.beta < 0.0 => {
                return Err(BoucWenError::InvalidParam {
                    name: "beta",
                    value: p.beta,
                    why: "the exact method needs beta >= 0",
                })
            }
            (Method::Exact, None) => {
                return Err(BoucWenError::InvalidParam {
                    name: "n",
                    value: p.n,
                    why: "the exact method needs n = 1 or n = 2",
                })
            }
        };
        Ok(Self::with_kernel(p, kernel))
    }

    fn with_kernel(p: BoucWenParams, kernel: Kernel) -> Self {
        BoucWen {
            p,
            varsigma: 0.0,
            v_prev: p.v_init,
            bound: p.bound(),
            kernel,
            cap_hits: 0,
            last_pieces: 0,
        }
    }

    /// The actuator of a validated scenario (`[actuator]` and
    /// `controller.v0`).
    pub fn from_scenario(s: &Valid) -> Self {
        Self::new(BoucWenParams::from_scenario(s))
    }

    /// [`Method::Exact`] or [`Method::Rk4`], fixed at construction.
    pub fn method(&self) -> Method {
        match self.kernel {
            Kernel::Exact(_) => Method::Exact,
            Kernel::Rk4 { .. } => Method::Rk4,
        }
    }

    /// One sample: advance ς along Δv = v − v_prev, return u and ς.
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
        let mut pieces = 0;
        if dv != 0.0 {
            match self.kernel {
                Kernel::Exact(k) => {
                    self.varsigma = closed_increment(k, self.bound, self.varsigma, dv);
                }
                Kernel::Rk4 { shape, max_h } => {
                    let want = (dv.abs() / max_h).ceil();
                    pieces = if want > f64::from(self.p.max_pieces) {
                        self.cap_hits += 1;
                        self.p.max_pieces
                    } else {
                        // 1 <= want <= max_pieces: exact conversion
                        (want as u32).max(1)
                    };
                    self.varsigma = rk4_pieces(
                        shape,
                        self.p.beta,
                        self.p.chi,
                        self.bound,
                        self.varsigma,
                        dv,
                        pieces,
                    );
                }
            }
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

    /// How many samples hit the RK4 piece cap (always 0 for
    /// [`Method::Exact`]).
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

    /// RK4 pieces used by the last accepted sample: 0 when Δv = 0, and
    /// always 0 for [`Method::Exact`] (no pieces).
    pub fn last_pieces(&self) -> u32 {
        self.last_pieces
    }

    /// The parameters.
    pub fn params(&self) -> &BoucWenParams {
        &self.p
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn params(beta: f64, chi: f64, n: f64) -> BoucWenParams {
        BoucWenParams::example2_shaped(beta, chi, n)
    }

    /// The final clamp only trims rounding: before it, the closed forms
    /// stay within bound·(1 + 4ε) for every start on a grid over [−bound,
    /// bound] (on and next to the bound included) and |Δv| from 1e-12 to
    /// 1e6, and are never NaN.
    #[test]
    fn closed_forms_stay_in_bound_before_the_clamp() {
        let sets = [
            (2.0, 1.0),
            (1.0, 2.0),
            (1.0, 1.0),
            (0.0, 1.0),
            (2.0, -1.0),
            (1e-9, 1.0),
        ];
        let mut ws = vec![0.0];
        let mut w = 1e-12;
        while w < 1e6 {
            ws.push(w);
            w *= 1.7;
        }
        for (beta, chi) in sets {
            for n in [1.0, 2.0] {
                let p = params(beta, chi, n);
                let k = Closed::of(&p).unwrap();
                let bound = p.bound();
                let limit = bound * (1.0 + 4.0 * f64::EPSILON);
                let mut starts = vec![bound, -bound, 0.0, -0.0];
                for j in 0..=64 {
                    starts.push(bound * (f64::from(j) / 32.0 - 1.0));
                }
                for ulps in 1..4u64 {
                    starts.push(f64::from_bits(bound.to_bits() - ulps));
                    starts.push(-f64::from_bits(bound.to_bits() - ulps));
                }
                for &eta0 in &starts {
                    let mut last = eta0;
                    for &w in &ws {
                        let eta = k.advance(eta0, w);
                        assert!(
                            !eta.is_nan() && eta.abs() <= limit,
                            "beta {beta} chi {chi} n {n} eta0 {eta0} w {w}: {eta} (bound {bound})"
                        );
                        if eta0 < 0.0 {
                            // the shortcut from η = 0 is the general form there
                            let r = w / 3.0;
                            assert_eq!(
                                k.positive_from_zero(r).to_bits(),
                                k.positive(0.0, r).to_bits()
                            );
                        }
                        // η never decreases along the motion
                        assert!(eta >= last, "beta {beta} chi {chi} n {n} eta0 {eta0} w {w}");
                        last = eta;
                    }
                }
            }
        }
    }
}
