//! The samples the three processes exchange (docs/MODEL.md §8), as fixed-size
//! `#[repr(C)]` types that iceoryx2 can place in shared memory as they are.
//!
//! ```text
//! plant-proc ──PlantSample{k,t,σ,x}──▶ ctrl-proc ──ControlSample{k,v,y_d,z,θ̂,ι,v̄}──▶ hysteresis-proc
//!     ▲      ◀──────────(ControlSample, for the record)──────┘                            │
//!     └─────────────────────────── ActuatorSample{k,u,ς,v} ◀───────────────────────────────┘
//! ```
//!
//! docs/WIRE.md is this contract written out for a peer in another
//! language (sizes, offsets, the order of messages); a test holds the two
//! together.
//!
//! Rules every type here follows:
//!
//! - `#[repr(C)]`, only `u32`/`u64`/`f64`/`u8` fields and arrays of them, with
//!   explicit padding fields: no implicit padding, every bit pattern valid.
//!   This makes the types safe to view as bytes ([`Pod`]), which the Unix
//!   datagram transport of the benchmark uses.
//! - Vectors are `[f64; MAX_ORDER]` (16): only the first n entries are used,
//!   the rest are zero.
//! - The iceoryx2 type name carries a version (`…v3`): a process built with a
//!   different layout cannot open the same service (iceoryx2 compares type
//!   name, size and alignment), on top of the [`crate::services::PROTOCOL_VERSION`]
//!   check of the start-up handshake.
//! - Sizes are asserted at compile time, so a layout change is a deliberate
//!   edit of this file (bump the version with it).

use crate::scenario::MAX_ORDER;
use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

bitflags::bitflags! {
    /// The bits of [`Header::flags`] (the wire keeps them as a `u32`; read
    /// them with [`Header::flags`]). Bits 8..15 of an ABORT carry the fault
    /// role ([`Flags::fault`]).
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
    pub struct Flags: u32 {
        /// The sender ends the run with this sample; its payload carries no
        /// step data. Sent by the plant when the run is over (completed,
        /// diverged or failed) and forwarded by the controller so the
        /// actuator learns it too.
        const END = 1 << 0;
        /// The sender failed or was interrupted: the run is aborted.
        /// Combined with [`Flags::END`].
        const ABORT = 1 << 1;
        /// The sender was stopped by SIGINT/SIGTERM. Combined with
        /// [`Flags::END`] and [`Flags::ABORT`].
        const INTERRUPTED = 1 << 2;
        /// The actuator could not step (non-finite v_k); `u` and `varsigma`
        /// are NaN. The plant's divergence check on v_k then stops the run
        /// exactly as the in-process run does.
        const ACTUATOR_ERROR = 1 << 3;
        /// A warm-up ping (real time, before tick 0): the controller and the
        /// actuator echo it at once without stepping their models, so the
        /// ring is hot and every process is in its loop when the clock
        /// starts.
        const PING = 1 << 4;
        /// Replay: the controller must not step on this PlantSample (the
        /// real-time run it replays skipped it); it answers with a
        /// header-only ControlSample carrying [`Flags::SKIPPED`], and so
        /// does the actuator.
        const SKIP_CTRL = 1 << 5;
        /// Replay: the controller steps, the actuator must not (it answers
        /// with a header-only ActuatorSample carrying [`Flags::SKIPPED`]).
        /// Set by the plant on the PlantSample, copied by the controller.
        const SKIP_ACT = 1 << 6;
        /// The sender did not step on this sample (a replayed skip): no
        /// values.
        const SKIPPED = 1 << 7;
        /// The fault role of an ABORT (`services::Role as u32`): the peer
        /// that died or stopped answering, or the sender itself, so every
        /// survivor can name it.
        const FAULT = 0xff << 8;
    }
}

/// Where the fault role sits in [`Flags`].
const FAULT_SHIFT: u32 = 8;

impl Flags {
    /// These flags with the fault role set.
    #[inline]
    pub fn with_fault(self, role: crate::services::Role) -> Flags {
        (self - Flags::FAULT) | Flags::from_bits_retain((role as u32) << FAULT_SHIFT)
    }

    /// The fault role of an ABORT, if set.
    #[inline]
    pub fn fault(self) -> Option<crate::services::Role> {
        crate::services::Role::from_u32((self & Flags::FAULT).bits() >> FAULT_SHIFT)
    }
}

/// Monotonic timestamps (CLOCK_MONOTONIC, ns) of one step's journey around
/// the ring. Each process copies the stamps it received and adds its own,
/// so the plant sees the whole round trip. Zero = not stamped. Lockstep
/// fills them for the latency figures; real-time mode uses them for
/// deadline accounting.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[type_name("cosim::Stamps.v3")]
pub struct Stamps {
    /// Plant: just before publishing the PlantSample.
    pub plant_send_ns: u64,
    /// Controller: PlantSample received.
    pub ctrl_recv_ns: u64,
    /// Controller: just before publishing the ControlSample.
    pub ctrl_send_ns: u64,
    /// Actuator: ControlSample received.
    pub act_recv_ns: u64,
    /// Actuator: just before publishing the ActuatorSample.
    pub act_send_ns: u64,
    /// Zero on the wire: the plant times the receipt of an ActuatorSample
    /// on its own clock and keeps it to itself (the slot keeps the layout).
    pub plant_recv_ns: u64,
    /// Controller: time spent in the controller step itself (model only,
    /// without the IPC) [ns].
    pub ctrl_compute_ns: u64,
    /// Actuator: time spent in the Bouc–Wen step itself [ns].
    pub act_compute_ns: u64,
}

/// The common header of every sample.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("cosim::Header.v3")]
pub struct Header {
    /// Step index k (for an END sample: the number of completed steps).
    pub k: u64,
    /// t_k = k·dt [s].
    pub t: f64,
    /// The bits of [`Flags`] (read with [`Header::flags`]).
    pub flags: u32,
    /// Plant order n (entries used in the vectors).
    pub n: u32,
    /// Round-trip timestamps.
    pub stamps: Stamps,
    /// The step the controller stepped on before this one ([`NONE`] if
    /// none): on ControlSample and ActuatorSample (copied), so the plant
    /// learns which samples a real-time controller skipped.
    pub ctrl_prev: u64,
    /// The step the actuator stepped on before this one ([`NONE`] if none):
    /// on ActuatorSample.
    pub act_prev: u64,
}

/// "No step" in [`Header::ctrl_prev`] / [`Header::act_prev`].
pub const NONE: u64 = u64::MAX;

impl Header {
    /// The flags, typed (unknown bits kept).
    #[inline]
    pub fn flags(&self) -> Flags {
        Flags::from_bits_retain(self.flags)
    }

    /// Set the flags.
    #[inline]
    pub fn set_flags(&mut self, f: Flags) {
        self.flags = f.bits();
    }

    /// Whether [`Flags::END`] is set.
    #[inline]
    pub fn is_end(&self) -> bool {
        self.flags().contains(Flags::END)
    }

    /// Whether [`Flags::PING`] is set.
    #[inline]
    pub fn is_ping(&self) -> bool {
        self.flags().contains(Flags::PING)
    }
}

/// plant → controller: the state at step k.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("cosim::PlantSample.v3")]
pub struct PlantSample {
    /// k, t_k, flags, stamps.
    pub header: Header,
    /// σ_k, 1-based.
    pub sigma: u32,
    /// Explicit padding (zero).
    pub _pad: u32,
    /// x_k (first n entries).
    pub x: [f64; MAX_ORDER],
}

/// controller → actuator and plant: v_k and the controller's record.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("cosim::ControlSample.v3")]
pub struct ControlSample {
    /// k, t_k, flags, stamps.
    pub header: Header,
    /// v_k = N(ι_k) v̄_k + v₀.
    pub v: f64,
    /// y_d(t_k).
    pub yd: f64,
    /// ι_k (value used at step k).
    pub iota: f64,
    /// v̄_k.
    pub vbar: f64,
    /// z_{i,k}.
    pub z: [f64; MAX_ORDER],
    /// θ̂_{i,k} (values used at step k).
    pub theta: [f64; MAX_ORDER],
}

/// actuator → plant: u_k and ς_k.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("cosim::ActuatorSample.v3")]
pub struct ActuatorSample {
    /// k, t_k, flags, stamps.
    pub header: Header,
    /// u_k = μ1 v_k + μ2 ς_k.
    pub u: f64,
    /// ς_k.
    pub varsigma: f64,
    /// v_k, the input the actuator stepped on (checked by the plant when
    /// the sample arrives).
    pub v: f64,
    /// Samples so far whose Bouc–Wen increment hit the RK4 piece cap.
    pub cap_hits: u64,
}

/// Every data sample starts with a [`Header`], and is published by one
/// role.
pub trait HasHeader {
    /// The type's name in messages, e.g. "ControlSample".
    const NAME: &'static str;
    /// The role that publishes it.
    const SENDER: crate::services::Role;
    /// The header.
    fn header(&self) -> &Header;
    /// The header, to fill.
    fn header_mut(&mut self) -> &mut Header;
}

/// The one implementation: every sample type keeps its header in `header`.
macro_rules! has_header {
    ($($t:ident from $sender:ident),+) => {$(
        impl HasHeader for $t {
            const NAME: &'static str = stringify!($t);
            const SENDER: crate::services::Role = crate::services::Role::$sender;

            #[inline]
            fn header(&self) -> &Header {
                &self.header
            }

            #[inline]
            fn header_mut(&mut self) -> &mut Header {
                &mut self.header
            }
        }
    )+};
}

has_header!(PlantSample from Plant, ControlSample from Ctrl, ActuatorSample from Actuator);

/// Length of the scenario name carried in [`Hello`] (for error messages).
pub const HELLO_NAME_LEN: usize = 48;

/// The start-up handshake message: every process announces who it is and
/// what it was asked to run; peers refuse to start on any difference.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
// The Hello layout and name stay v2 across protocol versions, so builds of
// different versions still meet in the handshake and refuse each other
// with the protocol-mismatch error (not a timeout); new facts go into
// `reserved`.
#[type_name("cosim::Hello.v2")]
pub struct Hello {
    /// [`crate::services::PROTOCOL_VERSION`] of the sender's build.
    pub protocol: u32,
    /// [`crate::services::Role`] as u32.
    pub role: u32,
    /// [`crate::Scenario::fingerprint`] of the effective scenario (seed included).
    pub fingerprint: u64,
    /// The effective seed (for the error message).
    pub seed: u64,
    /// Planned steps K (for the error message).
    pub steps: u64,
    /// Sender's process id (to tell a dead peer from a slow one).
    pub pid: u32,
    /// Bytes of `name` used.
    pub name_len: u32,
    /// Scenario name, UTF-8, truncated to [`HELLO_NAME_LEN`] bytes.
    pub name: [u8; HELLO_NAME_LEN],
    /// The sender's real-time hygiene: 1 = SCHED_FIFO, 0 = other.
    pub fifo: u32,
    /// Its FIFO priority.
    pub priority: i32,
    /// CPUs it may run on (bit i = CPU i, first 64).
    pub cpus: u64,
    /// Bit 0: memory locked; bit 1: PM QoS request held.
    pub hygiene: u32,
    /// Explicit padding (zero).
    pub _pad: u32,
    /// Its timer slack [ns].
    pub timer_slack_ns: u64,
    /// Its iceoryx2 node id (low, high 64 bits; 0 on other transports).
    pub node_id: [u64; 2],
    /// Zero; room for facts of later protocol versions.
    pub reserved: [u64; 2],
}

impl Hello {
    /// The scenario name carried (lossy if truncated mid-character).
    pub fn name(&self) -> String {
        let len = (self.name_len as usize).min(HELLO_NAME_LEN);
        String::from_utf8_lossy(&self.name[..len]).into_owned()
    }

    /// Set the scenario name (truncated to [`HELLO_NAME_LEN`] bytes).
    pub fn set_name(&mut self, name: &str) {
        let b = name.as_bytes();
        let len = b.len().min(HELLO_NAME_LEN);
        self.name = [0; HELLO_NAME_LEN];
        self.name[..len].copy_from_slice(&b[..len]);
        self.name_len = len as u32;
    }
}

const _: () = assert!(core::mem::size_of::<Stamps>() == 64);
const _: () = assert!(core::mem::size_of::<Header>() == 104);
const _: () = assert!(core::mem::size_of::<PlantSample>() == 104 + 8 + 8 * MAX_ORDER);
const _: () = assert!(core::mem::size_of::<PlantSample>() == 240);
const _: () = assert!(core::mem::size_of::<ControlSample>() == 104 + 32 + 16 * MAX_ORDER);
const _: () = assert!(core::mem::size_of::<ControlSample>() == 392);
const _: () = assert!(core::mem::size_of::<ActuatorSample>() == 136);
const _: () = assert!(core::mem::size_of::<Hello>() == 40 + HELLO_NAME_LEN + 32 + 32);
const _: () = assert!(core::mem::align_of::<ControlSample>() == 8);

/// Plain old data: `#[repr(C)]`, no implicit padding, every bit pattern
/// valid. Such a value can be viewed as bytes and rebuilt from bytes.
///
/// # Safety
///
/// Implement only for types that satisfy the above (asserted by the size
/// checks of this module for the types here).
pub unsafe trait Pod: Copy + 'static {
    /// The value's bytes.
    #[inline]
    fn as_bytes(&self) -> &[u8] {
        // SAFETY: Pod types have no padding, so all size_of::<Self>() bytes
        // are initialised; the slice borrows self.
        unsafe {
            core::slice::from_raw_parts(
                (self as *const Self).cast::<u8>(),
                core::mem::size_of::<Self>(),
            )
        }
    }

    /// Rebuild a value from exactly `size_of::<Self>()` bytes.
    #[inline]
    fn from_bytes(b: &[u8]) -> Option<Self> {
        if b.len() != core::mem::size_of::<Self>() {
            return None;
        }
        // SAFETY: length checked; every bit pattern is a valid Self; the
        // read is unaligned-safe.
        Some(unsafe { core::ptr::read_unaligned(b.as_ptr().cast::<Self>()) })
    }
}

// SAFETY: repr(C), only u32/u64/f64/u8 fields, sizes asserted above
// (no implicit padding).
unsafe impl Pod for PlantSample {}
// SAFETY: as above.
unsafe impl Pod for ControlSample {}
// SAFETY: as above.
unsafe impl Pod for ActuatorSample {}
// SAFETY: as above.
unsafe impl Pod for Hello {}

/// A zeroed value, the starting point of every sample.
pub trait Zeroed: Pod {
    /// All fields zero.
    fn zeroed() -> Self;
}

impl<T: Pod> Zeroed for T {
    #[inline]
    fn zeroed() -> Self {
        // SAFETY: every bit pattern (in particular all zeros) is a valid Pod.
        unsafe { core::mem::zeroed() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bytes_round_trip() {
        let mut c = ControlSample::zeroed();
        c.header.k = 7;
        c.v = -1.5;
        c.z[3] = 2.0;
        let b = c.as_bytes().to_vec();
        assert_eq!(b.len(), 392);
        assert_eq!(ControlSample::from_bytes(&b), Some(c));
        assert_eq!(ControlSample::from_bytes(&b[1..]), None);
    }

    #[test]
    fn hello_name() {
        let mut h = Hello::zeroed();
        h.set_name("example2");
        assert_eq!(h.name(), "example2");
        h.set_name(&"x".repeat(100));
        assert_eq!(h.name().len(), HELLO_NAME_LEN);
    }

    #[test]
    fn type_names_are_versioned() {
        // SAFETY: type_name has no preconditions beyond being called.
        let names = unsafe {
            [
                <PlantSample as ZeroCopySend>::type_name(),
                <ControlSample as ZeroCopySend>::type_name(),
                <ActuatorSample as ZeroCopySend>::type_name(),
            ]
        };
        for n in names {
            assert!(n.starts_with("cosim::") && n.ends_with(".v3"), "{n}");
        }
        // SAFETY: as above.
        let hello = unsafe { <Hello as ZeroCopySend>::type_name() };
        assert_eq!(hello, "cosim::Hello.v2");
    }
}
