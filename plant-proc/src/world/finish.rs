//! Step 3 of the world, by phase ([`World::finish`]): drain what is due in
//! step k's window (late ControlSamples to the record, queued
//! ActuatorSamples into the window), order the window by arrival, check
//! and record each arrival while building the input pieces, draw ΔW_k and
//! record the step, integrate x_{k+1}.

use super::arrivals::{Actuated, Arrival};
use super::{World, MAX_PIECES};
use shared_types::latency::Actuation;
use shared_types::record::divergence::{check, Divergence, Signal};
use shared_types::record::Sink;
use shared_types::wire::NONE;

/// The input over step k's window: boundaries (time [ns], the input from
/// then on), starting with the input in force at t_k.
struct Pieces {
    bounds: [(u64, f64); MAX_PIECES],
    len: usize,
    /// The input in force at t_k, before any arrival of the window.
    at_start: f64,
}

impl Pieces {
    #[inline]
    fn new(start_ns: u64, u: f64) -> Self {
        let mut bounds = [(0u64, 0.0f64); MAX_PIECES];
        bounds[0] = (start_ns, u);
        Pieces {
            bounds,
            len: 1,
            at_start: u,
        }
    }

    /// The input changes to `u` at `at` (a burst past [`MAX_PIECES`]
    /// folds into the last piece).
    #[inline]
    fn change(&mut self, at: u64, u: f64) {
        let last = self.len - 1;
        if self.bounds[last].0 == at {
            self.bounds[last].1 = u;
        } else if self.len < MAX_PIECES {
            self.bounds[self.len] = (at, u);
            self.len += 1;
        } else {
            self.bounds[last].1 = u;
        }
    }
}

impl World {
    /// Step 3: the window's arrivals, ΔW_k, the record of step k and x_{k+1}.
    #[inline]
    pub fn finish<S: Sink>(&mut self, sink: &mut S) -> Result<(), Divergence> {
        let Some(sigma) = self.sigma.take() else {
            return Ok(());
        };
        let start = self.k * self.dt_ns;
        let end = start + self.dt_ns;
        self.drain_due(end, sink);
        self.order_window();
        let mut pieces = Pieces::new(start, self.in_force.1);
        let applied = self.apply_window(&mut pieces, sink);
        self.window.clear();
        let own = applied?;
        if own.is_none() {
            self.misses += 1;
        }
        let dw = self.noise.next_dw();
        let n = self.n;
        sink.step(self.k, sigma, &self.x[..n], dw);
        self.integrate(sigma, dw, own, &pieces, end);
        self.k += 1;
        Ok(())
    }

    /// Late ControlSamples due before `end` go to the record; queued
    /// ActuatorSamples due before `end` join the window.
    #[inline]
    fn drain_due<S: Sink>(&mut self, end: u64, sink: &mut S) {
        while self.late_controls.peek().is_some_and(|c| c.at < end) {
            if let Some(c) = self.late_controls.pop() {
                sink.control(c.j, c.at, &c.what);
            }
        }
        while self.pending.peek().is_some_and(|a| a.at < end) {
            if let Some(a) = self.pending.pop() {
                self.window.push(a);
            }
        }
    }

    /// Arrival order; (at, seq) is unique, so an unstable sort is exact.
    #[inline]
    fn order_window(&mut self) {
        if self.window.len() > 1 {
            self.window.sort_unstable_by_key(|a| (a.at, a.seq));
        }
    }

    /// Each arrival in order: check v, the actuator's refusal and u;
    /// record it; the newest sample becomes the input in force. Returns
    /// u_k if ActuatorSample k acted in this window.
    #[inline]
    fn apply_window<S: Sink>(
        &mut self,
        pieces: &mut Pieces,
        sink: &mut S,
    ) -> Result<Option<f64>, Divergence> {
        let (k, t) = (self.k, self.k as f64 * self.dt);
        let mut own = None;
        for i in 0..self.window.len() {
            let Arrival {
                at,
                j,
                what:
                    Actuated {
                        rec,
                        v,
                        error,
                        latency_ns,
                    },
                ..
            } = self.window[i];
            let refused = if error {
                Err(Divergence {
                    k,
                    t,
                    signal: Signal::V,
                    value: Some(v),
                })
            } else {
                Ok(())
            };
            check(k, t, Signal::V, v, self.limit)
                .and(refused)
                .and_then(|()| check(k, t, Signal::U, rec.u, self.limit))?;
            sink.actuator(j, at, &rec, latency_ns);
            if self.in_force.0 == NONE || j > self.in_force.0 {
                self.in_force = (j, rec.u);
                if j == k {
                    own = Some(rec.u);
                }
                pieces.change(at, rec.u);
            }
        }
        Ok(own)
    }

    /// x_{k+1} from x_k: u_k over the whole step (`ideal`, the input in
    /// force if u_k did not act), or the pieces of the window (`arrival`;
    /// one piece is exactly dt).
    #[inline]
    fn integrate(&mut self, sigma: u32, dw: f64, own: Option<f64>, p: &Pieces, end: u64) {
        let x = &mut self.x[..self.n];
        match self.actuation {
            Actuation::Ideal => {
                let u = own.unwrap_or(p.at_start);
                self.plant.step(x, u, sigma, dw);
            }
            Actuation::Arrival if p.len == 1 => {
                self.plant.step(x, p.bounds[0].1, sigma, dw);
            }
            Actuation::Arrival => {
                let mut pieces = [(0.0f64, 0.0f64); MAX_PIECES];
                for (i, piece) in pieces.iter_mut().enumerate().take(p.len) {
                    let to = if i + 1 < p.len {
                        p.bounds[i + 1].0
                    } else {
                        end
                    };
                    *piece = (p.bounds[i].1, (to - p.bounds[i].0) as f64 / 1e9);
                }
                self.plant.step_pieces(x, &pieces[..p.len], sigma, dw);
            }
        }
    }
}
