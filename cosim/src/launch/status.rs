//! The live status line of a real-time run: once a second, on a terminal
//! only, the simulated time, the real-time factor, the misses so far and
//! the loop latency p50/p99 of the last second. Data path: the plant's
//! record (`record.bin`, read through [`LogView`] while it is written) →
//! one `\r`-line on stdout.

use shared_types::record::log::LogView;
use std::io::{IsTerminal, Write};
use std::path::Path;
use std::time::{Duration, Instant};

/// The live status line of a real-time run (once a second, on a terminal).
pub(super) struct StatusLine {
    on: bool,
    dt: f64,
    last: Instant,
    shown: bool,
    prev: Option<(Instant, u64)>,
}

impl StatusLine {
    pub(super) fn new(on: bool, dt: f64) -> Self {
        StatusLine {
            on: on && std::io::stdout().is_terminal(),
            dt,
            last: Instant::now(),
            shown: false,
            prev: None,
        }
    }

    pub(super) fn tick(&mut self, out: &Path) {
        if !self.on || self.last.elapsed() < Duration::from_secs(1) {
            return;
        }
        self.last = Instant::now();
        let Ok(v) = LogView::open(out) else { return };
        let info = v.info();
        let c = info.committed;
        if c == 0 {
            return;
        }
        let now = Instant::now();
        // No rate before a second reading: nothing to show yet.
        let rtf = self.prev.map(|(t, k)| {
            (c.saturating_sub(k)) as f64 * self.dt / now.duration_since(t).as_secs_f64().max(1e-9)
        });
        self.prev = Some((now, c));
        // The last second of simulated time at this rate.
        let per_s = if info.meta.period_ns > 0 {
            (1e9 / info.meta.period_ns as f64) as u64
        } else {
            1000
        };
        let from = c.saturating_sub(per_s.max(1));
        let mut lat: Vec<u64> = Vec::with_capacity((c - from) as usize);
        let mut misses = 0u64;
        for j in 0..c {
            let a = v.actuator_arrival(j);
            let step_end = (j + 1) * info.meta.dt_ns;
            if !matches!(a, Some((at, _)) if at < step_end) {
                misses += 1;
            }
            if j >= from {
                if let Some((_, l)) = a {
                    lat.push(l);
                }
            }
        }
        lat.sort_unstable();
        let q = |p: f64| lat[((lat.len() - 1) as f64 * p).round() as usize] as f64 / 1000.0;
        let loop_us = (!lat.is_empty()).then(|| (q(0.5), q(0.99)));
        let line = format!(
            "\r\x1b[2K{}",
            status_text(c as f64 * self.dt, rtf, misses, c, loop_us)
        );
        let mut o = std::io::stdout().lock();
        let _ = o.write_all(line.as_bytes());
        let _ = o.flush();
        self.shown = true;
    }

    pub(super) fn clear(&mut self) {
        if self.shown {
            let mut o = std::io::stdout().lock();
            let _ = o.write_all(b"\r\x1b[2K");
            let _ = o.flush();
        }
    }
}

/// The status line's text: simulated time [s], the real-time factor (once
/// there is one), the misses among the `committed` steps, and the loop
/// latency p50/p99 of the last second [µs] (once a sample arrived in it).
fn status_text(
    t_s: f64,
    rtf: Option<f64>,
    misses: u64,
    committed: u64,
    loop_us: Option<(f64, f64)>,
) -> String {
    let mut line = format!(" t = {t_s:.1} s   ");
    if let Some(r) = rtf {
        line += &format!("RTF {r:.3}   ");
    }
    line += &format!(
        "misses {misses} ({:.3} %)   ",
        100.0 * misses as f64 / committed.max(1) as f64
    );
    if let Some((p50, p99)) = loop_us {
        line += &format!("loop p50 {p50:.1} µs   p99 {p99:.1} µs   ");
    }
    line
}

#[cfg(test)]
mod tests {
    use super::status_text;

    /// The first line has no rate yet and shows none (it showed RTF 0.000).
    #[test]
    fn a_figure_is_shown_once_there_is_one() {
        assert_eq!(
            status_text(1.0, None, 0, 1000, None),
            " t = 1.0 s   misses 0 (0.000 %)   "
        );
        assert_eq!(
            status_text(2.0, Some(0.999), 3, 2000, Some((20.1, 64.0))),
            " t = 2.0 s   RTF 0.999   misses 3 (0.150 %)   loop p50 20.1 µs   p99 64.0 µs   "
        );
    }
}
