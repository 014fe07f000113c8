//! Latency histograms: pre-sized HdrHistograms that never allocate when
//! recording, their percentile summary ([`HistStats`], in `summary.json`),
//! and the HdrHistogram percentile-distribution text format (`.hgrm`),
//! written by the real-time plant and read back by `cosim plot` and by the
//! `hgrm:FILE` latency model.

use hdrhistogram::Histogram;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;

/// Highest value a latency histogram holds: 60 s in ns (larger values saturate).
pub(crate) const HIST_MAX_NS: u64 = 60_000_000_000;

/// A latency histogram in ns, 1 ns .. 60 s at 3 significant digits.
#[derive(Debug, Clone)]
pub struct LatencyHist {
    h: Histogram<u64>,
}

impl Default for LatencyHist {
    fn default() -> Self {
        Self::new()
    }
}

/// Percentiles of a histogram [ns] (all 0 when empty).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct HistStats {
    /// Median.
    pub p50: u64,
    /// 90th percentile.
    pub p90: u64,
    /// 99th percentile.
    pub p99: u64,
    /// 99.9th percentile.
    pub p999: u64,
    /// 99.99th percentile.
    pub p9999: u64,
    /// Largest value.
    pub max: u64,
    /// Number of values.
    pub count: u64,
    /// Mean.
    pub mean: f64,
    /// Standard deviation (the jitter of the figure).
    #[serde(default)]
    pub stddev: f64,
}

impl LatencyHist {
    /// Empty histogram (its one allocation happens here).
    pub fn new() -> Self {
        // Constant bounds: new_with_bounds cannot fail for them.
        let mut h = Histogram::<u64>::new_with_bounds(1, HIST_MAX_NS, 3)
            .or_else(|_| Histogram::<u64>::new(3))
            .unwrap_or_else(|e| unreachable!("hdrhistogram rejects its own defaults: {e}"));
        h.auto(false);
        LatencyHist { h }
    }

    /// Record one value [ns] (clamped to the bounds).
    #[inline]
    pub fn record(&mut self, ns: u64) {
        self.h.saturating_record(ns.clamp(1, HIST_MAX_NS));
    }

    /// Record one value [ns] with coordinated-omission correction for an
    /// expected interval (a value of 3.5 intervals also records 2.5, 1.5,
    /// 0.5 intervals: the samples a stalled loop failed to take).
    #[inline]
    pub fn record_correct(&mut self, ns: u64, interval_ns: u64) {
        let ns = ns.clamp(1, HIST_MAX_NS);
        self.h.saturating_record(ns);
        if interval_ns == 0 || ns <= interval_ns {
            return;
        }
        let mut missing = ns - interval_ns;
        while missing >= interval_ns {
            self.h.saturating_record(missing);
            missing -= interval_ns;
        }
    }

    /// Number of recorded values.
    pub fn count(&self) -> u64 {
        self.h.len()
    }

    /// Value at a quantile in [0, 1] [ns] (0 if empty).
    pub fn quantile(&self, q: f64) -> u64 {
        if self.h.is_empty() {
            0
        } else {
            self.h.value_at_quantile(q)
        }
    }

    /// The percentile summary.
    pub fn stats(&self) -> HistStats {
        let empty = self.h.is_empty();
        HistStats {
            p50: self.quantile(0.5),
            p90: self.quantile(0.9),
            p99: self.quantile(0.99),
            p999: self.quantile(0.999),
            p9999: self.quantile(0.9999),
            max: if empty { 0 } else { self.h.max() },
            count: self.h.len(),
            mean: if empty { 0.0 } else { self.h.mean() },
            stddev: if empty { 0.0 } else { self.h.stdev() },
        }
    }

    /// The percentile distribution as `.hgrm` rows (values in µs).
    pub fn hgrm(&self) -> Hgrm {
        let scale = 1000.0; // ns -> µs
        let mut rows = Vec::new();
        if !self.h.is_empty() {
            let mut total = 0u64;
            for v in self.h.iter_quantiles(5) {
                total += v.count_since_last_iteration();
                let value = self.h.highest_equivalent(v.value_iterated_to()) as f64 / scale;
                rows.push(HgrmRow {
                    value,
                    percentile: v.quantile_iterated_to(),
                    total,
                });
            }
        }
        let empty = self.h.is_empty();
        Hgrm {
            rows,
            mean: if empty { 0.0 } else { self.h.mean() / scale },
            stdev: if empty { 0.0 } else { self.h.stdev() / scale },
            max: if empty {
                0.0
            } else {
                self.h.max() as f64 / scale
            },
            count: self.h.len(),
            buckets: self.h.buckets() as u64,
            sub_buckets: self.h.distinct_values() as u64,
        }
    }

    /// Write the `.hgrm` file.
    pub fn write_hgrm(&self, path: &Path) -> std::io::Result<()> {
        self.hgrm().write(path)
    }
}

/// One row of a percentile distribution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HgrmRow {
    /// Value [µs].
    pub value: f64,
    /// Percentile in [0, 1].
    pub percentile: f64,
    /// Values ≤ this one.
    pub total: u64,
}

/// A percentile distribution in the HdrHistogram text format: rows of
/// `Value Percentile TotalCount 1/(1-Percentile)` and a `#[...]` footer.
#[derive(Debug, Clone, PartialEq)]
pub struct Hgrm {
    /// The rows, percentile increasing.
    pub rows: Vec<HgrmRow>,
    /// Mean [µs].
    pub mean: f64,
    /// Standard deviation [µs].
    pub stdev: f64,
    /// Largest value [µs].
    pub max: f64,
    /// Total count.
    pub count: u64,
    /// Bucket count of the histogram.
    pub buckets: u64,
    /// Sub-bucket count of the histogram.
    pub sub_buckets: u64,
}

impl Hgrm {
    /// The text of the file.
    pub fn to_text(&self) -> String {
        use std::fmt::Write as _;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{:>12} {:>14} {:>10} {:>14}\n",
            "Value", "Percentile", "TotalCount", "1/(1-Percentile)"
        );
        for r in &self.rows {
            let (value, q, total) = (r.value, r.percentile, r.total);
            if q >= 1.0 {
                let _ = writeln!(s, "{value:>12.3} {q:>14.12} {total:>10}");
            } else {
                let _ = writeln!(
                    s,
                    "{value:>12.3} {q:>14.12} {total:>10} {:>14.2}",
                    1.0 / (1.0 - q)
                );
            }
        }
        let _ = write!(
            s,
            "#[Mean    = {:>12.3}, StdDeviation   = {:>12.3}]\n#[Max     = {:>12.3}, Total count    = {:>12}]\n#[Buckets = {:>12}, SubBuckets     = {:>12}]\n",
            self.mean, self.stdev, self.max, self.count, self.buckets, self.sub_buckets
        );
        s
    }

    /// Write it to `path`.
    pub(crate) fn write(&self, path: &Path) -> std::io::Result<()> {
        let mut f = std::fs::File::create(path)?;
        f.write_all(self.to_text().as_bytes())?;
        f.flush()
    }

    /// Parse the text format; `name` appears in errors (one line).
    pub(crate) fn parse(text: &str, name: &str) -> Result<Hgrm, String> {
        let name = crate::text::one_line(name);
        let mut h = Hgrm {
            rows: Vec::new(),
            mean: 0.0,
            stdev: 0.0,
            max: 0.0,
            count: 0,
            buckets: 0,
            sub_buckets: 0,
        };
        let mut saw_header = false;
        for (i, line) in text.lines().enumerate() {
            let l = line.trim();
            let bad = |what: &str| {
                format!(
                    "{name} line {}: {what}: \"{}\"",
                    i + 1,
                    crate::text::cut(l, 60)
                )
            };
            if l.is_empty() {
                continue;
            }
            if let Some(footer) = l.strip_prefix("#[") {
                for part in footer.trim_end_matches(']').split(',') {
                    let mut kv = part.splitn(2, '=');
                    let (k, v) = (
                        kv.next().unwrap_or("").trim(),
                        kv.next().unwrap_or("").trim(),
                    );
                    let num = || v.parse::<f64>().map_err(|_| bad("malformed footer"));
                    match k {
                        "Mean" => h.mean = num()?,
                        "StdDeviation" => h.stdev = num()?,
                        "Max" => h.max = num()?,
                        "Total count" => {
                            h.count = v.parse().map_err(|_| bad("malformed footer"))?
                        }
                        "Buckets" => h.buckets = v.parse().map_err(|_| bad("malformed footer"))?,
                        "SubBuckets" => {
                            h.sub_buckets = v.parse().map_err(|_| bad("malformed footer"))?
                        }
                        _ => {}
                    }
                }
                continue;
            }
            if l.starts_with('#') {
                continue;
            }
            if l.starts_with("Value") {
                saw_header = true;
                continue;
            }
            let f: Vec<&str> = l.split_whitespace().collect();
            if f.len() < 3 {
                return Err(bad("not an hgrm row"));
            }
            let value: f64 = f[0].parse().map_err(|_| bad("not an hgrm row"))?;
            let percentile: f64 = f[1].parse().map_err(|_| bad("not an hgrm row"))?;
            let total: u64 = f[2].parse().map_err(|_| bad("not an hgrm row"))?;
            if !(0.0..=1.0).contains(&percentile) || !value.is_finite() || value < 0.0 {
                return Err(bad("value or percentile out of range"));
            }
            if h.rows.last().is_some_and(|p| percentile < p.percentile) {
                return Err(bad("percentiles must not decrease"));
            }
            h.rows.push(HgrmRow {
                value,
                percentile,
                total,
            });
        }
        if !saw_header {
            return Err(format!(
                "{name}: not an HdrHistogram percentile file (no `Value Percentile TotalCount` header)"
            ));
        }
        Ok(h)
    }

    /// Read and parse a `.hgrm` file (one-line errors).
    pub fn read(path: &Path) -> Result<Hgrm, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read {}: {e}", crate::text::path(path)))?;
        Hgrm::parse(&text, &path.display().to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coordinated_omission_correction_fills_gaps() {
        let mut h = LatencyHist::new();
        h.record_correct(3_500, 1_000);
        assert_eq!(h.count(), 3); // 3500, 2500, 1500
        let mut h = LatencyHist::new();
        h.record_correct(500, 1_000);
        assert_eq!(h.count(), 1);
    }

    #[test]
    fn stats_of_empty_and_filled() {
        let mut h = LatencyHist::new();
        assert_eq!(h.stats().count, 0);
        for v in 1..=1000u64 {
            h.record(v * 1000);
        }
        let s = h.stats();
        assert_eq!(s.count, 1000);
        assert!((499_000..=501_000).contains(&s.p50), "{}", s.p50);
    }

    #[test]
    fn hgrm_text_round_trips() {
        let mut h = LatencyHist::new();
        for v in 1..=100u64 {
            h.record(v * 10_000);
        }
        let g = h.hgrm();
        let text = g.to_text();
        assert!(text.starts_with(&format!("{:>12}", "Value")));
        let back = Hgrm::parse(&text, "x").expect("parses");
        assert_eq!(back.rows.len(), g.rows.len());
        assert_eq!(back.count, 100);
        let last = back.rows.last().expect("rows");
        assert_eq!(last.percentile, 1.0);
        assert_eq!(last.total, 100);
        // Values are written with 3 decimals of µs.
        for (a, b) in back.rows.iter().zip(&g.rows) {
            assert!(
                (a.value - b.value).abs() <= 5e-4,
                "{} vs {}",
                a.value,
                b.value
            );
            assert_eq!(a.total, b.total);
        }
        assert!((back.max - 1000.0).abs() < 1.0, "{}", back.max);
    }

    #[test]
    fn malformed_hgrm_is_one_line() {
        for bad in [
            "",
            "hello",
            "       Value     Percentile TotalCount 1/(1-Percentile)\n\n 1.0 x 3\n",
            "       Value     Percentile TotalCount 1/(1-Percentile)\n\n 1.0 2.0 3\n",
            "       Value     Percentile TotalCount 1/(1-Percentile)\n\n 1.0 0.5 3\n 2.0 0.4 4\n",
            "       Value     Percentile TotalCount 1/(1-Percentile)\n\n 1.0 x\r 3\n",
        ] {
            let e = Hgrm::parse(bad, "f.hgrm").expect_err(bad);
            assert!(!e.contains('\n') && !e.contains('\r'), "{e}");
        }
    }
}
