//! The bytes of `record.bin`: a 4 KiB [`Header`], then one slot of
//! W = 3n + 12 words of 8 bytes per step.
//!
//! Data path: [`LogMeta`] → [`Header`] when the writer creates the log;
//! the writer stores slot words at the offsets of [`Slot`], the reader
//! loads them from the same offsets; [`Header`] → [`LogMeta`] when a log
//! is read back.
//!
//! Slot j starts at `4096 + j·8·W`: σ_j, x_j[n], ΔW_j; the ControlSample
//! part (presence = arrival + 1, y_d, z[n], θ̂[n], ι, v̄, v); the
//! ActuatorSample part (presence = arrival + 1, ς, u, loop latency [ns]);
//! the skip flags ([`flag`]). Everything is native-endian: a log is read
//! on the machine that wrote it.

use crate::record::summary::RunMode;
use std::sync::atomic::AtomicU64;

/// File name of the log in a run folder.
pub const LOG_FILE: &str = "record.bin";
pub(super) const MAGIC: [u8; 8] = *b"COSIMLOG";
pub(super) const VERSION: u32 = 1;
pub(super) const HEADER_BYTES: usize = 4096;
/// Largest log the recorder maps [bytes of virtual address space].
pub const MAX_LOG_BYTES: u64 = 1 << 42;

/// Bits of a slot's flag word.
pub(super) mod flag {
    pub(crate) const CTRL_SKIPPED: u64 = 1;
    pub(crate) const ACT_SKIPPED: u64 = 2;
    pub(crate) const UNKNOWN: u64 = 4;
}

/// The log's header, at the start of the file.
#[repr(C)]
pub(super) struct Header {
    pub magic: [u8; 8],
    pub version: u32,
    pub n: u32,
    pub slot_words: u32,
    pub mode: u32,
    pub steps: u64,
    pub dt_bits: u64,
    pub dt_ns: u64,
    pub seed: u64,
    pub fingerprint: u64,
    pub rate_scale_bits: u64,
    pub period_ns: u64,
    pub capacity: u64,
    /// Steps committed (rows 0..committed are whole).
    pub committed: AtomicU64,
    /// Slots backed by allocated, pre-faulted pages.
    pub allocated: AtomicU64,
    /// 1 once the run ended and the writer finished normally.
    pub finished: AtomicU64,
    /// Monotonic clock at tick 0 [ns] (real time; 0 otherwise).
    pub t0_mono_ns: AtomicU64,
    pub name_len: u32,
    pub _pad: u32,
    pub name: [u8; 64],
}

const _: () = assert!(std::mem::size_of::<Header>() <= HEADER_BYTES);

impl Header {
    /// Fill a zeroed header for a new log of `meta` (order `n`, `capacity`
    /// slots).
    pub(super) fn fill(&mut self, meta: &LogMeta, n: usize, capacity: u64) {
        self.magic = MAGIC;
        self.version = VERSION;
        self.n = n as u32;
        self.slot_words = slot_words(n) as u32;
        self.mode = meta.mode as u32;
        self.steps = meta.steps;
        self.dt_bits = meta.dt.to_bits();
        self.dt_ns = meta.dt_ns.max(1);
        self.seed = meta.seed;
        self.fingerprint = meta.fingerprint;
        self.rate_scale_bits = meta.rate_scale.to_bits();
        self.period_ns = meta.period_ns;
        self.capacity = capacity;
        let name = meta.scenario.as_bytes();
        let l = name.len().min(64);
        self.name[..l].copy_from_slice(&name[..l]);
        self.name_len = l as u32;
    }

    /// What the log was created for (the scenario name as kept: 64 bytes).
    pub(super) fn meta(&self) -> LogMeta {
        let len = (self.name_len as usize).min(64);
        LogMeta {
            n: self.n as usize,
            steps: self.steps,
            dt: f64::from_bits(self.dt_bits),
            dt_ns: self.dt_ns,
            seed: self.seed,
            fingerprint: self.fingerprint,
            scenario: String::from_utf8_lossy(&self.name[..len]).into_owned(),
            mode: match self.mode {
                0 => RunMode::InProcess,
                1 => RunMode::Lockstep,
                _ => RunMode::Realtime,
            },
            rate_scale: f64::from_bits(self.rate_scale_bits),
            period_ns: self.period_ns,
        }
    }
}

/// What a new log is for.
#[derive(Debug, Clone, PartialEq)]
pub struct LogMeta {
    /// Plant order n.
    pub n: usize,
    /// Planned steps K, or [`LogMeta::UNTIL_STOPPED`].
    pub steps: u64,
    /// dt [s].
    pub dt: f64,
    /// dt [ns] (the arrival grid).
    pub dt_ns: u64,
    /// Seed of the run.
    pub seed: u64,
    /// Scenario fingerprint.
    pub fingerprint: u64,
    /// Scenario name (first 64 bytes kept).
    pub scenario: String,
    /// How the run is driven.
    pub mode: RunMode,
    /// Simulated time per wall time (1 outside real time).
    pub rate_scale: f64,
    /// Wall period of a step [ns] (0 outside real time).
    pub period_ns: u64,
}

impl LogMeta {
    /// `steps` of a run without a planned length: it goes until it is
    /// stopped, and its record holds up to [`MAX_LOG_BYTES`].
    pub const UNTIL_STOPPED: u64 = u64::MAX;

    /// The run this record is of, as its header names it.
    pub fn id(&self) -> crate::record::summary::RunId {
        crate::record::summary::RunId {
            scenario: self.scenario.clone(),
            fingerprint: self.fingerprint,
            seed: self.seed,
        }
    }
}

/// Words W of one slot for plant order n.
pub(super) fn slot_words(n: usize) -> usize {
    3 * n + 12
}

/// Word offsets inside one slot of a log of order n.
#[derive(Debug, Clone, Copy)]
pub(super) struct Slot {
    n: usize,
}

impl Slot {
    pub(super) fn new(n: usize) -> Slot {
        Slot { n }
    }
    /// σ_j.
    pub(super) const SIGMA: usize = 0;
    /// x_j[i].
    #[inline]
    pub(super) fn x(self, i: usize) -> usize {
        1 + i
    }
    /// ΔW_j.
    #[inline]
    pub(super) fn dw(self) -> usize {
        self.n + 1
    }
    /// ControlSample presence (arrival + 1; 0: not arrived).
    #[inline]
    pub(super) fn ctrl(self) -> usize {
        self.n + 2
    }
    #[inline]
    pub(super) fn yd(self) -> usize {
        self.ctrl() + 1
    }
    #[inline]
    pub(super) fn z(self, i: usize) -> usize {
        self.ctrl() + 2 + i
    }
    #[inline]
    pub(super) fn theta(self, i: usize) -> usize {
        self.ctrl() + 2 + self.n + i
    }
    #[inline]
    pub(super) fn iota(self) -> usize {
        self.ctrl() + 2 + 2 * self.n
    }
    #[inline]
    pub(super) fn vbar(self) -> usize {
        self.ctrl() + 3 + 2 * self.n
    }
    #[inline]
    pub(super) fn v(self) -> usize {
        self.ctrl() + 4 + 2 * self.n
    }
    /// ActuatorSample presence (arrival + 1; 0: not arrived).
    #[inline]
    pub(super) fn act(self) -> usize {
        3 * self.n + 7
    }
    #[inline]
    pub(super) fn varsigma(self) -> usize {
        self.act() + 1
    }
    #[inline]
    pub(super) fn u(self) -> usize {
        self.act() + 2
    }
    /// Loop latency of the ActuatorSample [ns].
    #[inline]
    pub(super) fn latency(self) -> usize {
        self.act() + 3
    }
    /// The skip flags ([`flag`]).
    #[inline]
    pub(super) fn flags(self) -> usize {
        slot_words(self.n) - 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_slot_words_follow_one_another() {
        for n in 1..=crate::scenario::MAX_ORDER {
            let s = Slot::new(n);
            let mut at = vec![Slot::SIGMA];
            at.extend((0..n).map(|i| s.x(i)));
            at.extend([s.dw(), s.ctrl(), s.yd()]);
            at.extend((0..n).map(|i| s.z(i)));
            at.extend((0..n).map(|i| s.theta(i)));
            at.extend([s.iota(), s.vbar(), s.v(), s.act(), s.varsigma(), s.u()]);
            at.extend([s.latency(), s.flags()]);
            assert_eq!(at, (0..slot_words(n)).collect::<Vec<_>>(), "n = {n}");
        }
    }
}
