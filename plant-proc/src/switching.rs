//! The switching signal σ_k = σ(t_k), t_k = k·dt, 1-based modes (docs/MODEL.md §5).
//!
//! A switch at continuous time T takes effect at the first grid point with
//! t_k ≥ T − 1e-9·dt (the tolerance absorbs the rounding of k·dt, so a
//! periodic switch at t = 5.0 with dt = 1e-3 happens at k = 5000 exactly).
//! Random and Markov draws come from the switching stream
//! [`crate::noise::SWITCH_STREAM`] of the seed, in this order: at
//! construction the first dwell/holding time; at every switch first the
//! next mode, then the next dwell/holding time.

use rand_pcg::Lcg128Xsl64;
use shared_types::scenario::SwitchingSpec;

use crate::noise::{stream_rng, SWITCH_STREAM};
use crate::uniform::{exponential, uniform_01, uniform_index};

/// Relative tolerance (in units of dt) of "t_k ≥ switch time".
pub const SWITCH_TOLERANCE: f64 = 1e-9;

#[derive(Debug, Clone)]
enum Kind {
    /// P [s]; the j-th switch is at j·P.
    Periodic { period: f64, count: u64 },
    /// D [s] mean dwell, minimum dwell [s].
    Random { mean_dwell: f64, min_dwell: f64 },
    /// q [1/s] exit rate, jump matrix rows (empty = uniform over the others).
    Markov { mean_hold: f64, jump: Vec<Vec<f64>> },
    /// (t, mode) entries; `next` = index of the next entry to apply.
    Schedule {
        entries: Vec<(f64, usize)>,
        next: usize,
    },
}

/// The switching signal σ_k, from its own seeded stream.
#[derive(Debug, Clone)]
pub struct Switching {
    m: usize,
    dt: f64,
    tol: f64,
    kind: Kind,
    rng: Lcg128Xsl64,
    /// Current mode, 0-based.
    current: usize,
    /// Time of the next switch event [s] (∞ if none).
    next_time: f64,
    /// Whether the last `mode(k)` call changed the mode.
    switched: bool,
    /// k of the last `mode` call (None before the first).
    last_k: Option<u64>,
}

impl Switching {
    /// Signal for a validated spec.
    ///
    /// * `spec` — `[switching]`: the law of σ(t) (periodic P, random D,
    ///   Markov q, schedule).
    /// * `m` — m, the number of plant modes (σ ∈ {1..m}).
    /// * `seed` — `sim.seed`; the switching draws from stream
    ///   [`SWITCH_STREAM`], never from the noise stream.
    /// * `dt` — dt, the step [s]; σ_k = σ(k·dt).
    ///
    /// A spec that was not validated is made safe, not rejected: modes are
    /// clamped to 1..m, a non-positive period, dwell or rate means "never
    /// switch", and a period, dwell or holding time shorter than dt is one
    /// of dt (the validator refuses those), so a step applies a bounded
    /// number of switch events.
    pub fn new(spec: &SwitchingSpec, m: usize, seed: u64, dt: f64) -> Self {
        let m = m.max(1);
        let short = |v: f64| v < dt * (1.0 - 1e-9);
        let at_least_dt = |v: f64| if v > 0.0 && short(v) { dt } else { v };
        let mut rng = stream_rng(seed, SWITCH_STREAM);
        let initial = spec.initial_mode().clamp(1, m) - 1;
        let (kind, next_time) = match spec {
            SwitchingSpec::Periodic { period, .. } => {
                let period = at_least_dt(*period);
                let t = if m > 1 && period > 0.0 && period.is_finite() {
                    period
                } else {
                    f64::INFINITY
                };
                (Kind::Periodic { period, count: 0 }, t)
            }
            SwitchingSpec::Random {
                mean_dwell,
                min_dwell,
                ..
            } => {
                let min_dwell = if short(mean_dwell.max(*min_dwell)) {
                    dt
                } else {
                    *min_dwell
                };
                let t = if m > 1 && *mean_dwell > 0.0 {
                    exponential(&mut rng, *mean_dwell).max(min_dwell)
                } else {
                    f64::INFINITY
                };
                (
                    Kind::Random {
                        mean_dwell: *mean_dwell,
                        min_dwell,
                    },
                    t,
                )
            }
            SwitchingSpec::Markov { rate, jump, .. } => {
                let mean_hold = at_least_dt(1.0 / rate);
                let t = if m > 1 && *rate > 0.0 {
                    exponential(&mut rng, mean_hold)
                } else {
                    f64::INFINITY
                };
                (
                    Kind::Markov {
                        mean_hold,
                        jump: jump.clone(),
                    },
                    t,
                )
            }
            SwitchingSpec::Schedule { entries } => {
                let entries: Vec<(f64, usize)> = entries
                    .iter()
                    .map(|&(t, mode)| (t, mode.clamp(1, m) - 1))
                    .collect();
                // Entries at or before t = 0 are applied by the first `mode` call.
                let t = entries.first().map_or(f64::INFINITY, |e| e.0);
                (Kind::Schedule { entries, next: 0 }, t)
            }
        };
        Switching {
            m,
            dt,
            tol: SWITCH_TOLERANCE * dt,
            kind,
            rng,
            current: initial,
            next_time,
            switched: false,
            last_k: None,
        }
    }

    /// σ_k (1-based) at t_k = k·dt; call with k = 0, 1, 2, … in order
    /// (skipping ahead is fine: every switch in between is applied; a k
    /// smaller than the last one returns the current mode).
    ///
    /// * `k` — the step index.
    #[inline]
    pub fn mode(&mut self, k: u64) -> u32 {
        if self.last_k.is_some_and(|last| k <= last) {
            if self.last_k != Some(k) {
                self.switched = false;
            }
            return self.current as u32 + 1;
        }
        self.last_k = Some(k);
        let t = k as f64 * self.dt;
        let before = self.current;
        while t >= self.next_time - self.tol {
            self.advance();
        }
        self.switched = self.current != before;
        self.current as u32 + 1
    }

    /// Whether the last [`Self::mode`] call returned a different mode than
    /// the call before it (false on the first call): the step just after a
    /// switch.
    pub fn switched(&self) -> bool {
        self.switched
    }

    /// Time [s] of the next pending switch event (∞ if none); it takes
    /// effect at the first grid point t_k ≥ this time.
    pub fn next_switch_time(&self) -> f64 {
        self.next_time
    }

    /// Current mode (1-based), as returned by the last [`Self::mode`] call
    /// (σ(0) before the first call).
    pub fn current(&self) -> u32 {
        self.current as u32 + 1
    }

    /// Number of modes m.
    pub fn modes(&self) -> usize {
        self.m
    }

    /// Apply the pending switch event and schedule the next one.
    fn advance(&mut self) {
        let m = self.m;
        match &mut self.kind {
            Kind::Periodic { period, count } => {
                *count += 1;
                self.current = (self.current + 1) % m;
                // Multiply, never accumulate: the j-th switch is at j·P.
                self.next_time = (*count + 1) as f64 * *period;
            }
            Kind::Random {
                mean_dwell,
                min_dwell,
            } => {
                self.current = other_uniform(&mut self.rng, self.current, m);
                let dwell = exponential(&mut self.rng, *mean_dwell).max(*min_dwell);
                self.next_time += dwell;
            }
            Kind::Markov { mean_hold, jump } => {
                self.current = match jump.get(self.current) {
                    Some(row) if row.len() == m => jump_from_row(&mut self.rng, row, self.current),
                    _ => other_uniform(&mut self.rng, self.current, m),
                };
                let hold = exponential(&mut self.rng, *mean_hold);
                self.next_time += hold;
            }
            Kind::Schedule { entries, next } => {
                if let Some(&(_, mode)) = entries.get(*next) {
                    self.current = mode;
                }
                *next += 1;
                self.next_time = entries.get(*next).map_or(f64::INFINITY, |e| e.0);
            }
        }
    }
}

/// A mode uniform over the m − 1 modes other than `cur` (0-based).
fn other_uniform(rng: &mut Lcg128Xsl64, cur: usize, m: usize) -> usize {
    if m < 2 {
        return cur;
    }
    let r = uniform_index(rng, m - 1);
    if r >= cur {
        r + 1
    } else {
        r
    }
}

/// The next mode drawn from a row of the jump matrix by one uniform
/// U ∈ [0, 1): the first j whose cumulative probability exceeds U (the last
/// positive entry if rounding leaves U above the total).
fn jump_from_row(rng: &mut Lcg128Xsl64, row: &[f64], cur: usize) -> usize {
    let u = uniform_01(rng);
    let mut acc = 0.0;
    let mut last_pos = None;
    for (j, &p) in row.iter().enumerate() {
        if p > 0.0 {
            last_pos = Some(j);
            acc += p;
            if u < acc {
                return j;
            }
        }
    }
    // A row without any positive entry (invalid spec): stay.
    last_pos.unwrap_or(cur)
}
