//! Everything that can end a process's part in a run, as one typed error
//! whose `Display` is one line naming the peer involved, and the exit codes
//! the processes and the supervisor share.

use crate::services::Role;
use crate::wire::Flags;
use std::time::Duration;

/// Everything that can end a process's participation in a run. `Display` is
/// one line that names the peer involved.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NodeError {
    /// A bad flag value.
    #[error("{flag}: {message}")]
    Flag {
        /// The flag.
        flag: &'static str,
        /// What is wrong.
        message: String,
    },
    /// The iceoryx2 node could not be created.
    #[error("cannot create the iceoryx2 node in domain `{domain}`: {reason}")]
    Node {
        /// Domain name.
        domain: String,
        /// iceoryx2's error.
        reason: String,
    },
    /// A service or port could not be opened.
    #[error("cannot open {what} of service `{service}` in domain `{domain}`: {reason}")]
    Open {
        /// "service", "publisher", "subscriber", "notifier", "listener", "socket".
        what: &'static str,
        /// Service name.
        service: &'static str,
        /// Domain name.
        domain: String,
        /// The transport's error.
        reason: String,
    },
    /// Another process of the same role is already running in the domain.
    #[error("domain `{domain}` is in use: another {role} is already running in it (pid {pid}); pick another --domain or stop that run")]
    DomainBusy {
        /// Domain name.
        domain: String,
        /// The duplicated role.
        role: Role,
        /// pid of the other process (0 if unknown).
        pid: u32,
    },
    /// A peer never joined the handshake.
    #[error("timed out after {timeout:?} waiting for {missing} to join domain `{domain}` (is it running? start all three, e.g. with scripts/launch.sh)")]
    HandshakeTimeout {
        /// The peer(s) not seen, e.g. "hysteresis-proc".
        missing: String,
        /// Domain name.
        domain: String,
        /// The timeout.
        timeout: Duration,
    },
    /// A peer runs another protocol version.
    #[error("protocol mismatch: {peer} speaks protocol v{theirs}, {me} speaks v{ours}; rebuild all three from the same source")]
    Protocol {
        /// This process.
        me: Role,
        /// The peer.
        peer: Role,
        /// Our version.
        ours: u32,
        /// Theirs.
        theirs: u32,
    },
    /// A peer was given another scenario (or seed, duration, noise, switching).
    #[error("scenario mismatch: {peer} runs `{their_name}` seed {their_seed} ({their_steps} steps, fingerprint {their_fp:016x}) but {me} runs `{our_name}` seed {our_seed} ({our_steps} steps, fingerprint {our_fp:016x}); start all three with the same --scenario/--seed/--duration/--noise-scale/--switching")]
    ScenarioMismatch {
        /// This process.
        me: Role,
        /// The peer.
        peer: Role,
        /// Our scenario name.
        our_name: String,
        /// Our seed.
        our_seed: u64,
        /// Our K.
        our_steps: u64,
        /// Our fingerprint.
        our_fp: u64,
        /// Their scenario name.
        their_name: String,
        /// Their seed.
        their_seed: u64,
        /// Their K.
        their_steps: u64,
        /// Their fingerprint.
        their_fp: u64,
    },
    /// A peer's connection did not appear in time after the handshake.
    #[error("timed out after {timeout:?} waiting for {peer} to connect to `{service}`")]
    ConnectTimeout {
        /// The peer.
        peer: Role,
        /// Service name.
        service: &'static str,
        /// The timeout.
        timeout: Duration,
    },
    /// A peer stopped answering.
    #[error(
        "no {what} of step {k} from {peer} within {timeout:?} (peer hung or stopped answering)"
    )]
    Timeout {
        /// The silent peer.
        peer: Role,
        /// The awaited message, e.g. "ActuatorSample".
        what: &'static str,
        /// The step awaited.
        k: u64,
        /// The timeout.
        timeout: Duration,
    },
    /// A peer process is gone.
    #[error("{peer} (pid {pid}) died before sending its {what} of step {k}")]
    PeerDied {
        /// The dead peer.
        peer: Role,
        /// Its pid.
        pid: u32,
        /// The awaited message.
        what: &'static str,
        /// The step awaited.
        k: u64,
    },
    /// A peer aborted the run (it failed or was interrupted) and said so.
    #[error("{peer} aborted the run at step {k}{}{}",
        if *.interrupted { " (interrupted)" } else { "" },
        match .fault { Some(f) if f != .peer => format!(": {f} failed"), _ => String::new() })]
    PeerAborted {
        /// The peer.
        peer: Role,
        /// Step at which its END arrived.
        k: u64,
        /// Whether it was stopped by a signal.
        interrupted: bool,
        /// The process whose failure caused the abort, if the peer said.
        fault: Option<Role>,
    },
    /// A sample out of sequence: a bug or a foreign process in the domain.
    #[error("protocol error: expected {what} of step {expected} from {peer}, got step {got}")]
    Sequence {
        /// The peer.
        peer: Role,
        /// The message.
        what: &'static str,
        /// The step expected.
        expected: u64,
        /// The step received.
        got: u64,
    },
    /// Sending or receiving failed at the transport level.
    #[error("{op} on `{service}` failed: {reason}")]
    Transport {
        /// "send", "receive", "notify", "wait".
        op: &'static str,
        /// Service name.
        service: &'static str,
        /// The transport's error.
        reason: String,
    },
    /// SIGINT or SIGTERM.
    #[error("interrupted by signal {0}")]
    Interrupted(i32),
    /// A scenario that cannot be used.
    #[error(transparent)]
    Scenario(#[from] crate::scenario::ScenarioError),
    /// The record could not be created, grown or rendered.
    #[error(transparent)]
    Record(#[from] crate::record::RecordError),
    /// Any other input that cannot be used (a latency spec, a replay
    /// folder, a model parameter): one line.
    #[error("{0}")]
    Input(String),
}

/// Exit codes of the three processes (and of `scripts/launch.sh`).
pub mod exit_code {
    /// A run failed: bad input, a peer failure, a mismatch, a timeout.
    pub const FAILURE: u8 = 1;
    /// The run diverged (as `cosim sim`): the trace is valid up to it.
    pub const DIVERGED: u8 = 3;
    /// Stopped by SIGINT/SIGTERM.
    pub const INTERRUPTED: u8 = 130;
}

/// `Err(Interrupted)` once a stop signal came: what every wait and loop
/// checks between polls.
#[inline]
pub fn check_stop() -> Result<(), NodeError> {
    match super::signals::stop_requested() {
        Some(sig) => Err(NodeError::Interrupted(sig)),
        None => Ok(()),
    }
}

impl NodeError {
    /// Whether this error means the run was interrupted (SIGINT/SIGTERM
    /// here, or a peer that reported one): exit code 130, not 1.
    pub fn is_interrupt(&self) -> bool {
        matches!(
            self,
            NodeError::Interrupted(_)
                | NodeError::PeerAborted {
                    interrupted: true,
                    ..
                }
        ) || super::signals::stop_requested().is_some()
    }

    /// The process at fault for this error, seen from `me`: the silent,
    /// dead or misbehaving peer, the origin of a forwarded abort, or `me`.
    pub fn fault(&self, me: Role) -> Role {
        match self {
            NodeError::Timeout { peer, .. }
            | NodeError::PeerDied { peer, .. }
            | NodeError::Sequence { peer, .. }
            | NodeError::ConnectTimeout { peer, .. } => *peer,
            NodeError::PeerAborted { peer, fault, .. } => fault.unwrap_or(*peer),
            _ => me,
        }
    }

    /// The END flags that tell the peers about this error.
    pub fn abort_flags(&self, me: Role) -> Flags {
        let mut fl = Flags::END | Flags::ABORT;
        if matches!(
            self,
            NodeError::Interrupted(_)
                | NodeError::PeerAborted {
                    interrupted: true,
                    ..
                }
        ) {
            fl |= Flags::INTERRUPTED;
        }
        fl.with_fault(self.fault(me))
    }

    /// Build the error for an END|ABORT received from `peer` at step `k`.
    pub fn from_abort(peer: Role, k: u64, fl: Flags) -> NodeError {
        NodeError::PeerAborted {
            peer,
            k,
            interrupted: fl.contains(Flags::INTERRUPTED),
            fault: fl.fault(),
        }
    }
}
