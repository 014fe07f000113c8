//! Decimation for drawing: long series are cut down to a bounded number of
//! points while keeping what a reader must see (spikes, loop shapes). Data
//! path: full columns → a few thousand (x, y) points for a [`super::Series`].

/// Points drawn per series at most (min/max decimation beyond that).
pub const MAX_POINTS: usize = 4000;

/// Min/max decimation: at most `max_points` points (≥ 2), keeping per bucket
/// of consecutive rows the lowest and highest value in time order, so spikes
/// survive. Non-finite points are dropped.
pub fn decimate_minmax(t: &[f64], y: &[f64], max_points: usize) -> Vec<(f64, f64)> {
    let len = t.len().min(y.len());
    let finite = |i: usize| t[i].is_finite() && y[i].is_finite();
    if len <= max_points {
        return (0..len)
            .filter(|&i| finite(i))
            .map(|i| (t[i], y[i]))
            .collect();
    }
    let buckets = (max_points / 2).max(1);
    let size = len.div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets);
    let mut start = 0;
    while start < len {
        let end = (start + size).min(len);
        let (mut lo, mut hi): (Option<usize>, Option<usize>) = (None, None);
        for i in start..end {
            if !finite(i) {
                continue;
            }
            if lo.is_none_or(|j| y[i] < y[j]) {
                lo = Some(i);
            }
            if hi.is_none_or(|j| y[i] > y[j]) {
                hi = Some(i);
            }
        }
        match (lo, hi) {
            (Some(a), Some(b)) if a == b => out.push((t[a], y[a])),
            (Some(a), Some(b)) => {
                let (first, second) = if a < b { (a, b) } else { (b, a) };
                out.push((t[first], y[first]));
                out.push((t[second], y[second]));
            }
            _ => {}
        }
        start = end;
    }
    out
}

/// Decimation of a parametric curve (x(k), y(k)), e.g. the hysteresis loop:
/// keep a point once it moves more than 1/800 of the data range (in x or y)
/// away from the last kept one, then stride down to `max_points`; the last
/// point is always kept.
pub fn decimate_curve(x: &[f64], y: &[f64], max_points: usize) -> Vec<(f64, f64)> {
    let pts: Vec<(f64, f64)> = x
        .iter()
        .zip(y)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(a, b)| (*a, *b))
        .collect();
    if pts.len() <= max_points {
        return pts;
    }
    let (xr, yr) = (span(pts.iter().map(|p| p.0)), span(pts.iter().map(|p| p.1)));
    let (tx, ty) = (xr / 800.0, yr / 800.0);
    let mut kept = Vec::new();
    let mut last = pts[0];
    kept.push(last);
    for &p in &pts[1..] {
        if (p.0 - last.0).abs() > tx || (p.1 - last.1).abs() > ty {
            kept.push(p);
            last = p;
        }
    }
    if let Some(&end) = pts.last() {
        if kept.last() != Some(&end) {
            kept.push(end);
        }
    }
    if kept.len() > max_points {
        let stride = kept.len().div_ceil(max_points);
        kept = kept.into_iter().step_by(stride).collect();
    }
    kept
}

/// max − min of the values (0 when there are none).
fn span(it: impl Iterator<Item = f64>) -> f64 {
    let (lo, hi) = it.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if hi >= lo {
        hi - lo
    } else {
        0.0
    }
}
