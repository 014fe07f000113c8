//! Latency models and actuation rules, as the user writes them
//! (`--latency`, `--actuation`): parsed and checked here, sampled by the
//! plant's world from its own seeded stream.
//!
//! `--latency none|const:DUR|uniform:MIN:MAX|hgrm:FILE|replay:DIR`, each
//! optionally followed by `,loss:P` (every sample lost independently with
//! probability P: it never arrives). DUR is a number with a unit: `300us`,
//! `0.3ms`, `1.5s`, `800ns` (`µs` too). A latency of a whole period or more
//! lands the sample in a later step, exactly as a real miss.

use std::path::PathBuf;

/// When a sample's input acts on the plant (docs/MODEL.md §9).
///
/// The one rule, for every command: `arrival` unless `--actuation ideal`
/// is given; a replay (`--latency replay:DIR`) takes the actuation of the
/// run it replays, and refuses a different `--actuation`. With zero
/// latency the two give the same bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Actuation {
    /// u_k over the whole step [t_k, t_{k+1}) if it arrived before t_{k+1},
    /// else the input in force.
    Ideal,
    /// Each input from the moment it arrives (the default).
    #[default]
    Arrival,
}

crate::names::named!(pub Actuation, "an actuation", { Ideal => "ideal", Arrival => "arrival" });

/// Compared with its name (`actuation == "arrival"`), as when it was text.
impl PartialEq<&str> for Actuation {
    fn eq(&self, other: &&str) -> bool {
        self.name() == *other
    }
}

/// The delay part of a latency model.
#[derive(Debug, Clone, PartialEq)]
pub enum Delay {
    /// Zero latency: a_j = t_j.
    None,
    /// a_j = t_j + L [ns].
    Const(u64),
    /// L uniform in [min, max] [ns].
    Uniform(u64, u64),
    /// L drawn from a measured `.hgrm` distribution.
    Hgrm(PathBuf),
    /// The arrival times (and skips) recorded in a run folder.
    Replay(PathBuf),
}

/// A latency model: a delay and an independent loss probability.
#[derive(Debug, Clone, PartialEq)]
pub struct LatencySpec {
    /// How long a sample takes.
    pub delay: Delay,
    /// Probability that a sample never arrives, in [0, 1].
    pub loss: f64,
    text: String,
}

impl Default for LatencySpec {
    fn default() -> Self {
        LatencySpec {
            delay: Delay::None,
            loss: 0.0,
            text: "none".into(),
        }
    }
}

impl LatencySpec {
    /// The run folder a replay reads, if this is one.
    pub fn replayed(&self) -> Option<&std::path::Path> {
        match &self.delay {
            Delay::Replay(p) => Some(p),
            _ => None,
        }
    }

    /// Whether this is zero latency without loss.
    pub fn is_none(&self) -> bool {
        self.delay == Delay::None && self.loss == 0.0
    }

    /// The spec as the user wrote it.
    pub fn text(&self) -> &str {
        &self.text
    }
}

impl std::fmt::Display for LatencySpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.text)
    }
}

/// Parse a duration with a unit into ns.
pub(crate) fn parse_duration_ns(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let shown = crate::text::one_line(t);
    if t.chars().any(char::is_control) {
        return Err(format!("duration `{shown}` holds a control character"));
    }
    let (num, scale) = [
        ("ns", 1.0),
        ("us", 1e3),
        ("µs", 1e3),
        ("ms", 1e6),
        ("s", 1e9),
    ]
    .iter()
    .find_map(|(u, sc)| t.strip_suffix(u).map(|n| (n, *sc)))
    .ok_or_else(|| format!("duration `{shown}` needs a unit (ns, us, ms or s), e.g. 300us"))?;
    let v: f64 = num
        .trim()
        .parse()
        .map_err(|_| format!("duration `{shown}` is not a number with a unit, e.g. 300us"))?;
    if !v.is_finite() || v < 0.0 {
        return Err(format!("duration `{shown}` must be a finite number >= 0"));
    }
    let ns = v * scale;
    if ns > 3.6e12 {
        return Err(format!("duration `{shown}` is longer than an hour"));
    }
    Ok(ns.round() as u64)
}

impl std::str::FromStr for LatencySpec {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let err = |m: String| format!("--latency `{}`: {m}", crate::text::one_line(s));
        let (model, loss) = match s.split_once(",loss:") {
            Some((m, p)) => {
                let p: f64 = p.trim().parse().map_err(|_| {
                    err(format!(
                        "loss `{}` is not a number",
                        crate::text::one_line(p)
                    ))
                })?;
                if !(0.0..=1.0).contains(&p) {
                    return Err(err(format!("loss {p} must be a probability in [0, 1]")));
                }
                (m, p)
            }
            None => (s, 0.0),
        };
        let (kind, rest) = model.split_once(':').unwrap_or((model, ""));
        let delay = match kind {
            "none" if rest.is_empty() => Delay::None,
            "const" => Delay::Const(parse_duration_ns(rest).map_err(err)?),
            "uniform" => {
                let (a, b) = rest
                    .split_once(':')
                    .ok_or_else(|| err("expected uniform:MIN:MAX, e.g. uniform:100us:900us".into()))?;
                let (a, b) = (
                    parse_duration_ns(a).map_err(err)?,
                    parse_duration_ns(b).map_err(err)?,
                );
                if a > b {
                    return Err(err(format!("MIN ({a} ns) is above MAX ({b} ns)")));
                }
                Delay::Uniform(a, b)
            }
            "hgrm" if !rest.is_empty() => Delay::Hgrm(PathBuf::from(rest)),
            "replay" if !rest.is_empty() => Delay::Replay(PathBuf::from(rest)),
            _ => {
                return Err(err(
                    "expected none, const:DUR, uniform:MIN:MAX, hgrm:FILE or replay:DIR, optionally followed by ,loss:P".into(),
                ))
            }
        };
        if matches!(delay, Delay::Replay(_)) && loss > 0.0 {
            return Err(err(
                "a replay takes its losses from the record; drop ,loss:P".into(),
            ));
        }
        Ok(LatencySpec {
            delay,
            loss,
            text: s.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ok(s: &str) -> LatencySpec {
        s.parse().unwrap_or_else(|e| panic!("{s}: {e}"))
    }

    #[test]
    fn specs_parse() {
        assert_eq!(ok("none").delay, Delay::None);
        assert_eq!(ok("const:300us").delay, Delay::Const(300_000));
        assert_eq!(ok("const:0.3ms").delay, Delay::Const(300_000));
        assert_eq!(ok("const:0us").delay, Delay::Const(0));
        assert_eq!(
            ok("uniform:1ms:2ms").delay,
            Delay::Uniform(1_000_000, 2_000_000)
        );
        let l = ok("const:1ms,loss:0.25");
        assert_eq!((l.delay, l.loss), (Delay::Const(1_000_000), 0.25));
        assert!(matches!(ok("hgrm:x.hgrm").delay, Delay::Hgrm(_)));
        assert!(matches!(ok("replay:runs/a").delay, Delay::Replay(_)));
    }

    #[test]
    fn bad_specs_are_one_line() {
        for bad in [
            "const:-1us",
            "uniform:5:1",
            "uniform:5us:1us",
            "const:1ms,loss:1.5",
            "const:1",
            "const:",
            "sometimes",
            "none:3",
            "hgrm:",
            "replay:d,loss:0.1",
            "const:1e99s",
            "const:1\nus",
            "sometimes\r",
            "uniform:1us:2\rus",
            "const:1ms,loss:0.\n5",
        ] {
            let e = bad.parse::<LatencySpec>().expect_err(bad);
            assert!(
                !e.contains('\n') && !e.contains('\r') && e.starts_with("--latency"),
                "{bad}: {e}"
            );
        }
    }
}
