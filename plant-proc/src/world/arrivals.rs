//! Deliveries into the step being played: each sample that reaches the
//! plant (at its measured time, or when the latency model says) goes into
//! the window of the step begun if it arrives before t_{k+1}, else into the
//! queue of later windows; what will never arrive goes to the record at
//! once. [`super::finish`] consumes the window.

use super::World;
use shared_types::record::{ActuatorRecord, ControlRecord, Missing, Sink};
use std::cmp::Ordering;

/// Sample j of the ring on its way to the plant: it arrives at `at` [ns];
/// `seq` orders equal arrival times first come, first served.
#[derive(Debug, Clone, Copy)]
pub(super) struct Queued<T> {
    pub(super) at: u64,
    pub(super) seq: u64,
    pub(super) j: u64,
    pub(super) what: T,
}

/// An ActuatorSample on its way.
pub(super) type Arrival = Queued<Actuated>;

/// A ControlSample that arrives after the window of the step begun.
pub(super) type LateControl = Queued<ControlRecord>;

/// What an ActuatorSample brings: its record, the v_j it stepped on,
/// whether it refused v_j, and the measured loop latency [ns] (0 when the
/// latency model set the arrival).
#[derive(Debug, Clone, Copy)]
pub(super) struct Actuated {
    pub(super) rec: ActuatorRecord,
    pub(super) v: f64,
    pub(super) error: bool,
    pub(super) latency_ns: u64,
}

/// Earliest first, FIFO among equal arrival times (a min-heap on (at, seq)).
impl<T> PartialEq for Queued<T> {
    fn eq(&self, o: &Self) -> bool {
        (self.at, self.seq) == (o.at, o.seq)
    }
}
impl<T> Eq for Queued<T> {}
impl<T> PartialOrd for Queued<T> {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl<T> Ord for Queued<T> {
    fn cmp(&self, o: &Self) -> Ordering {
        (o.at, o.seq).cmp(&(self.at, self.seq))
    }
}

impl World {
    /// The earliest time an arrival can have: the start of the step
    /// being played (nothing arrives before it).
    fn floor(&self, at: u64) -> u64 {
        at.max(self.k * self.dt_ns)
    }

    /// ControlSample j reached the plant at `measured` [ns] (real time), or
    /// when the latency model says.
    #[inline]
    pub(crate) fn control<S: Sink>(
        &mut self,
        j: u64,
        rec: &ControlRecord,
        measured: Option<u64>,
        sink: &mut S,
    ) {
        let at = match measured {
            Some(a) => Some(a),
            None => self.latency.control_arrival(j, j * self.dt_ns),
        };
        match at.map(|a| self.floor(a)) {
            Some(a) if a < (self.k + 1) * self.dt_ns => sink.control(j, a, rec),
            Some(a) => {
                self.seq += 1;
                self.late_controls.push(LateControl {
                    at: a,
                    seq: self.seq,
                    j,
                    what: *rec,
                });
            }
            None => sink.missing(j, Missing::Control),
        }
    }

    /// ActuatorSample j (u_j, ς_j, the v_j it stepped on, whether it
    /// refused v_j) reached the plant at `measured` = (arrival [ns], loop
    /// latency [ns]) in real time, or when the latency model says.
    #[inline]
    pub fn actuator<S: Sink>(
        &mut self,
        j: u64,
        rec: &ActuatorRecord,
        v: f64,
        error: bool,
        measured: Option<(u64, u64)>,
        sink: &mut S,
    ) {
        let (at, latency_ns) = match measured {
            Some((a, l)) => (Some(a), l),
            None => (self.latency.actuator_arrival(j, j * self.dt_ns), 0),
        };
        match at.map(|a| self.floor(a)) {
            Some(at) => {
                self.seq += 1;
                let a = Arrival {
                    at,
                    seq: self.seq,
                    j,
                    what: Actuated {
                        rec: *rec,
                        v,
                        error,
                        latency_ns,
                    },
                };
                if at < (self.k + 1) * self.dt_ns {
                    self.window.push(a);
                } else {
                    self.pending.push(a);
                }
            }
            None => sink.missing(j, Missing::Actuator),
        }
    }

    /// What the plant learned about sample j's fate (a skip, a loss).
    pub(crate) fn missing<S: Sink>(&mut self, j: u64, what: Missing, sink: &mut S) {
        sink.missing(j, what);
        if matches!(what, Missing::CtrlSkipped) {
            sink.missing(j, Missing::Control);
        }
    }
}
