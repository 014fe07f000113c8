//! Every validation error of the scenario format: one line, naming the field.

use shared_types::scenario::{Overrides, Scenario, ScenarioError};

fn base_text() -> String {
    shared_types::scenario::BUILTIN
        .iter()
        .find(|(n, _)| *n == "example2")
        .map(|(_, t)| t.to_string())
        .expect("example2 is built in")
}

/// Parse + validate `text`, expect an error whose message contains every needle.
fn expect_err(text: &str, needles: &[&str]) -> String {
    let r = Scenario::from_toml(text, "test.toml").and_then(|s| s.validate());
    let e = r.expect_err("scenario should be rejected").to_string();
    assert!(!e.contains('\n'), "error must be one line: {e:?}");
    for n in needles {
        assert!(e.contains(n), "error {e:?} lacks {n:?}");
    }
    e
}

/// Each `(from, to, needles)`: example2 with its first `from` replaced by
/// `to` is refused with an error naming every needle. (The tables are
/// `rustfmt::skip`: a case a line.)
fn refuses(cases: &[(&str, &str, &[&str])]) {
    for (from, to, needles) in cases {
        let r = Scenario::from_toml(&replace(from, to), "test.toml").and_then(|s| s.validate());
        let e = r
            .expect_err(&format!("`{to}` should be refused"))
            .to_string();
        assert!(!e.contains('\n'), "error must be one line: {e:?}");
        for n in *needles {
            assert!(e.contains(n), "`{to}`: error {e:?} lacks {n:?}");
        }
    }
}

fn replace(from: &str, to: &str) -> String {
    let t = base_text();
    assert!(t.contains(from), "base scenario lacks {from:?}");
    t.replacen(from, to, 1)
}

#[test]
fn base_is_valid() {
    let s = Scenario::from_toml(&base_text(), "x").expect("parses");
    s.validate().expect("valid");
    assert_eq!(s.order(), 2);
    assert_eq!(s.modes(), 2);
    assert_eq!(s.steps(), 40_000);
}

#[test]
fn unknown_key_is_rejected_with_line() {
    let t = replace("mu1 = 1.0", "mu1 = 1.0\nmu3 = 4.0");
    expect_err(&t, &["test.toml", "line", "unknown field", "mu3"]);
    let t = base_text() + "\n[extra]\nfoo = 1\n";
    expect_err(&t, &["unknown field", "extra"]);
}

#[test]
fn malformed_toml_is_one_line() {
    expect_err("name = \"x\"\n[sim\n", &["test.toml", "line"]);
    expect_err(&replace("dt = 1e-3", "dt = \"fast\""), &["line", "dt"]);
}

#[test]
fn order_out_of_range() {
    let t = replace("x0 = [0.0, 0.3]", "x0 = []");
    expect_err(&t, &["plant.x0", "order n = 0"]);
    let x0 = vec!["0.0"; 17].join(", ");
    let t = replace("x0 = [0.0, 0.3]", &format!("x0 = [{x0}]"));
    expect_err(&t, &["plant.x0", "order n = 17"]);
}

#[test]
fn modes_out_of_range() {
    let t = base_text();
    let start = t.find("[[plant.modes]]").expect("modes");
    let end = t.find("[switching]").expect("switching");
    let t = format!("{}{}", &t[..start], &t[end..]).replace(
        "[plant]\nx0 = [0.0, 0.3]",
        "[plant]\nx0 = [0.0, 0.3]\nmodes = []",
    );
    expect_err(&t, &["plant.modes", "m = 0"]);
}

#[test]
fn expression_does_not_parse() {
    let t = replace("\"x2 - x1 + sin(x1)\"", "\"x2 - * (x1\"");
    expect_err(&t, &["plant.modes[1].f[1]", "does not parse"]);
}

#[test]
fn expression_unknown_variable() {
    let t = replace("\"x2 - x1 + sin(x1)\"", "\"x2 - x7\"");
    expect_err(&t, &["plant.modes[1].f[1]", "unknown variable `x7`"]);
    // psi may not use u
    let t = replace("psi = [\"0.5*x2\", \"0\"]", "psi = [\"0.5*u\", \"0\"]");
    expect_err(&t, &["plant.modes[2].psi[1]", "unknown variable `u`"]);
}

#[test]
#[rustfmt::skip]
fn each_bad_value_is_refused_naming_its_field() {
    let centres = "centres = [-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5]";
    refuses(&[
        // lengths that do not match n
        ("f   = [\"x2*(1 + x1^2)\", \"u\"]", "f   = [\"x2\"]", &["plant.modes[2].f", "expected 2 expressions"]),
        ("k = [2.0, 4.0]", "k = [2.0]", &["controller.k", "expected 2 values"]),
        ("theta0 = [0.2, 0.3]", "theta0 = [0.2, 0.3, 0.4]", &["controller.theta0", "expected 2 values"]),
        ("x0_next = [0.0]", "x0_next = [0.0, 1.0]", &["controller.x0_next", "expected 1 values"]),
        // sim.dt > 0
        ("dt = 1e-3", "dt = 0.0", &["sim.dt", "> 0"]),
        ("dt = 1e-3", "dt = -1e-3", &["sim.dt", "> 0"]),
        // finite numbers
        ("dt = 1e-3", "dt = nan", &["sim.dt", "finite"]),
        ("mu2 = 2.0", "mu2 = inf", &["actuator.mu2", "finite"]),
        ("x0 = [0.0, 0.3]", "x0 = [0.0, -inf]", &["plant.x0[2]", "finite"]),
        ("a = [3.0, 2.0]", "a = [3.0, nan]", &["controller.a[2]", "finite"]),
        // the controller's ranges
        (centres, "centres = []", &["controller.centres", "got 0"]),
        (centres, "centres = [0.0, nan]", &["controller.centres[2]", "finite"]),
        ("width = 2.0", "width = 0.0", &["controller.width", "> 0"]),
        ("width = 2.0", "width = inf", &["controller.width", "finite"]),
        ("substeps = 1", "substeps = 0", &["controller.substeps", ">= 1"]),
        ("k = [2.0, 4.0]", "k = [0.0, 4.0]", &["controller.k[1]", "> 0"]),
        ("theta0 = [0.2, 0.3]", "theta0 = [-0.1, 0.3]", &["controller.theta0[1]", ">= 0"]),
        ("gamma = 1.0", "gamma = inf", &["controller.gamma", "finite"]),
        // the switching signal's values
        ("period = 5.0", "period = 0.0", &["switching.period", "> 0"]),
        ("initial_mode = 1", "initial_mode = 3", &["switching.initial_mode", "out of range 1..=2"]),
    ]);
}

#[test]
fn more_fuzzy_rules_than_the_limit_are_refused() {
    let many = vec!["0.0"; shared_types::scenario::MAX_RULES + 1].join(", ");
    let centres = "centres = [-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5]";
    expect_err(
        &replace(centres, &format!("centres = [{many}]")),
        &["controller.centres", "1..=32", "got 33"],
    );
}

#[test]
fn beta_plus_chi_must_be_positive() {
    let t = replace("beta = 2.0", "beta = -1.0").replacen("chi = 1.0", "chi = 0.5", 1);
    expect_err(&t, &["actuator.beta", "beta + chi must be > 0"]);
}

#[test]
fn bouc_wen_exponent() {
    expect_err(&replace("n = 2.0", "n = 0.5"), &["actuator.n", ">= 1"]);
    // n = 1 is a valid Bouc-Wen model
    let s = Scenario::from_toml(&replace("n = 2.0", "n = 1.0"), "x").expect("parses");
    s.validate().expect("n = 1 accepted");
}

#[test]
fn duration_not_a_multiple_of_dt() {
    expect_err(
        &replace("duration = 40.0", "duration = 40.0005"),
        &["sim.duration", "not a whole number of steps"],
    );
}

#[test]
fn unknown_switching_spec() {
    expect_err(
        &replace("kind = \"periodic\"", "kind = \"chaotic\""),
        &["unknown variant", "chaotic"],
    );
    let mut s = Scenario::from_toml(&base_text(), "x").expect("parses");
    let e = s
        .apply_overrides(&Overrides {
            switching: Some("sometimes:3".into()),
            ..Default::default()
        })
        .expect_err("bad override");
    assert!(matches!(e, ScenarioError::Override { .. }));
    assert!(e.to_string().contains("unknown switching spec"), "{e}");
    let e = s
        .apply_overrides(&Overrides {
            switching: Some("periodic:abc".into()),
            ..Default::default()
        })
        .expect_err("bad number");
    assert!(e.to_string().contains("--switching"), "{e}");
}

#[test]
fn overrides_apply() {
    let mut s = Scenario::from_toml(&base_text(), "x").expect("parses");
    s.apply_overrides(&Overrides {
        seed: Some(7),
        duration: Some(2.0),
        noise_scale: Some(0.0),
        switching: Some("random:0.05:0.01".into()),
    })
    .expect("ok");
    s.validate().expect("valid");
    assert_eq!(s.sim.seed, 7);
    assert_eq!(s.steps(), 2000);
    assert_eq!(s.sim.noise_scale, 0.0);
    assert_eq!(
        s.switching,
        shared_types::scenario::SwitchingSpec::Random {
            mean_dwell: 0.05,
            min_dwell: 0.01,
            initial_mode: 1
        }
    );
}

#[test]
fn fingerprint_changes_with_seed() {
    let s = Scenario::from_toml(&base_text(), "x").expect("parses");
    let mut t = s.clone();
    assert_eq!(s.fingerprint(), t.fingerprint());
    t.sim.seed += 1;
    assert_ne!(s.fingerprint(), t.fingerprint());
}

#[test]
fn missing_file_is_clear() {
    let e = Scenario::load("/nonexistent/scenario.toml").expect_err("missing");
    let e = e.to_string();
    assert!(
        e.contains("cannot read scenario /nonexistent/scenario.toml"),
        "{e}"
    );
    assert!(e.contains("example2"), "lists built-ins: {e}");
}

#[test]
fn bouc_wen_bound_must_be_finite() {
    let t = replace("beta = 2.0", "beta = 1e-320").replacen("chi = 1.0", "chi = 0.0", 1);
    expect_err(&t, &["actuator.beta", "bound"]);
}

/// The errors quote the user's text; a carriage return or newline in it is
/// escaped, so the message stays one line (found by the fuzzing).
#[test]
fn quoted_line_breaks_stay_one_line() {
    let t = replace("centres = [", "centres = [-1.5,\r ");
    let e = expect_err(&t, &["line", "\\r"]);
    assert!(!e.contains('\r'), "{e:?}");
    let t = replace("f   = [\"x2 - x1 + sin(x1)\"", "f   = [\"x2 -\\r x1 + (\"");
    let e = expect_err(&t, &["plant.modes[1].f[1]", "does not parse"]);
    assert!(!e.contains('\r'), "{e:?}");
    let mut s = Scenario::from_toml(&base_text(), "x").expect("parses");
    let e = s
        .apply_overrides(&Overrides {
            switching: Some("chaotic\n:1".into()),
            ..Default::default()
        })
        .expect_err("bad override")
        .to_string();
    assert!(!e.contains('\n') && e.contains("chaotic\\n"), "{e:?}");
    let dir = crate::common::scratch("schedule");
    let p = dir.path().join("schedule.txt");
    std::fs::write(&p, "0 1\r5 2\n").expect("write");
    let e = s
        .apply_overrides(&Overrides {
            switching: Some(format!("schedule:{}", p.display())),
            ..Default::default()
        })
        .expect_err("lone carriage return")
        .to_string();
    assert!(
        !e.contains('\r') && e.contains("expected `t mode`"),
        "{e:?}"
    );
}

/// A switching signal faster than the step grid is refused: its events
/// were counted one by one, so a period of 1e-300 s hung the first step
/// (found by the fuzzing).
#[test]
fn switching_faster_than_a_step_is_refused() {
    expect_err(
        &replace("period = 5.0", "period = 1e-300"),
        &["switching.period", "shorter than one step"],
    );
    let random = replace(
        "kind = \"periodic\"\nperiod = 5.0",
        "kind = \"random\"\nmean_dwell = 1e-12\nmin_dwell = 0.0",
    );
    expect_err(&random, &["switching.mean_dwell", "shorter than one step"]);
    // A minimum dwell of a step or more is enough.
    let ok = random.replace("min_dwell = 0.0", "min_dwell = 0.001");
    let s = Scenario::from_toml(&ok, "x").expect("parses");
    s.validate().expect("a minimum dwell of one step is valid");
    let markov = replace(
        "kind = \"periodic\"\nperiod = 5.0",
        "kind = \"markov\"\nrate = 1e300",
    );
    expect_err(&markov, &["switching.rate", "shorter than one step"]);
}

/// A run whose end overflows the 64-bit ns clock of arrival times is
/// refused (found by the fuzzing).
#[test]
fn run_end_fits_the_ns_clock() {
    let t = replace("dt = 1e-3", "dt = 1e9").replace("duration = 40.0", "duration = 2e10");
    expect_err(&t, &["sim.duration", "ns clock"]);
}

/// Milstein differentiates ψ with exmex, whose derivative recursed deep
/// enough to overflow a thread's stack for a sum of 25 terms (found by the
/// fuzzing): such a ψ is refused, and any expression is bounded in length.
#[test]
fn milstein_psi_and_expressions_are_bounded() {
    let long = vec!["x1"; 40].join("+");
    let t = replace(
        "psi = [\"0.5*x1/(2 + x2^2)\", \"0\"]",
        &format!("psi = [\"{long}\", \"0\"]"),
    );
    let em = Scenario::from_toml(&t, "x").expect("parses");
    em.validate()
        .expect("Euler-Maruyama does not differentiate");
    let t = t.replace(
        "integrator = \"euler-maruyama\"",
        "integrator = \"milstein\"",
    );
    expect_err(&t, &["plant.modes[1].psi[1]", "Milstein", "39 operations"]);
    let t = replace(
        "psi = [\"0.5*x1/(2 + x2^2)\", \"0\"]",
        "psi = [\"abs(x1)\", \"0\"]",
    )
    .replace(
        "integrator = \"euler-maruyama\"",
        "integrator = \"milstein\"",
    );
    expect_err(&t, &["plant.modes[1].psi[1]", "`abs` has no derivative"]);
    let huge = vec!["x1"; 3400].join("+");
    let t = replace(
        "f   = [\"x2 - x1 + sin(x1)\"",
        &format!("f   = [\"{huge}\""),
    );
    expect_err(&t, &["plant.modes[1].f[1]", "longer than 10000"]);
}
