//! The streamed statistics of a Monte Carlo run, mergeable across shards.
//!
//! Data path: the driver folds each finished path into a `Stats`
//! (`Stats::add`, in path order). A shard exports its `Stats` as a
//! [`StatsPartial`] (stored in `mc_partial.json`); a merge
//! `Stats::absorb`s the partials of all shards, in shard order, into an
//! empty `Stats`. The report reads the finished `Stats`
//! (`Stats::timecourse`, [`distribution`] of the per-path values).
//!
//! **What is kept.** At each grid point g (trace row k = g·grid/dt), over
//! the paths alive at that row ("surviving paths"): their count, Σ Σ_j z_j⁴
//! (the quantity Theorem 1 bounds), Σ z1, Σ z1², and an exact-count
//! histogram of z1 with bins of width [`HIST_DELTA`] in
//! asinh(z1/[`HIST_EPS`]) (relative resolution ±0.5 % for |z1| ≫ 1e-6). Of
//! each path that did not diverge: its final θ̂_i and ι and its second-half
//! RMS of z1; of each diverged path: its divergence time and signal. Memory
//! does not grow with the trace length, and with N only by these few
//! numbers per path.
//!
//! **Why a result does not depend on threads, path order or shards.**
//! Counts and histograms are integers. Every floating-point sum over paths
//! is an [`ExactSum`]: Shewchuk's non-overlapping partials (the algorithm of
//! Python's `math.fsum`, from the `fsum` crate) keep the sum of the addends
//! without any rounding, and reading it rounds once, correctly (to nearest,
//! ties to even). The exact sum of a set of numbers is the same whatever
//! their order or grouping, so one run over all paths, any split into
//! shards merged later, and any thread count give the same value, bit for
//! bit. (Plain `+` is not associative: sums folded per shard would differ
//! from the single run in the last digits.) A partial file stores an exact
//! sum S as its expansion t₁ = round(S), t₂ = round(S − t₁), … until the rest
//! is 0: at most about 40 doubles, exactly S in total, which the merge adds
//! exactly. Addends that are ±∞ or NaN, or whose magnitude is at least
//! 2^960 ≈ 1e289 (2^32 of those could overflow the partials), count as ±∞
//! (NaN as NaN): a sum holding one reads ±∞, or NaN for both signs.
//! Per-path values are kept in path order (shards are consecutive paths,
//! merged in shard order), and their quantiles sort them anyway.
//!
//! **Quantiles.** z1 at a grid point: the centre of the histogram bin
//! holding the ⌈q·count⌉-th smallest value. Per-path values: exact, linear
//! interpolation between order statistics (numpy's default, "type 7").

use super::PathResult;
use anyhow::{bail, Context, Result};
use fsum::FSum;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Histogram scale: bins are uniform in asinh(z / HIST_EPS).
pub const HIST_EPS: f64 = 1e-6;
/// Bin width in asinh units.
pub const HIST_DELTA: f64 = 0.01;
/// Half-range in asinh units (|z| up to HIST_EPS·sinh(30) ≈ 5.3e6; larger
/// values fall into the end bins).
pub const HIST_HALF: f64 = 30.0;
/// Bins per grid point.
pub const HIST_BINS: usize = (2.0 * HIST_HALF / HIST_DELTA) as usize;
/// Bounds the histogram memory: 4001 × 6000 × 4 B ≈ 96 MB.
pub const MAX_GRID_POINTS: usize = 4001;

/// 2^960: addends of at least this magnitude count as ±∞.
const HUGE: f64 = f64::from_bits((960 + 1023) << 52);
/// 2^993: no term of a stored expansion can reach it (N ≤ 2^32 addends
/// below 2^960 sum to less than 2^992).
const TERM_MAX: f64 = f64::from_bits((993 + 1023) << 52);

/// Bin of z in the histogram, 0..HIST_BINS (NaN in bin 0).
#[inline]
pub fn hist_bin(z: f64) -> usize {
    let a = (z / HIST_EPS).asinh();
    let b = ((a + HIST_HALF) / HIST_DELTA).floor();
    if b.is_nan() || b < 0.0 {
        0
    } else {
        (b as usize).min(HIST_BINS - 1)
    }
}

/// Centre of bin b, in asinh space, mapped back to z.
pub fn hist_value(b: usize) -> f64 {
    HIST_EPS * (-HIST_HALF + (b as f64 + 0.5) * HIST_DELTA).sinh()
}

/// Quantile q ∈ [0, 1] of a histogram of `count` values: the centre of the
/// bin holding the ⌈q·count⌉-th smallest (at least the first); None when
/// empty.
pub fn hist_quantile(h: &[u32], count: u64, q: f64) -> Option<f64> {
    if count == 0 {
        return None;
    }
    let rank = ((q * count as f64).ceil() as u64).clamp(1, count);
    let mut cum = 0u64;
    for (b, &c) in h.iter().enumerate() {
        cum += u64::from(c);
        if cum >= rank {
            return Some(hist_value(b));
        }
    }
    None
}

/// Quantile q ∈ [0, 1] of an ascending slice by linear interpolation
/// between order statistics (numpy's default, "type 7"); None when empty.
pub fn sorted_quantile(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let h = q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    Some(sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo]))
}

/// A sum of f64 addends kept without rounding; see the module doc.
#[derive(Debug, Clone, Default)]
pub struct ExactSum {
    finite: FSum,
    /// IEEE sum of the addends counted as ±∞ or NaN; None while there are
    /// none.
    special: Option<f64>,
}

impl ExactSum {
    /// Add x exactly (±∞ if |x| ≥ 2^960 or x is infinite; NaN stays NaN).
    #[inline]
    pub fn add(&mut self, x: f64) {
        if x.abs() < HUGE {
            self.finite.add(x);
        } else {
            let s = if x.is_nan() {
                x
            } else {
                f64::INFINITY.copysign(x)
            };
            self.special = Some(self.special.map_or(s, |a| a + s));
        }
    }

    /// The sum rounded to nearest, ties to even; an exact zero reads +0.
    pub fn value(&self) -> f64 {
        match self.special {
            Some(s) => s,
            None => self.finite.value() + 0.0,
        }
    }

    /// The stored form: the expansion of the finite sum (empty for 0), or
    /// the non-finite value it reads.
    pub fn state(&self) -> SumState {
        if let Some(s) = self.special {
            return SumState::Special(NonFinite::of(s));
        }
        let mut rest = self.finite.clone();
        let mut terms = Vec::new();
        loop {
            // Each step leaves a rest of at most half an ulp of the term,
            // still an exact sum of doubles: about 40 steps at most.
            let t = rest.value();
            if t == 0.0 {
                break;
            }
            terms.push(t);
            rest.add(-t);
        }
        SumState::Terms(terms)
    }

    /// Add a stored sum exactly.
    pub fn absorb(&mut self, s: &SumState) {
        match s {
            SumState::Terms(terms) => {
                for &t in terms {
                    self.finite.add(t);
                }
            }
            SumState::Special(k) => self.add(k.value()),
        }
    }
}

/// An [`ExactSum`] as stored in a partial file: JSON `[t1, t2, …]` (finite
/// terms whose exact sum is the sum) or `"+inf"`, `"-inf"`, `"nan"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum SumState {
    Terms(Vec<f64>),
    Special(NonFinite),
}

impl SumState {
    fn check(&self) -> Result<()> {
        if let SumState::Terms(t) = self {
            if let Some(x) = t.iter().find(|x| x.is_nan() || x.abs() >= TERM_MAX) {
                bail!("sum term {x} out of range");
            }
        }
        Ok(())
    }
}

/// A non-finite value, spelt out (JSON has no ±∞ or NaN).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum NonFinite {
    #[serde(rename = "+inf")]
    PosInf,
    #[serde(rename = "-inf")]
    NegInf,
    #[serde(rename = "nan")]
    Nan,
}

impl NonFinite {
    fn of(x: f64) -> Self {
        if x.is_nan() {
            NonFinite::Nan
        } else if x > 0.0 {
            NonFinite::PosInf
        } else {
            NonFinite::NegInf
        }
    }

    fn value(self) -> f64 {
        match self {
            NonFinite::PosInf => f64::INFINITY,
            NonFinite::NegInf => f64::NEG_INFINITY,
            NonFinite::Nan => f64::NAN,
        }
    }
}

/// Per-path values in JSON: numbers, or `"+inf"`/`"-inf"`/`"nan"`, so that
/// no value is lost to JSON's `null`.
mod values {
    use super::NonFinite;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    #[derive(Serialize, Deserialize)]
    #[serde(untagged)]
    enum Value {
        Number(f64),
        Word(NonFinite),
    }

    pub(crate) fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(v.iter().map(|&x| {
            if x.is_finite() {
                Value::Number(x)
            } else {
                Value::Word(NonFinite::of(x))
            }
        }))
    }

    pub(crate) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        let v: Vec<Value> = Vec::deserialize(d)?;
        Ok(v.into_iter()
            .map(|x| match x {
                Value::Number(x) => x,
                Value::Word(w) => w.value(),
            })
            .collect())
    }

    /// The same for a list of lists.
    pub(crate) mod nested {
        use serde::{Deserialize, Deserializer, Serialize, Serializer};

        #[derive(Deserialize)]
        struct Row(#[serde(with = "super")] Vec<f64>);

        struct RowRef<'a>(&'a [f64]);

        impl Serialize for RowRef<'_> {
            fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                super::serialize(self.0, s)
            }
        }

        pub(crate) fn serialize<S: Serializer>(v: &[Vec<f64>], s: S) -> Result<S::Ok, S::Error> {
            s.collect_seq(v.iter().map(|r| RowRef(r)))
        }

        pub(crate) fn deserialize<'de, D: Deserializer<'de>>(
            d: D,
        ) -> Result<Vec<Vec<f64>>, D::Error> {
            let v: Vec<Row> = Vec::deserialize(d)?;
            Ok(v.into_iter().map(|r| r.0).collect())
        }
    }
}

/// Summary numbers of a set of per-path values; `{"count": 0}` in JSON when
/// the set is empty.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Distribution {
    pub count: u64,
    /// Absent when count is 0.
    #[serde(flatten)]
    pub summary: Option<DistSummary>,
}

/// The numbers of a non-empty [`Distribution`] (in JSON key order).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DistSummary {
    pub max: f64,
    /// Exact sum / count.
    pub mean: f64,
    pub min: f64,
    /// 5 % quantile (type 7; as q25 … q95).
    pub q05: f64,
    pub q25: f64,
    pub q50: f64,
    pub q75: f64,
    pub q95: f64,
    /// Sample standard deviation (n − 1) from the exact Σ (v − mean)²; None
    /// for a single value.
    pub std: Option<f64>,
}

impl DistSummary {
    /// The summary with quantiles `q(p)` for p = 0.05, 0.25, 0.5, 0.75, 0.95.
    pub(crate) fn new(
        (min, max): (f64, f64),
        mean: f64,
        std: Option<f64>,
        q: impl Fn(f64) -> f64,
    ) -> DistSummary {
        DistSummary {
            max,
            mean,
            min,
            q05: q(0.05),
            q25: q(0.25),
            q50: q(0.5),
            q75: q(0.75),
            q95: q(0.95),
            std,
        }
    }
}

/// mean, std (n − 1), min, 5/25/50/75/95 % quantiles, max of `values`; the
/// result does not depend on their order.
pub fn distribution(values: &[f64]) -> Distribution {
    if values.is_empty() {
        return Distribution {
            count: 0,
            summary: None,
        };
    }
    let n = values.len() as f64;
    let mut sum = ExactSum::default();
    for &v in values {
        sum.add(v);
    }
    let mean = sum.value() / n;
    let std = (values.len() > 1).then(|| {
        let mut sq = ExactSum::default();
        for &v in values {
            sq.add((v - mean) * (v - mean));
        }
        (sq.value() / (n - 1.0)).sqrt()
    });
    let mut s = values.to_vec();
    s.sort_by(f64::total_cmp);
    let q = |p| sorted_quantile(&s, p).unwrap_or(f64::NAN);
    Distribution {
        count: values.len() as u64,
        summary: Some(DistSummary::new((s[0], s[s.len() - 1]), mean, std, q)),
    }
}

/// One row of the time course (one grid point; None where no path is
/// alive, std also for one path).
#[derive(Debug, Clone, PartialEq)]
pub struct GridRow {
    /// [s]
    pub t: f64,
    /// Paths alive at t.
    pub alive: u64,
    /// E[Σ_j z_j⁴] over them.
    pub e_sum_z4: Option<f64>,
    pub z1_mean: Option<f64>,
    /// Sample standard deviation (n − 1).
    pub z1_std: Option<f64>,
    /// 5 % quantile (histogram bin centre; as q50 and q95).
    pub z1_q05: Option<f64>,
    pub z1_q50: Option<f64>,
    pub z1_q95: Option<f64>,
}

/// The streamed statistics; see the module doc.
#[derive(Debug)]
pub(crate) struct Stats {
    /// Plant order n.
    order: usize,
    /// Per grid point.
    alive: Vec<u64>,
    sum_z4: Vec<ExactSum>,
    sum_z1: Vec<ExactSum>,
    sum_z1sq: Vec<ExactSum>,
    /// HIST_BINS counts per grid point, grid point after grid point.
    hist: Vec<u32>,
    div_times: Vec<f64>,
    div_signals: BTreeMap<String, u64>,
    /// θ̂_1 … θ̂_n, ι of the last row, one list each.
    finals: Vec<Vec<f64>>,
    z1_rms: Vec<f64>,
    paths: u64,
    /// Trace rows over all paths.
    steps_total: u64,
}

impl Stats {
    /// No paths yet, for plant order n and `grid_points` grid points.
    pub(crate) fn new(order: usize, grid_points: usize) -> Self {
        Stats {
            order,
            alive: vec![0; grid_points],
            sum_z4: vec![ExactSum::default(); grid_points],
            sum_z1: vec![ExactSum::default(); grid_points],
            sum_z1sq: vec![ExactSum::default(); grid_points],
            hist: vec![0; grid_points * HIST_BINS],
            div_times: Vec::new(),
            div_signals: BTreeMap::new(),
            finals: vec![Vec::new(); order + 1],
            z1_rms: Vec::new(),
            paths: 0,
            steps_total: 0,
        }
    }

    /// Fold in one path (the caller keeps path order).
    pub(crate) fn add(&mut self, p: &PathResult) {
        self.paths += 1;
        self.steps_total += p.stats.steps();
        let g = self.alive.len();
        for (j, (&z1, &s4)) in p.z1.iter().zip(&p.sum_z4).enumerate().take(g) {
            self.alive[j] += 1;
            self.sum_z4[j].add(s4);
            self.sum_z1[j].add(z1);
            self.sum_z1sq[j].add(z1 * z1);
            self.hist[j * HIST_BINS + hist_bin(z1)] += 1;
        }
        match &p.divergence {
            Some(d) => {
                self.div_times.push(d.t);
                *self.div_signals.entry(d.signal.to_string()).or_insert(0) += 1;
            }
            None => {
                if let Some(c) = p.last.and_then(|r| r.ctrl) {
                    for i in 0..self.order {
                        self.finals[i].push(c.theta[i]);
                    }
                    self.finals[self.order].push(c.iota);
                }
                if let Some(rms) = p.stats.z1_rms() {
                    self.z1_rms.push(rms);
                }
            }
        }
    }

    /// Trace rows over all paths (as `cosim sim` would write them).
    pub(crate) fn steps_total(&self) -> u64 {
        self.steps_total
    }

    /// Divergence times [s], one per diverged path.
    pub(crate) fn div_times(&self) -> &[f64] {
        &self.div_times
    }

    /// Diverged paths per signal name (`x1`, `v`, …).
    pub(crate) fn div_signals(&self) -> &BTreeMap<String, u64> {
        &self.div_signals
    }

    /// Final θ̂_{i+1} of the surviving paths for i < n; ι for i = n.
    pub(crate) fn finals(&self, i: usize) -> &[f64] {
        &self.finals[i]
    }

    /// Second-half RMS of z1 of the surviving paths.
    pub(crate) fn z1_rms(&self) -> &[f64] {
        &self.z1_rms
    }

    /// The time course at grid times `grid_t` [s] (one per grid point).
    pub(crate) fn timecourse(&self, grid_t: &[f64]) -> Vec<GridRow> {
        let mut rows = Vec::with_capacity(grid_t.len());
        for (j, &t) in grid_t.iter().enumerate().take(self.alive.len()) {
            let c = self.alive[j];
            let cf = c as f64;
            let s1 = self.sum_z1[j].value();
            let std = (c > 1).then(|| {
                let m = s1 / cf;
                ((self.sum_z1sq[j].value() - cf * m * m).max(0.0) / (cf - 1.0)).sqrt()
            });
            let h = &self.hist[j * HIST_BINS..(j + 1) * HIST_BINS];
            rows.push(GridRow {
                t,
                alive: c,
                e_sum_z4: (c > 0).then(|| self.sum_z4[j].value() / cf),
                z1_mean: (c > 0).then(|| s1 / cf),
                z1_std: std,
                z1_q05: hist_quantile(h, c, 0.05),
                z1_q50: hist_quantile(h, c, 0.5),
                z1_q95: hist_quantile(h, c, 0.95),
            });
        }
        rows
    }

    /// The stored form of these statistics.
    pub(crate) fn to_partial(&self) -> StatsPartial {
        let states = |v: &[ExactSum]| v.iter().map(ExactSum::state).collect();
        StatsPartial {
            paths: self.paths,
            steps_total: self.steps_total,
            alive: self.alive.clone(),
            sum_z4: states(&self.sum_z4),
            sum_z1: states(&self.sum_z1),
            sum_z1sq: states(&self.sum_z1sq),
            z1_hist: self
                .hist
                .chunks_exact(HIST_BINS)
                .map(|h| {
                    h.iter()
                        .enumerate()
                        .filter(|(_, &c)| c > 0)
                        .map(|(b, &c)| (b as u32, c))
                        .collect()
                })
                .collect(),
            div_times: self.div_times.clone(),
            div_signals: self.div_signals.clone(),
            finals: self.finals.clone(),
            z1_rms: self.z1_rms.clone(),
        }
    }

    /// Add the statistics of other paths (a later shard: per-path values
    /// are appended). Checks the partial first: an error leaves `self`
    /// unchanged.
    pub(crate) fn absorb(&mut self, p: &StatsPartial) -> Result<()> {
        p.check(self.order, self.alive.len())?;
        let paths = self.paths.checked_add(p.paths);
        let steps = self.steps_total.checked_add(p.steps_total);
        let (Some(paths), Some(steps)) = (paths, steps) else {
            bail!("path or step count overflows");
        };
        self.paths = paths;
        self.steps_total = steps;
        for j in 0..self.alive.len() {
            self.alive[j] += p.alive[j];
            self.sum_z4[j].absorb(&p.sum_z4[j]);
            self.sum_z1[j].absorb(&p.sum_z1[j]);
            self.sum_z1sq[j].absorb(&p.sum_z1sq[j]);
            let h = &mut self.hist[j * HIST_BINS..(j + 1) * HIST_BINS];
            for &(b, c) in &p.z1_hist[j] {
                h[b as usize] = h[b as usize].saturating_add(c);
            }
        }
        self.div_times.extend_from_slice(&p.div_times);
        for (s, c) in &p.div_signals {
            *self.div_signals.entry(s.clone()).or_insert(0) += c;
        }
        for (mine, theirs) in self.finals.iter_mut().zip(&p.finals) {
            mine.extend_from_slice(theirs);
        }
        self.z1_rms.extend_from_slice(&p.z1_rms);
        Ok(())
    }
}

/// `Stats` as stored in `mc_partial.json` (same fields; histograms
/// sparse).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StatsPartial {
    pub paths: u64,
    pub steps_total: u64,
    /// Per grid point, as the three sums and the histogram.
    pub alive: Vec<u64>,
    /// Σ Σ_j z_j⁴.
    pub sum_z4: Vec<SumState>,
    pub sum_z1: Vec<SumState>,
    /// Σ z1².
    pub sum_z1sq: Vec<SumState>,
    /// (bin, count) of the non-empty bins, bins ascending.
    pub z1_hist: Vec<Vec<(u32, u32)>>,
    /// [s]
    #[serde(with = "values")]
    pub div_times: Vec<f64>,
    pub div_signals: BTreeMap<String, u64>,
    /// θ̂_1 … θ̂_n, ι.
    #[serde(with = "values::nested")]
    pub finals: Vec<Vec<f64>>,
    #[serde(with = "values")]
    pub z1_rms: Vec<f64>,
}

impl StatsPartial {
    /// Shapes and counts agree with each other, with plant order `order`
    /// and with `grid_points`.
    pub(crate) fn check(&self, order: usize, grid_points: usize) -> Result<()> {
        let g = grid_points;
        for (what, len) in [
            ("alive", self.alive.len()),
            ("sum_z4", self.sum_z4.len()),
            ("sum_z1", self.sum_z1.len()),
            ("sum_z1sq", self.sum_z1sq.len()),
            ("z1_hist", self.z1_hist.len()),
        ] {
            if len != g {
                bail!("stats.{what} has {len} grid points, the grid {g}");
            }
        }
        for j in 0..g {
            let alive = self.alive[j];
            if alive > self.paths {
                bail!(
                    "stats.alive[{j}] = {alive} is more than the {} paths",
                    self.paths
                );
            }
            let mut last = None;
            let mut total = 0u64;
            for &(b, c) in &self.z1_hist[j] {
                if b as usize >= HIST_BINS || last.is_some_and(|l| b <= l) || c == 0 {
                    bail!("stats.z1_hist[{j}]: bins must be ascending, below {HIST_BINS}, with counts > 0");
                }
                last = Some(b);
                total += u64::from(c);
            }
            if total != alive {
                bail!("stats.z1_hist[{j}] counts {total} values, stats.alive[{j}] {alive}");
            }
            for (what, s) in [
                ("sum_z4", &self.sum_z4[j]),
                ("sum_z1", &self.sum_z1[j]),
                ("sum_z1sq", &self.sum_z1sq[j]),
            ] {
                s.check().with_context(|| format!("stats.{what}[{j}]"))?;
            }
        }
        if self.finals.len() != order + 1 {
            bail!(
                "stats.finals has {} lists, plant order {order} needs {}",
                self.finals.len(),
                order + 1
            );
        }
        let diverged = self.div_times.len() as u64;
        let signals = self
            .div_signals
            .values()
            .try_fold(0u64, |a, &c| a.checked_add(c));
        if signals != Some(diverged) {
            let signals = signals.map_or("too many".to_string(), |c| c.to_string());
            bail!("stats.div_signals counts {signals} paths, stats.div_times {diverged}");
        }
        let survivors = self
            .paths
            .checked_sub(diverged)
            .with_context(|| format!("{diverged} diverged paths of {} paths", self.paths))?;
        let finals = self.finals[0].len();
        if self.finals.iter().any(|f| f.len() != finals) || finals as u64 > survivors {
            bail!("stats.finals: lists of unequal length or longer than the {survivors} surviving paths");
        }
        if self.z1_rms.len() as u64 > survivors {
            bail!(
                "stats.z1_rms has {} values for {survivors} surviving paths",
                self.z1_rms.len()
            );
        }
        Ok(())
    }
}
