//! The start-up handshake every transport runs: each process publishes one
//! [`Hello`] (protocol version, scenario fingerprint with the seed, pid,
//! node id, its real-time hygiene) and collects both peers'. A protocol or
//! scenario difference is refused with one line naming both sides; a second
//! process of the same role is refused as a busy domain. A refusing process
//! keeps its Hello visible until both peers have it (or the timeout), so
//! every process reports the mismatch, not a timeout.

use super::error::check_stop;
use super::error::NodeError;
use super::transport::Peers;
use crate::scenario::Scenario;
use crate::services::{Role, PROTOCOL_VERSION};
use crate::wire::{Hello, Zeroed};
use std::time::{Duration, Instant};

/// How long a process that refuses a peer keeps its Hello visible, so the
/// peers refuse it too rather than time out.
pub const HELLO_LINGER: Duration = Duration::from_millis(100);

/// Our Hello for a validated scenario (hygiene and node id are added by
/// the process skeleton and the transport).
pub fn hello_for(role: Role, s: &Scenario) -> Hello {
    let mut h = Hello::zeroed();
    h.protocol = PROTOCOL_VERSION;
    h.role = role as u32;
    h.fingerprint = s.fingerprint();
    h.seed = s.sim.seed;
    h.steps = s.steps();
    h.pid = std::process::id();
    h.set_name(&s.name);
    h
}

/// Check the Hellos of both peers against ours.
pub(crate) fn check_peers(me: &Hello, peers: &[Hello; 2]) -> Result<(), NodeError> {
    peers.iter().try_for_each(|p| check_peer(me, p))
}

/// Check one peer's Hello against ours: same protocol, same scenario.
pub(crate) fn check_peer(me: &Hello, p: &Hello) -> Result<(), NodeError> {
    let my_role = Role::from_u32(me.role).unwrap_or(Role::Plant);
    let peer = Role::from_u32(p.role).unwrap_or(Role::Plant);
    if p.protocol != me.protocol {
        return Err(NodeError::Protocol {
            me: my_role,
            peer,
            ours: me.protocol,
            theirs: p.protocol,
        });
    }
    if p.fingerprint != me.fingerprint {
        return Err(NodeError::ScenarioMismatch {
            me: my_role,
            peer,
            our_name: me.name(),
            our_seed: me.seed,
            our_steps: me.steps,
            our_fp: me.fingerprint,
            their_name: p.name(),
            their_seed: p.seed,
            their_steps: p.steps,
            their_fp: p.fingerprint,
        });
    }
    Ok(())
}

/// Collects peer Hellos during a handshake; shared by every transport.
#[derive(Debug)]
pub struct HelloCollector {
    me: Hello,
    my_role: Role,
    seen: [Option<Hello>; 2],
    /// A Hello of this peer arrived (matching or not): it has our Hello
    /// or can still read it, so a refusing process need not wait for it.
    heard: [bool; 2],
    domain: String,
}

impl HelloCollector {
    /// A collector for our Hello `me` in `domain`.
    pub(crate) fn new(me: &Hello, domain: &str) -> Self {
        HelloCollector {
            me: *me,
            my_role: Role::from_u32(me.role).unwrap_or(Role::Plant),
            seen: [None, None],
            heard: [false, false],
            domain: domain.to_string(),
        }
    }

    /// Account for one received Hello.
    pub(crate) fn add(&mut self, h: &Hello) -> Result<(), NodeError> {
        if h.pid == self.me.pid && h.role == self.me.role {
            return Ok(()); // our own
        }
        let Some(role) = Role::from_u32(h.role) else {
            return Ok(()); // not ours to judge; ignore
        };
        if role == self.my_role {
            return Err(NodeError::DomainBusy {
                domain: self.domain.clone(),
                role,
                pid: h.pid,
            });
        }
        let peers = self.my_role.peers();
        let i = if peers[0] == role { 0 } else { 1 };
        self.heard[i] = true;
        if let Some(prev) = &self.seen[i] {
            if prev.pid != h.pid {
                return Err(NodeError::DomainBusy {
                    domain: self.domain.clone(),
                    role,
                    pid: h.pid,
                });
            }
        }
        // Refuse a mismatch as soon as it is seen (the peer may leave
        // before the third process's Hello arrives).
        check_peer(&self.me, h)?;
        self.seen[i] = Some(*h);
        Ok(())
    }

    /// Both peers have been heard from (whatever they said).
    pub fn heard_all(&self) -> bool {
        self.heard == [true, true]
    }

    /// Peer `i` (index into `Role::peers`) has been heard from.
    pub(crate) fn heard(&self, i: usize) -> bool {
        self.heard[i]
    }

    /// Both peers' Hellos, once both came and matched.
    pub(crate) fn done(&self) -> Option<Peers> {
        match self.seen {
            [Some(a), Some(b)] => Some(Peers { hellos: [a, b] }),
            _ => None,
        }
    }

    /// Between two polls of a handshake: a stop request or the timeout
    /// (counted from `start`) ends it with its error, else pause 1 ms.
    pub(crate) fn pause(&self, start: Instant, timeout: Duration) -> Result<(), NodeError> {
        check_stop()?;
        if start.elapsed() >= timeout {
            return Err(NodeError::HandshakeTimeout {
                missing: self.missing(),
                domain: self.domain.clone(),
                timeout,
            });
        }
        std::thread::sleep(Duration::from_millis(1));
        Ok(())
    }

    /// The peers not seen yet, e.g. "hysteresis-proc".
    pub(crate) fn missing(&self) -> String {
        let peers = self.my_role.peers();
        let names: Vec<&str> = (0..2)
            .filter(|i| self.seen[*i].is_none())
            .map(|i| peers[i].process_name())
            .collect();
        names.join(" and ")
    }
}
