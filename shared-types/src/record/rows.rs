//! Whole rows from record events, in memory: a row is handed out once its
//! step is committed and both its samples have arrived (in a committed
//! step) or are known never to arrive; at the end the rest is handed out
//! with the missing parts empty. With zero latency every row is complete
//! at its own step, so the window of pending rows is one row long; with a
//! latency model it spans the longest latency.

use super::trace::{ActuatorRecord, ControlRecord, StepRecord};
use super::{Missing, Sink};
use crate::scenario::MAX_ORDER;
use std::collections::VecDeque;

#[derive(Debug, Clone, Copy)]
enum Part<T> {
    Pending,
    Arrived(T, u64),
    Never,
}

#[derive(Debug, Clone, Copy)]
struct Pending {
    k: u64,
    step: Option<(u32, [f64; MAX_ORDER], f64)>,
    ctrl: Part<ControlRecord>,
    act: Part<ActuatorRecord>,
}

/// Assembles rows from [`Sink`] events (see the module doc).
#[derive(Debug, Clone)]
pub struct RowAssembler {
    n: usize,
    dt: f64,
    dt_ns: u64,
    /// Rows first..first+len, in order.
    pending: VecDeque<Pending>,
    first: u64,
    committed: u64,
    ready: VecDeque<StepRecord>,
}

impl RowAssembler {
    /// For order n and step dt (its whole ns `dt_ns` is the arrival grid).
    pub fn new(n: usize, dt: f64, dt_ns: u64) -> Self {
        RowAssembler {
            n,
            dt,
            dt_ns,
            pending: VecDeque::with_capacity(64),
            first: 0,
            committed: 0,
            ready: VecDeque::with_capacity(64),
        }
    }

    fn slot(&mut self, j: u64) -> Option<&mut Pending> {
        if j < self.first {
            return None;
        }
        let i = (j - self.first) as usize;
        while self.pending.len() <= i {
            let k = self.first + self.pending.len() as u64;
            self.pending.push_back(Pending {
                k,
                step: None,
                ctrl: Part::Pending,
                act: Part::Pending,
            });
        }
        self.pending.get_mut(i)
    }

    fn row(&self, p: &Pending, end_ns: u64) -> Option<StepRecord> {
        let (sigma, x, dw) = p.step?;
        let ctrl = match p.ctrl {
            Part::Arrived(c, a) if a < end_ns => Some(c),
            _ => None,
        };
        let act = match p.act {
            Part::Arrived(u, a) if a < end_ns => Some(u),
            _ => None,
        };
        Some(StepRecord {
            k: p.k,
            t: p.k as f64 * self.dt,
            sigma,
            x,
            dw,
            ctrl,
            act,
        })
    }

    fn release(&mut self) {
        let end_ns = self.committed.saturating_mul(self.dt_ns);
        while let Some(p) = self.pending.front() {
            let decided = |arrived: Option<u64>, pending: bool| {
                !pending && arrived.is_none_or(|a| a < end_ns)
            };
            let c_ok = match p.ctrl {
                Part::Pending => false,
                Part::Arrived(_, a) => decided(Some(a), false),
                Part::Never => true,
            };
            let a_ok = match p.act {
                Part::Pending => false,
                Part::Arrived(_, a) => decided(Some(a), false),
                Part::Never => true,
            };
            if p.k >= self.committed || !c_ok || !a_ok {
                break;
            }
            let p = *p;
            if let Some(r) = self.row(&p, end_ns) {
                self.ready.push_back(r);
            }
            self.pending.pop_front();
            self.first += 1;
        }
    }

    /// The next finished row, if any.
    pub fn pop(&mut self) -> Option<StepRecord> {
        self.ready.pop_front()
    }

    /// The run is over: every committed row is finished with what arrived
    /// in committed steps; pending parts stay empty.
    pub fn finish(&mut self) {
        let end_ns = self.committed.saturating_mul(self.dt_ns);
        while let Some(p) = self.pending.pop_front() {
            if p.k >= self.committed {
                break;
            }
            if let Some(r) = self.row(&p, end_ns) {
                self.ready.push_back(r);
            }
        }
        self.pending.clear();
        self.first = self.committed;
    }
}

impl Sink for RowAssembler {
    fn control(&mut self, j: u64, arrival_ns: u64, c: &ControlRecord) {
        if let Some(p) = self.slot(j) {
            p.ctrl = Part::Arrived(*c, arrival_ns);
        }
    }

    fn actuator(&mut self, j: u64, arrival_ns: u64, a: &ActuatorRecord, _latency_ns: u64) {
        if let Some(p) = self.slot(j) {
            p.act = Part::Arrived(*a, arrival_ns);
        }
    }

    fn missing(&mut self, j: u64, what: Missing) {
        if let Some(p) = self.slot(j) {
            match what {
                Missing::Control => p.ctrl = Part::Never,
                Missing::Actuator | Missing::ActSkipped => p.act = Part::Never,
                Missing::CtrlSkipped => {
                    p.ctrl = Part::Never;
                    p.act = Part::Never;
                }
                Missing::Unknown => {}
            }
        }
        self.release();
    }

    fn step(&mut self, k: u64, sigma: u32, x: &[f64], dw: f64) {
        let n = self.n;
        if let Some(p) = self.slot(k) {
            let mut xs = [0.0; MAX_ORDER];
            xs[..n].copy_from_slice(&x[..n]);
            p.step = Some((sigma, xs, dw));
        }
        self.committed = k + 1;
        self.release();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ctrl(v: f64) -> ControlRecord {
        ControlRecord {
            yd: 0.0,
            z: [0.0; MAX_ORDER],
            theta: [0.0; MAX_ORDER],
            iota: 0.0,
            vbar: 0.0,
            v,
        }
    }

    fn act(u: f64) -> ActuatorRecord {
        ActuatorRecord { u, varsigma: 0.0 }
    }

    #[test]
    fn late_samples_hold_their_row_until_they_arrive() {
        let mut r = RowAssembler::new(1, 1e-3, 1_000_000);
        r.control(0, 0, &ctrl(1.0));
        r.step(0, 1, &[0.5], 0.01);
        assert!(r.pop().is_none(), "u_0 has not arrived");
        r.control(1, 1_000_000, &ctrl(2.0));
        r.actuator(0, 1_500_000, &act(3.0), 0);
        r.actuator(1, 1_600_000, &act(4.0), 0);
        r.step(1, 1, &[0.6], 0.02);
        let a = r.pop().expect("row 0");
        assert_eq!((a.k, a.act.map(|x| x.u)), (0, Some(3.0)));
        let b = r.pop().expect("row 1");
        assert_eq!((b.k, b.act.map(|x| x.u)), (1, Some(4.0)));
    }

    #[test]
    fn never_and_end_leave_fields_empty() {
        let mut r = RowAssembler::new(1, 1e-3, 1_000_000);
        r.control(0, 0, &ctrl(1.0));
        r.missing(0, Missing::Actuator);
        r.step(0, 1, &[0.5], 0.01);
        assert!(r.pop().expect("row 0").act.is_none());
        r.control(1, 1_000_000, &ctrl(1.0));
        r.step(1, 1, &[0.5], 0.01);
        // An arrival in the step after the last committed one does not count.
        r.actuator(1, 2_000_000, &act(9.0), 0);
        r.finish();
        let b = r.pop().expect("row 1");
        assert!(b.act.is_none() && b.ctrl.is_some());
        assert!(r.pop().is_none());
    }
}
