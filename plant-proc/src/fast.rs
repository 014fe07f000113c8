//! A compact stack-machine form of an exmex expression, for the hot loop.
//!
//! exmex parses, validates and differentiates every expression; its own
//! evaluator costs 40–80 ns per small expression (operator function
//! pointers, priority bookkeeping). This module re-reads the same text with
//! exmex's grammar — prefix operators (`-`, `sin`, …) bind tighter than any
//! binary operator (`-x^2` is `(-x)^2` in exmex), binary priorities
//! `^` 4 > `/` 3 > `*` 2 > `-` 1 > `+` 0, equal priorities left to right —
//! into postfix code. It is used only if it agrees with exmex's own
//! evaluation at [`CHECK_POINTS`] deterministic points (relative 1e-10);
//! anything it does not know (other operators, a disagreement) keeps exmex.
//!
//! The one deliberate numeric difference to exmex: `a^2` is computed as
//! `a·a` (exmex: `a.powf(2.0)`, which may differ in the last bit); every
//! other power is `powf`. Constant sub-expressions are folded at compile
//! time with the same operations.

use crate::expr::MAX_SLOTS;
use shared_types::scenario::INPUT_VAR;

/// Deepest evaluation stack a fast expression may need.
pub const STACK: usize = 32;
/// Number of points at which a fast expression is checked against exmex.
pub const CHECK_POINTS: usize = 24;

/// A unary function of exmex's float operators.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Func {
    /// `-a`.
    Neg,
    /// `abs`.
    Abs,
    /// `signum`.
    Signum,
    /// `sin`.
    Sin,
    /// `cos`.
    Cos,
    /// `tan`.
    Tan,
    /// `asin`.
    Asin,
    /// `acos`.
    Acos,
    /// `atan`.
    Atan,
    /// `sinh`.
    Sinh,
    /// `cosh`.
    Cosh,
    /// `tanh`.
    Tanh,
    /// `exp`.
    Exp,
    /// `sqrt`.
    Sqrt,
    /// `cbrt`.
    Cbrt,
    /// `ln` and `log`.
    Ln,
    /// `log2`.
    Log2,
    /// `log10`.
    Log10,
    /// `floor`.
    Floor,
    /// `ceil`.
    Ceil,
    /// `round`.
    Round,
    /// `trunc`.
    Trunc,
}

impl Func {
    fn from_name(name: &str) -> Option<Func> {
        Some(match name {
            "abs" => Func::Abs,
            "signum" => Func::Signum,
            "sin" => Func::Sin,
            "cos" => Func::Cos,
            "tan" => Func::Tan,
            "asin" => Func::Asin,
            "acos" => Func::Acos,
            "atan" => Func::Atan,
            "sinh" => Func::Sinh,
            "cosh" => Func::Cosh,
            "tanh" => Func::Tanh,
            "exp" => Func::Exp,
            "sqrt" => Func::Sqrt,
            "cbrt" => Func::Cbrt,
            "ln" | "log" => Func::Ln,
            "log2" => Func::Log2,
            "log10" => Func::Log10,
            "floor" => Func::Floor,
            "ceil" => Func::Ceil,
            "round" => Func::Round,
            "trunc" => Func::Trunc,
            _ => return None,
        })
    }

    #[inline(always)]
    fn apply(self, a: f64) -> f64 {
        match self {
            Func::Neg => -a,
            Func::Abs => a.abs(),
            Func::Signum => a.signum(),
            Func::Sin => a.sin(),
            Func::Cos => a.cos(),
            Func::Tan => a.tan(),
            Func::Asin => a.asin(),
            Func::Acos => a.acos(),
            Func::Atan => a.atan(),
            Func::Sinh => a.sinh(),
            Func::Cosh => a.cosh(),
            Func::Tanh => a.tanh(),
            Func::Exp => a.exp(),
            Func::Sqrt => a.sqrt(),
            Func::Cbrt => a.cbrt(),
            Func::Ln => a.ln(),
            Func::Log2 => a.log2(),
            Func::Log10 => a.log10(),
            Func::Floor => a.floor(),
            Func::Ceil => a.ceil(),
            Func::Round => a.round(),
            Func::Trunc => a.trunc(),
        }
    }
}

/// A binary operator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Bin {
    /// `+`.
    Add,
    /// `-`.
    Sub,
    /// `*`.
    Mul,
    /// `/`.
    Div,
    /// `^` (powf).
    Pow,
}

impl Bin {
    /// exmex's priority of the operator.
    fn prio(self) -> u8 {
        match self {
            Bin::Add => 0,
            Bin::Sub => 1,
            Bin::Mul => 2,
            Bin::Div => 3,
            Bin::Pow => 4,
        }
    }

    #[inline(always)]
    fn apply(self, a: f64, b: f64) -> f64 {
        match self {
            Bin::Add => a + b,
            Bin::Sub => a - b,
            Bin::Mul => a * b,
            Bin::Div => a / b,
            Bin::Pow => a.powf(b),
        }
    }
}

/// One instruction of the postfix code.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Op {
    /// Push a constant.
    Const(f64),
    /// Push slot s (x1..xn = 0..n−1, u = n).
    Var(u8),
    /// Replace the top a by f(a).
    Un(Func),
    /// Replace the top two (a, b) by a ∘ b.
    Bin(Bin),
    /// Replace the top a by a·a (`a^2`).
    Square,
}

/// A compiled postfix expression.
#[derive(Debug, Clone)]
pub struct FastExpr {
    ops: Box<[Op]>,
}

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Num(f64),
    Ident(String),
    Bin(Bin),
    LParen,
    RParen,
}

fn tokenize(text: &str) -> Option<Vec<Tok>> {
    let b = text.as_bytes();
    let mut i = 0;
    let mut out = Vec::new();
    while i < b.len() {
        let c = b[i];
        match c {
            b' ' | b'\t' | b'\n' | b'\r' => i += 1,
            b'(' => {
                out.push(Tok::LParen);
                i += 1;
            }
            b')' => {
                out.push(Tok::RParen);
                i += 1;
            }
            b'+' | b'-' | b'*' | b'/' | b'^' => {
                out.push(Tok::Bin(match c {
                    b'+' => Bin::Add,
                    b'-' => Bin::Sub,
                    b'*' => Bin::Mul,
                    b'/' => Bin::Div,
                    _ => Bin::Pow,
                }));
                i += 1;
            }
            b'{' => {
                let end = text[i..].find('}')? + i;
                out.push(Tok::Ident(text[i + 1..end].to_string()));
                i = end + 1;
            }
            b'0'..=b'9' | b'.' => {
                let start = i;
                while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'.') {
                    i += 1;
                }
                if i + 1 < b.len() && (b[i] == b'e' || b[i] == b'E') {
                    let mut j = i + 1;
                    if b[j] == b'+' || b[j] == b'-' {
                        j += 1;
                    }
                    if j < b.len() && b[j].is_ascii_digit() {
                        while j < b.len() && b[j].is_ascii_digit() {
                            j += 1;
                        }
                        i = j;
                    }
                }
                out.push(Tok::Num(text[start..i].parse().ok()?));
            }
            c if c.is_ascii_alphabetic() || c == b'_' => {
                let start = i;
                while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
                    i += 1;
                }
                out.push(Tok::Ident(text[start..i].to_string()));
            }
            _ => return None,
        }
    }
    Some(out)
}

struct Parser<'t> {
    toks: &'t [Tok],
    pos: usize,
    n: usize,
    ops: Vec<Op>,
}

impl Parser<'_> {
    fn peek(&self) -> Option<&Tok> {
        self.toks.get(self.pos)
    }

    /// expr := operand (bin operand)*, by exmex priorities, left to right.
    fn expr(&mut self) -> Option<()> {
        // Shunting-yard on binary operators; operands emit their own code.
        let mut stack: Vec<Bin> = Vec::new();
        self.operand()?;
        while let Some(Tok::Bin(op)) = self.peek().cloned() {
            self.pos += 1;
            while let Some(&top) = stack.last() {
                if top.prio() >= op.prio() {
                    stack.pop();
                    self.emit_bin(top);
                } else {
                    break;
                }
            }
            stack.push(op);
            self.operand()?;
        }
        while let Some(top) = stack.pop() {
            self.emit_bin(top);
        }
        Some(())
    }

    /// operand := prefix* atom; prefix := `-` | function name.
    fn operand(&mut self) -> Option<()> {
        let mut prefixes: Vec<Func> = Vec::new();
        loop {
            match self.peek()?.clone() {
                Tok::Bin(Bin::Sub) => {
                    prefixes.push(Func::Neg);
                    self.pos += 1;
                }
                Tok::Ident(name) => {
                    if let Some(f) = Func::from_name(&name) {
                        prefixes.push(f);
                        self.pos += 1;
                    } else {
                        break;
                    }
                }
                _ => break,
            }
        }
        self.atom()?;
        for f in prefixes.into_iter().rev() {
            self.emit_un(f);
        }
        Some(())
    }

    fn atom(&mut self) -> Option<()> {
        let tok = self.peek()?.clone();
        self.pos += 1;
        match tok {
            Tok::Num(v) => self.ops.push(Op::Const(v)),
            Tok::LParen => {
                self.expr()?;
                if self.peek()? != &Tok::RParen {
                    return None;
                }
                self.pos += 1;
            }
            Tok::Ident(name) => {
                let c = match name.as_str() {
                    "PI" => Some(std::f64::consts::PI),
                    "E" | "e" => Some(std::f64::consts::E),
                    "TAU" => Some(std::f64::consts::TAU),
                    _ => None,
                };
                match c {
                    Some(v) => self.ops.push(Op::Const(v)),
                    None => {
                        let slot = slot_of(&name, self.n)?;
                        self.ops.push(Op::Var(u8::try_from(slot).ok()?));
                    }
                }
            }
            _ => return None,
        }
        Some(())
    }

    fn emit_un(&mut self, f: Func) {
        if let Some(Op::Const(a)) = self.ops.last().copied() {
            self.ops.pop();
            self.ops.push(Op::Const(f.apply(a)));
        } else {
            self.ops.push(Op::Un(f));
        }
    }

    fn emit_bin(&mut self, op: Bin) {
        let len = self.ops.len();
        if len >= 2 {
            if let (Op::Const(a), Op::Const(b)) = (self.ops[len - 2], self.ops[len - 1]) {
                self.ops.truncate(len - 2);
                let v = if op == Bin::Pow && b == 2.0 {
                    a * a
                } else {
                    op.apply(a, b)
                };
                self.ops.push(Op::Const(v));
                return;
            }
        }
        if op == Bin::Pow && self.ops.last() == Some(&Op::Const(2.0)) {
            self.ops.pop();
            self.ops.push(Op::Square);
            return;
        }
        self.ops.push(Op::Bin(op));
    }
}

/// Slot of a variable name: `xj` → j−1 (1 ≤ j ≤ n), `u` → n.
fn slot_of(name: &str, n: usize) -> Option<usize> {
    if name == INPUT_VAR {
        return Some(n);
    }
    let d = name.strip_prefix('x')?;
    if d.starts_with('0') || !d.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let j: usize = d.parse().ok()?;
    (1..=n).contains(&j).then(|| j - 1)
}

impl FastExpr {
    /// Postfix code of `text` for an order-n plant, or None if the text
    /// uses anything this module does not know, needs a stack deeper than
    /// [`STACK`], or reads a slot outside x1..xn, u.
    pub fn parse(text: &str, n: usize) -> Option<FastExpr> {
        if n + 1 > MAX_SLOTS {
            return None;
        }
        let toks = tokenize(text)?;
        let mut p = Parser {
            toks: &toks,
            pos: 0,
            n,
            ops: Vec::new(),
        };
        p.expr()?;
        if p.pos != toks.len() {
            return None;
        }
        // Stack depth check.
        let mut depth: usize = 0;
        let mut max = 0;
        for op in &p.ops {
            match op {
                Op::Const(_) | Op::Var(_) => depth += 1,
                Op::Un(_) | Op::Square => {
                    if depth < 1 {
                        return None;
                    }
                }
                Op::Bin(_) => {
                    if depth < 2 {
                        return None;
                    }
                    depth -= 1;
                }
            }
            max = max.max(depth);
        }
        if depth != 1 || max > STACK {
            return None;
        }
        Some(FastExpr {
            ops: p.ops.into_boxed_slice(),
        })
    }

    /// The code.
    pub fn ops(&self) -> &[Op] {
        &self.ops
    }

    /// The constant value, if the code is a single constant.
    pub fn as_const(&self) -> Option<f64> {
        match *self.ops {
            [Op::Const(c)] => Some(c),
            _ => None,
        }
    }

    /// The slot, if the code reads a single variable.
    pub fn as_var(&self) -> Option<usize> {
        match *self.ops {
            [Op::Var(s)] => Some(usize::from(s)),
            _ => None,
        }
    }

    /// Value at `slots` (x1..xn, u). No allocation, no panic: the depth was
    /// checked at compile time and indices are masked to the stack size.
    #[inline]
    pub fn eval(&self, slots: &[f64; MAX_SLOTS]) -> f64 {
        const MASK: usize = STACK - 1;
        let mut st = [0.0f64; STACK];
        let mut sp: usize = 0; // number of values on the stack
        for op in self.ops.iter() {
            match *op {
                Op::Const(c) => {
                    st[sp & MASK] = c;
                    sp += 1;
                }
                Op::Var(s) => {
                    st[sp & MASK] = slots[usize::from(s) % MAX_SLOTS];
                    sp += 1;
                }
                Op::Un(f) => {
                    let t = sp.wrapping_sub(1) & MASK;
                    st[t] = f.apply(st[t]);
                }
                Op::Square => {
                    let t = sp.wrapping_sub(1) & MASK;
                    st[t] *= st[t];
                }
                Op::Bin(b) => {
                    sp = sp.wrapping_sub(1);
                    let t = sp.wrapping_sub(1) & MASK;
                    st[t] = b.apply(st[t], st[sp & MASK]);
                }
            }
        }
        st[sp.wrapping_sub(1) & MASK]
    }
}

/// The check points: slot values in roughly [−1.9, 1.9], deterministic,
/// never integers (so `x^0.5`-like and division cases are exercised away
/// from special values).
pub fn check_point(p: usize) -> [f64; MAX_SLOTS] {
    let mut s = [0.0; MAX_SLOTS];
    let mut h: u64 = 0x9E37_79B9_7F4A_7C15 ^ (p as u64).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    for v in s.iter_mut() {
        h ^= h >> 31;
        h = h.wrapping_mul(0x94D0_49BB_1331_11EB);
        h ^= h >> 29;
        let unit = (h >> 11) as f64 / (1u64 << 53) as f64; // [0, 1)
        *v = (unit * 3.8 - 1.9) + 1e-3;
    }
    s
}

/// Whether two values agree for the cross-check (both NaN, equal, or
/// within 1e-10·(1 + |a| + |b|)).
pub fn agree(a: f64, b: f64) -> bool {
    if a.is_nan() || b.is_nan() {
        return a.is_nan() && b.is_nan();
    }
    if a == b {
        return true;
    }
    (a - b).abs() <= 1e-10 * (1.0 + a.abs() + b.abs())
}
