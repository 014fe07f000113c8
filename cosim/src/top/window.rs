//! One second of what the tap saw, and the line `cosim top` prints of it.
//! Pure: samples in ([`Window::see`]), one [`Figures`] out; no iceoryx2,
//! so the arithmetic is tested without a run. Data path: [`super::run`]'s
//! drained samples → [`Window::see`] → [`Window::close`] → [`Figures`] →
//! its `Display` line.

use shared_types::record::hist::LatencyHist;
use shared_types::scenario::MAX_ORDER;
use shared_types::wire::{ActuatorSample, ControlSample, Flags, Header, PlantSample};
use std::fmt;

/// What one window holds.
#[derive(Debug, Default)]
pub(crate) struct Window {
    /// Lockstep (no deadline, so no misses) or real time.
    lockstep: bool,
    /// First and last x_k seen: (k, t_k [s], plant_send_ns).
    first: Option<(u64, f64, u64)>,
    last: Option<(u64, f64, u64)>,
    /// u_k's round trip, plant_send_ns → act_send_ns [ns].
    loop_ns: Vec<u64>,
    sigma: u32,
    n: usize,
    x: [f64; MAX_ORDER],
    v: Option<f64>,
    u: Option<f64>,
}

/// The figures of one window.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Figures {
    /// Simulated time of the last x_k [s].
    pub t: f64,
    /// Steps per wall-clock second (from the plant's own send stamps).
    pub rate: f64,
    /// Simulated seconds per wall-clock second.
    pub rtf: f64,
    /// In real time: u_k whose round trip was longer than the period (the
    /// plant's deadline, less its wake-up: an upper estimate of the misses
    /// the summary counts). None in lockstep.
    pub misses: Option<u64>,
    /// Round trips seen in the window.
    pub round_trips: u64,
    /// Loop latency p50 and p99 of the window [µs] (None without a round trip).
    pub p50_us: Option<f64>,
    pub p99_us: Option<f64>,
    /// σ of the last x_k.
    pub sigma: u32,
    /// The last x_k (its n entries).
    pub x: Vec<f64>,
    /// The last v_k and u_k seen.
    pub v: Option<f64>,
    pub u: Option<f64>,
}

/// Whether a sample carries step data: not the END, not a warm-up ping,
/// not a replayed skip.
fn carries_a_step(h: &Header) -> bool {
    !h.flags()
        .intersects(Flags::END | Flags::PING | Flags::SKIPPED)
}

impl Window {
    /// An empty window; `lockstep` says whether the run has a deadline.
    pub(crate) fn new(lockstep: bool) -> Window {
        Window {
            lockstep,
            loop_ns: Vec::with_capacity(16_384),
            ..Window::default()
        }
    }

    /// x_k.
    pub(crate) fn plant(&mut self, p: &PlantSample) {
        if !carries_a_step(&p.header) {
            return;
        }
        let at = (p.header.k, p.header.t, p.header.stamps.plant_send_ns);
        if self.first.is_none() {
            self.first = Some(at);
        }
        self.last = Some(at);
        self.sigma = p.sigma;
        self.n = (p.header.n as usize).min(MAX_ORDER);
        self.x = p.x;
    }

    /// v_k.
    pub(crate) fn control(&mut self, c: &ControlSample) {
        if carries_a_step(&c.header) {
            self.v = Some(c.v);
        }
    }

    /// u_k, with the stamps of its way round the ring.
    pub(crate) fn actuator(&mut self, a: &ActuatorSample) {
        if !carries_a_step(&a.header) {
            return;
        }
        self.u = Some(a.u);
        let s = &a.header.stamps;
        if s.plant_send_ns > 0 && s.act_send_ns >= s.plant_send_ns {
            self.loop_ns.push(s.act_send_ns - s.plant_send_ns);
        }
    }

    /// The window's figures (None before its first x_k); the window is
    /// emptied for the next second but keeps the last values.
    pub(crate) fn close(&mut self) -> Option<Figures> {
        let (first, last) = (self.first?, self.last?);
        let steps = last.0.saturating_sub(first.0);
        let wall_s = last.2.saturating_sub(first.2) as f64 * 1e-9;
        let (rate, rtf) = if steps > 0 && wall_s > 0.0 {
            (steps as f64 / wall_s, (last.1 - first.1) / wall_s)
        } else {
            (0.0, 0.0)
        };
        let period_ns = last
            .2
            .saturating_sub(first.2)
            .checked_div(steps)
            .unwrap_or(0);
        let mut h = LatencyHist::new();
        for &ns in &self.loop_ns {
            h.record(ns);
        }
        let misses = (!self.lockstep && period_ns > 0)
            .then(|| self.loop_ns.iter().filter(|&&ns| ns > period_ns).count() as u64);
        let q = |p: f64| (h.count() > 0).then(|| h.quantile(p) as f64 * 1e-3);
        let f = Figures {
            t: last.1,
            rate,
            rtf,
            misses,
            round_trips: self.loop_ns.len() as u64,
            p50_us: q(0.5),
            p99_us: q(0.99),
            sigma: self.sigma,
            x: self.x[..self.n].to_vec(),
            v: self.v,
            u: self.u,
        };
        self.first = Some(last);
        self.loop_ns.clear();
        Some(f)
    }
}

fn opt(v: Option<f64>, prec: usize) -> String {
    v.map_or_else(|| "-".to_string(), |v| format!("{v:.prec$}"))
}

impl fmt::Display for Figures {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "t {:.3} s  {:.0} steps/s  RTF {:.2}  misses {}  loop p50 {} µs p99 {} µs  σ {}  x [",
            self.t,
            self.rate,
            self.rtf,
            self.misses
                .map_or_else(|| "-".to_string(), |m| m.to_string()),
            opt(self.p50_us, 1),
            opt(self.p99_us, 1),
            self.sigma,
        )?;
        for (i, x) in self.x.iter().enumerate() {
            write!(f, "{}{x:+.4}", if i > 0 { " " } else { "" })?;
        }
        write!(f, "]  v {}  u {}", opt(self.v, 4), opt(self.u, 4))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::wire::Zeroed;

    fn x(k: u64, send_ns: u64) -> PlantSample {
        let mut p = PlantSample::zeroed();
        p.header.k = k;
        p.header.t = k as f64 * 1e-3;
        p.header.n = 2;
        p.header.stamps.plant_send_ns = send_ns;
        p.sigma = 2;
        p.x[0] = 0.5;
        p.x[1] = -0.25;
        p
    }

    fn u(send_ns: u64, back_ns: u64) -> ActuatorSample {
        let mut a = ActuatorSample::zeroed();
        a.u = 1.5;
        a.header.stamps.plant_send_ns = send_ns;
        a.header.stamps.act_send_ns = send_ns + back_ns;
        a
    }

    #[test]
    fn a_second_at_one_khz_in_real_time() {
        let mut w = Window::new(false);
        assert_eq!(w.close(), None, "nothing seen yet");
        for k in 0..=1000u64 {
            let at = 1_000_000_000 + k * 1_000_000;
            w.plant(&x(k, at));
            // Every tenth round trip 1.5 ms: past the 1 ms period.
            w.actuator(&u(at, if k % 10 == 0 { 1_500_000 } else { 50_000 }));
        }
        let f = w.close().expect("figures");
        assert!((f.rate - 1000.0).abs() < 1e-9, "{}", f.rate);
        assert!((f.rtf - 1.0).abs() < 1e-9, "{}", f.rtf);
        assert_eq!(f.misses, Some(101));
        assert_eq!(f.round_trips, 1001);
        assert!(
            (f.p50_us.expect("p50") - 50.0).abs() < 0.1,
            "{:?}",
            f.p50_us
        );
        assert!(f.p99_us.expect("p99") > 1400.0, "{:?}", f.p99_us);
        assert_eq!(f.x, vec![0.5, -0.25]);
        assert_eq!((f.sigma, f.v, f.u), (2, None, Some(1.5)));
        let line = f.to_string();
        assert!(
            line.starts_with("t 1.000 s  1000 steps/s  RTF 1.00  misses 101  loop p50 50."),
            "{line}"
        );
        assert!(
            line.ends_with("σ 2  x [+0.5000 -0.2500]  v -  u 1.5000"),
            "{line}"
        );
        // The next window starts where this one ended and keeps the values.
        w.plant(&x(1001, 1_000_000_000 + 1001 * 1_000_000));
        let g = w.close().expect("figures");
        assert_eq!((g.round_trips, g.p50_us, g.u), (0, None, Some(1.5)));
        assert!((g.rate - 1000.0).abs() < 1e-9);
    }

    #[test]
    fn lockstep_has_no_misses() {
        let mut w = Window::new(true);
        for k in 0..100u64 {
            w.plant(&x(k, 1 + k * 5_000));
            w.actuator(&u(1 + k * 5_000, 10_000));
        }
        let f = w.close().expect("figures");
        assert_eq!(f.misses, None);
        assert!(f.to_string().contains("misses -"), "{f}");
    }
}
