//! Benchmark (figures, not a test): the cost of one controller step and one
//! plant step for n = 1..10, the Bouc–Wen step by method (exact increments
//! and RK4 pieces), the plant step of the examples by integrator, and the
//! in-process steps/s of both examples.
//!
//! Run: `cargo bench -p cosim --bench models` (add `-- --quick` for a short run).
//! Each figure is the median of several timed repetitions.

use cosim::{Next, Simulation};
use ctrl_proc::Model;
use hysteresis_proc::{BoucWen, BoucWenParams, Method};
use plant_proc::Plant;
use shared_types::scenario::{ControllerModel, Integrator, ModeSpec, SineTerm};
use shared_types::{Scenario, Valid, MAX_ORDER};
use std::hint::black_box;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// An order-n chain: dx_i = (x_{i+1} + 0.1 sin x_i) dt + 0.1 x_i dw, dx_n = (u − x_n) dt,
/// two modes (the second with a cubic term), so every plant expression is live.
fn order_n_scenario(n: usize) -> Valid {
    let mut s = Scenario::load("linear1").expect("built-in").scenario;
    let mode = |cubic: bool| ModeSpec {
        f: (1..=n)
            .map(|i| {
                let next = if i < n {
                    format!("x{}", i + 1)
                } else {
                    "u".into()
                };
                if cubic {
                    format!("{next} - 0.1*x{i}^3")
                } else {
                    format!("{next} + 0.1*sin(x{i})")
                }
            })
            .collect(),
        g: vec![],
        psi: (1..=n).map(|i| format!("0.1*x{i}")).collect(),
    };
    s.plant.x0 = vec![0.1; n];
    s.plant.modes = vec![mode(false), mode(true)];
    s.sim.noise_scale = 1.0;
    let ControllerModel::FuzzyBackstepping(c) = &mut s.controller else {
        unreachable!("linear1 runs the fuzzy backstepping controller")
    };
    c.k = vec![2.0; n];
    c.a = vec![2.0; n];
    c.lambda = vec![1.0; n];
    c.gamma_i = vec![0.5; n];
    c.theta0 = vec![0.5; n];
    c.x0_next = vec![];
    s.reference.terms = vec![SineTerm {
        amp: 0.5,
        freq: 1.0,
        phase: 0.0,
    }];
    s.into_valid().expect("valid order-n scenario")
}

fn bench_ctrl(s: &Valid, iters: usize, reps: usize) -> f64 {
    let n = s.order();
    let mut times = Vec::with_capacity(reps);
    for _ in 0..reps {
        let mut c = Model::from_scenario(s);
        let mut x = [0.0; MAX_ORDER];
        x[..n].copy_from_slice(&s.plant.x0);
        let dt = s.sim.dt;
        let start = Instant::now();
        for k in 0..iters {
            let out = c.step(k as f64 * dt, black_box(&x[..n]));
            // feed back a little so the inputs move like a trajectory
            x[0] = 0.1 * (k as f64 * dt).sin() + 1e-3 * out.v.tanh();
        }
        times.push(start.elapsed().as_nanos() as f64 / iters as f64);
    }
    median(times)
}

fn bench_plant(s: &Valid, iters: usize, reps: usize) -> f64 {
    let n = s.order();
    let mut times = Vec::with_capacity(reps);
    for _ in 0..reps {
        let mut p = Plant::from_scenario(s).expect("plant");
        let mut x = [0.0; MAX_ORDER];
        let start = Instant::now();
        for k in 0..iters {
            if k % 1024 == 0 {
                x[..n].copy_from_slice(&s.plant.x0);
            }
            let mode = 1 + ((k >> 10) & 1) as u32;
            p.step(black_box(&mut x[..n]), 0.1, mode, 1e-3);
        }
        black_box(&x);
        times.push(start.elapsed().as_nanos() as f64 / iters as f64);
    }
    median(times)
}

/// Steps/s of the whole in-process loop (models only, no trace I/O), and
/// the share of the actuator: the same v sequence replayed through a fresh
/// Bouc–Wen model alone. Returns (steps/s, rows, method, actuator ns per
/// sample).
fn bench_sim(name: &str, steps: u64, reps: usize) -> (f64, u64, Method, f64) {
    let base =
        shared_types::scenario::load(name, &shared_types::Overrides::default()).expect("built-in");
    let s = shared_types::scenario::load(
        name,
        &shared_types::Overrides {
            duration: Some(steps as f64 * base.sim.dt),
            ..Default::default()
        },
    )
    .expect("built-in");
    let mut rates = Vec::with_capacity(reps);
    let mut done = 0;
    let mut vs = Vec::with_capacity(steps as usize);
    for rep in 0..reps {
        let mut sim = Simulation::new(&s).expect("scenario");
        let start = Instant::now();
        let mut rows = 0u64;
        while let Next::Row(r) = sim.next_row() {
            black_box(&r);
            rows += 1;
            if rep == 0 {
                vs.push(r.ctrl.map_or(0.0, |c| c.v));
            }
        }
        rates.push(rows as f64 / start.elapsed().as_secs_f64());
        done = rows;
    }
    let method = BoucWen::from_scenario(&s).method();
    let mut act_ns = Vec::with_capacity(reps);
    for _ in 0..reps {
        let mut bw = BoucWen::from_scenario(&s);
        let start = Instant::now();
        for v in &vs {
            black_box(bw.step(black_box(*v)).ok());
        }
        act_ns.push(start.elapsed().as_nanos() as f64 / vs.len().max(1) as f64);
    }
    (median(rates), done, method, median(act_ns))
}

/// ns per Bouc–Wen step with |Δv| ≈ 2 alternating (the Example 2 regime),
/// for exponent n by `method`.
fn bench_actuator(n: f64, method: Method, iters: usize, reps: usize) -> f64 {
    let p = BoucWenParams::example2_shaped(2.0, 1.0, n);
    let mut times = Vec::with_capacity(reps);
    for _ in 0..reps {
        let mut bw = BoucWen::with_method(p, method).expect("actuator");
        let start = Instant::now();
        for k in 0..iters {
            let v = if k % 2 == 0 { 1.0 } else { -1.0 } * (1.0 + 0.05 * (k as f64 * 1e-3).sin());
            black_box(bw.step(black_box(v)).ok());
        }
        times.push(start.elapsed().as_nanos() as f64 / iters as f64);
    }
    median(times)
}

/// ns per plant step of a built-in scenario with an integrator.
fn bench_example_plant(name: &str, integrator: Integrator, iters: usize, reps: usize) -> f64 {
    let mut s = Scenario::load(name).expect("built-in").scenario;
    s.sim.integrator = integrator;
    bench_plant(&s.into_valid().expect("valid"), iters, reps)
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let (iters, reps) = if quick { (20_000, 3) } else { (200_000, 7) };
    println!("# one model step, median of {reps} x {iters} steps");
    println!("{:>3} {:>14} {:>14}", "n", "ctrl ns/step", "plant ns/step");
    for n in 1..=10 {
        let s = order_n_scenario(n);
        let c = bench_ctrl(&s, iters, reps);
        let p = bench_plant(&s, iters, reps);
        println!("{n:>3} {c:>14.1} {p:>14.1}");
    }
    println!();
    println!("# Bouc-Wen step, |dv| ~ 2 alternating (beta 2, chi 1), median of {reps} x {iters}");
    println!("{:>5} {:>10} {:>10}", "n", "exact ns", "RK4 ns");
    for n in [2.0, 1.0] {
        let e = bench_actuator(n, Method::Exact, iters, reps);
        let r = bench_actuator(n, Method::Rk4, iters / 10, reps);
        println!("{n:>5} {e:>10.1} {r:>10.1}");
    }
    let r = bench_actuator(3.5, Method::Rk4, iters / 10, reps);
    println!("{:>5} {:>10} {r:>10.1}", 3.5, "-");
    println!();
    println!("# plant step of the examples (exmex), by integrator, ns");
    for name in ["example2", "example1"] {
        let em = bench_example_plant(name, Integrator::EulerMaruyama, iters, reps);
        let mi = bench_example_plant(name, Integrator::Milstein, iters, reps);
        println!("{name:<10} Euler-Maruyama {em:>8.1}   Milstein {mi:>8.1}");
    }
    println!();
    let steps = if quick { 20_000 } else { 200_000 };
    println!("# in-process loop (plant + controller + actuator + noise + switching, no trace I/O)");
    println!("# actuator = the run's v sequence replayed through Bouc-Wen alone");
    println!(
        "{:<18} {:>8} {:>12} {:>8} {:>14}",
        "scenario", "steps", "steps/s", "method", "actuator ns"
    );
    for name in ["example2", "example1-noise0.1", "example1"] {
        let (rate, rows, method, act) = bench_sim(name, steps, reps);
        println!(
            "{name:<18} {rows:>8} {rate:>12.0} {:>8} {act:>14.1}",
            format!("{method:?}")
        );
    }
}
