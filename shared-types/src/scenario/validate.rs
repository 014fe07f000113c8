//! The one validator of a scenario: every rule a run needs, each refused
//! with one [`ScenarioError`] line naming the field (`controller.k`,
//! `plant.modes[2].psi[1]`, ...). Nothing downstream checks these again:
//! models and processes are built from the [`Valid`] scenario it returns.

use super::{
    invalid, ControllerModel, ControllerSpec, Integrator, PidSpec, Scenario, ScenarioError,
    SwitchingSpec, Valid, INPUT_VAR, MAX_EXPRESSION_LEN, MAX_MILSTEIN_OPS, MAX_MODES, MAX_ORDER,
    MAX_RULES,
};
use crate::text::one_line;

/// Largest end of a run on the ns clock of arrival times (half of u64,
/// leaving room for latencies) [ns].
const MAX_END_NS: f64 = 9.2e18;

impl Scenario {
    /// Validate and wrap: the scenario every model is built from.
    pub fn into_valid(self) -> Result<Valid, ScenarioError> {
        self.validate()?;
        Ok(Valid(self))
    }

    /// Check everything a run needs. Expressions are checked for syntax and
    /// variables (`x1..xn`, and `u` outside ψ). The sections are checked
    /// in this order and the first error is returned.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let (n, m) = self.check_dimensions()?;
        self.check_sim()?;
        self.check_plant_modes(n)?;
        self.switching.validate(m, self.sim.dt)?;
        self.check_actuator()?;
        self.check_controller(n)?;
        self.check_reference()
    }

    /// The plant's order n (from `plant.x0`, which must be finite) and its
    /// number of modes m, each within the supported range.
    fn check_dimensions(&self) -> Result<(usize, usize), ScenarioError> {
        let n = self.order();
        let m = self.modes();
        if n == 0 || n > MAX_ORDER {
            return Err(invalid(
                "plant.x0",
                format!("order n = {n} out of range 1..={MAX_ORDER}"),
            ));
        }
        if m == 0 || m > MAX_MODES {
            return Err(invalid(
                "plant.modes",
                format!("number of modes m = {m} out of range 1..={MAX_MODES}"),
            ));
        }
        finite_vec("plant.x0", &self.plant.x0)?;
        Ok((n, m))
    }

    /// `[sim]`: dt, a duration of a whole number of steps that fits the ns
    /// clock, the noise scale and the divergence limit.
    fn check_sim(&self) -> Result<(), ScenarioError> {
        let s = &self.sim;
        finite("sim.dt", s.dt)?;
        if s.dt <= 0.0 {
            return Err(invalid("sim.dt", format!("must be > 0, got {}", s.dt)));
        }
        finite("sim.duration", s.duration)?;
        if s.duration <= 0.0 {
            return Err(invalid(
                "sim.duration",
                format!("must be > 0, got {}", s.duration),
            ));
        }
        let k = s.duration / s.dt;
        if (k - k.round()).abs() > 1e-6 * k.max(1.0) || k.round() < 1.0 {
            return Err(invalid(
                "sim.duration",
                format!(
                    "{} s is not a whole number of steps of dt = {} s ({k} steps)",
                    s.duration, s.dt
                ),
            ));
        }
        if k.round() > 1e12 {
            return Err(invalid("sim.duration", format!("{k} steps is too many")));
        }
        // Arrival times are whole ns in 64 bits (with room for latencies).
        let end_ns = (k.round() + 1.0) * (s.dt * 1e9).round().max(1.0);
        if end_ns > MAX_END_NS {
            return Err(invalid(
                "sim.duration",
                format!(
                    "{} s does not fit the ns clock of arrival times (at most {:.3e} s)",
                    s.duration,
                    MAX_END_NS / 1e9
                ),
            ));
        }
        finite("sim.noise_scale", s.noise_scale)?;
        if s.noise_scale < 0.0 {
            return Err(invalid("sim.noise_scale", "must be >= 0"));
        }
        positive("sim.divergence_limit", s.divergence_limit)?;
        Ok(())
    }

    /// `[[plant.modes]]`: n expressions of f (required), g and ψ (optional)
    /// per mode, each parsing and using only the allowed variables; ψ
    /// differentiable under Milstein.
    fn check_plant_modes(&self, n: usize) -> Result<(), ScenarioError> {
        for (j, mode) in self.plant.modes.iter().enumerate() {
            for (name, list, allow_u, required) in [
                ("f", &mode.f, true, true),
                ("g", &mode.g, true, false),
                ("psi", &mode.psi, false, false),
            ] {
                let field = format!("plant.modes[{}].{name}", j + 1);
                if list.is_empty() && !required {
                    continue;
                }
                if list.len() != n {
                    return Err(invalid(
                        field,
                        format!("expected {n} expressions (n = {n}), got {}", list.len()),
                    ));
                }
                for (i, e) in list.iter().enumerate() {
                    let f = format!("{field}[{}]", i + 1);
                    check_expression(&f, e, n, allow_u)?;
                    if name == "psi" && self.sim.integrator == Integrator::Milstein {
                        check_milstein_psi(&f, e)?;
                    }
                }
            }
        }
        Ok(())
    }

    /// `[actuator]`: finite Bouc–Wen parameters with a positive finite
    /// bound (1/(β+χ))^(1/n), n ≥ 1, and at least one RK4 piece.
    fn check_actuator(&self) -> Result<(), ScenarioError> {
        let a = &self.actuator;
        for (f, v) in [
            ("actuator.mu1", a.mu1),
            ("actuator.mu2", a.mu2),
            ("actuator.beta", a.beta),
            ("actuator.chi", a.chi),
            ("actuator.n", a.n),
        ] {
            finite(f, v)?;
        }
        if a.beta + a.chi <= 0.0 {
            return Err(invalid(
                "actuator.beta",
                format!(
                    "beta + chi must be > 0 (the bound (1/(beta+chi))^(1/n) must exist), got {} + {}",
                    a.beta, a.chi
                ),
            ));
        }
        if a.n < 1.0 {
            return Err(invalid(
                "actuator.n",
                format!("Bouc-Wen exponent must be >= 1, got {}", a.n),
            ));
        }
        // libm's pow, as the actuator model computes it (hysteresis-proc).
        let bound = libm::pow(1.0 / (a.beta + a.chi), 1.0 / a.n);
        if !bound.is_finite() || bound <= 0.0 {
            return Err(invalid(
                "actuator.beta",
                format!(
                    "the bound (1/(beta+chi))^(1/n) is not a positive finite number for beta + chi = {:e}, n = {}",
                    a.beta + a.chi,
                    a.n
                ),
            ));
        }
        if a.max_pieces == 0 {
            return Err(invalid("actuator.max_pieces", "must be >= 1"));
        }
        Ok(())
    }

    /// `[controller]`: the checks of its kind.
    fn check_controller(&self, n: usize) -> Result<(), ScenarioError> {
        match &self.controller {
            ControllerModel::FuzzyBackstepping(c) => check_fuzzy_backstepping(c, n),
            ControllerModel::Pid(p) => check_pid(p),
        }
    }

    /// `[reference]`: a finite offset and finite amplitude, frequency and
    /// phase of every term.
    fn check_reference(&self) -> Result<(), ScenarioError> {
        finite("reference.offset", self.reference.offset)?;
        for (j, t) in self.reference.terms.iter().enumerate() {
            finite(&format!("reference.terms[{}].amp", j + 1), t.amp)?;
            finite(&format!("reference.terms[{}].freq", j + 1), t.freq)?;
            finite(&format!("reference.terms[{}].phase", j + 1), t.phase)?;
        }
        Ok(())
    }
}

/// `[controller]` (fuzzy backstepping): n gains each (k, a positive; λ,
/// γ_i, θ̂0 non-negative), finite scalars, n − 1 initial virtual states,
/// the fuzzy centres and width, at least one substep.
fn check_fuzzy_backstepping(c: &ControllerSpec, n: usize) -> Result<(), ScenarioError> {
    for (f, v, positive) in [
        ("controller.k", &c.k, true),
        ("controller.a", &c.a, true),
        ("controller.lambda", &c.lambda, false),
        ("controller.gamma_i", &c.gamma_i, false),
        ("controller.theta0", &c.theta0, false),
    ] {
        if v.len() != n {
            return Err(invalid(
                f,
                format!("expected {n} values (n = {n}), got {}", v.len()),
            ));
        }
        finite_vec(f, v)?;
        for (i, x) in v.iter().enumerate() {
            if positive && *x <= 0.0 {
                return Err(invalid(
                    format!("{f}[{}]", i + 1),
                    format!("must be > 0, got {x}"),
                ));
            }
            if !positive && *x < 0.0 {
                return Err(invalid(
                    format!("{f}[{}]", i + 1),
                    format!("must be >= 0, got {x}"),
                ));
            }
        }
    }
    finite("controller.gamma", c.gamma)?;
    finite("controller.iota0", c.iota0)?;
    finite("controller.v0", c.v0)?;
    if !c.x0_next.is_empty() && c.x0_next.len() != n - 1 {
        return Err(invalid(
            "controller.x0_next",
            format!("expected {} values (n - 1), got {}", n - 1, c.x0_next.len()),
        ));
    }
    finite_vec("controller.x0_next", &c.x0_next)?;
    if c.centres.is_empty() || c.centres.len() > MAX_RULES {
        return Err(invalid(
            "controller.centres",
            format!("needs 1..={MAX_RULES} centres, got {}", c.centres.len()),
        ));
    }
    finite_vec("controller.centres", &c.centres)?;
    positive("controller.width", c.width)?;
    if c.substeps == 0 {
        return Err(invalid("controller.substeps", "must be >= 1"));
    }
    Ok(())
}

/// `[controller] kind = "pid"`: finite gains and v₀.
fn check_pid(p: &PidSpec) -> Result<(), ScenarioError> {
    for (f, v) in [
        ("controller.kp", p.kp),
        ("controller.ki", p.ki),
        ("controller.kd", p.kd),
        ("controller.v0", p.v0),
    ] {
        finite(f, v)?;
    }
    Ok(())
}

impl SwitchingSpec {
    /// Check the signal for m modes on the step grid dt: a mode must last
    /// at least one step on average (a faster signal is never seen on the
    /// grid, and its events would be counted one by one at every step).
    fn validate(&self, m: usize, dt: f64) -> Result<(), ScenarioError> {
        let at_least_a_step = |field: &str, what: &str, v: f64| {
            if v < dt * (1.0 - 1e-9) {
                Err(invalid(
                    field,
                    format!(
                        "{what} {v} s is shorter than one step (dt = {dt} s): a mode lasts at least one step"
                    ),
                ))
            } else {
                Ok(())
            }
        };
        let mode_ok = |field: &str, mode: usize| {
            if mode == 0 || mode > m {
                Err(invalid(field, format!("mode {mode} out of range 1..={m}")))
            } else {
                Ok(())
            }
        };
        match self {
            SwitchingSpec::Periodic {
                period,
                initial_mode,
            } => {
                positive("switching.period", *period)?;
                at_least_a_step("switching.period", "the period", *period)?;
                mode_ok("switching.initial_mode", *initial_mode)
            }
            SwitchingSpec::Random {
                mean_dwell,
                min_dwell,
                initial_mode,
            } => {
                positive("switching.mean_dwell", *mean_dwell)?;
                finite("switching.min_dwell", *min_dwell)?;
                if *min_dwell < 0.0 {
                    return Err(invalid("switching.min_dwell", "must be >= 0"));
                }
                at_least_a_step(
                    "switching.mean_dwell",
                    "the longer of mean and minimum dwell,",
                    mean_dwell.max(*min_dwell),
                )?;
                mode_ok("switching.initial_mode", *initial_mode)
            }
            SwitchingSpec::Markov {
                rate,
                jump,
                initial_mode,
            } => {
                positive("switching.rate", *rate)?;
                at_least_a_step(
                    "switching.rate",
                    "the mean holding time 1/rate =",
                    1.0 / rate,
                )?;
                if !jump.is_empty() {
                    if jump.len() != m || jump.iter().any(|r| r.len() != m) {
                        return Err(invalid(
                            "switching.jump",
                            format!("must be {m} x {m} (m = {m})"),
                        ));
                    }
                    for (i, row) in jump.iter().enumerate() {
                        finite_vec(&format!("switching.jump[{}]", i + 1), row)?;
                        if row.iter().any(|p| *p < 0.0)
                            || (row.iter().sum::<f64>() - 1.0).abs() > 1e-9
                        {
                            return Err(invalid(
                                format!("switching.jump[{}]", i + 1),
                                "entries must be >= 0 and sum to 1",
                            ));
                        }
                    }
                }
                mode_ok("switching.initial_mode", *initial_mode)
            }
            SwitchingSpec::Schedule { entries } => {
                if entries.is_empty() {
                    return Err(invalid("switching.entries", "needs at least one entry"));
                }
                if entries[0].0 != 0.0 {
                    return Err(invalid(
                        "switching.entries",
                        "the first entry must be at t = 0",
                    ));
                }
                let mut last = f64::NEG_INFINITY;
                for (j, (t, mode)) in entries.iter().enumerate() {
                    let f = format!("switching.entries[{}]", j + 1);
                    finite(&f, *t)?;
                    if *t <= last {
                        return Err(invalid(f, "times must increase"));
                    }
                    last = *t;
                    mode_ok(&f, *mode)?;
                }
                Ok(())
            }
        }
    }
}

fn finite(field: &str, v: f64) -> Result<(), ScenarioError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(invalid(field, format!("must be a finite number, got {v}")))
    }
}

/// [`finite`] and > 0.
fn positive(field: &str, v: f64) -> Result<(), ScenarioError> {
    finite(field, v)?;
    if v <= 0.0 {
        return Err(invalid(field, "must be > 0"));
    }
    Ok(())
}

fn finite_vec(field: &str, v: &[f64]) -> Result<(), ScenarioError> {
    for (i, x) in v.iter().enumerate() {
        finite(&format!("{field}[{}]", i + 1), *x)?;
    }
    Ok(())
}

/// The variable names an expression of an order-n plant may use.
pub fn allowed_variables(n: usize, allow_u: bool) -> Vec<String> {
    let mut v: Vec<String> = (1..=n).map(|i| format!("x{i}")).collect();
    if allow_u {
        v.push(INPUT_VAR.to_string());
    }
    v
}

/// Check one plant expression for an order-`n` plant: it parses, and uses
/// only `x1..xn` (and `u` if `allow_u`); `field` names it in the error.
pub fn check_expression(
    field: &str,
    text: &str,
    n: usize,
    allow_u: bool,
) -> Result<(), ScenarioError> {
    use exmex::Express;
    if text.len() > MAX_EXPRESSION_LEN {
        return Err(invalid(
            field,
            format!(
                "expression of {} bytes is longer than {MAX_EXPRESSION_LEN}",
                text.len()
            ),
        ));
    }
    let expr = crate::math::parse(text).map_err(|e| {
        invalid(
            field,
            format!(
                "expression `{}` does not parse: {}",
                one_line(text),
                one_line(e.msg())
            ),
        )
    })?;
    let allowed = allowed_variables(n, allow_u);
    for var in expr.var_names() {
        if !allowed.iter().any(|a| a == var) {
            return Err(invalid(
                field,
                format!(
                    "expression `{}` uses unknown variable `{}` (allowed: {})",
                    one_line(text),
                    one_line(var),
                    allowed.join(", ")
                ),
            ));
        }
    }
    Ok(())
}

/// Operations of an expression text as `MAX_MILSTEIN_OPS` counts them:
/// each `+ - * / ^` and each opening parenthesis (a function call or a
/// group).
pub fn expression_ops(text: &str) -> usize {
    text.bytes().filter(|b| b"+-*/^(".contains(b)).count()
}

/// The operators exmex differentiates (Milstein needs every ∂ψ/∂x_j).
pub const DIFFERENTIABLE_OPS: &[&str] = &[
    "+", "-", "*", "/", "^", "sqrt", "ln", "log", "log10", "log2", "exp", "sin", "cos", "tan",
    "asin", "acos", "atan", "sinh", "cosh", "tanh", "asinh", "acosh", "atanh",
];

/// Check that ψ `text` (of `field`) can be differentiated for Milstein:
/// small enough (`MAX_MILSTEIN_OPS`) and of [`DIFFERENTIABLE_OPS`] only
/// (a text that does not parse is left to [`check_expression`]).
pub fn check_milstein_psi(field: &str, text: &str) -> Result<(), ScenarioError> {
    use exmex::Express;
    if let Ok(ex) = crate::math::parse(text) {
        if let Some(op) = ex
            .operator_reprs()
            .iter()
            .find(|op| !DIFFERENTIABLE_OPS.contains(&op.as_str()))
        {
            return Err(invalid(
                field,
                format!(
                    "Milstein differentiates psi, and `{}` has no derivative (it may use {}): use integrator = \"euler-maruyama\"",
                    one_line(op),
                    DIFFERENTIABLE_OPS.join(" ")
                ),
            ));
        }
    }
    let ops = expression_ops(text);
    if ops > MAX_MILSTEIN_OPS {
        return Err(invalid(
            field,
            format!(
                "Milstein differentiates psi, and `{}` has {ops} operations (+ - * / ^ and parentheses; at most {MAX_MILSTEIN_OPS}): simplify it or use integrator = \"euler-maruyama\"",
                crate::text::cut(text, 60)
            ),
        ));
    }
    Ok(())
}
