//! The streamed statistics of one sweep point, in memory that does not
//! depend on the number of paths.
//!
//! Data path: the Monte Carlo driver (`mc::drive`) folds each finished
//! path into a [`PointStats`] ([`PathFold::fold`], in path order, one
//! thread); the report reads the finished statistics (`PointStats::summary`
//! of each per-path quantity, `PointStats::e_sum_z4` of the time course).
//!
//! **What is kept.** Counts of paths, steps, diverged paths and deadline
//! misses; for each per-path quantity (divergence time, second-half RMS of
//! z1, deadline misses) a `Streamed`: count, exact Σv, exact Σd and Σd²
//! of the differences d = v − v₀ from the first value folded (so that the
//! variance does not cancel), min, max and an exact-count histogram of
//! [`HIST_BINS`] bins in asinh(v/10⁻⁶)
//! (the Monte Carlo's z1 histogram: ±0.5 % relative resolution); at each
//! grid point the number of paths alive there and the exact Σ Σ_j z_j⁴ over
//! them. No per-path value is retained: the size is fixed by the grid when
//! the statistics are made ([`PointStats::heap_bytes`]).
//!
//! **Why a result does not depend on threads.** Counts and histograms are
//! integers, every floating-point sum is an [`ExactSum`] (read with one
//! rounding), min and max do not depend on order, and the fold is in path
//! order, so v₀ is always the first path's value.

use crate::mc::stats::{hist_bin, hist_quantile, DistSummary, Distribution, ExactSum, HIST_BINS};
use crate::mc::{PathFold, PathResult};

/// A per-path quantity in bounded memory; see the module doc.
#[derive(Debug, Clone)]
pub(crate) struct Streamed {
    count: u64,
    sum: ExactSum,
    /// v₀: the first value (None before it).
    shift: Option<f64>,
    /// Σ (v − v₀).
    sum_d: ExactSum,
    /// Σ (v − v₀)².
    sum_d2: ExactSum,
    min: f64,
    max: f64,
    /// HIST_BINS counts, allocated once.
    hist: Vec<u32>,
    /// Values are whole numbers: quantiles are rounded to the nearest one.
    integer: bool,
}

impl Streamed {
    /// No values yet; `integer` for counts.
    pub(crate) fn new(integer: bool) -> Self {
        Streamed {
            count: 0,
            sum: ExactSum::default(),
            shift: None,
            sum_d: ExactSum::default(),
            sum_d2: ExactSum::default(),
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
            hist: vec![0; HIST_BINS],
            integer,
        }
    }

    /// Account for one value.
    pub(crate) fn add(&mut self, v: f64) {
        self.count += 1;
        self.sum.add(v);
        let d = v - *self.shift.get_or_insert(v);
        self.sum_d.add(d);
        self.sum_d2.add(d * d);
        self.min = self.min.min(v);
        self.max = self.max.max(v);
        let b = &mut self.hist[hist_bin(v)];
        *b = b.saturating_add(1);
    }

    /// Values accounted for.
    pub(crate) fn count(&self) -> u64 {
        self.count
    }

    /// count, exact mean, sample std (n − 1, from the exact shifted sums:
    /// the two-pass value up to rounding), exact min
    /// and max, and 5/25/50/75/95 % quantiles from the histogram (bin
    /// centre, clamped to [min, max]; rounded for whole numbers); `{"count":
    /// 0}` when empty.
    pub(crate) fn summary(&self) -> Distribution {
        if self.count == 0 {
            return Distribution {
                count: 0,
                summary: None,
            };
        }
        let n = self.count as f64;
        let mean = self.sum.value() / n;
        let std = (self.count > 1).then(|| {
            let sd = self.sum_d.value();
            ((self.sum_d2.value() - sd * sd / n).max(0.0) / (n - 1.0)).sqrt()
        });
        let q = |p: f64| {
            let v = hist_quantile(&self.hist, self.count, p)
                .unwrap_or(f64::NAN)
                .clamp(self.min, self.max);
            if self.integer {
                v.round()
            } else {
                v
            }
        };
        Distribution {
            count: self.count,
            summary: Some(DistSummary::new((self.min, self.max), mean, std, q)),
        }
    }

    fn heap_bytes(&self) -> usize {
        self.hist.capacity() * std::mem::size_of::<u32>()
    }
}

/// The time-course summary of E[Σ_j z_j⁴] over the paths alive at each
/// grid time (as `mc.json`'s `timecourse`); None where no path is alive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct E4Summary {
    /// Largest over the grid.
    pub max: Option<f64>,
    /// Mean over the grid times t ≥ duration/2.
    pub mean_second_half: Option<f64>,
    /// At the last grid time.
    pub last: Option<f64>,
}

/// The statistics of one sweep point; see the module doc.
#[derive(Debug, Clone)]
pub struct PointStats {
    paths: u64,
    steps_total: u64,
    misses_total: u64,
    paths_with_misses: u64,
    /// Divergence time [s] of the diverged paths.
    div_time: Streamed,
    /// Second-half RMS of z1 of the paths that did not diverge.
    z1_rms: Streamed,
    /// Deadline misses of every path.
    misses: Streamed,
    /// Paths alive at each grid point.
    alive: Vec<u64>,
    /// Σ Σ_j z_j⁴ over them.
    sum_z4: Vec<ExactSum>,
}

impl PointStats {
    /// No paths yet, on `grid_points` grid points.
    pub fn new(grid_points: usize) -> Self {
        PointStats {
            paths: 0,
            steps_total: 0,
            misses_total: 0,
            paths_with_misses: 0,
            div_time: Streamed::new(false),
            z1_rms: Streamed::new(false),
            misses: Streamed::new(true),
            alive: vec![0; grid_points],
            sum_z4: vec![ExactSum::default(); grid_points],
        }
    }

    pub fn paths(&self) -> u64 {
        self.paths
    }

    /// Trace rows over all paths.
    pub(crate) fn steps_total(&self) -> u64 {
        self.steps_total
    }

    /// Deadline misses over all paths.
    pub(crate) fn misses_total(&self) -> u64 {
        self.misses_total
    }

    /// Paths with at least one deadline miss.
    pub(crate) fn paths_with_misses(&self) -> u64 {
        self.paths_with_misses
    }

    /// Divergence times [s] (count = diverged paths).
    pub(crate) fn div_time(&self) -> &Streamed {
        &self.div_time
    }

    /// Second-half RMS of z1 over the paths that did not diverge.
    pub(crate) fn z1_rms(&self) -> &Streamed {
        &self.z1_rms
    }

    /// Deadline misses per path, over all paths.
    pub(crate) fn misses(&self) -> &Streamed {
        &self.misses
    }

    /// E[Σ_j z_j⁴] at grid times `grid_t` [s] (one per grid point) over
    /// the paths alive there, summarised; `duration` [s] of one path.
    pub(crate) fn e_sum_z4(&self, grid_t: &[f64], duration: f64) -> E4Summary {
        let mut max: Option<f64> = None;
        let mut last = None;
        let mut half = ExactSum::default();
        let mut half_count = 0u64;
        for ((&t, &alive), sum) in grid_t.iter().zip(&self.alive).zip(&self.sum_z4) {
            let e = (alive > 0).then(|| sum.value() / alive as f64);
            if let Some(e) = e {
                max = Some(max.map_or(e, |m| m.max(e)));
                if t >= duration / 2.0 {
                    half.add(e);
                    half_count += 1;
                }
            }
            last = e;
        }
        E4Summary {
            max,
            mean_second_half: (half_count > 0).then(|| half.value() / half_count as f64),
            last,
        }
    }

    /// Bytes held on the heap, outside the [`ExactSum`] expansions (whose
    /// length is bounded by the exponent range, not by the paths): fixed
    /// when the statistics are made, whatever the number of paths folded.
    pub fn heap_bytes(&self) -> usize {
        self.div_time.heap_bytes()
            + self.z1_rms.heap_bytes()
            + self.misses.heap_bytes()
            + self.alive.capacity() * std::mem::size_of::<u64>()
            + self.sum_z4.capacity() * std::mem::size_of::<ExactSum>()
    }
}

impl PathFold for PointStats {
    fn fold(&mut self, p: &PathResult) {
        self.paths += 1;
        self.steps_total += p.stats.steps();
        self.misses_total += p.misses;
        if p.misses > 0 {
            self.paths_with_misses += 1;
        }
        self.misses.add(p.misses as f64);
        for ((alive, sum), &s4) in self.alive.iter_mut().zip(&mut self.sum_z4).zip(&p.sum_z4) {
            *alive += 1;
            sum.add(s4);
        }
        match &p.divergence {
            Some(d) => self.div_time.add(d.t),
            None => {
                if let Some(rms) = p.stats.z1_rms() {
                    self.z1_rms.add(rms);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_of_streamed_values() {
        let mut s = Streamed::new(false);
        assert_eq!(s.summary().count, 0);
        for i in 1..=1000 {
            s.add(f64::from(i) / 1000.0);
        }
        let d = s.summary().summary.expect("non-empty");
        assert_eq!((d.min, d.max), (0.001, 1.0));
        assert!((d.mean - 0.5005).abs() < 1e-12, "{}", d.mean);
        assert!((d.q50 - 0.5).abs() < 0.005 * 0.5 + 1e-3, "{}", d.q50);
        assert!((d.q95 - 0.95).abs() < 0.005 * 0.95 + 1e-3, "{}", d.q95);
        let mut m = Streamed::new(true);
        for v in [0.0, 0.0, 3.0, 7.0] {
            m.add(v);
        }
        let d = m.summary().summary.expect("non-empty");
        assert_eq!((d.q05, d.q50, d.q95), (0.0, 0.0, 7.0));
    }
}
