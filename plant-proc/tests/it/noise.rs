//! The noise stream: reproducible, N(0, dt), independent of the switching.

use plant_proc::noise::stream_rng;
use plant_proc::{NoiseStream, Switching, NOISE_STREAM, SWITCH_STREAM};
use rand::Rng;
use shared_types::scenario::SwitchingSpec;

fn seq(seed: u64, dt: f64, n: usize) -> Vec<f64> {
    let mut s = NoiseStream::new(seed, dt);
    (0..n).map(|_| s.next_dw()).collect()
}

#[test]
fn same_seed_same_sequence_different_seed_differs() {
    let a = seq(7, 1e-3, 1000);
    let b = seq(7, 1e-3, 1000);
    assert_eq!(
        a.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        b.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
    for other in [0, 1, 8, u64::MAX] {
        let c = seq(other, 1e-3, 1000);
        let same = a.iter().zip(&c).filter(|(x, y)| x == y).count();
        assert!(same < 5, "seed {other}: {same} equal values");
    }
}

#[test]
fn increments_are_n0dt() {
    for dt in [1e-3, 1e-4] {
        let n = 400_000;
        let v = seq(3, dt, n);
        let mean = v.iter().sum::<f64>() / n as f64;
        let var = v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1) as f64;
        // standard error of the mean: sqrt(dt/n); of the variance: dt·sqrt(2/n)
        assert!(
            mean.abs() < 5.0 * (dt / n as f64).sqrt(),
            "dt {dt}: mean {mean}"
        );
        assert!(
            (var / dt - 1.0).abs() < 5.0 * (2.0 / n as f64).sqrt(),
            "dt {dt}: var/dt {}",
            var / dt
        );
    }
}

#[test]
fn noise_path_does_not_depend_on_switching() {
    let reference = seq(11, 1e-3, 5000);
    let specs = [
        SwitchingSpec::Periodic {
            period: 0.1,
            initial_mode: 1,
        },
        SwitchingSpec::Random {
            mean_dwell: 0.01,
            min_dwell: 0.0,
            initial_mode: 2,
        },
        SwitchingSpec::Markov {
            rate: 100.0,
            jump: vec![],
            initial_mode: 1,
        },
    ];
    for spec in &specs {
        let mut sw = Switching::new(spec, 3, 11, 1e-3);
        let mut noise = NoiseStream::new(11, 1e-3);
        let mut got = Vec::new();
        for k in 0..5000u64 {
            sw.mode(k);
            got.push(noise.next_dw());
        }
        assert_eq!(got, reference, "{spec}");
    }
    // and the two streams of one seed are not the same numbers
    let mut a = stream_rng(11, NOISE_STREAM);
    let mut b = stream_rng(11, SWITCH_STREAM);
    let same = (0..1000).filter(|_| a.next_u64() == b.next_u64()).count();
    assert_eq!(same, 0);
}

#[test]
fn noise_stream_is_pinned() {
    // Golden values: the derivation (documented in `plant_proc::noise`) must
    // not change silently; a change would alter every recorded run.
    let v = seq(1, 1.0, 3);
    let bits: Vec<u64> = v.iter().map(|x| x.to_bits()).collect();
    println!("golden {bits:x?} = {v:?}");
    assert_eq!(bits, GOLDEN.to_vec());
}

/// ΔW_1..3 of seed 1 at dt = 1 (−0.72903…, −0.26720…, −1.35128…).
const GOLDEN: [u64; 3] = [0xbfe75440bc6ddcf0, 0xbfd119ce41e6515d, 0xbff59ee08e669fb9];

/// The ziggurat of the noise stream (src/normal.rs, over the `libm` crate)
/// draws as `rand_distr::StandardNormal` does: from the same generator the
/// same values, except in the tail |Z| > R = 3.654…, where the value is
/// computed from ln and so may differ in its last bits between libm and the
/// host's C library (about 240 tail draws in a million). The two stay in
/// step (the same outputs consumed), and the wedge test's exp (about 12,000
/// draws) decides alike (a one-ulp difference flips it with probability
/// ~2⁻⁵³).
#[test]
fn ziggurat_draws_as_rand_distr_standard_normal() {
    use rand_distr::{Distribution, StandardNormal};
    const R: f64 = 3.654_152_885_361_009;
    let (mut tail, mut tail_differs) = (0, 0);
    for seed in [0u64, 1, 2, 3] {
        let mut ours = NoiseStream::new(seed, 1.0);
        let mut theirs = stream_rng(seed, NOISE_STREAM);
        for k in 0..250_000 {
            // dt = 1: ΔW_k = 1 · Z_k = Z_k exactly.
            let a = ours.next_dw();
            let b: f64 = StandardNormal.sample(&mut theirs);
            if b.abs() >= R {
                tail += 1;
                let ulps = a.to_bits().abs_diff(b.to_bits());
                assert!(ulps <= 4, "seed {seed}, tail draw {k}: {a} vs {b}");
                tail_differs += usize::from(ulps != 0);
            } else {
                assert_eq!(
                    a.to_bits(),
                    b.to_bits(),
                    "seed {seed}, draw {k}: {a} vs {b}"
                );
            }
        }
    }
    println!("{tail} tail draws, {tail_differs} differ in their last bits");
    assert!((100..500).contains(&tail), "{tail} tail draws");
}
