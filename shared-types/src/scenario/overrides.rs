//! Command-line overrides shared by `cosim`, the three processes and the
//! supervisor: `--seed`, `--duration`, `--noise-scale`, `--switching`.

use super::{Scenario, ScenarioError, SwitchingSpec};
use crate::text::one_line;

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
