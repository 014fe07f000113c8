//! Time: the monotonic clock every process stamps with, an absolute sleep,
//! and the plant's absolute-deadline pacer.

/// Monotonic clock (CLOCK_MONOTONIC) in ns. System-wide, so stamps taken in
/// different processes on this machine are comparable.
#[inline]
pub fn mono_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into the timespec we own; CLOCK_MONOTONIC
    // is always available on Linux.
    unsafe {
        libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts);
    }
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Sleep until the absolute monotonic time `deadline_ns` (clock_nanosleep
/// with TIMER_ABSTIME, restarted on EINTR).
#[inline]
pub(crate) fn sleep_until(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: plain syscall on a timespec we own; a null remainder is
        // allowed with TIMER_ABSTIME.
        let r = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                std::ptr::null_mut(),
            )
        };
        if r != libc::EINTR {
            break;
        }
    }
}

/// Ticks every `period_ns` against absolute deadlines t0 + k·period: sleep
/// until `spin_ns` before the deadline, then spin (yielding) the last stretch.
#[derive(Debug, Clone)]
pub struct Pacer {
    t0: u64,
    period_ns: u64,
    spin_ns: u64,
    k: u64,
}

/// One tick of a [`Pacer`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tick {
    /// Tick index k.
    pub k: u64,
    /// Scheduled wake t0 + k·period [ns, monotonic].
    pub scheduled_ns: u64,
    /// Actual wake [ns, monotonic] (≥ scheduled).
    pub actual_ns: u64,
}

impl Tick {
    /// actual − scheduled [ns].
    pub fn lateness_ns(&self) -> u64 {
        self.actual_ns.saturating_sub(self.scheduled_ns)
    }
}

impl Pacer {
    /// Tick 0 is due at `t0_ns`.
    pub fn new(t0_ns: u64, period_ns: u64, spin_ns: u64) -> Self {
        Pacer {
            t0: t0_ns,
            period_ns: period_ns.max(1),
            spin_ns,
            k: 0,
        }
    }

    /// Scheduled time of tick k.
    #[inline]
    pub fn deadline(&self, k: u64) -> u64 {
        self.t0 + k * self.period_ns
    }

    /// Wait for the next tick and return it. A late tick returns at once
    /// (ticks are never skipped: the lateness shows in the histogram).
    #[inline]
    pub fn wait(&mut self) -> Tick {
        let k = self.k;
        self.k += 1;
        let due = self.deadline(k);
        let now = mono_ns();
        if now + self.spin_ns < due {
            sleep_until(due - self.spin_ns);
        }
        let mut now = mono_ns();
        let mut spins = 0u32;
        while now < due {
            spins += 1;
            if spins.is_multiple_of(64) {
                std::thread::yield_now();
            } else {
                std::hint::spin_loop();
            }
            now = mono_ns();
        }
        Tick {
            k,
            scheduled_ns: due,
            actual_ns: now,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pacer_ticks_are_never_early() {
        let mut p = Pacer::new(mono_ns() + 100_000, 200_000, 50_000);
        for _ in 0..5 {
            let t = p.wait();
            assert!(t.actual_ns >= t.scheduled_ns);
        }
        assert_eq!(p.k, 5);
    }
}
