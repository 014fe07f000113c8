//! When a run stops as diverged: a non-finite or runaway signal, checked in
//! the order of one step (x_k at its start, then v_k, the actuator's
//! refusal and u_k when ActuatorSample k reaches the plant).

/// Why and when a run stopped as diverged.
#[derive(Debug, Clone, PartialEq)]
pub struct Divergence {
    /// Step at which the signal was found non-finite or runaway (row k is
    /// not kept; rows 0..k−1 are).
    pub k: u64,
    /// t_k [s].
    pub t: f64,
    /// Which signal: `x1`..`xn`, `v` or `u`.
    pub signal: Signal,
    /// Its value; None where the divergence is taken from the record of
    /// the run a replay replays: that run diverged at step k, where its
    /// record ends, on an arrival the record does not hold (a divergence
    /// of x is found again, with its value).
    pub value: Option<f64>,
}

/// The signal a divergence was found on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Signal {
    /// x_i (0-based index i).
    X(usize),
    /// v, the controller output (or the actuator refused it).
    V,
    /// u, the actuator output.
    U,
}

impl std::fmt::Display for Signal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Signal::X(i) => write!(f, "x{}", i + 1),
            Signal::V => f.write_str("v"),
            Signal::U => f.write_str("u"),
        }
    }
}

impl std::str::FromStr for Signal {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "v" => Ok(Signal::V),
            "u" => Ok(Signal::U),
            _ => s
                .strip_prefix('x')
                .and_then(|d| d.parse::<usize>().ok())
                .filter(|i| *i >= 1)
                .map(|i| Signal::X(i - 1))
                .ok_or_else(|| format!("`{s}` is not a signal (x1.., v, u)")),
        }
    }
}

impl serde::Serialize for Signal {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for Signal {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

impl std::fmt::Display for Divergence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "diverged at t = {} s (step {}): ", Brief(self.t), self.k)?;
        match self.value {
            Some(v) => write!(f, "{} = {}", self.signal, Brief(v)),
            None => write!(
                f,
                "{}, as the run it replays did (its record ends there)",
                self.signal
            ),
        }
    }
}

/// A number as a message shows it: at most 9 decimals with the trailing
/// zeros dropped (t = 4.677, not 4.6770000000000005), and 7 significant
/// digits in scientific notation at and above 10⁶ or below 10⁻³ in
/// magnitude (x1 = 7.557180e301, not 302 digits). `summary.json` keeps
/// the exact value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Brief(pub f64);

impl std::fmt::Display for Brief {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let x = self.0;
        if !x.is_finite() || x == 0.0 {
            return write!(f, "{x}");
        }
        if !(1e-3..1e6).contains(&x.abs()) {
            return write!(f, "{x:.6e}");
        }
        let s = format!("{x:.9}");
        f.write_str(s.trim_end_matches('0').trim_end_matches('.'))
    }
}

/// A value within the divergence limit, or the divergence it is.
#[inline]
pub fn check(k: u64, t: f64, signal: Signal, value: f64, limit: f64) -> Result<(), Divergence> {
    if value.is_finite() && value.abs() <= limit {
        Ok(())
    } else {
        Err(Divergence {
            k,
            t,
            signal,
            value: Some(value),
        })
    }
}

/// Checks x_k before the controller sees it (the first check of a step).
#[inline]
pub fn check_state(k: u64, t: f64, x: &[f64], limit: f64) -> Result<(), Divergence> {
    for (i, xi) in x.iter().enumerate() {
        check(k, t, Signal::X(i), *xi, limit)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::Brief;

    #[test]
    fn brief_numbers_read_as_a_person_writes_them() {
        for (x, s) in [
            (4.6770000000000005, "4.677"),
            (685.371, "685.371"),
            (2.0, "2"),
            (-0.25, "-0.25"),
            (0.0, "0"),
            (3197296.3880285746, "3.197296e6"),
            (-7.557180278093254e301, "-7.557180e301"),
            (1.5e-7, "1.500000e-7"),
            (f64::NAN, "NaN"),
            (f64::NEG_INFINITY, "-inf"),
        ] {
            assert_eq!(Brief(x).to_string(), s, "{x:e}");
        }
    }
}
