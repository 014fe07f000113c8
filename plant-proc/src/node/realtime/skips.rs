//! Which samples the peers never stepped on, learned in real time from the
//! chains the samples carry: every ControlSample and ActuatorSample names
//! the step the controller (and the actuator) stepped on before it, so a
//! link p → j says "stepped on p and j, on nothing in between". A skip is
//! written into the record as soon as it is known (a crash keeps it). A
//! sample inside the known chains that no link covers is marked of unknown
//! fate (its replay is not exact) once it is settled: at the end, or when
//! it leaves the window of recent samples; samples after the last link are
//! the run's tail, whose samples never arrived, so they need no flag.
//!
//! Memory is constant in the run's length: each chain keeps the states of
//! the last [`Skips::window`] samples only. A sample leaves the window
//! long after any link can still name it (a peer silent for that long has
//! been named at the grace period and the run stopped).

use shared_types::record::{Missing, Sink};
use shared_types::wire::NONE;

const UNKNOWN: u8 = 0;
const STEPPED: u8 = 1;
const SKIPPED: u8 = 2;

/// Fewest samples the window holds.
const MIN_WINDOW: u64 = 4096;
/// Most samples the window holds (4 MiB per chain).
const MAX_WINDOW: u64 = 1 << 22;

/// One peer's chain over the samples of the window.
#[derive(Debug)]
struct Chain {
    /// State of sample j at `j & mask`, for j in `base..base + len`.
    state: Vec<u8>,
    last: Option<u64>,
}

impl Chain {
    fn new(len: usize) -> Self {
        Chain {
            state: vec![UNKNOWN; len],
            last: None,
        }
    }
}

/// Both peers' chains over a window of recent samples.
#[derive(Debug)]
pub(crate) struct Skips {
    ctrl: Chain,
    act: Chain,
    /// The oldest sample still in the window.
    base: u64,
    mask: u64,
}

impl Skips {
    /// The window for a grace period of `grace_ns` at one step every
    /// `period_ns`: twice the steps of the grace period, a power of two
    /// in [4096, 4 Mi].
    pub(crate) fn window(grace_ns: u64, period_ns: u64) -> u64 {
        (grace_ns / period_ns.max(1))
            .saturating_mul(2)
            .clamp(MIN_WINDOW, MAX_WINDOW)
            .next_power_of_two()
    }

    /// For a window of `window` samples (a power of two; allocated here,
    /// before the loop).
    pub(crate) fn new(window: u64) -> Self {
        let len = window.next_power_of_two().max(1);
        Skips {
            ctrl: Chain::new(len as usize),
            act: Chain::new(len as usize),
            base: 0,
            mask: len - 1,
        }
    }

    #[inline]
    fn len(&self) -> u64 {
        self.mask + 1
    }

    #[inline]
    fn at(&self, j: u64) -> usize {
        (j & self.mask) as usize
    }

    /// Make room for sample `j`: the samples leaving the window are settled.
    #[inline]
    fn reach<S: Sink>(&mut self, j: u64, sink: &mut S) {
        let len = self.len();
        if j < self.base + len {
            return;
        }
        let upto = j + 1 - len;
        while self.base < upto {
            let b = self.base;
            self.settle(b, sink);
            let i = self.at(b);
            self.ctrl.state[i] = UNKNOWN;
            self.act.state[i] = UNKNOWN;
            self.base += 1;
        }
    }

    /// The fate of sample j not settled while the run went, if any.
    #[inline]
    fn settle<S: Sink>(&self, j: u64, sink: &mut S) {
        let i = self.at(j);
        let (c, a) = (self.ctrl.state[i], self.act.state[i]);
        let in_ctrl = self.ctrl.last.is_some_and(|l| j < l);
        let in_act = self.act.last.is_some_and(|l| j < l);
        if c == SKIPPED {
            // written when it was learned
        } else if c == UNKNOWN && in_ctrl && a != STEPPED {
            sink.missing(j, Missing::Unknown);
        } else if a == SKIPPED && c == UNKNOWN {
            // The controller must have stepped on it if the actuator's
            // chain passed it while the controller's did not say.
            sink.missing(j, Missing::Unknown);
        } else if a == UNKNOWN && in_act {
            sink.missing(j, Missing::Unknown);
        }
    }

    /// Link `prev` → `j` in one chain (`ctrl`: the controller's, else the
    /// actuator's); `newly` gets each sample in between not yet known
    /// skipped, with the controller's state of it.
    #[inline]
    fn link(&mut self, ctrl: bool, prev: u64, j: u64, mut newly: impl FnMut(u64, u8)) {
        let base = self.base;
        let from = if prev == NONE {
            base
        } else if prev < j {
            if prev >= base {
                let i = self.at(prev);
                self.chain(ctrl).state[i] = STEPPED;
            }
            (prev + 1).max(base)
        } else {
            return;
        };
        for m in from..j {
            let i = self.at(m);
            if self.chain(ctrl).state[i] == UNKNOWN {
                self.chain(ctrl).state[i] = SKIPPED;
                newly(m, self.ctrl.state[i]);
            }
        }
        let i = self.at(j);
        let c = self.chain(ctrl);
        c.state[i] = STEPPED;
        c.last = Some(c.last.map_or(j, |l| l.max(j)));
    }

    #[inline]
    fn chain(&mut self, ctrl: bool) -> &mut Chain {
        if ctrl {
            &mut self.ctrl
        } else {
            &mut self.act
        }
    }

    /// ControlSample j came, naming the controller's previous step.
    #[inline]
    pub(crate) fn control<S: Sink>(&mut self, j: u64, ctrl_prev: u64, sink: &mut S) {
        if j < self.base {
            return;
        }
        self.reach(j, sink);
        self.link(true, ctrl_prev, j, |m, _| {
            sink.missing(m, Missing::CtrlSkipped)
        });
    }

    /// ActuatorSample j came, naming both previous steps.
    #[inline]
    pub(crate) fn actuator<S: Sink>(
        &mut self,
        j: u64,
        ctrl_prev: u64,
        act_prev: u64,
        sink: &mut S,
    ) {
        if j < self.base {
            return;
        }
        self.control(j, ctrl_prev, sink);
        self.link(false, act_prev, j, |m, ctrl_state| {
            // Skipped by the actuator itself only if the controller stepped
            // on it; undecided ones are settled later.
            if ctrl_state == STEPPED {
                sink.missing(m, Missing::ActSkipped);
            }
        });
    }

    /// At the end: the samples up to `committed` whose fate was not
    /// settled while the run went.
    pub(crate) fn flush<S: Sink>(&self, committed: u64, sink: &mut S) {
        let end = committed.min(self.base + self.len());
        for j in self.base..end {
            self.settle(j, sink);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::record::{ActuatorRecord, ControlRecord};

    /// The skips a sink was told of.
    #[derive(Default)]
    struct Told(Vec<(u64, Missing)>);
    impl Sink for Told {
        fn control(&mut self, _: u64, _: u64, _: &ControlRecord) {}
        fn actuator(&mut self, _: u64, _: u64, _: &ActuatorRecord, _: u64) {}
        fn missing(&mut self, j: u64, what: Missing) {
            self.0.push((j, what));
        }
        fn step(&mut self, _: u64, _: u32, _: &[f64], _: f64) {}
    }

    #[test]
    fn links_mark_what_lies_between() {
        let mut s = Skips::new(16);
        let mut t = Told::default();
        s.control(0, NONE, &mut t);
        s.control(1, 0, &mut t);
        s.control(4, 1, &mut t);
        assert_eq!(
            t.0,
            vec![(2, Missing::CtrlSkipped), (3, Missing::CtrlSkipped)]
        );
        let st: Vec<u8> = (0..5).map(|j| s.ctrl.state[s.at(j)]).collect();
        assert_eq!(st, vec![STEPPED, STEPPED, SKIPPED, SKIPPED, STEPPED]);
        assert_eq!(s.ctrl.last, Some(4));
    }

    #[test]
    fn a_window_settles_what_leaves_it_and_stays_its_size() {
        // The first sample heard is 5, naming 4 as the step before: the
        // fate of 0..=3 is unknown once the chains pass them, whether that
        // is settled on leaving a small window or at the end of a large one.
        let run = |window: u64| {
            let mut s = Skips::new(window);
            let mut t = Told::default();
            for j in 5..40u64 {
                s.actuator(j, j - 1, j - 1, &mut t);
            }
            s.flush(40, &mut t);
            (t.0, s.ctrl.state.len())
        };
        let (small, len_small) = run(8);
        let (large, len_large) = run(64);
        assert_eq!(small, large);
        assert_eq!((len_small, len_large), (8, 64));
        let unknown: Vec<(u64, Missing)> = (0..4).map(|j| (j, Missing::Unknown)).collect();
        assert_eq!(small, unknown);
    }

    #[test]
    fn the_window_follows_the_grace_period() {
        assert_eq!(Skips::window(500_000_000, 1_000_000), 4096);
        assert_eq!(Skips::window(2_000_000_000, 100_000), 65_536);
        assert_eq!(Skips::window(86_400_000_000_000, 1_000), MAX_WINDOW);
    }
}
