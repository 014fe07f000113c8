//! Plant expressions: a grammar of exmex expressions (numbers at their
//! extremes, known and unknown variables and functions, unbalanced
//! parentheses, long flat chains, deep nesting), the built-in scenarios'
//! expressions mutated, and random text. The validator and the plant's
//! compiler must agree on every text (of at most `MAX_EXPRESSION_LEN`
//! bytes, the validator's bound) for every order n; a refusal is one
//! line; an accepted expression evaluates at extreme inputs, and a ψ the
//! validator accepts for Milstein differentiates by every state.

use crate::fuzz::gen;
use crate::fuzz::material;
use plant_proc::{CompiledExpr, MAX_SLOTS};
use proptest::prelude::*;
use proptest::sample::select;
use shared_types::scenario::{check_expression, MAX_EXPRESSION_LEN, MAX_ORDER};

/// One expression input.
#[derive(Debug, Clone)]
pub struct Input {
    /// The text.
    pub text: String,
    /// The plant order n it is compiled for (0 and 17 are out of range).
    pub n: usize,
    /// Whether `u` is allowed (f and g; not ψ).
    pub allow_u: bool,
    /// x1..x16 and u for the evaluation.
    pub slots: Vec<f64>,
}

const NAMES: &[&str] = &[
    "x1", "x2", "x3", "x9", "x10", "x16", "x17", "x0", "x01", "u", "y", "X1", "x1x2", "PI", "E",
    "π", "e", "xx", "x", "u1",
];

const FUNCS: &[&str] = &[
    "sin", "cos", "tan", "exp", "ln", "log", "sqrt", "abs", "signum", "atan", "asin", "acos",
    "sinh", "cosh", "tanh", "floor", "ceil", "round", "fract", "log2", "log10", "cbrt", "foo",
    "x1", "",
];

const BINARY: &[&str] = &["+", "-", "*", "/", "^", "%", "**", "&&", "|", " ", "=="];

fn atom() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => select(NAMES).prop_map(str::to_string),
        3 => select(gen::NUM_TOKENS).prop_map(str::to_string),
        1 => gen::text(),
    ]
}

/// A random expression of the grammar (possibly malformed).
pub fn grammar() -> impl Strategy<Value = String> {
    atom().prop_recursive(5, 48, 3, |inner| {
        prop_oneof![
            4 => (inner.clone(), select(BINARY), inner.clone())
                .prop_map(|(a, o, b)| format!("{a}{o}{b}")),
            1 => (select(&["-", "+", "!", "--"][..]), inner.clone())
                .prop_map(|(o, a)| format!("{o}{a}")),
            2 => (select(FUNCS), inner.clone()).prop_map(|(f, a)| format!("{f}({a})")),
            1 => inner.clone().prop_map(|a| format!("({a})")),
            1 => inner.clone().prop_map(|a| format!("({a}")),
            1 => inner.prop_map(|a| format!("{a})")),
        ]
    })
}

/// Long flat chains (`x1+x1+…`) and deep nesting (`sin(sin(…x1…))`).
fn long() -> impl Strategy<Value = String> {
    prop_oneof![
        (select(BINARY), 1..80usize, select(NAMES)).prop_map(|(op, k, a)| vec![a; k].join(op)),
        (
            select(&["sin(", "(", "-(", "exp(", "x1*("][..]),
            1..200usize
        )
            .prop_map(|(open, k)| format!("{}x1{}", open.repeat(k), ")".repeat(k))),
    ]
}

/// The generator.
pub fn input() -> impl Strategy<Value = Input> {
    let text = prop_oneof![
        6 => grammar(),
        3 => gen::mutated_bytes(material::expressions())
            .prop_map(|b| String::from_utf8_lossy(&b).into_owned()),
        1 => long(),
    ];
    (
        text,
        prop_oneof![8 => 1..=MAX_ORDER, 1 => Just(0usize), 1 => Just(MAX_ORDER + 1)],
        any::<bool>(),
        proptest::collection::vec(gen::float(), MAX_SLOTS),
    )
        .prop_map(|(text, n, allow_u, slots)| Input {
            text,
            n,
            allow_u,
            slots,
        })
}

/// Validate, compile, evaluate and (ψ) differentiate.
pub fn run(input: &Input) {
    let field = "plant.modes[1].psi[1]";
    let (text, n) = (input.text.as_str(), input.n);
    let checked = check_expression(field, text, n, input.allow_u);
    let compiled = CompiledExpr::compile(text, n, input.allow_u, field);
    if let Err(e) = &checked {
        crate::fuzz::one_line("expression (validator)", &e.to_string());
    }
    if let Err(e) = &compiled {
        crate::fuzz::one_line("expression (plant)", &e.to_string());
    }
    // The validator also bounds the length (the compiler does not).
    if (1..=MAX_ORDER).contains(&n) && text.len() <= MAX_EXPRESSION_LEN {
        assert_eq!(
            checked.is_ok(),
            compiled.is_ok(),
            "validator and plant disagree on {text:?} (n = {n}): {checked:?} / {compiled:?}"
        );
    }
    let Ok(c) = compiled else { return };
    let mut slots = [0.0; MAX_SLOTS];
    slots.copy_from_slice(&input.slots);
    let _ = c.eval(&slots);
    if input.allow_u || !(1..=MAX_ORDER).contains(&n) || checked.is_err() {
        return;
    }
    if shared_types::scenario::check_milstein_psi(field, text).is_err() {
        return;
    }
    for j in 0..n {
        match c.partial_x(j, n, field) {
            Ok(d) => {
                let _ = d.eval(&slots);
            }
            Err(e) => panic!("ψ {text:?} passes validation but not ∂/∂x{}: {e}", j + 1),
        }
    }
}
