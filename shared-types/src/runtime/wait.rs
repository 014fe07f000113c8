//! Waiting for the next sample: the wait strategy of the flags (spin, then
//! yield, then block on the link's event, each phase optional), the timeout
//! that names a silent peer, the liveness check that names a dead one, and
//! the stop request.

use super::error::check_stop;
use super::error::NodeError;
use super::transport::{Rx, Wire};
use crate::services::Role;
use crate::wire::HasHeader;
use std::time::{Duration, Instant};

/// How a process waits for the sample of step k: spin on the receive queue
/// for `spins` polls, then `sched_yield` between polls for `yields` polls,
/// then (if `block`) sleep on an event (iceoryx2 Listener / `poll(2)` on the
/// socket) in slices. The last phase given lasts until the sample or the
/// timeout.
///
/// Flag syntax (`--wait`): comma-separated phases in this order,
/// `spin[:N]`, `yield[:N]`, `block`, e.g. `yield` (the default),
/// `spin:20,yield`, `spin` (pure busy polling), `block`,
/// `spin:100,yield:1000,block`.
///
/// Which strategy is the default for each role and mode, and why, is
/// measured in BENCHMARKS.md; the defaults live in [`super::args::defaults`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WaitStrategy {
    /// Busy polls before yielding.
    pub spins: u64,
    /// Yielding polls before blocking (unbounded if `block` is false).
    pub yields: u64,
    /// Whether the last phase blocks on an event.
    pub block: bool,
    /// Whether a yield phase exists at all (if not, and no block, spin forever).
    pub yield_phase: bool,
}

impl WaitStrategy {
    /// `yield`: sched_yield between polls until the sample or the timeout.
    pub(crate) const YIELD: WaitStrategy = WaitStrategy {
        spins: 0,
        yields: u64::MAX,
        block: false,
        yield_phase: true,
    };

    /// `block`: sleep on the link's event until the sample or the timeout.
    pub(crate) const BLOCK: WaitStrategy = WaitStrategy {
        spins: 0,
        yields: 0,
        block: true,
        yield_phase: false,
    };

    /// `spin:N,block`: poll N times, then sleep on the event.
    pub(crate) const fn spin_then_block(spins: u64) -> WaitStrategy {
        WaitStrategy {
            spins,
            yields: 0,
            block: true,
            yield_phase: false,
        }
    }

    /// Whether a wait with this strategy can keep the CPU for longer than
    /// a bounded spin (a yield or spin phase without a block phase after
    /// it): under SCHED_FIFO that starves every other process on the CPU.
    pub(crate) fn polls_unbounded(&self) -> bool {
        !self.block
    }
}

impl std::fmt::Display for WaitStrategy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut parts: Vec<String> = Vec::new();
        let unbounded_spin = !self.yield_phase && !self.block;
        if self.spins > 0 || unbounded_spin {
            parts.push(if unbounded_spin {
                "spin".into()
            } else {
                format!("spin:{}", self.spins)
            });
        }
        if self.yield_phase {
            parts.push(if self.block {
                format!("yield:{}", self.yields)
            } else {
                "yield".into()
            });
        }
        if self.block {
            parts.push("block".into());
        }
        f.write_str(&parts.join(","))
    }
}

impl std::str::FromStr for WaitStrategy {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let mut w = WaitStrategy {
            spins: 0,
            yields: 0,
            block: false,
            yield_phase: false,
        };
        let mut stage = 0; // 1 spin, 2 yield, 3 block
        let mut spin_count: Option<u64> = None;
        let mut yield_count: Option<u64> = None;
        let mut have_spin = false;
        for part in s.split(',').map(str::trim) {
            let (name, count) = match part.split_once(':') {
                Some((n, c)) => (
                    n,
                    Some(
                        c.parse::<u64>()
                            .map_err(|_| format!("`{c}` in `{part}` is not a count"))?,
                    ),
                ),
                None => (part, None),
            };
            let st = match name {
                "spin" => 1,
                "yield" => 2,
                "block" => 3,
                _ => {
                    return Err(format!(
                    "unknown phase `{name}` (expected spin[:N], yield[:N], block, in this order)"
                ))
                }
            };
            if st <= stage {
                return Err(format!(
                    "phases must appear once each, in the order spin, yield, block (got `{s}`)"
                ));
            }
            stage = st;
            match st {
                1 => {
                    have_spin = true;
                    spin_count = count;
                }
                2 => {
                    w.yield_phase = true;
                    yield_count = count;
                }
                _ => {
                    if count.is_some() {
                        return Err("`block` takes no count".into());
                    }
                    w.block = true;
                }
            }
        }
        if stage == 0 {
            return Err("empty wait strategy".into());
        }
        let spin_is_last = have_spin && !w.yield_phase && !w.block;
        if spin_is_last && spin_count.is_some() {
            return Err(format!(
                "`{s}`: the last phase is unbounded, so `spin` takes no count there (use `spin` for pure busy polling)"
            ));
        }
        w.spins = if have_spin {
            spin_count.unwrap_or(if spin_is_last { 0 } else { 200 })
        } else {
            0
        };
        w.yields = if w.yield_phase {
            if w.block {
                yield_count.unwrap_or(1000)
            } else {
                u64::MAX
            }
        } else {
            0
        };
        Ok(w)
    }
}

/// Longest single block of the block phase (the stop flag, the peer and
/// the timeout are checked between blocks).
const BLOCK_SLICE: Duration = Duration::from_millis(20);
/// How often the slow path checks that the peer process still exists.
const LIVENESS_EVERY: Duration = Duration::from_millis(50);

/// Waits for samples with the strategy and timeout of the flags.
#[derive(Debug, Clone, Copy)]
pub struct Waiter {
    /// Strategy.
    pub strategy: WaitStrategy,
    /// Timeout per sample.
    pub timeout: Duration,
}

/// Who we wait for (for the error message and the liveness check).
#[derive(Debug, Clone, Copy)]
pub struct Expect {
    /// The peer that publishes it.
    pub peer: Role,
    /// Its pid (for the message).
    pub pid: u32,
    /// The message type, e.g. "ControlSample".
    pub what: &'static str,
    /// The step awaited.
    pub k: u64,
}

impl Expect {
    /// Sample type `T` of step k, from its sender (pid `pid`).
    pub fn sample<T: HasHeader>(pid: u32, k: u64) -> Self {
        Expect {
            peer: T::SENDER,
            pid,
            what: T::NAME,
            k,
        }
    }
}

impl Waiter {
    /// A waiter with this strategy and timeout.
    pub fn new(strategy: WaitStrategy, timeout: Duration) -> Self {
        Waiter { strategy, timeout }
    }

    /// Wait for the next sample on `rx`. Fails with [`NodeError::Timeout`]
    /// after the timeout, [`NodeError::PeerDied`] when the peer process is
    /// gone, [`NodeError::Interrupted`] on SIGINT/SIGTERM.
    #[inline]
    pub fn recv<T: Wire, R: Rx<T>>(&self, rx: &mut R, e: Expect) -> Result<T, NodeError> {
        self.recv_within(rx, e, self.timeout)
    }

    /// As [`Self::recv`] with another timeout.
    #[inline]
    pub fn recv_within<T: Wire, R: Rx<T>>(
        &self,
        rx: &mut R,
        e: Expect,
        timeout: Duration,
    ) -> Result<T, NodeError> {
        for _ in 0..self.strategy.spins {
            if let Some(v) = rx.try_recv()? {
                return Ok(v);
            }
            std::hint::spin_loop();
        }
        self.slow_path(rx, e, timeout)
    }

    #[inline(never)]
    fn slow_path<T: Wire, R: Rx<T>>(
        &self,
        rx: &mut R,
        e: Expect,
        timeout: Duration,
    ) -> Result<T, NodeError> {
        let w = self.strategy;
        let start = Instant::now();
        let mut last_liveness = start;
        let mut polls: u64 = 0;
        loop {
            if let Some(v) = rx.try_recv()? {
                return Ok(v);
            }
            polls += 1;
            let blocking = w.block && polls > w.yields;
            if blocking {
                let left = timeout.saturating_sub(start.elapsed());
                rx.block(left.min(BLOCK_SLICE))?;
            } else if w.yield_phase {
                std::thread::yield_now();
            } else {
                std::hint::spin_loop();
            }
            if blocking || polls & 63 == 0 {
                check_stop()?;
                let now = Instant::now();
                if now.duration_since(last_liveness) >= LIVENESS_EVERY {
                    last_liveness = now;
                    if !rx.publisher_alive() {
                        // One last look: it may have sent before dying.
                        if let Some(v) = rx.try_recv()? {
                            return Ok(v);
                        }
                        return Err(NodeError::PeerDied {
                            peer: e.peer,
                            pid: e.pid,
                            what: e.what,
                            k: e.k,
                        });
                    }
                }
                if now.duration_since(start) >= timeout {
                    return Err(NodeError::Timeout {
                        peer: e.peer,
                        what: e.what,
                        k: e.k,
                        timeout,
                    });
                }
            }
        }
    }
}

/// Poll `cond` every millisecond until it holds, the timeout passes or a
/// signal arrives (start-up only).
pub fn poll_until<F: FnMut() -> Result<bool, NodeError>>(
    timeout: Duration,
    mut cond: F,
    on_timeout: impl FnOnce() -> NodeError,
) -> Result<(), NodeError> {
    let start = Instant::now();
    loop {
        if cond()? {
            return Ok(());
        }
        check_stop()?;
        if start.elapsed() >= timeout {
            return Err(on_timeout());
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}
