//! Cost of one plant step (release): `cargo test --release -p plant-proc
//! --test perf -- --ignored --nocapture`.

use plant_proc::{NoiseStream, Plant, Switching};
use shared_types::Scenario;
use std::hint::black_box;
use std::time::Instant;

fn ns_per_step(name: &str, integrator: shared_types::scenario::Integrator) -> (f64, f64) {
    let mut s = Scenario::load(name).expect("built-in").scenario;
    s.sim.integrator = integrator;
    let mut p = Plant::from_scenario(&s).expect("compiles");
    let mut noise = NoiseStream::new(1, s.sim.dt);
    let mut sw = Switching::new(&s.switching, s.modes(), 1, s.sim.dt);
    let n = 2_000_000u64;
    let mut x = s.plant.x0.clone();
    let dws: Vec<f64> = (0..1024).map(|_| noise.next_dw()).collect();
    // plant step alone, both modes alternating every 1024 steps
    let t0 = Instant::now();
    for k in 0..n {
        let mode = 1 + ((k >> 10) & 1) as u32;
        p.step(
            black_box(&mut x),
            black_box(0.1),
            mode,
            dws[(k & 1023) as usize],
        );
        // keep the state bounded and non-trivial
        if (k & 1023) == 1023 {
            x.copy_from_slice(&s.plant.x0);
        }
    }
    let step = t0.elapsed().as_nanos() as f64 / n as f64;
    black_box(&x);
    // noise + switching + step
    let t0 = Instant::now();
    for k in 0..n {
        let mode = sw.mode(k);
        let dw = noise.next_dw();
        p.step(black_box(&mut x), black_box(0.1), mode, dw);
        if (k & 1023) == 1023 {
            x.copy_from_slice(&s.plant.x0);
        }
    }
    let all = t0.elapsed().as_nanos() as f64 / n as f64;
    black_box(&x);
    (step, all)
}

#[test]
#[ignore = "timing; run in release"]
fn plant_step_cost() {
    use shared_types::scenario::Integrator::*;
    for name in ["example2", "example1"] {
        for integ in [EulerMaruyama, Milstein] {
            let (step, all) = ns_per_step(name, integ);
            println!("{name} {integ:?}: step {step:.1} ns, with noise+switching {all:.1} ns");
        }
    }
}

#[test]
#[ignore = "timing; run in release"]
fn expression_eval_cost() {
    use plant_proc::{CompiledExpr, MAX_SLOTS};
    let mut slots = [0.0; MAX_SLOTS];
    slots[0] = 0.3;
    slots[1] = 0.2;
    for text in [
        "x2 - x1 + sin(x1)",
        "0.5*x1/(2 + x2^2)",
        "x2*(1 + x1^2)",
        "x1",
    ] {
        let e = CompiledExpr::compile(text, 2, true, "f").expect("compiles");
        let n = 5_000_000;
        let t0 = Instant::now();
        let mut acc = 0.0;
        for k in 0..n {
            slots[0] = black_box(0.3 + (k & 7) as f64 * 1e-3);
            acc += e.eval(black_box(&slots));
        }
        black_box(acc);
        println!(
            "`{text}`: {:.1} ns",
            t0.elapsed().as_nanos() as f64 / n as f64
        );
    }
}
