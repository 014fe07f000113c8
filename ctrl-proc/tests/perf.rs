//! Timing of `Controller::step` (run with
//! `cargo test --release -p ctrl-proc --test perf -- --ignored --nocapture`).
#![allow(clippy::unwrap_used)]

use ctrl_proc::Controller;
use shared_types::Scenario;
use std::hint::black_box;
use std::time::Instant;

fn time_scenario(name: &str) -> f64 {
    let s = Scenario::load(name).unwrap().scenario;
    let mut c = Controller::from_scenario(&s).unwrap();
    let n = c.order();
    let steps = 2_000_000u32;
    let mut x = [0.0f64; 16];
    let mut acc = 0.0;
    let start = Instant::now();
    for k in 0..steps {
        let t = f64::from(k) * 1e-4;
        x[0] = 0.1 * (k & 1023) as f64 / 1024.0;
        let o = c.step(black_box(t), black_box(&x[..n]));
        acc += o.v;
    }
    let ns = start.elapsed().as_nanos() as f64 / f64::from(steps);
    black_box(acc);
    ns
}

#[test]
#[ignore = "timing; run in release with --ignored --nocapture"]
fn controller_step_ns() {
    for name in ["linear1", "example2", "example1"] {
        println!("{name}: {:.1} ns/step", time_scenario(name));
    }
}

#[test]
#[ignore = "timing; run in release with --ignored --nocapture"]
fn parts_ns() {
    use ctrl_proc::{FuzzyBasis, Reference, SineTerm};
    let fb = FuzzyBasis::new(&[-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5], 2.0).unwrap();
    let r = Reference::new(
        0.0,
        vec![
            SineTerm {
                amp: 1.0,
                freq: 0.5,
                phase: 0.0,
            },
            SineTerm {
                amp: 1.0,
                freq: 1.5,
                phase: 0.0,
            },
        ],
    )
    .unwrap();
    let steps = 2_000_000u32;
    let mut acc = 0.0;
    let start = Instant::now();
    for k in 0..steps {
        let x = [0.1 * f64::from(k & 255), 0.2, 0.3, 0.4, 0.5, 0.6];
        acc += fb.s_value(black_box(&x));
    }
    let ns = start.elapsed().as_nanos() as f64 / f64::from(steps);
    println!("s_value (6 inputs, 7 rules): {ns:.1} ns");
    let start = Instant::now();
    let mut d = [0.0; 3];
    for k in 0..steps {
        r.derivatives(black_box(f64::from(k) * 1e-4), &mut d);
        acc += d[2];
    }
    let ns = start.elapsed().as_nanos() as f64 / f64::from(steps);
    println!("reference derivatives (2 terms, order 2): {ns:.1} ns");
    black_box(acc);
}
