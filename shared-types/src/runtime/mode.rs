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

impl Mode {
    /// `lockstep` / `realtime`.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Lockstep => "lockstep",
            Mode::Realtime => "realtime",
        }
    }
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Mode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "lockstep" => Ok(Mode::Lockstep),
            "realtime" | "real-time" => Ok(Mode::Realtime),
            _ => Err(format!(
                "`{s}` is not a mode (expected realtime or lockstep)"
            )),
        }
    }
}
