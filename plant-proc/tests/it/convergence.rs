//! Strong order of Euler–Maruyama (≈ 0.5) and Milstein (≈ 1.0) on geometric
//! Brownian motion dx = a x dt + b x dw, exact x0·exp((a − b²/2)t + b W_t).

use plant_proc::{NoiseStream, Plant};
use shared_types::scenario::{Integrator, ModeSpec, PlantSpec};

const A: f64 = 1.5;
const B: f64 = 1.0;
const X0: f64 = 1.0;
const T: f64 = 1.0;
const FINE_LOG2: u32 = 12; // 4096 fine Brownian increments on [0, T]
const LEVELS: [u32; 5] = [3, 4, 5, 6, 7]; // coarse dt = T / 2^p
const PATHS: usize = 400;

fn gbm(dt: f64, integrator: Integrator) -> Plant {
    let spec = PlantSpec {
        x0: vec![X0],
        modes: vec![ModeSpec {
            f: vec![format!("{A}*x1")],
            g: vec![],
            psi: vec![format!("{B}*x1")],
        }],
    };
    Plant::new(&spec, dt, 1.0, integrator).expect("compiles")
}

/// (dt, mean |x_T − exact|) per level.
fn strong_errors(integrator: Integrator) -> Vec<(f64, f64)> {
    let nfine = 1usize << FINE_LOG2;
    let dt_fine = T / nfine as f64;
    let mut noise = NoiseStream::new(20240401, dt_fine);
    let mut plants: Vec<Plant> = LEVELS
        .iter()
        .map(|&p| gbm(T / f64::from(1u32 << p), integrator))
        .collect();
    let mut err = vec![0.0; LEVELS.len()];
    let mut dw = vec![0.0; nfine];
    for _ in 0..PATHS {
        let mut w = 0.0;
        for d in dw.iter_mut() {
            *d = noise.next_dw();
            w += *d;
        }
        let exact = X0 * ((A - 0.5 * B * B) * T + B * w).exp();
        for (l, &p) in LEVELS.iter().enumerate() {
            let ratio = nfine >> p;
            let mut x = [X0];
            for chunk in dw.chunks_exact(ratio) {
                let dwc: f64 = chunk.iter().sum();
                plants[l].step(&mut x, 0.0, 1, dwc);
            }
            err[l] += (x[0] - exact).abs();
        }
    }
    LEVELS
        .iter()
        .zip(err)
        .map(|(&p, e)| (T / f64::from(1u32 << p), e / PATHS as f64))
        .collect()
}

/// Least-squares slope of log(err) against log(dt).
fn slope(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    let (mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0);
    for &(dt, e) in points {
        let (x, y) = (dt.ln(), e.ln());
        sx += x;
        sy += y;
        sxx += x * x;
        sxy += x * y;
    }
    (n * sxy - sx * sy) / (n * sxx - sx * sx)
}

/// The strong errors of `i` fall with dt at a slope within `order`.
fn assert_strong_order(i: Integrator, order: std::ops::RangeInclusive<f64>) {
    let e = strong_errors(i);
    let s = slope(&e);
    println!("{i:?}: errors {e:?}, slope {s:.3}");
    assert!(order.contains(&s), "{i:?} slope {s}, errors {e:?}");
}

#[test]
fn euler_maruyama_strong_order_half() {
    assert_strong_order(Integrator::EulerMaruyama, 0.35..=0.65);
}

#[test]
fn milstein_strong_order_one() {
    assert_strong_order(Integrator::Milstein, 0.8..=1.2);
}
