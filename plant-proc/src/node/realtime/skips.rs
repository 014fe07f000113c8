//! Which samples the peers never stepped on, learned in real time from the
//! chains the samples carry: every ControlSample and ActuatorSample names
//! the step the controller (and the actuator) stepped on before it, so a
//! link p → j says "stepped on p and j, on nothing in between". A skip is
//! written into the record as soon as it is known (a crash keeps it); at
//! the end, a sample inside the known chains that no link covers is marked
//! of unknown fate (its replay is not exact); samples after the last link
//! are the run's tail, whose samples never arrived, so they need no flag.

use shared_types::record::{Missing, Sink};
use shared_types::wire::NONE;

const UNKNOWN: u8 = 0;
const STEPPED: u8 = 1;
const SKIPPED: u8 = 2;

/// One peer's chain over the run's samples.
#[derive(Debug)]
struct Chain {
    state: Vec<u8>,
    last: Option<u64>,
}

impl Chain {
    fn new(steps: usize) -> Self {
        Chain {
            state: vec![UNKNOWN; steps],
            last: None,
        }
    }

    /// The peer stepped on `prev` (NONE: nothing before) and then on `j`;
    /// `newly` gets each sample in between that was not known skipped yet.
    #[inline]
    fn link(&mut self, prev: u64, j: u64, mut newly: impl FnMut(u64)) {
        let len = self.state.len() as u64;
        if j >= len {
            return;
        }
        let from = if prev == NONE {
            0
        } else if prev < j {
            self.state[prev as usize] = STEPPED;
            prev + 1
        } else {
            return;
        };
        for m in from..j {
            if self.state[m as usize] == UNKNOWN {
                self.state[m as usize] = SKIPPED;
                newly(m);
            }
        }
        self.state[j as usize] = STEPPED;
        self.last = Some(self.last.map_or(j, |l| l.max(j)));
    }
}

/// Both peers' chains.
#[derive(Debug)]
pub struct Skips {
    ctrl: Chain,
    act: Chain,
}

impl Skips {
    /// For a run of `steps` samples (allocated before the loop).
    pub fn new(steps: u64) -> Self {
        let n = usize::try_from(steps).unwrap_or(0);
        Skips {
            ctrl: Chain::new(n),
            act: Chain::new(n),
        }
    }

    /// ControlSample j came, naming the controller's previous step.
    #[inline]
    pub fn control<S: Sink>(&mut self, j: u64, ctrl_prev: u64, sink: &mut S) {
        self.ctrl
            .link(ctrl_prev, j, |m| sink.missing(m, Missing::CtrlSkipped));
    }

    /// ActuatorSample j came, naming both previous steps.
    #[inline]
    pub fn actuator<S: Sink>(&mut self, j: u64, ctrl_prev: u64, act_prev: u64, sink: &mut S) {
        self.control(j, ctrl_prev, sink);
        let ctrl = &self.ctrl.state;
        self.act.link(act_prev, j, |m| {
            // Skipped by the actuator itself only if the controller stepped
            // on it; undecided ones are settled at the end.
            if ctrl.get(m as usize) == Some(&STEPPED) {
                sink.missing(m, Missing::ActSkipped);
            }
        });
    }

    /// At the end: the samples 0..committed whose fate was not settled
    /// while the run went.
    pub fn flush<S: Sink>(&self, committed: u64, sink: &mut S) {
        let last_c = self.ctrl.last;
        let last_a = self.act.last;
        for j in 0..committed.min(self.ctrl.state.len() as u64) {
            let c = self.ctrl.state[j as usize];
            let a = self.act.state[j as usize];
            let in_ctrl = last_c.is_some_and(|l| j < l);
            let in_act = last_a.is_some_and(|l| j < l);
            if c == SKIPPED {
                continue; // written when it was learned
            }
            if c == UNKNOWN && in_ctrl && a != STEPPED {
                sink.missing(j, Missing::Unknown);
            } else if a == SKIPPED && c == UNKNOWN {
                // The controller must have stepped on it if the actuator's
                // chain passed it while the controller's did not say.
                sink.missing(j, Missing::Unknown);
            } else if a == UNKNOWN && in_act {
                sink.missing(j, Missing::Unknown);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn links_mark_what_lies_between() {
        let mut c = Chain::new(10);
        let mut new = Vec::new();
        c.link(NONE, 0, |m| new.push(m));
        c.link(0, 1, |m| new.push(m));
        c.link(1, 4, |m| new.push(m));
        assert_eq!(new, vec![2, 3]);
        assert_eq!(
            &c.state[..5],
            &[STEPPED, STEPPED, SKIPPED, SKIPPED, STEPPED]
        );
        assert_eq!(c.last, Some(4));
        c.link(6, 7, |m| new.push(m)); // 5 unknown, 6 stepped
        assert_eq!(&c.state[5..8], &[UNKNOWN, STEPPED, STEPPED]);
    }
}
