//! Benchmark (figures, not a test): the cost of one controller step and one
//! plant step for n = 1..10, and the in-process steps/s of both examples.
//!
//! Run: `cargo bench -p cosim --bench models` (add `-- --quick` for a short run).
//! Each figure is the median of several timed repetitions.

use cosim::{Simulation, StepEnd};
use ctrl_proc::Controller;
use plant_proc::Plant;
use shared_types::scenario::{ModeSpec, SineTerm};
use shared_types::{Scenario, MAX_ORDER};
use std::hint::black_box;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// An order-n chain: dx_i = (x_{i+1} + 0.1 sin x_i) dt + 0.1 x_i dw, dx_n = (u − x_n) dt,
/// two modes (the second with a cubic term), so every plant expression is live.
fn order_n_scenario(n: usize) -> Scenario {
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
    let c = &mut s.controller;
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
    s.validate().expect("valid order-n scenario");
    s
}

fn bench_ctrl(s: &Scenario, iters: usize, reps: usize) -> f64 {
    let n = s.order();
    let mut times = Vec::with_capacity(reps);
    for _ in 0..reps {
        let mut c = Controller::from_scenario(s).expect("controller");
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

fn bench_plant(s: &Scenario, iters: usize, reps: usize) -> f64 {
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
/// Bouc–Wen model alone. Returns (steps/s, rows, RK4 pieces per sample,
/// actuator ns per sample).
fn bench_sim(name: &str, steps: u64, reps: usize) -> (f64, u64, f64, f64) {
    let mut s = Scenario::load(name).expect("built-in").scenario;
    s.sim.duration = steps as f64 * s.sim.dt;
    let mut rates = Vec::with_capacity(reps);
    let mut done = 0;
    let mut vs = Vec::with_capacity(steps as usize);
    let mut pieces = 0u64;
    for rep in 0..reps {
        let mut sim = Simulation::new(&s).expect("scenario");
        let start = Instant::now();
        let mut rows = 0u64;
        while let StepEnd::Row(r) = sim.step() {
            black_box(&r);
            rows += 1;
            if rep == 0 {
                vs.push(r.v);
                pieces += u64::from(sim.actuator().last_pieces());
            }
        }
        rates.push(rows as f64 / start.elapsed().as_secs_f64());
        done = rows;
    }
    let mut act_ns = Vec::with_capacity(reps);
    for _ in 0..reps {
        let mut bw = hysteresis_proc::BoucWen::from_scenario(&s).expect("actuator");
        let start = Instant::now();
        for v in &vs {
            black_box(bw.step(black_box(*v)).ok());
        }
        act_ns.push(start.elapsed().as_nanos() as f64 / vs.len().max(1) as f64);
    }
    (
        median(rates),
        done,
        pieces as f64 / done.max(1) as f64,
        median(act_ns),
    )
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
    let steps = if quick { 20_000 } else { 200_000 };
    println!("# in-process loop (plant + controller + actuator + noise + switching, no trace I/O)");
    println!("# actuator = the run's v sequence replayed through Bouc-Wen alone");
    println!(
        "{:<18} {:>8} {:>12} {:>12} {:>14}",
        "scenario", "steps", "steps/s", "RK4 pieces", "actuator ns"
    );
    for name in ["example2", "example1-noise0.1", "example1"] {
        let (rate, rows, pieces, act) = bench_sim(name, steps, reps);
        println!("{name:<18} {rows:>8} {rate:>12.0} {pieces:>12.1} {act:>14.1}");
    }
}
