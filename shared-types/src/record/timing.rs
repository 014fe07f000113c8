//! `timing.csv`: when each sample acted, one row per sample j of the
//! recorded steps:
//!
//! ```text
//! j,arrival_ns,control_arrival_ns,skipped_by
//! ```
//!
//! `arrival_ns` is when ActuatorSample j reached the plant, in ns of
//! simulated time since tick 0 (wall ns × rate scale in real time), empty
//! if it never did; `control_arrival_ns` the same for ControlSample j (the
//! record only); `skipped_by` names the process that never stepped on
//! sample j (`ctrl-proc`, `hysteresis-proc`), `unknown` if the plant could
//! not tell, empty otherwise. This is everything a replay needs to
//! reproduce the run's physics bit for bit.

use std::io::BufRead;
use std::path::Path;

/// The header line (no newline).
pub(crate) const HEADER: &str = "j,arrival_ns,control_arrival_ns,skipped_by";

/// Which process never stepped on a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Skipped {
    /// The controller (so the actuator never saw it either).
    Ctrl,
    /// The actuator.
    Act,
    /// The plant could not tell.
    Unknown,
}

impl Skipped {
    fn name(self) -> &'static str {
        match self {
            Skipped::Ctrl => "ctrl-proc",
            Skipped::Act => "hysteresis-proc",
            Skipped::Unknown => "unknown",
        }
    }
}

/// One row of `timing.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TimingRow {
    /// Sample index j.
    pub j: u64,
    /// ActuatorSample j reached the plant at [ns since tick 0].
    pub arrival_ns: Option<u64>,
    /// ControlSample j reached the plant at [ns since tick 0].
    pub control_arrival_ns: Option<u64>,
    /// Who never stepped on it.
    pub skipped: Option<Skipped>,
}

/// Append one row (with its newline).
pub(crate) fn push_row(b: &mut Vec<u8>, r: &TimingRow) {
    use super::float::push_u64;
    push_u64(b, r.j);
    b.push(b',');
    if let Some(a) = r.arrival_ns {
        push_u64(b, a);
    }
    b.push(b',');
    if let Some(a) = r.control_arrival_ns {
        push_u64(b, a);
    }
    b.push(b',');
    if let Some(s) = r.skipped {
        b.extend_from_slice(s.name().as_bytes());
    }
    b.push(b'\n');
}

/// Read `timing.csv` (one-line errors naming the file and line).
pub fn read(path: &Path) -> Result<Vec<TimingRow>, String> {
    let name = crate::text::path(path);
    let f = std::fs::File::open(path).map_err(|e| format!("cannot read {name}: {e}"))?;
    parse(std::io::BufReader::new(f), &name)
}

/// [`read`] on any reader.
pub(crate) fn parse<R: BufRead>(r: R, name: &str) -> Result<Vec<TimingRow>, String> {
    let mut lines = r.lines();
    match lines.next() {
        Some(Ok(h)) if h.trim_end() == HEADER => {}
        Some(Ok(h)) => {
            return Err(format!(
                "{name} line 1: not a timing header (expected {HEADER}, found \"{}\")",
                crate::text::one_line(&h.chars().take(80).collect::<String>())
            ))
        }
        Some(Err(e)) => return Err(format!("cannot read {name}: {e}")),
        None => return Err(format!("{name}: empty file (no header line)")),
    }
    let mut rows = Vec::new();
    for (i, line) in lines.enumerate() {
        let line = line.map_err(|e| format!("cannot read {name}: {e}"))?;
        let line = line.trim_end();
        if line.is_empty() {
            continue;
        }
        let bad = |what: &str| format!("{name} line {}: {what}", i + 2);
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 4 {
            return Err(bad(&format!("expected 4 fields, found {}", f.len())));
        }
        let opt = |s: &str, col: &str| -> Result<Option<u64>, String> {
            if s.is_empty() {
                Ok(None)
            } else {
                s.parse()
                    .map(Some)
                    .map_err(|_| bad(&format!("column {col} is not a whole number")))
            }
        };
        let j: u64 = f[0]
            .parse()
            .map_err(|_| bad("column j is not a whole number"))?;
        if j != rows.len() as u64 {
            return Err(bad(&format!("expected sample {}, found {j}", rows.len())));
        }
        let skipped = match f[3] {
            "" => None,
            "ctrl-proc" => Some(Skipped::Ctrl),
            "hysteresis-proc" => Some(Skipped::Act),
            "unknown" => Some(Skipped::Unknown),
            other => {
                return Err(bad(&format!(
                    "column skipped_by is `{}` (expected ctrl-proc, hysteresis-proc, unknown or nothing)",
                    crate::text::one_line(&other.chars().take(30).collect::<String>())
                )))
            }
        };
        rows.push(TimingRow {
            j,
            arrival_ns: opt(f[1], "arrival_ns")?,
            control_arrival_ns: opt(f[2], "control_arrival_ns")?,
            skipped,
        });
    }
    Ok(rows)
}
