//! Compiled plant expressions: one exmex expression per f_{i,σ}, g_{i,σ},
//! ψ_{i,σ} (and ∂ψ_{i,σ}/∂x_j for Milstein), with constants folded and the
//! variable order of exmex mapped onto the plant's slots.
//!
//! exmex is the authority: it parses and validates every text, folds
//! variable-free expressions to constants and differentiates ψ. For
//! evaluation each expression takes the cheapest equivalent form: a
//! constant, a single slot read, or exmex's own `eval` (no allocation: exmex
//! keeps small expressions on the stack). The operators are
//! [`shared_types::math::LibmOps`]: exmex's own set, computed by the `libm`
//! crate, so that the values do not depend on the host's C library.
//!
//! Slots: `x1..xn` are slots `0..n-1`, `u` is slot `n`. exmex sorts the
//! variable names of an expression alphabetically (so `x10` comes before
//! `x2`) and its `eval` takes the values in that order; [`CompiledExpr`]
//! keeps, for every exmex variable, the slot it reads.

use exmex::prelude::*;
use exmex::Differentiate;
use shared_types::math::{self, Expr};
use shared_types::scenario::{INPUT_VAR, MAX_ORDER};
use shared_types::text::one_line;

use crate::PlantError;

/// Number of slots: x1..x_MAX_ORDER and u.
pub const MAX_SLOTS: usize = MAX_ORDER + 1;

/// One compiled expression of the plant.
#[derive(Debug, Clone)]
pub enum CompiledExpr {
    /// Uses no variable: its value, computed once at compile time
    /// (also the zero of an omitted g or ψ list).
    Const(f64),
    /// Exactly one variable and nothing else (e.g. `u`): read the slot.
    Var(usize),
    /// A general expression: exmex evaluates it from the slots in its map.
    Expr(Box<GeneralExpr>),
}

/// A general compiled expression (boxed: exmex keeps its nodes inline).
#[derive(Debug, Clone)]
pub struct GeneralExpr {
    /// The parsed expression.
    ex: Expr,
    /// `map[k]` = slot of exmex's k-th (alphabetical) variable, k < `len`.
    map: [u8; MAX_SLOTS],
    /// Number of variables of `ex`.
    len: usize,
}

impl GeneralExpr {
    fn new(ex: Expr, slots: &[usize]) -> Self {
        let mut map = [0u8; MAX_SLOTS];
        for (m, &s) in map.iter_mut().zip(slots) {
            // Slots are < MAX_SLOTS = 17 (checked by `var_slots`).
            *m = s as u8;
        }
        GeneralExpr {
            ex,
            map,
            len: slots.len().min(MAX_SLOTS),
        }
    }

    /// Slots read by the expression, in exmex's variable order.
    fn slots(&self) -> &[u8] {
        &self.map[..self.len]
    }

    /// exmex's value at `slots`.
    #[inline]
    fn eval(&self, slots: &[f64; MAX_SLOTS]) -> f64 {
        let mut buf = [0.0f64; MAX_SLOTS];
        for (b, &s) in buf.iter_mut().zip(self.slots()) {
            *b = slots[usize::from(s)];
        }
        self.ex.eval(&buf[..self.len]).unwrap_or(f64::NAN)
    }

    /// The cheapest form: a slot read for a bare variable, else exmex.
    fn into_compiled(self, text: &str) -> CompiledExpr {
        if self.len == 1 && self.ex.var_names()[0] == text.trim() {
            return CompiledExpr::Var(usize::from(self.map[0]));
        }
        CompiledExpr::Expr(Box::new(self))
    }
}

impl CompiledExpr {
    /// The zero expression (omitted g or ψ).
    pub(crate) const ZERO: CompiledExpr = CompiledExpr::Const(0.0);

    /// Parse `text` for an order-`n` plant. `allow_u` says whether `u` may
    /// appear; `field` (e.g. `plant.modes[2].psi[1]`) names it in errors.
    /// An order outside 1..=[`MAX_ORDER`] is refused (`u` lives in slot n).
    pub fn compile(text: &str, n: usize, allow_u: bool, field: &str) -> Result<Self, PlantError> {
        order_ok(n, field)?;
        let ex = math::parse(text).map_err(|e| PlantError::Expression {
            field: field.to_string(),
            message: format!(
                "expression `{}` does not parse: {}",
                one_line(text),
                one_line(e.msg())
            ),
        })?;
        Self::from_flatex(ex, text, n, allow_u, field)
    }

    fn from_flatex(
        ex: Expr,
        text: &str,
        n: usize,
        allow_u: bool,
        field: &str,
    ) -> Result<Self, PlantError> {
        let map = var_slots(ex.var_names(), n, allow_u).map_err(|var| PlantError::Expression {
            field: field.to_string(),
            message: format!(
                "expression `{}` uses unknown variable `{}` (allowed: x1..x{n}{})",
                one_line(text),
                one_line(&var),
                if allow_u { ", u" } else { "" }
            ),
        })?;
        if map.is_empty() {
            let v = ex.eval(&[]).map_err(|e| PlantError::Expression {
                field: field.to_string(),
                message: format!(
                    "constant expression `{}`: {}",
                    one_line(text),
                    one_line(e.msg())
                ),
            })?;
            return Ok(CompiledExpr::Const(v));
        }
        Ok(GeneralExpr::new(ex, &map).into_compiled(text))
    }

    /// ∂/∂x_j (j 0-based) of the expression (exmex differentiates it); zero if x_j does not occur.
    /// `field` names it in errors.
    pub fn partial_x(&self, j: usize, n: usize, field: &str) -> Result<Self, PlantError> {
        order_ok(n, field)?;
        let ge: &GeneralExpr = match self {
            CompiledExpr::Const(_) => return Ok(CompiledExpr::ZERO),
            CompiledExpr::Var(slot) => {
                return Ok(CompiledExpr::Const(if *slot == j { 1.0 } else { 0.0 }))
            }
            CompiledExpr::Expr(ge) => ge,
        };
        let ex = &ge.ex;
        let Some(idx) = ge.slots().iter().position(|&s| usize::from(s) == j) else {
            return Ok(CompiledExpr::ZERO);
        };
        let err = |m: String| PlantError::Expression {
            field: field.to_string(),
            message: format!(
                "cannot differentiate `{}` by x{}: {}",
                one_line(ex.unparse()),
                j + 1,
                one_line(&m)
            ),
        };
        // exmex keeps the variables of the original expression in the
        // derivative; re-parse its text to see whether any is still used,
        // and fold it to a constant if not (e.g. ∂(0.5·x2)/∂x2 = 0.5).
        let (d, uses_vars) = on_deep_stack(|| {
            let d = ex.clone().partial(idx)?;
            let uses_vars = math::parse(d.unparse())
                .map(|r| !r.var_names().is_empty())
                .unwrap_or(true);
            Ok::<_, exmex::ExError>((d, uses_vars))
        })
        .map_err(err)?
        .map_err(|e| err(e.msg().to_string()))?;
        if !uses_vars {
            let zeros = [0.0; MAX_SLOTS];
            let v = d
                .eval(&zeros[..d.var_names().len()])
                .map_err(|e| err(e.msg().to_string()))?;
            return Ok(CompiledExpr::Const(v));
        }
        let dmap = var_slots(d.var_names(), n, true).map_err(|v| err(format!("variable `{v}`")))?;
        let dtext = d.unparse().to_string();
        Ok(GeneralExpr::new(d, &dmap).into_compiled(&dtext))
    }

    /// Value at `slots` (x1..xn, u). No allocation; NaN if exmex reports an
    /// error (it only does for a wrong variable count, which cannot happen).
    #[inline]
    pub fn eval(&self, slots: &[f64; MAX_SLOTS]) -> f64 {
        match self {
            CompiledExpr::Const(c) => *c,
            CompiledExpr::Var(s) => slots[*s],
            CompiledExpr::Expr(ge) => ge.eval(slots),
        }
    }
}

/// Stack of the thread that differentiates: exmex's derivative recurses
/// over the expression (a ψ of the most operations the scenario check
/// lets Milstein differentiate, `MAX_MILSTEIN_OPS`, can need
/// several MiB, more than a worker thread's 2 MiB).
const DIFF_STACK_BYTES: usize = 256 << 20;

/// Run `f` on a thread of its own with a [`DIFF_STACK_BYTES`] stack (only
/// the pages it touches are used). Err if no thread can be started.
fn on_deep_stack<T: Send>(f: impl FnOnce() -> T + Send) -> Result<T, String> {
    std::thread::scope(|s| {
        let h = std::thread::Builder::new()
            .name("plant-derivative".into())
            .stack_size(DIFF_STACK_BYTES)
            .spawn_scoped(s, f)
            .map_err(|e| format!("cannot start a thread to differentiate on: {e}"))?;
        Ok(h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
    })
}

/// Err unless 1 ≤ n ≤ [`MAX_ORDER`]: slots x1..xn and u (slot n) must fit
/// the [`MAX_SLOTS`] of an evaluation.
fn order_ok(n: usize, field: &str) -> Result<(), PlantError> {
    if (1..=MAX_ORDER).contains(&n) {
        Ok(())
    } else {
        Err(PlantError::Expression {
            field: field.to_string(),
            message: format!("plant order {n} is out of range 1..={MAX_ORDER}"),
        })
    }
}

/// Slot of every name (`xj` → j−1, `u` → n); Err(name) for an unknown one.
fn var_slots(names: &[String], n: usize, allow_u: bool) -> Result<Vec<usize>, String> {
    names
        .iter()
        .map(|name| {
            if allow_u && name == INPUT_VAR {
                return Ok(n);
            }
            name.strip_prefix('x')
                .filter(|d| !d.starts_with('0') && d.bytes().all(|b| b.is_ascii_digit()))
                .and_then(|d| d.parse::<usize>().ok())
                .filter(|&j| (1..=n.min(MAX_ORDER)).contains(&j))
                .map(|j| j - 1)
                .ok_or_else(|| name.clone())
        })
        .collect()
}
