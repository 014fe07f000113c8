//! Byte-for-byte comparison of `fastfmt` with std's `Display`.

use std::fmt::Write as _;

use rand::{Rng, RngExt, SeedableRng};
use rand_pcg::Lcg128Xsl64;
use shared_types::record::float::{push_f64, push_u32, push_u64};

/// The tests' generator: seeded, so every run checks the same values.
type TestRng = Lcg128Xsl64;

/// Log-uniform in `[lo, hi)`, both positive.
fn log_uniform(rng: &mut TestRng, lo: f64, hi: f64) -> f64 {
    (lo.ln() + (hi.ln() - lo.ln()) * rng.random::<f64>()).exp()
}

/// ±1 with equal odds.
fn sign(rng: &mut TestRng) -> f64 {
    if rng.random_bool(0.5) {
        1.0
    } else {
        -1.0
    }
}

/// Reusable buffers; `check` panics on the first mismatch.
#[derive(Default)]
struct Checker {
    ours: Vec<u8>,
    std: String,
    count: u64,
}

impl Checker {
    fn check(&mut self, v: f64) {
        self.ours.clear();
        self.std.clear();
        push_f64(&mut self.ours, v);
        write!(self.std, "{v}").expect("String write");
        assert!(
            self.ours == self.std.as_bytes(),
            "bits {:#018x}: std {:?}, fastfmt {:?}",
            v.to_bits(),
            self.std,
            String::from_utf8_lossy(&self.ours),
        );
        self.count += 1;
    }

    fn check_both_signs(&mut self, v: f64) {
        self.check(v);
        self.check(-v);
    }
}

/// Significant digits of a decimal string in any notation (`-1.25e-7` ->
/// `125`), to compare zmij's digit choice with std's.
fn significant_digits(s: &str) -> String {
    let mantissa = s.split('e').next().unwrap_or(s);
    let digits: String = mantissa.chars().filter(char::is_ascii_digit).collect();
    digits
        .trim_start_matches('0')
        .trim_end_matches('0')
        .to_owned()
}

#[test]
fn special_values() {
    let mut c = Checker::default();
    let values = [
        0.0,
        -0.0,
        f64::NAN,
        -f64::NAN,
        f64::from_bits(0x7ff0_0000_0000_0001),
        f64::from_bits(0xfff8_0000_0000_0001),
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::MIN_POSITIVE,
        -f64::MIN_POSITIVE,
        5e-324,
        -5e-324,
        f64::from_bits(0x000f_ffff_ffff_ffff),
        f64::MAX,
        f64::MIN,
        f64::EPSILON,
        1.0,
        -1.0,
    ];
    for v in values {
        c.check(v);
    }
    for (v, expected) in [
        (0.0, "0"),
        (-0.0, "-0"),
        (1.0, "1"),
        (1e-7, "0.0000001"),
        (f64::NAN, "NaN"),
        (f64::INFINITY, "inf"),
        (f64::NEG_INFINITY, "-inf"),
        // 1245315403051669.25, a tie between ...669.2 and ...669.3.
        (4_981_261_612_206_677.0 / 4.0, "1245315403051669.3"),
    ] {
        let mut out = Vec::new();
        push_f64(&mut out, v);
        assert_eq!(String::from_utf8(out).expect("UTF-8"), expected);
    }
    let mut out = Vec::new();
    push_f64(&mut out, 1e300);
    assert_eq!(out.len(), 301);
    assert!(out.starts_with(b"10") && out[1..].iter().all(|&b| b == b'0'));
}

#[test]
fn listed_values() {
    let mut c = Checker::default();
    let values = [
        0.1,
        0.2,
        0.3,
        0.1 + 0.2,
        1.0 / 3.0,
        2.0 / 3.0,
        123_456_789.0,
        1e15,
        1e16,
        1e17,
        9_007_199_254_740_992.0,
        9_007_199_254_740_993.0,
        9_007_199_254_740_994.0,
        4_503_599_627_370_495.5,
        1e21,
        1e22,
        1e23,
        0.5,
        0.25,
        0.125,
        1.5,
        100.0,
        1e-3,
        1e-11,
        1e-12,
        2.5e-10,
        std::f64::consts::PI,
        std::f64::consts::E,
        299_792_458.0,
        6.02214076e23,
        1.602176634e-19,
        u64::MAX as f64,
        i64::MIN as f64,
    ];
    for v in values {
        c.check_both_signs(v);
    }
}

/// 10^e for every e from -320 to 308, its neighbours a few ulps away, and
/// the multiples 2..9 * 10^e. Covers zmij's switch between positional and
/// exponent notation as well as std's digit-position changes.
#[test]
fn powers_of_ten() {
    let mut c = Checker::default();
    for e in -320..=308 {
        for lead in 1..=9 {
            let p: f64 = format!("{lead}e{e}").parse().expect("float literal");
            if !p.is_finite() {
                continue;
            }
            let mut up = p;
            let mut down = p;
            c.check_both_signs(p);
            for _ in 0..3 {
                up = up.next_up();
                down = down.next_down();
                c.check_both_signs(up);
                c.check_both_signs(down);
            }
        }
    }
    println!("powers_of_ten: {} values checked", c.count);
}

/// First and last few values of every binade, including the subnormal
/// range and the transitions into the infinities and NaNs.
#[test]
fn binary_exponent_boundaries() {
    const MASK: u64 = (1 << 52) - 1;
    let mut c = Checker::default();
    for biased in 0..=0x7ff_u64 {
        for fraction in [0, 1, 2, 3, 1 << 51, MASK - 2, MASK - 1, MASK] {
            let bits = (biased << 52) | fraction;
            c.check_both_signs(f64::from_bits(bits));
        }
    }
    println!("binary_exponent_boundaries: {} values checked", c.count);
}

/// Values `m * 2^-q` whose exact expansion has at most 18 digits: the only
/// ones where the shortest representation can be a tie. zmij breaks ties to
/// even and std to the larger magnitude; this proves the tie handling is
/// exercised, not just that it exists.
#[test]
fn midpoint_ties() {
    let mut rng = TestRng::seed_from_u64(7);
    let mut c = Checker::default();
    let mut zmij_differs = 0_u64;
    let mut zmij = zmij::Buffer::new();
    for q in 1..=25_u32 {
        let limit = (1e18 / 5_f64.powi(q as i32)).min(2_f64.powi(53)) as u64;
        for _ in 0..20_000 {
            let m = (rng.next_u64() % limit) | 1;
            let v = m as f64 / 2_f64.powi(q as i32);
            c.check_both_signs(v);
            let std_digits = significant_digits(&format!("{v}"));
            if significant_digits(zmij.format(v)) != std_digits {
                zmij_differs += 1;
            }
        }
    }
    for v in [
        4_981_261_612_206_677.0 / 4.0,
        1.0 + 2_f64.powi(-17),
        2_f64.powi(-25),
    ] {
        c.check_both_signs(v);
    }
    println!(
        "midpoint_ties: {} values checked, zmij's raw digits differ from std in {zmij_differs}",
        c.count
    );
    assert!(zmij_differs > 10_000, "tie cases not exercised");
}

fn check_random_bits(seed: u64, n: u64) -> u64 {
    let mut rng = TestRng::seed_from_u64(seed);
    let mut c = Checker::default();
    for _ in 0..n {
        c.check(f64::from_bits(rng.next_u64()));
    }
    c.count
}

#[test]
fn random_bit_patterns() {
    let count = check_random_bits(1, 1_000_000);
    println!("random_bit_patterns: {count} values checked");
}

/// 100,000,000 random bit patterns on two threads; run with
/// `cargo test --release -- --ignored`.
#[test]
#[ignore]
fn random_bit_patterns_100m() {
    let total: u64 = std::thread::scope(|s| {
        let handles: Vec<_> = (0..2)
            .map(|t| s.spawn(move || check_random_bits(1000 + t, 50_000_000)))
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("checker thread"))
            .sum()
    });
    assert_eq!(total, 100_000_000);
    println!("random_bit_patterns_100m: {total} values checked");
}

#[test]
fn random_typical_values() {
    let mut rng = TestRng::seed_from_u64(2);
    let mut c = Checker::default();
    for i in 0..1_000_000_u64 {
        let v = match i % 10 {
            0 => rng.random_range(-1e3..1e3),
            1 => sign(&mut rng) * log_uniform(&mut rng, 1e-12, 1e-3),
            2 => sign(&mut rng) * log_uniform(&mut rng, 1e-3, 1e2),
            3 => rng.random::<f64>(),
            4 => (rng.random_range(-1e6..1e6_f64)).round(),
            5 => (rng.random_range(-1e3..1e3_f64) * 1e3).round() / 1e3,
            6 => (rng.next_u64() % 1_000_000) as f64 / 1024.0,
            7 => sign(&mut rng) * log_uniform(&mut rng, 1e-300, 1e300),
            8 => rng.random_range(-1.0..1.0) * 1e-9,
            _ => (rng.next_u64() % 100) as f64 * 0.1,
        };
        c.check(v);
    }
    println!("random_typical_values: {} values checked", c.count);
}

#[test]
fn integers() {
    let mut rng = TestRng::seed_from_u64(3);
    let mut out = Vec::new();
    let mut check_u64 = |v: u64| {
        out.clear();
        push_u64(&mut out, v);
        assert_eq!(out, v.to_string().as_bytes());
    };
    for shift in 0..64 {
        let p = 1_u64 << shift;
        check_u64(p);
        check_u64(p - 1);
        check_u64(p + 1);
    }
    let mut p = 1_u64;
    while let Some(next) = p.checked_mul(10) {
        check_u64(p - 1);
        check_u64(p);
        p = next;
    }
    check_u64(u64::MAX);
    for _ in 0..1_000_000 {
        let v = rng.next_u64();
        check_u64(v);
        check_u64(v >> (v % 64));
    }
    let mut out = Vec::new();
    for v in [0, 1, 9, 10, 99, 100, u32::MAX - 1, u32::MAX] {
        out.clear();
        push_u32(&mut out, v);
        assert_eq!(out, v.to_string().as_bytes());
    }
    for _ in 0..1_000_000 {
        let v = rng.next_u64() as u32;
        out.clear();
        push_u32(&mut out, v);
        assert_eq!(out, v.to_string().as_bytes());
    }
}

/// Integral values take a separate path below 1e15.
#[test]
fn integral_values() {
    let mut rng = TestRng::seed_from_u64(4);
    let mut c = Checker::default();
    for i in 0..100_000 {
        c.check_both_signs(f64::from(i));
    }
    for shift in 0..64 {
        let p = 2_f64.powi(shift);
        c.check_both_signs(p);
        c.check_both_signs(p - 1.0);
        c.check_both_signs(p + 1.0);
    }
    let below = 1e15_f64;
    let mut v = below;
    for _ in 0..1000 {
        v = v.next_down();
        c.check_both_signs(v);
        c.check_both_signs(v.trunc());
    }
    for _ in 0..1_000_000 {
        let digits = rng.next_u64() % 16 + 1;
        let v = (rng.next_u64() % 10_u64.pow(digits as u32)) as f64;
        c.check(v * sign(&mut rng));
    }
    println!("integral_values: {} values checked", c.count);
}

/// The example of `push_f64`'s documentation.
#[test]
fn the_documented_example_holds() {
    let mut out = Vec::new();
    push_f64(&mut out, 1e-7);
    out.push(b',');
    push_f64(&mut out, 2.0);
    assert_eq!(out, b"0.0000001,2");
}
