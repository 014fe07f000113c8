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
        let rtf = self.prev.map_or(0.0, |(t, k)| {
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
        let q = |p: f64| -> f64 {
            if lat.is_empty() {
                0.0
            } else {
                lat[((lat.len() - 1) as f64 * p).round() as usize] as f64 / 1000.0
            }
        };
        let line = format!(
            "\r t = {:.1} s   RTF {:.3}   misses {} ({:.3} %)   loop p50 {:.1} µs   p99 {:.1} µs   ",
            c as f64 * self.dt,
            rtf,
            misses,
            100.0 * misses as f64 / c as f64,
            q(0.5),
            q(0.99)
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
