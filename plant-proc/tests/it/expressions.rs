//! Compiled expressions vs hand values, variable-order mapping, errors.

use plant_proc::{CompiledExpr, Plant, PlantError, MAX_SLOTS};
use shared_types::scenario::{Integrator, ModeSpec, PlantSpec, MAX_ORDER};
use shared_types::{Scenario, Valid};

fn strings(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

fn spec(x0: Vec<f64>, modes: Vec<(Vec<&str>, Vec<&str>, Vec<&str>)>) -> PlantSpec {
    PlantSpec {
        x0,
        modes: modes
            .into_iter()
            .map(|(f, g, psi)| ModeSpec {
                f: strings(&f),
                g: strings(&g),
                psi: strings(&psi),
            })
            .collect(),
    }
}

fn example(name: &str) -> Valid {
    example_with(name, |_| {})
}

fn example_with(name: &str, edit: impl FnOnce(&mut Scenario)) -> Valid {
    let mut s = Scenario::load(name).expect("built-in scenario").scenario;
    edit(&mut s);
    s.into_valid().expect("valid")
}

#[test]
fn example2_mode1_hand_values() {
    let p = Plant::from_scenario(&example("example2")).expect("compiles");
    assert_eq!(p.order(), 2);
    assert_eq!(p.modes(), 2);
    let x = [0.7, -0.4];
    let u = 1.25;
    let mut d = [0.0; 2];
    p.drift(&x, u, 1, &mut d);
    assert_eq!(d[0], (x[1] - x[0] + f64::sin(x[0])) + 0.0);
    assert_eq!(d[1], u + 0.0);
    let mut psi = [0.0; 2];
    p.diffusion(&x, 1, &mut psi);
    let psi11 = 0.5 * x[0] / (2.0 + x[1] * x[1]);
    assert!((psi[0] - psi11).abs() < 1e-15, "{} vs {psi11}", psi[0]);
    assert_eq!(psi[1], 0.0);
    // mode 2: f1 = x2 (1 + x1^2), ψ12 = 0.5 x2
    p.drift(&x, u, 2, &mut d);
    assert!((d[0] - x[1] * (1.0 + x[0] * x[0])).abs() < 1e-15);
    p.diffusion(&x, 2, &mut psi);
    assert!((psi[0] - 0.5 * x[1]).abs() < 1e-15);
}

#[test]
fn example2_em_step_matches_hand_formula() {
    let mut p = Plant::from_scenario(&example("example2")).expect("compiles");
    let (dt, s) = (1e-3, 1.0);
    let x0 = [0.7, -0.4];
    let (u, dw) = (1.25, 0.031);
    let mut x = x0;
    p.step(&mut x, u, 1, dw);
    let mut d = [0.0; 2];
    let mut psi = [0.0; 2];
    p.drift(&x0, u, 1, &mut d);
    p.diffusion(&x0, 1, &mut psi);
    for i in 0..2 {
        let want = x0[i] + (d[i] * dt + (s * psi[i]) * dw);
        assert_eq!(x[i].to_bits(), want.to_bits(), "state {i}");
    }
    // hand value of x1
    let f1 = x0[1] - x0[0] + x0[0].sin();
    let psi11 = 0.5 * x0[0] / (2.0 + x0[1] * x0[1]);
    assert!((x[0] - (x0[0] + f1 * dt + psi11 * dw)).abs() < 1e-15);
    assert!((x[1] - (x0[1] + u * dt)).abs() < 1e-15);
}

#[test]
fn example1_all_expressions() {
    let p = Plant::from_scenario(&example("example1")).expect("compiles");
    let [x1, x2, x3] = [0.3, -0.6, 1.1];
    let x = [x1, x2, x3];
    let u = -0.8;
    let mut d = [0.0; 3];
    let mut psi = [0.0; 3];
    p.drift(&x, u, 1, &mut d);
    p.diffusion(&x, 1, &mut psi);
    let want_d = [
        x2 - x1 * (1.0 + x1 * x1) + x1.sin(),
        x3 + x2 + 0.1 * x1 * x1,
        (1.0 + x3 * x3) * u - x1 * x1 * x3 + x3 * x3 * x2.sin(),
    ];
    let want_psi = [0.2 * (x1 * x1 + x2 * x2), 2.0 * x1 * x1, x1 * x1];
    for i in 0..3 {
        assert!((d[i] - want_d[i]).abs() < 1e-14, "mode 1 drift {i}");
        assert!((psi[i] - want_psi[i]).abs() < 1e-14, "mode 1 psi {i}");
    }
    p.drift(&x, u, 2, &mut d);
    p.diffusion(&x, 2, &mut psi);
    let want_d = [
        x2 * (1.0 + x1 * x1) + x1 + x1 * x2.sin(),
        x2 + 0.99 * x3 + 0.1 * x1 * x1 * x2.sin(),
        x3 * x3 - x2 * x2 + u + 0.01 * x1 * x3 * x3 * x2.sin(),
    ];
    let want_psi = [0.5 * x2 * x2, x1 * x1 * x2, x1 * x1 * x3];
    for i in 0..3 {
        assert!((d[i] - want_d[i]).abs() < 1e-14, "mode 2 drift {i}");
        assert!((psi[i] - want_psi[i]).abs() < 1e-14, "mode 2 psi {i}");
    }
}

#[test]
fn variable_order_x10_before_x2() {
    // exmex sorts names alphabetically: u, x1, x10, x2, x9 — the map must
    // still send every name to its own state.
    let f10: Vec<&str> = (0..9).map(|_| "0").collect();
    let mut f = vec!["x10*1000 + x2*10 + x1 - u*x9"];
    f.extend(f10);
    let psi = vec![
        "x2 - x10",
        "0",
        "0",
        "0",
        "0",
        "0",
        "0",
        "0",
        "0",
        "x10^2 + x2",
    ];
    let mut p = Plant::new(
        &spec((1..=10).map(f64::from).collect(), vec![(f, vec![], psi)]),
        0.5,
        1.0,
        Integrator::EulerMaruyama,
    )
    .expect("compiles");
    let x: Vec<f64> = (1..=10).map(f64::from).collect();
    let u = 3.0;
    let mut d = [0.0; 10];
    p.drift(&x, u, 1, &mut d);
    assert_eq!(d[0], 10.0 * 1000.0 + 2.0 * 10.0 + 1.0 - 3.0 * 9.0);
    assert!(d[1..].iter().all(|v| *v == 0.0));
    let mut psi = [0.0; 10];
    p.diffusion(&x, 1, &mut psi);
    assert_eq!(psi[0], 2.0 - 10.0);
    assert_eq!(psi[9], 100.0 + 2.0);
    // one step, dt = 0.5, dW = 0.25
    let mut y = x.clone();
    p.step(&mut y, u, 1, 0.25);
    assert_eq!(y[0], 1.0 + (9994.0 * 0.5 + (-8.0) * 0.25));
    assert_eq!(y[9], 10.0 + 102.0 * 0.25);
    assert_eq!(&y[1..9], &x[1..9]);
}

#[test]
fn milstein_term_matches_hand_formula() {
    // ψ_i depends on x̄_i only (docs/MODEL.md §2); ψ3 uses x1 and x3.
    let psi = vec!["0.5*x1", "x1*x2", "x1^2 + x3"];
    let mut p = Plant::new(
        &spec(vec![0.0; 3], vec![(vec!["x2", "x3", "u"], vec![], psi)]),
        0.01,
        0.7,
        Integrator::Milstein,
    )
    .expect("compiles");
    let x0 = [0.4, -1.3, 0.9];
    let (u, dw, dt, s) = (0.2, 0.05, 0.01, 0.7);
    let mut x = x0;
    p.step(&mut x, u, 1, dw);
    let [a, b, c] = x0;
    let psi = [0.5 * a, a * b, a * a + c];
    // ∂ψ_i/∂x_j
    let dpsi = [[0.5, 0.0, 0.0], [b, a, 0.0], [2.0 * a, 0.0, 1.0]];
    let drift = [b, c, u];
    for i in 0..3 {
        let sum: f64 = (0..3).map(|j| psi[j] * dpsi[i][j]).sum();
        let want = x0[i] + drift[i] * dt + s * psi[i] * dw + 0.5 * s * s * sum * (dw * dw - dt);
        assert!((x[i] - want).abs() < 1e-15, "state {i}: {} vs {want}", x[i]);
    }
}

#[test]
fn zero_noise_scale_is_the_ode_step() {
    let s = example_with("example2", |s| s.sim.noise_scale = 0.0);
    let mut p = Plant::from_scenario(&s).expect("compiles");
    let mut x = [0.7, -0.4];
    p.step(&mut x, 1.0, 2, 123.0);
    let want0 = 0.7 + (-0.4 * (1.0 + 0.49)) * 1e-3;
    assert!((x[0] - want0).abs() < 1e-16);
}

fn err_of(modes: Vec<(Vec<&str>, Vec<&str>, Vec<&str>)>) -> PlantError {
    Plant::new(
        &spec(vec![0.0, 0.0], modes),
        1e-3,
        1.0,
        Integrator::Milstein,
    )
    .expect_err("must fail")
}

#[test]
fn errors_name_the_field() {
    let ok = (vec!["x2", "u"], vec![], vec![]);
    // unknown variable in mode 2, psi 1
    let e = err_of(vec![ok.clone(), (vec!["x2", "u"], vec![], vec!["x3", "0"])]);
    let PlantError::Expression { field, message } = &e;
    assert_eq!(field, "plant.modes[2].psi[1]");
    assert!(message.contains("x3"), "{message}");
    // u is not allowed in ψ
    let e = err_of(vec![(vec!["x2", "u"], vec![], vec!["0", "u*x1"])]);
    assert!(matches!(&e, PlantError::Expression { field, .. } if field == "plant.modes[1].psi[2]"));
    // bad syntax in f
    let e = err_of(vec![(vec!["x2", "sin(x1"], vec![], vec![])]);
    assert!(matches!(&e, PlantError::Expression { field, .. } if field == "plant.modes[1].f[2]"));
    assert!(
        e.to_string()
            .starts_with("scenario field `plant.modes[1].f[2]`"),
        "{e}"
    );
    // x0 is not a state
    let e = err_of(vec![ok.clone(), (vec!["x2", "u"], vec!["x0", "0"], vec![])]);
    assert!(matches!(&e, PlantError::Expression { field, .. } if field == "plant.modes[2].g[1]"));
}

#[test]
fn all_builtin_scenarios_compile() {
    for (name, _) in shared_types::scenario::BUILTIN {
        Plant::from_scenario(&example(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        let s = example_with(name, |s| s.sim.integrator = Integrator::Milstein);
        Plant::from_scenario(&s).unwrap_or_else(|e| panic!("{name} (Milstein): {e}"));
    }
}

#[test]
fn milstein_derivatives_of_example1_are_right() {
    // deterministic points in [-1.9, 1.9) for x1..x3 (other slots unused)
    let check_point = |p: usize| {
        let mut s = [0.0; shared_types::MAX_ORDER + 1];
        for (i, v) in s.iter_mut().enumerate() {
            *v = (((p * 7 + i * 13) % 38) as f64) / 10.0 - 1.9 + 1e-3;
        }
        s
    };
    // ψ13 = x1^2 x3 (mode 2): ∂/∂x1 = 2 x1 x3, ∂/∂x3 = x1^2, ∂/∂x2 = 0
    let text = "x1^2*x3";
    let c = CompiledExpr::compile(text, 3, false, "psi").expect("compiles");
    let d1 = c.partial_x(0, 3, "psi").expect("d1");
    let d2 = c.partial_x(1, 3, "psi").expect("d2");
    let d3 = c.partial_x(2, 3, "psi").expect("d3");
    assert!(matches!(d2, CompiledExpr::Const(z) if z == 0.0));
    for p in 0..20 {
        let s = check_point(p);
        assert!((d1.eval(&s) - 2.0 * s[0] * s[2]).abs() < 1e-14);
        assert!((d3.eval(&s) - s[0] * s[0]).abs() < 1e-14);
    }
    // ∂(0.5*x2)/∂x2 is folded to the constant 0.5
    let c = CompiledExpr::compile("0.5*x2", 2, false, "psi").expect("compiles");
    assert!(matches!(c.partial_x(1, 2, "psi"), Ok(CompiledExpr::Const(v)) if v == 0.5));
}

/// exmex differentiates ψ for Milstein by recursion: a sum of 25 terms
/// overflowed the 2 MiB stack of a worker thread (found by the fuzzing).
/// The derivative now runs on a thread with a deep stack (the validator
/// bounds ψ for Milstein; see shared-types/tests/it/validation.rs).
#[test]
fn milstein_derivatives_of_long_psi_on_small_stacks() {
    let psi = vec!["x1*x2"; 16].join("+");
    let s = spec(
        vec![0.1, 0.2],
        vec![(vec!["x2", "u"], vec![], vec![&psi, "0"])],
    );
    let plant = std::thread::Builder::new()
        .stack_size(2 << 20)
        .spawn(move || Plant::new(&s, 1e-3, 1.0, Integrator::Milstein).map(|_| ()))
        .expect("thread")
        .join()
        .expect("no stack overflow");
    plant.expect("a ψ of 31 operations differentiates");
}

/// `u` lives in slot n: compiled for n = 17 (past `MAX_ORDER`), `u` read
/// slot 17 of 17 and the evaluation panicked (found by the fuzzing). An
/// order outside 1..=16 is refused when compiling.
#[test]
fn orders_outside_the_slots_are_refused() {
    for n in [0, MAX_ORDER + 1] {
        for text in ["u", "x1 + u", "2"] {
            let e = CompiledExpr::compile(text, n, true, "plant.modes[1].f[1]")
                .expect_err("order out of range");
            assert!(e.to_string().contains("out of range 1..=16"), "{e}");
        }
    }
    let c = CompiledExpr::compile("x1*u", MAX_ORDER, true, "f").expect("n = 16 compiles");
    let mut slots = [0.0; MAX_SLOTS];
    (slots[0], slots[MAX_ORDER]) = (2.0, 3.0);
    assert_eq!(c.eval(&slots), 6.0);
    assert!(c.partial_x(0, MAX_ORDER + 1, "f").is_err());
}
