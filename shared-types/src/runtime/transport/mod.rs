//! The transport trait: how the three processes exchange samples, so that
//! their loops are written once. Three implementations:
//!
//! - [`iox`]: iceoryx2 zero-copy publish/subscribe (the product);
//! - [`uds`]: Unix datagram sockets (the benchmark's baseline);
//! - [`mem`]: threads of one process (the protocol tests, in milliseconds).
//!
//! and [`tap`], a read-only subscriber to a running run's data services
//! (`cosim top`).
//!
//! Data path: a process opens its publisher(s) and subscriber(s) first,
//! shakes hands ([`Transport::handshake`]), waits until every connection is
//! there, then loops `send_with` / `try_recv`; [`super::wait::Waiter`]
//! turns `try_recv` + `block` into a wait with a timeout.

use super::error::NodeError;
use super::mode::Mode;
use crate::services::{Link, Role};
use crate::wire::{Hello, Pod};
use std::fmt::Debug;
use std::path::PathBuf;
use std::time::Duration;

#[cfg(feature = "iceoryx2")]
pub mod iox;
pub mod mem;
#[cfg(feature = "iceoryx2")]
pub mod tap;
pub mod uds;
#[cfg(feature = "zenoh")]
pub mod zenoh;

/// What a transport needs to know to open ports and wait.
#[derive(Debug, Clone)]
pub struct TransportOptions {
    /// Who we are.
    pub role: Role,
    /// The domain: runs in different domains never see each other.
    pub domain: String,
    /// Timeout for the handshake, the connections and every sample.
    pub timeout: Duration,
    /// Lockstep or real time (buffer and overflow settings differ).
    pub mode: Mode,
    /// Whether our subscribers will block on events (they need listeners).
    pub blocking: bool,
    /// How the zenoh transport joins its network (unused by the others).
    pub zenoh: ZenohOptions,
}

/// How a process joins the zenoh network (`--zenoh-listen`,
/// `--zenoh-connect`, `--zenoh-config`).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ZenohOptions {
    /// Endpoints to listen on, e.g. `tcp/0.0.0.0:7447` (makes this process
    /// the router of the star).
    pub listen: Vec<String>,
    /// Endpoints to connect to, e.g. `tcp/SIM_HOST:7447`.
    pub connect: Vec<String>,
    /// A zenoh configuration file used instead of the two lists.
    pub config: Option<PathBuf>,
}

/// The error of `--transport zenoh` in a build without the zenoh feature.
#[cfg(not(feature = "zenoh"))]
pub fn zenoh_missing() -> NodeError {
    NodeError::Flag {
        flag: "--transport",
        message: "zenoh: this build has no zenoh transport (feature `zenoh`)".into(),
    }
}

/// Check a `--domain` name: 1..=64 characters of `[A-Za-z0-9._-]`.
pub(crate) fn validate_domain(d: &str) -> Result<(), NodeError> {
    let ok = !d.is_empty()
        && d.len() <= 64
        && d.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-' || b == b'.');
    if ok {
        Ok(())
    } else {
        Err(NodeError::Flag {
            flag: "--domain",
            message: format!("`{d}` must be 1 to 64 characters of A-Z a-z 0-9 . _ -"),
        })
    }
}

/// A type that can travel on a data link.
pub trait Wire:
    Pod + iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend + Debug + Send
{
}
impl<T: Pod + iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend + Debug + Send> Wire
    for T
{
}

/// The sending end of a link.
pub trait Tx<T: Wire> {
    /// Fill a zeroed sample in place (in shared memory for iceoryx2) and
    /// deliver it to every subscriber.
    fn send_with<F: FnOnce(&mut T)>(&mut self, fill: F) -> Result<(), NodeError>;
    /// Wait until every subscriber of the link is connected.
    fn wait_connected(&mut self, timeout: Duration) -> Result<(), NodeError>;
}

/// The receiving end of a link.
pub trait Rx<T: Wire> {
    /// The next sample, if one is there (copied out).
    fn try_recv(&mut self) -> Result<Option<T>, NodeError>;
    /// Block until a sample may be there or `max` has passed (only called by
    /// strategies with a block phase).
    fn block(&mut self, max: Duration) -> Result<(), NodeError>;
    /// Wait until the publisher of the link is connected.
    fn wait_connected(&mut self, timeout: Duration) -> Result<(), NodeError>;
    /// Whether the process publishing on the link is still alive (asked
    /// only on the slow path of a stalled wait; true until
    /// [`Rx::set_publisher`] said who it is).
    fn publisher_alive(&mut self) -> bool;
    /// After the handshake: the Hello of the link's publisher.
    fn set_publisher(&mut self, hello: &Hello);
}

/// The two peers of a process, as announced in their Hellos.
#[derive(Debug, Clone, Copy)]
pub struct Peers {
    pub(crate) hellos: [Hello; 2],
}

impl Peers {
    /// The Hello of `role` (must be a peer).
    pub fn hello(&self, role: Role) -> &Hello {
        if self.hellos[0].role == role as u32 {
            &self.hellos[0]
        } else {
            &self.hellos[1]
        }
    }

    /// pid of `role`.
    pub fn pid(&self, role: Role) -> u32 {
        self.hello(role).pid
    }
}

/// A way to wire the three processes.
pub trait Transport {
    /// Sending end.
    type Tx<T: Wire>: Tx<T>;
    /// Receiving end.
    type Rx<T: Wire>: Rx<T>;
    /// Open the publishing end of `link` (we must be its publisher).
    fn publisher<T: Wire>(&mut self, link: &'static Link) -> Result<Self::Tx<T>, NodeError>;
    /// Open our subscription to `link`.
    fn subscriber<T: Wire>(&mut self, link: &'static Link) -> Result<Self::Rx<T>, NodeError>;
    /// Exchange Hellos with both peers; call after opening every data port.
    /// A peer's Hello implies its data ports exist.
    fn handshake(&mut self, me: &Hello) -> Result<Peers, NodeError>;
    /// Transport name for the summary.
    fn name(&self) -> &'static str;
}
