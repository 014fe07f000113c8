//! Number formatting for the CSV files of the record (`trace.csv`,
//! `timing.csv`): exactly the bytes of Rust's `{}`, fast.
//!
//! [`push_f64`] appends to a `Vec<u8>` exactly the bytes that
//! `format!("{}", v)` produces, for every `f64` bit pattern (NaN, the
//! infinities, `-0.0` and subnormals included), at a fraction of the cost of
//! `write!(out, "{}", v)`. [`push_u64`] and [`push_u32`] do the same for
//! integers. Nothing is allocated per call: the only allocation is the
//! `Vec`'s own growth, so a buffer reserved up front and flushed to a file in
//! big chunks keeps formatting allocation-free.
//!
//! # What `Display` prints for an `f64`
//!
//! Without a precision, `{}` prints the *shortest* decimal digit string that
//! parses back to the same `f64`, laid out in plain positional notation,
//! never with an exponent and without a trailing `.0`: `1.0` prints as `1`,
//! `1e-7` as `0.0000001`, `1e300` as a `1` followed by 300 zeros, `-0.0` as
//! `-0`, and the non-finite values as `NaN`, `inf` and `-inf`.
//!
//! # Why the output is identical
//!
//! Integral values below 1e15 are printed with [`itoa`]: below 2^53 the
//! rounding interval of an integral value is narrower than 1, so the value
//! itself is its unique shortest representation.
//!
//! All other digits come from the [`zmij`] crate (the Żmij algorithm, based
//! on Schubfach). zmij and std (Grisu with an exact Dragon fallback) compute
//! the same mathematically defined digit string: the shortest decimal inside
//! the value's round-to-nearest interval, end points included exactly when
//! the binary significand is even, and among several shortest candidates the
//! one closest to the exact value. That string is unique except when the
//! exact binary value lies precisely halfway between the two closest
//! shortest candidates. There the two break the tie differently: zmij picks
//! the candidate with the even last digit, std the one of larger magnitude
//! (1245315403051669.25 prints as `1245315403051669.3` with std and as
//! `1245315403051669.2` with zmij; 2^-25 is another such value).
//!
//! A tie needs the exact value to have a decimal expansion of at most 18
//! significant digits, which is decided exactly and cheaply from the bits
//! (see `Midpoint`); only then the digits are compared with the lower
//! candidate and, if zmij chose it, the last digit is incremented. Everything
//! else is layout: zmij writes either positional (`12.5`, `0.001`, `3.0`) or
//! exponent notation (`1.5e+20`, `1e-7`), which is rewritten into std's
//! positional form.
//!
//! The tests check byte equality with `format!("{}", v)` over special
//! values, every binary exponent boundary, all powers of ten and their
//! neighbours, targeted tie cases, integral values, and millions of random
//! bit patterns and typical values; an ignored test checks 100,000,000
//! random bit patterns.

/// Appends `v` formatted exactly like `format!("{}", v)` (the example is
/// asserted in `tests/it/float_format.rs`).
///
/// ```
/// let mut out = Vec::new();
/// shared_types::record::float::push_f64(&mut out, 1e-7);
/// out.push(b',');
/// shared_types::record::float::push_f64(&mut out, 2.0);
/// assert_eq!(out, b"0.0000001,2");
/// ```
#[inline]
pub fn push_f64(out: &mut Vec<u8>, v: f64) {
    let magnitude = v.abs();
    // The common cases are decided from the value alone, so that no branch
    // has to wait for zmij's output.
    if magnitude < 1e15 {
        // `truncated` is exact as an `f64` here, so the comparison holds
        // exactly when `v` is integral.
        let truncated = magnitude as u64;
        if truncated as f64 == magnitude {
            // The shortest representation is the integer itself (see the
            // module documentation). This also prints -0.0 as "-0".
            if v.is_sign_negative() {
                out.push(b'-');
            }
            push_u64(out, truncated);
            return;
        }
        if magnitude >= MIN_POSITIONAL && Midpoint::of(v).is_none() {
            // zmij prints these non-integral values positionally, which is
            // already std's layout (its ".0" suffix only follows integers).
            let mut buffer = zmij::Buffer::new();
            let s = buffer.format_finite(v).as_bytes();
            debug_assert!(!s.contains(&b'e') && !s.ends_with(b".0"));
            out.extend_from_slice(s);
            return;
        }
    }
    push_other(out, v);
}

/// Smallest magnitude that zmij prints in positional notation; it switches
/// to exponent notation below. The bound is tested at every power of ten,
/// and values below it go through the general path, which accepts either
/// notation.
const MIN_POSITIONAL: f64 = 1e-5;

/// Appends the values not handled by [`push_f64`]'s fast paths: tiny and
/// huge magnitudes, ties, and non-finite values.
#[inline(never)]
fn push_other(out: &mut Vec<u8>, v: f64) {
    let mut buffer = zmij::Buffer::new();
    let s = buffer.format(v).as_bytes();
    if v.is_finite() {
        let negative = v.is_sign_negative();
        if negative {
            out.push(b'-');
        }
        // Skip zmij's '-' without a branch on its output.
        push_general(out, &s[usize::from(negative)..], Midpoint::of(v));
    } else {
        // zmij prints "NaN", "inf" and "-inf", as std does.
        out.extend_from_slice(s);
    }
}

/// Appends `v` in decimal, exactly like `format!("{}", v)`.
#[inline]
pub fn push_u64(out: &mut Vec<u8>, v: u64) {
    out.extend_from_slice(itoa::Buffer::new().format(v).as_bytes());
}

/// Appends `v` in decimal, exactly like `format!("{}", v)`.
#[inline]
pub fn push_u32(out: &mut Vec<u8>, v: u32) {
    out.extend_from_slice(itoa::Buffer::new().format(v).as_bytes());
}

/// The exact value of an `f64` whose decimal expansion is short enough for
/// the shortest representation to be a tie between two candidates.
///
/// A finite `v` equals `m * 2^-q` with `m` odd, and then its exact decimal
/// expansion is `(m * 5^q) * 10^-q`, whose last digit is `5` when `q > 0`.
/// A tie between two shortest candidates `d * 10^-(q-1)` and
/// `(d + 1) * 10^-(q-1)` means this expansion has exactly one digit more than
/// the shortest representation, which has at most 17 digits; so it requires
/// `m * 5^q < 10^18`. Integral values (`q == 0`) cannot be ties.
#[derive(Clone, Copy)]
struct Midpoint {
    /// `floor(m * 5^q / 10)`: the candidate of smaller magnitude.
    lower: u64,
    /// Decimal exponent of the candidates' last digit, `-(q - 1)`.
    exp10: i32,
}

impl Midpoint {
    #[inline]
    fn of(v: f64) -> Option<Self> {
        /// `5^25 < 10^18 <= 5^26`, so larger `q` can never qualify.
        const MAX_Q: u32 = 25;
        let bits = v.to_bits();
        let biased_exp = ((bits >> 52) & 0x7ff) as u32;
        let fraction = bits & ((1 << 52) - 1);
        // v = significand * 2^-shift (for shift > 0 only; larger values are
        // integral and rejected below).
        let (significand, shift) = if biased_exp == 0 {
            (fraction, 1074)
        } else {
            (fraction | (1 << 52), 1075_u32.saturating_sub(biased_exp))
        };
        if significand == 0 || shift == 0 {
            return None;
        }
        let zeros = significand.trailing_zeros().min(shift);
        let q = shift - zeros;
        if q == 0 || q > MAX_Q {
            return None;
        }
        let exact = (significand >> zeros).checked_mul(5_u64.pow(q))?;
        if exact >= 1_000_000_000_000_000_000 {
            return None;
        }
        Some(Self {
            lower: exact / 10,
            exp10: 1 - q as i32,
        })
    }
}

/// Rewrites zmij's output `s` for a finite value, without its sign and
/// possibly in exponent notation, into std's positional layout, breaking a
/// tie at `midpoint` the way std does.
fn push_general(out: &mut Vec<u8>, s: &[u8], midpoint: Option<Midpoint>) {
    let decimal = Decimal::parse(s);
    let last_digit = decimal.push_positional(out);
    if let (Some(m), Some(last)) = (midpoint, last_digit) {
        if decimal.is_lower_candidate(m) {
            // zmij rounded the tie to the candidate with the even last
            // digit, std rounds it up; incrementing an even digit cannot
            // carry.
            out[last] += 1;
        }
    }
}

/// A decimal `0.d1 d2 ... dn * 10^point`, where `d1 ... dn` are the digits of
/// `int` followed by those of `frac`, without leading or trailing zeros;
/// zero when both are empty.
struct Decimal<'a> {
    int: &'a [u8],
    frac: &'a [u8],
    point: i32,
}

impl<'a> Decimal<'a> {
    /// Parses zmij's finite, unsigned output: `123.0`, `0.00123`,
    /// `1.23e+45` or `1e-7`.
    fn parse(s: &'a [u8]) -> Self {
        let (mantissa, exp10) = match s.iter().rposition(|&b| b == b'e') {
            Some(e) => (&s[..e], parse_exponent(&s[e + 1..])),
            None => (s, 0),
        };
        let (mut int, mut frac) = match mantissa.iter().position(|&b| b == b'.') {
            Some(dot) => (&mantissa[..dot], &mantissa[dot + 1..]),
            None => (mantissa, &[][..]),
        };
        let mut point = int.len() as i32 + exp10;
        let leading = int.iter().take_while(|&&d| d == b'0').count();
        int = &int[leading..];
        point -= leading as i32;
        if int.is_empty() {
            let leading = frac.iter().take_while(|&&d| d == b'0').count();
            frac = &frac[leading..];
            point -= leading as i32;
        }
        frac = trim_trailing_zeros(frac);
        if frac.is_empty() {
            int = trim_trailing_zeros(int);
        }
        Self { int, frac, point }
    }

    fn len(&self) -> usize {
        self.int.len() + self.frac.len()
    }

    /// Whether these digits are the smaller candidate of the tie at `m`.
    fn is_lower_candidate(&self, m: Midpoint) -> bool {
        let last_exp10 = i64::from(self.point) - self.len() as i64;
        last_exp10 == i64::from(m.exp10)
            && self.len() <= 18
            && self
                .int
                .iter()
                .chain(self.frac)
                .fold(0_u64, |acc, &d| acc * 10 + u64::from(d - b'0'))
                == m.lower
    }

    /// Appends the value in positional notation without trailing fractional
    /// zeros, as std's `Display` does. Returns the index in `out` of the last
    /// significant digit, or `None` for zero.
    fn push_positional(&self, out: &mut Vec<u8>) -> Option<usize> {
        let (int, frac) = (self.int, self.frac);
        let len = self.len();
        if len == 0 {
            out.push(b'0');
            return None;
        }
        let mut trailing_zeros = 0;
        if self.point <= 0 {
            out.extend_from_slice(b"0.");
            out.resize(out.len() + self.point.unsigned_abs() as usize, b'0');
            out.extend_from_slice(int);
            out.extend_from_slice(frac);
        } else if (self.point as usize) < len {
            let point = self.point as usize;
            if point <= int.len() {
                out.extend_from_slice(&int[..point]);
                out.push(b'.');
                out.extend_from_slice(&int[point..]);
                out.extend_from_slice(frac);
            } else {
                out.extend_from_slice(int);
                out.extend_from_slice(&frac[..point - int.len()]);
                out.push(b'.');
                out.extend_from_slice(&frac[point - int.len()..]);
            }
        } else {
            trailing_zeros = self.point as usize - len;
            out.extend_from_slice(int);
            out.extend_from_slice(frac);
            out.resize(out.len() + trailing_zeros, b'0');
        }
        Some(out.len() - 1 - trailing_zeros)
    }
}

fn trim_trailing_zeros(digits: &[u8]) -> &[u8] {
    let len = digits
        .iter()
        .rposition(|&d| d != b'0')
        .map_or(0, |last| last + 1);
    &digits[..len]
}

/// Parses an exponent such as `+300`, `-7` or `12`.
fn parse_exponent(s: &[u8]) -> i32 {
    let (negative, digits) = match s.split_first() {
        Some((b'-', rest)) => (true, rest),
        Some((b'+', rest)) => (false, rest),
        _ => (false, s),
    };
    let magnitude = digits
        .iter()
        .fold(0_i32, |acc, &d| acc * 10 + i32::from(d - b'0'));
    if negative {
        -magnitude
    } else {
        magnitude
    }
}
