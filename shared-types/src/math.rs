//! The math of plant expressions: exmex's operators computed by the
//! pure-Rust `libm` crate (pinned to one version in the workspace), so that
//! an expression gives the same bits on every host.
//!
//! `f64::sin`, `exp`, `ln`, `powf` … call the platform's C library, whose
//! results differ in the last bit between C libraries, versions and
//! architectures; `libm` is Rust code that uses hardware only for exactly
//! rounded operations (sqrt, fma, rounding), so a given version gives the
//! same bits on x86_64 and aarch64 (docs/MODEL.md, "The math library").
//!
//! Data path: scenario text → [`parse`] (the validator, and the plant's
//! compiled expressions) → [`Expr`] → `eval` and `partial` (Milstein's
//! ∂ψ/∂x_j: exmex builds derivatives from these same operators, by name).
//!
//! [`LibmOps`] has exactly the operators, spellings and priorities of
//! exmex's default `FloatOpsFactory`; only the functions behind them
//! change. The exact IEEE operations (+ − × ÷, `sqrt`, `abs`, `signum`,
//! `min`, `max`) stay Rust's own, which give the same bits everywhere.

use exmex::{BinOp, Express, FlatEx, MakeOperators, Operator};

/// A parsed plant expression over [`LibmOps`].
pub type Expr = FlatEx<f64, LibmOps>;

/// Parse `text` with the [`LibmOps`] operators (constant parts are folded
/// with them too).
pub fn parse(text: &str) -> exmex::ExResult<Expr> {
    Expr::parse(text)
}

/// exmex's default float operators with every non-exact function computed
/// by the `libm` crate.
///
/// | text | function |
/// |---|---|
/// | `a ^ b` (priority 4), `atan2(y, x)` | `libm::pow`, `libm::atan2` |
/// | `/` (3), `*` (2), `-` (1, also unary), `+` (0, also unary), `min`, `max` | exact, Rust's |
/// | `sin cos tan asin acos atan sinh cosh tanh asinh acosh atanh` | `libm::` of the same name |
/// | `exp`, `ln` = `log`, `log2`, `log10`, `cbrt` | `libm::exp`, `log`, `log2`, `log10`, `cbrt` |
/// | `floor round ceil trunc fract` | `libm::` (exact; `fract` = a − trunc a) |
/// | `sqrt`, `abs`, `signum` | exact, Rust's |
/// | `PI` `π`, `TAU` `τ`, `E` `e` | the constants |
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord)]
pub struct LibmOps;

impl MakeOperators<f64> for LibmOps {
    fn make<'a>() -> Vec<Operator<'a, f64>> {
        let bin = |apply: fn(f64, f64) -> f64, prio: i64, is_commutative: bool| BinOp {
            apply,
            prio,
            is_commutative,
        };
        vec![
            Operator::make_bin("^", bin(libm::pow, 4, false)),
            Operator::make_bin("*", bin(|a, b| a * b, 2, true)),
            Operator::make_bin("/", bin(|a, b| a / b, 3, false)),
            Operator::make_bin_unary("+", bin(|a, b| a + b, 0, true), |a| a),
            Operator::make_bin_unary("-", bin(|a, b| a - b, 1, false), |a| -a),
            Operator::make_bin("atan2", bin(libm::atan2, 0, false)),
            Operator::make_bin("min", bin(f64::min, 0, false)),
            Operator::make_bin("max", bin(f64::max, 0, false)),
            Operator::make_unary("abs", f64::abs),
            Operator::make_unary("signum", f64::signum),
            Operator::make_unary("sin", libm::sin),
            Operator::make_unary("cos", libm::cos),
            Operator::make_unary("tan", libm::tan),
            Operator::make_unary("asin", libm::asin),
            Operator::make_unary("acos", libm::acos),
            Operator::make_unary("atan", libm::atan),
            Operator::make_unary("sinh", libm::sinh),
            Operator::make_unary("cosh", libm::cosh),
            Operator::make_unary("tanh", libm::tanh),
            Operator::make_unary("asinh", libm::asinh),
            Operator::make_unary("acosh", libm::acosh),
            Operator::make_unary("atanh", libm::atanh),
            Operator::make_unary("floor", libm::floor),
            Operator::make_unary("round", libm::round),
            Operator::make_unary("ceil", libm::ceil),
            Operator::make_unary("trunc", libm::trunc),
            Operator::make_unary("fract", |a| a - libm::trunc(a)),
            Operator::make_unary("exp", libm::exp),
            Operator::make_unary("sqrt", f64::sqrt),
            Operator::make_unary("cbrt", libm::cbrt),
            Operator::make_unary("ln", libm::log),
            Operator::make_unary("log2", libm::log2),
            Operator::make_unary("log10", libm::log10),
            Operator::make_unary("log", libm::log),
            Operator::make_constant("PI", std::f64::consts::PI),
            Operator::make_constant("π", std::f64::consts::PI),
            Operator::make_constant("E", std::f64::consts::E),
            Operator::make_constant("e", std::f64::consts::E),
            Operator::make_constant("TAU", std::f64::consts::TAU),
            Operator::make_constant("τ", std::f64::consts::TAU),
        ]
    }
}
