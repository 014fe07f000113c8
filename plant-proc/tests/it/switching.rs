//! The switching signal: periodic on the grid, random/Markov dwell laws,
//! schedules, reproducibility.

use plant_proc::Switching;
use shared_types::scenario::SwitchingSpec;

fn periodic(period: f64, initial_mode: usize) -> SwitchingSpec {
    SwitchingSpec::Periodic {
        period,
        initial_mode,
    }
}

/// Exponential dwells of mean `mean_dwell` [s], each at least `min_dwell` [s].
fn random(mean_dwell: f64, min_dwell: f64, initial_mode: usize) -> SwitchingSpec {
    SwitchingSpec::Random {
        mean_dwell,
        min_dwell,
        initial_mode,
    }
}

/// σ_0..σ_{K-1}.
fn run(spec: &SwitchingSpec, m: usize, seed: u64, dt: f64, steps: u64) -> Vec<u32> {
    let mut s = Switching::new(spec, m, seed, dt);
    (0..steps).map(|k| s.mode(k)).collect()
}

/// (start index, length in steps) of every completed dwell.
fn dwells(modes: &[u32]) -> Vec<usize> {
    let mut out = Vec::new();
    let mut start = 0;
    for k in 1..modes.len() {
        if modes[k] != modes[k - 1] {
            if start > 0 {
                out.push(k - start);
            }
            start = k;
        }
    }
    out
}

#[test]
fn periodic_switches_exactly_at_period_over_dt() {
    for (dt, period) in [(1e-3, 5.0_f64), (1e-4, 5.0), (1e-3, 0.3), (0.01, 0.07)] {
        let per = (period / dt).round() as u64;
        let mut s = Switching::new(&periodic(period, 1), 2, 1, dt);
        for k in 0..6 * per {
            let want = 1 + ((k / per) % 2) as u32;
            assert_eq!(s.mode(k), want, "dt {dt} P {period} k {k}");
            assert_eq!(s.switched(), k > 0 && k % per == 0, "k {k}");
        }
    }
    // example: t = 5.0 with dt = 1e-3 switches at k = 5000 exactly
    let v = run(&periodic(5.0, 1), 2, 1, 1e-3, 10_001);
    assert_eq!((v[4999], v[5000], v[9999], v[10_000]), (1, 2, 2, 1));
}

#[test]
fn periodic_cycles_from_initial_mode() {
    let v = run(&periodic(1.0, 2), 3, 1, 0.5, 8);
    assert_eq!(v, vec![2, 2, 3, 3, 1, 1, 2, 2]);
    let mut s = Switching::new(&periodic(1.0, 2), 3, 1, 0.5);
    assert_eq!(s.next_switch_time(), 1.0);
    s.mode(2);
    assert_eq!(s.next_switch_time(), 2.0);
    // m = 1 never switches
    assert!(run(&periodic(0.1, 1), 1, 1, 0.01, 1000)
        .iter()
        .all(|&m| m == 1));
}

#[test]
fn random_dwell_min_and_mean() {
    let (d, min, dt) = (0.5, 0.2, 1e-3);
    let spec = random(d, min, 1);
    let v = run(&spec, 3, 5, dt, 2_000_000); // 2000 s
    let dw = dwells(&v);
    assert!(dw.len() > 3000, "{} switches", dw.len());
    let shortest = *dw.iter().min().expect("dwells") as f64 * dt;
    // a dwell on the grid is at least min_dwell minus one step
    assert!(shortest >= min - dt - 1e-12, "shortest {shortest}");
    let mean = dw.iter().sum::<usize>() as f64 * dt / dw.len() as f64;
    // E max(Exp(D), min) = min + D e^{-min/D}
    let expect = min + d * (-min / d).exp();
    println!(
        "random: {} dwells, mean {mean:.4} (law {expect:.4}, D {d}), min {shortest}",
        dw.len()
    );
    assert!((mean - d).abs() < 0.1 * d, "mean dwell {mean} vs D {d}");
    assert!(
        (mean - expect).abs() < 0.05 * expect,
        "mean dwell {mean} vs {expect}"
    );
    // modes stay in range and always change at a switch
    assert!(v.iter().all(|&m| (1..=3).contains(&m)));
    // all three modes are visited
    for m in 1..=3 {
        assert!(v.contains(&m));
    }
}

#[test]
fn random_without_min_dwell_mean_is_d() {
    let spec = random(0.2, 0.0, 2);
    let v = run(&spec, 2, 9, 1e-3, 1_000_000);
    assert_eq!(v[0], 2);
    let dw = dwells(&v);
    let mean = dw.iter().sum::<usize>() as f64 * 1e-3 / dw.len() as f64;
    assert!((mean - 0.2).abs() < 0.02, "mean {mean}");
    // m = 1 never switches
    assert!(run(&spec, 1, 9, 1e-3, 10_000).iter().all(|&m| m == 1));
}

/// A Markov chain of 3 modes, rate `rate` [1/s] and jump matrix rows
/// `jump` (none: uniform over the other modes) that starts in mode 1.
fn markov_from_1(rate: f64, jump: &[[f64; 3]]) -> SwitchingSpec {
    SwitchingSpec::Markov {
        rate,
        jump: jump.iter().map(|r| r.to_vec()).collect(),
        initial_mode: 1,
    }
}

#[test]
fn markov_mean_holding_and_jump_matrix() {
    let q = 4.0;
    let dt = 1e-3;
    let spec = markov_from_1(q, &[]);
    let v = run(&spec, 3, 2, dt, 1_000_000);
    let dw = dwells(&v);
    let mean = dw.iter().sum::<usize>() as f64 * dt / dw.len() as f64;
    println!(
        "markov: {} holds, mean {mean:.4} (1/q {})",
        dw.len(),
        1.0 / q
    );
    assert!((mean * q - 1.0).abs() < 0.1, "mean holding {mean}");

    // deterministic cycle 1 → 2 → 3 → 1 through the jump matrix
    let cycle = [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]];
    let spec = markov_from_1(q, &cycle);
    let v = run(&spec, 3, 2, dt, 200_000);
    // On the grid two jumps within one step (holding < dt, probability
    // 1 − e^{−q dt} ≈ 0.4 %) show as one jump 1 → 3.
    let (mut succ, mut total) = (0u32, 0u32);
    for k in 1..v.len() {
        if v[k] != v[k - 1] {
            total += 1;
            if v[k] == v[k - 1] % 3 + 1 {
                succ += 1;
            }
        }
    }
    assert!(f64::from(succ) / f64::from(total) > 0.98, "{succ}/{total}");
    // a biased row: from 1, go to 3 with probability 0.9
    let biased = [[0.0, 0.1, 0.9], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
    let spec = markov_from_1(q, &biased);
    let v = run(&spec, 3, 4, dt, 1_000_000);
    let (mut to2, mut to3) = (0, 0);
    for k in 1..v.len() {
        if v[k - 1] == 1 && v[k] == 2 {
            to2 += 1;
        }
        if v[k - 1] == 1 && v[k] == 3 {
            to3 += 1;
        }
    }
    let p3 = f64::from(to3) / f64::from(to2 + to3);
    assert!((p3 - 0.9).abs() < 0.03, "p(1→3) = {p3}");
}

#[test]
fn schedule_follows_entries() {
    let spec = SwitchingSpec::Schedule {
        entries: vec![(0.0, 2), (0.25, 1), (1.0, 3), (1.0005, 1), (1.5, 1)],
    };
    let mut s = Switching::new(&spec, 3, 1, 1e-3);
    let v: Vec<u32> = (0..2000).map(|k| s.mode(k)).collect();
    assert_eq!(v[0], 2);
    assert_eq!(v[249], 2);
    assert_eq!(v[250], 1);
    assert_eq!(v[999], 1);
    assert_eq!(v[1000], 3);
    // a switch between grid points takes effect at the next grid point
    assert_eq!(v[1001], 1);
    assert!(v[1001..].iter().all(|&m| m == 1));
    assert!(s.next_switch_time().is_infinite());
}

#[test]
fn same_seed_same_signal() {
    let spec = random(0.05, 0.01, 1);
    let a = run(&spec, 4, 77, 1e-3, 100_000);
    let b = run(&spec, 4, 77, 1e-3, 100_000);
    assert_eq!(a, b);
    let c = run(&spec, 4, 78, 1e-3, 100_000);
    assert_ne!(a, c);
    let spec = SwitchingSpec::Markov {
        rate: 20.0,
        jump: vec![],
        initial_mode: 3,
    };
    assert_eq!(
        run(&spec, 4, 5, 1e-3, 50_000),
        run(&spec, 4, 5, 1e-3, 50_000)
    );
}

#[test]
fn skipping_steps_applies_every_switch() {
    let spec = periodic(0.1, 1);
    let mut s = Switching::new(&spec, 3, 1, 0.01);
    assert_eq!(s.mode(0), 1);
    // t = 0.25: two switches later
    assert_eq!(s.mode(25), 3);
    assert!(s.switched());
    assert_eq!(s.mode(26), 3);
    assert!(!s.switched());
}

/// A signal faster than the grid, not validated, still costs a bounded
/// number of events per step: a period of 1e-300 s used to hang the first
/// step (found by the fuzzing; the validator refuses it).
#[test]
fn signals_faster_than_a_step_do_not_hang() {
    let dt = 1e-3;
    let specs = [
        periodic(1e-300, 1),
        random(1e-12, 0.0, 1),
        markov_from_1(1e300, &[]),
    ];
    for spec in &specs {
        let modes = run(spec, 3, 1, dt, 2000);
        assert!(modes.iter().all(|m| (1..=3).contains(m)), "{spec:?}");
    }
    // At one step per dwell, the periodic signal changes at every step.
    let modes = run(&specs[0], 2, 1, dt, 6);
    assert_eq!(modes, [1, 2, 1, 2, 1, 2]);
}
