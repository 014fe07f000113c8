//! `trace.csv`: one row per step, written and read here.
//!
//! A header, then one row per step k = 0..K−1:
//! `k,t,sigma,x1..xn,yd,z1..zn,theta1..thetan,iota,vbar,v,varsigma,u,dw`.
//! sigma is the 1-based mode; θ̂ and ι are the values used at step k; dw is
//! the ΔW_k that steps x_k to x_{k+1}. The controller's fields (yd, z, θ̂,
//! ι, v̄, v) and the actuator's (ς, u) are those of step k's own samples,
//! whether or not they acted; a sample that never reached the plant leaves
//! its fields empty. A controller that does not have the paper's
//! diagnostics (z2..zn, θ̂, ι, v̄; a PID, a foreign client) sends them as
//! NaN, and they are written empty too: yd, z1 and v are every
//! controller's. Floats are written exactly as Rust's `{}` writes them
//! (shortest round trip, fixed notation), so equal trajectories give equal
//! files and [`read_trace`] gets every f64 back bit for bit.
//!
//! Data path: the [`super::Recorder`] renders rows ([`StepRecord`]) from its
//! log with `RowWriter`; `cosim plot`, `cosim recover`, the tests and the
//! Monte Carlo hash read them back with [`read_trace`].

use super::float;
use crate::scenario::MAX_ORDER;
use std::io::{BufRead, Write};
use std::path::Path;

/// The controller's record of one step: the values of ControlSample k.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlRecord {
    /// y_d(t_k).
    pub yd: f64,
    /// z_{i,k} (first n entries used).
    pub z: [f64; MAX_ORDER],
    /// θ̂_{i,k}, the estimates used at step k (first n entries used).
    pub theta: [f64; MAX_ORDER],
    /// ι_k, the Nussbaum argument used at step k [rad].
    pub iota: f64,
    /// v̄_k.
    pub vbar: f64,
    /// v_k = N(ι_k) v̄_k + v₀.
    pub v: f64,
}

/// The actuator's record of one step: the values of ActuatorSample k.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorRecord {
    /// u_k = μ1 v_k + μ2 ς_k.
    pub u: f64,
    /// ς_k, the Bouc–Wen state after the increment v_k − v_{k−1}.
    pub varsigma: f64,
}

/// One row of `trace.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepRecord {
    /// Step index k.
    pub k: u64,
    /// t_k = k·dt [s].
    pub t: f64,
    /// σ_k, 1-based.
    pub sigma: u32,
    /// x_k (first n entries used).
    pub x: [f64; MAX_ORDER],
    /// ΔW_k (unscaled Brownian increment, N(0, dt)).
    pub dw: f64,
    /// ControlSample k, if it reached the plant.
    pub ctrl: Option<ControlRecord>,
    /// ActuatorSample k, if it reached the plant.
    pub act: Option<ActuatorRecord>,
}

/// The header line of `trace.csv` for order n (no newline).
pub fn header(n: usize) -> String {
    let mut cols: Vec<String> = vec!["k".into(), "t".into(), "sigma".into()];
    cols.extend((1..=n).map(|i| format!("x{i}")));
    cols.push("yd".into());
    cols.extend((1..=n).map(|i| format!("z{i}")));
    cols.extend((1..=n).map(|i| format!("theta{i}")));
    for c in ["iota", "vbar", "v", "varsigma", "u", "dw"] {
        cols.push(c.into());
    }
    cols.join(",")
}

/// Number of columns of a trace of order n.
pub(crate) fn columns(n: usize) -> usize {
    3 * n + 10
}

/// Formats rows into a large in-memory buffer and hands it to a writer in
/// big chunks.
#[derive(Debug)]
pub(crate) struct RowWriter<W: Write> {
    out: W,
    buf: Vec<u8>,
    n: usize,
}

/// Bytes gathered before one write to the file.
const CHUNK: usize = 1 << 20;

impl<W: Write> RowWriter<W> {
    /// Write the header of order n to `out`.
    pub(crate) fn new(mut out: W, n: usize) -> std::io::Result<Self> {
        writeln!(out, "{}", header(n))?;
        Ok(RowWriter {
            out,
            buf: Vec::with_capacity(CHUNK + 4096),
            n,
        })
    }

    /// Append one row.
    #[inline]
    pub(crate) fn write(&mut self, r: &StepRecord) -> std::io::Result<()> {
        push_row(&mut self.buf, r, self.n);
        if self.buf.len() >= CHUNK {
            self.out.write_all(&self.buf)?;
            self.buf.clear();
        }
        Ok(())
    }

    /// Append rows already formatted by [`push_row`] (whole lines).
    pub(crate) fn write_raw(&mut self, rows: &[u8]) -> std::io::Result<()> {
        self.out.write_all(&self.buf)?;
        self.buf.clear();
        self.out.write_all(rows)
    }

    /// Write what is buffered and flush.
    pub(crate) fn flush(&mut self) -> std::io::Result<()> {
        self.out.write_all(&self.buf)?;
        self.buf.clear();
        self.out.flush()
    }
}

/// Append row `r` of order n (with its newline) to `b`.
#[inline]
pub(crate) fn push_row(b: &mut Vec<u8>, r: &StepRecord, n: usize) {
    float::push_u64(b, r.k);
    b.push(b',');
    float::push_f64(b, r.t);
    b.push(b',');
    float::push_u64(b, u64::from(r.sigma));
    for x in &r.x[..n] {
        b.push(b',');
        float::push_f64(b, *x);
    }
    match &r.ctrl {
        Some(c) => {
            b.push(b',');
            float::push_f64(b, c.yd);
            b.push(b',');
            float::push_f64(b, c.z[0]);
            for d in c.z[1..n]
                .iter()
                .chain(&c.theta[..n])
                .chain([&c.iota, &c.vbar])
            {
                b.push(b',');
                push_diagnostic(b, *d);
            }
            b.push(b',');
            float::push_f64(b, c.v);
        }
        None => b.extend(std::iter::repeat_n(b',', 2 * n + 4)),
    }
    match &r.act {
        Some(a) => {
            b.push(b',');
            float::push_f64(b, a.varsigma);
            b.push(b',');
            float::push_f64(b, a.u);
        }
        None => b.extend_from_slice(b",,"),
    }
    b.push(b',');
    float::push_f64(b, r.dw);
    b.push(b'\n');
}

/// A controller diagnostic (z2..zn, θ̂, ι, v̄): empty where the controller
/// has none (NaN).
#[inline]
fn push_diagnostic(b: &mut Vec<u8>, v: f64) {
    if !v.is_nan() {
        float::push_f64(b, v);
    }
}

/// A trace read back: its order and rows (every float bit for bit).
#[derive(Debug, Clone, PartialEq)]
pub struct Trace {
    /// Plant order n (from the header).
    pub n: usize,
    /// The rows, in file order.
    pub rows: Vec<StepRecord>,
}

/// Why a `trace.csv` could not be read (one line, naming file and line).
#[derive(Debug, thiserror::Error)]
pub enum TraceError {
    /// The file could not be opened or read.
    #[error("cannot read {path}: {reason}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        reason: String,
    },
    /// The content is not a trace.
    #[error("{path} line {line}: {message}")]
    Format {
        /// The file.
        path: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
}

/// Read `trace.csv`: the header must be the contract's header for some n;
/// every row must have that many fields, numbers where the contract has
/// numbers and all-or-nothing emptiness per sample.
pub fn read_trace(path: &Path) -> Result<Trace, TraceError> {
    let p = crate::text::path(path);
    let io = |e: std::io::Error| TraceError::Io {
        path: p.clone(),
        reason: e.to_string(),
    };
    let file = std::fs::File::open(path).map_err(io)?;
    parse_trace(std::io::BufReader::with_capacity(1 << 20, file), &p)
}

/// [`read_trace`] on any reader; `name` appears in errors.
pub(crate) fn parse_trace<R: BufRead>(r: R, name: &str) -> Result<Trace, TraceError> {
    let fmt = |line: usize, message: String| TraceError::Format {
        path: name.to_string(),
        line,
        message,
    };
    let mut lines = r.lines();
    let head = match lines.next() {
        Some(h) => h.map_err(|e| TraceError::Io {
            path: name.to_string(),
            reason: e.to_string(),
        })?,
        None => return Err(fmt(1, "empty file (no header line)".into())),
    };
    let head = head.trim_end();
    let n = head
        .split(',')
        .filter(|c| c.len() > 1 && c.starts_with('x') && c[1..].bytes().all(|b| b.is_ascii_digit()))
        .count();
    if n == 0 || n > MAX_ORDER || head != header(n) {
        return Err(fmt(
            1,
            format!(
                "not a trace header (expected k,t,sigma,x1..xn,yd,z1..zn,theta1..thetan,iota,vbar,v,varsigma,u,dw; found \"{}\")",
                crate::text::cut(head, 120)
            ),
        ));
    }
    let mut rows = Vec::new();
    for (i, line) in lines.enumerate() {
        let lineno = i + 2;
        let line = line.map_err(|e| TraceError::Io {
            path: name.to_string(),
            reason: e.to_string(),
        })?;
        if line.trim().is_empty() {
            continue;
        }
        rows.push(parse_row(line.trim_end(), n).map_err(|m| fmt(lineno, m))?);
    }
    Ok(Trace { n, rows })
}

/// Cell j of row `f` as a T, or a line naming its column (`names[j]`)
/// and what it should be (`what`).
fn cell<T: std::str::FromStr>(
    f: &[&str],
    names: &[&str],
    j: usize,
    what: &str,
) -> Result<T, String> {
    f[j].parse::<T>().map_err(|_| {
        format!(
            "column {} is not {what}: \"{}\"",
            names[j],
            crate::text::cut(f[j], 40)
        )
    })
}

/// One row of order n.
pub(crate) fn parse_row(line: &str, n: usize) -> Result<StepRecord, String> {
    let f: Vec<&str> = line.split(',').collect();
    if f.len() != columns(n) {
        return Err(format!("expected {} fields, found {}", columns(n), f.len()));
    }
    let names = header(n);
    let names: Vec<&str> = names.split(',').collect();
    let num = |j: usize| cell::<f64>(&f, &names, j, "a number");
    // A controller diagnostic: empty is a controller without it (NaN).
    let diag = |j: usize| -> Result<f64, String> {
        if f[j].is_empty() {
            Ok(f64::NAN)
        } else {
            num(j)
        }
    };
    let int = |j: usize| cell::<u64>(&f, &names, j, "a whole number");
    let mut r = StepRecord {
        k: int(0)?,
        t: num(1)?,
        sigma: u32::try_from(int(2)?).map_err(|_| "column sigma is out of range".to_string())?,
        x: [0.0; MAX_ORDER],
        dw: num(3 * n + 9)?,
        ctrl: None,
        act: None,
    };
    for i in 0..n {
        r.x[i] = num(3 + i)?;
    }
    // Controller fields: yd (3+n), z, theta, iota, vbar, v.
    let c0 = 3 + n;
    let c1 = c0 + 2 * n + 4;
    r.ctrl = if f[c0..c1].iter().all(|s| s.is_empty()) {
        None
    } else {
        let mut c = ControlRecord {
            yd: num(c0)?,
            z: [0.0; MAX_ORDER],
            theta: [0.0; MAX_ORDER],
            iota: diag(c0 + 1 + 2 * n)?,
            vbar: diag(c0 + 2 + 2 * n)?,
            v: num(c0 + 3 + 2 * n)?,
        };
        c.z[0] = num(c0 + 1)?;
        for i in 0..n {
            if i > 0 {
                c.z[i] = diag(c0 + 1 + i)?;
            }
            c.theta[i] = diag(c0 + 1 + n + i)?;
        }
        Some(c)
    };
    r.act = if f[c1].is_empty() && f[c1 + 1].is_empty() {
        None
    } else {
        Some(ActuatorRecord {
            u: num(c1 + 1)?,
            varsigma: num(c1)?,
        })
    };
    Ok(r)
}

/// A 64-bit hash of a trace, row by row, over the exact bits of every field
/// in the trace.csv column order (k and σ as integers, floats by
/// `f64::to_bits`, an empty field as a marker word). Equal traces give equal
/// hashes, and a trace read back with [`read_trace`] hashes like the rows
/// that were written.
#[derive(Debug, Clone, Copy)]
pub struct TraceHasher(u64);

impl Default for TraceHasher {
    fn default() -> Self {
        TraceHasher(0xcbf2_9ce4_8422_2325)
    }
}

/// Stands for an empty field in [`TraceHasher`].
const EMPTY: u64 = 0x7ff4_dead_beef_0001;

impl TraceHasher {
    #[inline]
    fn word(&mut self, w: u64) {
        self.0 = (self.0 ^ w)
            .wrapping_mul(0x0000_0100_0000_01b3)
            .rotate_left(29);
    }

    /// Add one row of order n.
    #[inline]
    pub fn add(&mut self, r: &StepRecord, n: usize) {
        self.word(r.k);
        self.word(r.t.to_bits());
        self.word(u64::from(r.sigma));
        for x in &r.x[..n] {
            self.word(x.to_bits());
        }
        match &r.ctrl {
            Some(c) => {
                self.word(c.yd.to_bits());
                for z in &c.z[..n] {
                    self.word(z.to_bits());
                }
                for th in &c.theta[..n] {
                    self.word(th.to_bits());
                }
                for v in [c.iota, c.vbar, c.v] {
                    self.word(v.to_bits());
                }
            }
            None => (0..2 * n + 4).for_each(|_| self.word(EMPTY)),
        }
        match &r.act {
            Some(a) => {
                self.word(a.varsigma.to_bits());
                self.word(a.u.to_bits());
            }
            None => (0..2).for_each(|_| self.word(EMPTY)),
        }
        self.word(r.dw.to_bits());
    }

    /// The hash.
    pub fn finish(&self) -> u64 {
        self.0
    }
}

/// Hash a `trace.csv` file as [`TraceHasher`] hashes the rows of a run.
pub fn hash_trace_csv(path: &Path) -> Result<u64, TraceError> {
    let tr = read_trace(path)?;
    let mut h = TraceHasher::default();
    for r in &tr.rows {
        h.add(r, tr.n);
    }
    Ok(h.finish())
}
