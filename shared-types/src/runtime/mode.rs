//! The co-simulation mode, lockstep or real time: chosen by a flag
//! ([`super::args`]), read by the transports (buffers, overflow) and by
//! the stage loop.

/// The co-simulation mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    /// Each step waits for the whole ring: deterministic, as fast as possible.
    Lockstep,
    /// The plant ticks every dt of wall time; a late u_k is a deadline miss.
    #[default]
    Realtime,
}

crate::names::named!(pub Mode, "a mode", {
    Lockstep => "lockstep",
    Realtime => "realtime" | "real-time",
});
