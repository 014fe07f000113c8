//! Command-line overrides shared by `cosim`, the three processes and the
//! supervisor: `--seed`, `--duration`, `--noise-scale`, `--switching`; and
//! the run length `--duration` gives ([`RunLength`]: seconds, or `inf`).

use super::{Scenario, ScenarioError, SwitchingSpec};
use crate::text::one_line;

/// The one line a run with an end refuses `--duration inf` with (lockstep,
/// `cosim sim`, `mc`, `sweep`).
pub const UNTIL_STOPPED_REFUSED: &str =
    "--duration inf: only a real-time run can go until it is stopped";

/// What `--duration` says: a length in seconds (it overrides
/// `sim.duration`), or `inf`: a real-time run that goes until it is
/// stopped (Ctrl-C); the scenario's own `sim.duration` then stays as it is
/// (finite, and in the fingerprint), only the plant does not stop there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RunLength {
    /// S seconds (overrides `sim.duration`; the validator checks it).
    Seconds(f64),
    /// `inf`: until the run is stopped (real time only).
    UntilStopped,
}

impl std::str::FromStr for RunLength {
    type Err = String;
    /// `inf` (also `infinity`, `+inf`, any case) or a number of seconds;
    /// any other non-finite number is refused here.
    fn from_str(s: &str) -> Result<Self, String> {
        let v = s
            .trim()
            .parse::<f64>()
            .map_err(|_| format!("`{}` is not a number of seconds or `inf`", one_line(s)))?;
        if v == f64::INFINITY {
            Ok(RunLength::UntilStopped)
        } else if v.is_finite() {
            Ok(RunLength::Seconds(v))
        } else {
            Err(format!(
                "`{}` is not a number of seconds or `inf`",
                one_line(s)
            ))
        }
    }
}

impl std::fmt::Display for RunLength {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunLength::Seconds(s) => write!(f, "{s}"),
            RunLength::UntilStopped => f.write_str("inf"),
        }
    }
}

/// Command-line overrides shared by `cosim sim`, the processes and the
/// launch script.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overrides {
    /// `--seed N`.
    pub seed: Option<u64>,
    /// `--duration S`.
    pub duration: Option<f64>,
    /// `--noise-scale S`.
    pub noise_scale: Option<f64>,
    /// `--switching periodic:P|random:MEAN[:MIN]|markov:RATE|schedule:FILE`.
    pub switching: Option<String>,
}

/// Parse `periodic:P`, `random:MEAN[:MIN]`, `markov:RATE`, `schedule:FILE`.
/// The initial mode of the scenario is kept. A schedule file has one
/// `t mode` pair per line (whitespace or comma separated, `#` comments).
pub fn parse_switching_override(
    spec: &str,
    current: &SwitchingSpec,
) -> Result<SwitchingSpec, ScenarioError> {
    let err = |m: String| ScenarioError::Override {
        flag: "--switching".into(),
        message: m,
    };
    let num = |s: &str, what: &str| -> Result<f64, ScenarioError> {
        s.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| err(format!("{what} `{}` is not a finite number", one_line(s))))
    };
    let initial_mode = current.initial_mode();
    let (kind, rest) = spec.split_once(':').unwrap_or((spec, ""));
    match kind {
        "periodic" => Ok(SwitchingSpec::Periodic {
            period: num(rest, "period")?,
            initial_mode,
        }),
        "random" => {
            let (mean, min) = rest.split_once(':').unwrap_or((rest, "0"));
            Ok(SwitchingSpec::Random {
                mean_dwell: num(mean, "mean dwell")?,
                min_dwell: num(min, "minimum dwell")?,
                initial_mode,
            })
        }
        "markov" => Ok(SwitchingSpec::Markov {
            rate: num(rest, "rate")?,
            jump: Vec::new(),
            initial_mode,
        }),
        "schedule" => {
            let file = one_line(rest);
            let text = std::fs::read_to_string(rest)
                .map_err(|e| err(format!("cannot read schedule file `{file}`: {e}")))?;
            let mut entries = Vec::new();
            for (ln, line) in text.lines().enumerate() {
                let line = line.split('#').next().unwrap_or("").trim();
                if line.is_empty() {
                    continue;
                }
                let parts: Vec<&str> = line
                    .split(|c: char| c == ',' || c.is_whitespace())
                    .filter(|p| !p.is_empty())
                    .collect();
                let bad = || {
                    err(format!(
                        "{file}:{}: expected `t mode`, got `{}`",
                        ln + 1,
                        one_line(line)
                    ))
                };
                if parts.len() != 2 {
                    return Err(bad());
                }
                let t = parts[0].parse::<f64>().map_err(|_| bad())?;
                let mode = parts[1].parse::<usize>().map_err(|_| bad())?;
                entries.push((t, mode));
            }
            Ok(SwitchingSpec::Schedule { entries })
        }
        _ => Err(err(format!(
            "unknown switching spec `{}` (expected periodic:P, random:MEAN[:MIN], markov:RATE or schedule:FILE)",
            one_line(spec)
        ))),
    }
}

impl Scenario {
    /// Apply the command-line overrides shared by every front end.
    pub fn apply_overrides(&mut self, o: &Overrides) -> Result<(), ScenarioError> {
        if let Some(seed) = o.seed {
            self.sim.seed = seed;
        }
        if let Some(d) = o.duration {
            self.sim.duration = d;
        }
        if let Some(s) = o.noise_scale {
            self.sim.noise_scale = s;
        }
        if let Some(spec) = &o.switching {
            self.switching = parse_switching_override(spec, &self.switching)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_length_is_seconds_or_inf() {
        let p = |s: &str| s.parse::<RunLength>();
        assert_eq!(p("2.5"), Ok(RunLength::Seconds(2.5)));
        assert_eq!(p(" 40 "), Ok(RunLength::Seconds(40.0)));
        for inf in ["inf", "INF", "infinity", "+inf", "Inf"] {
            assert_eq!(p(inf), Ok(RunLength::UntilStopped), "{inf}");
        }
        // A non-positive length parses and is the validator's to refuse.
        assert_eq!(p("-1"), Ok(RunLength::Seconds(-1.0)));
        for bad in ["-inf", "nan", "", "forever", "1s"] {
            let e = p(bad).expect_err(bad);
            assert!(e.contains("not a number of seconds or `inf`"), "{e}");
            assert!(!e.contains('\n'), "{e}");
        }
        assert_eq!(RunLength::UntilStopped.to_string(), "inf");
        assert_eq!(RunLength::Seconds(0.5).to_string(), "0.5");
        assert_eq!(
            "inf".parse::<RunLength>().map(|r| r.to_string()),
            Ok("inf".to_string()),
            "round trip through the supervisor's arguments"
        );
    }

    #[test]
    fn the_scenario_file_keeps_a_finite_duration() {
        let mut s = Scenario::load("example2").expect("example2").scenario;
        s.apply_overrides(&Overrides {
            duration: Some(f64::INFINITY),
            ..Overrides::default()
        })
        .expect("an override is applied, then validated");
        let e = s.into_valid().expect_err("an infinite sim.duration");
        assert!(
            e.to_string().starts_with("scenario field `sim.duration`"),
            "{e}"
        );
    }
}
