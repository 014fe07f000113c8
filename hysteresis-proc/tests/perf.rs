//! Timing of `BoucWen::step` (run with
//! `cargo test --release -p hysteresis-proc --test perf -- --ignored --nocapture`).
#![allow(clippy::unwrap_used)]

use hysteresis_proc::{BoucWen, BoucWenParams};
use std::hint::black_box;
use std::time::Instant;

fn time(n: f64, amp: f64) -> (f64, f64) {
    let p = BoucWenParams {
        mu1: 1.0,
        mu2: 2.0,
        beta: 2.0,
        chi: 1.0,
        n,
        max_pieces: 100_000,
        v_init: 0.0,
    };
    let mut bw = BoucWen::new(p).unwrap();
    let steps = 1_000_000u32;
    let mut acc = 0.0;
    let mut pieces = 0u64;
    let start = Instant::now();
    for k in 0..steps {
        let v = amp * (f64::from(k) * 1e-3).sin();
        acc += bw.step(black_box(v)).unwrap().u;
        pieces += u64::from(bw.last_pieces());
    }
    let ns = start.elapsed().as_nanos() as f64 / f64::from(steps);
    black_box(acc);
    (ns, pieces as f64 / f64::from(steps))
}

#[test]
#[ignore = "timing; run in release with --ignored --nocapture"]
fn bouc_wen_step_ns() {
    for (n, amp) in [(2.0, 1.0), (2.0, 100.0), (3.5, 1.0), (1.0, 1.0)] {
        let (ns, pieces) = time(n, amp);
        println!("n = {n}, v = {amp} sin(1e-3 k): {ns:.1} ns/step, {pieces:.2} pieces/step");
    }
}
