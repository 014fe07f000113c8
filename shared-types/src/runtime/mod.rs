//! The runtime of the three processes (feature `runtime`; the iceoryx2
//! transport with feature `iceoryx2`): everything that turns the models
//! into processes that exchange samples at a fixed rate.
//!
//! Data path of a process: [`process::main`] parses [`args`], applies the
//! [`hygiene`], and runs the node: it opens a [`transport`] (iceoryx2, Unix
//! sockets or in-memory), shakes hands ([`handshake`]), then loops —
//! waiting with [`wait`], stamping with [`clock`] — the plant its own
//! loops, the controller and the actuator the [`stage`] loop. Errors are
//! one [`error::NodeError`]; allocations are counted by [`alloc_count`].

pub mod alloc_count;
pub mod args;
pub mod clock;
pub mod error;
pub mod handshake;
pub mod hygiene;
pub mod mode;
pub mod process;
pub mod signals;
pub mod stage;
pub mod transport;
pub mod wait;

pub use args::{CommonArgs, PeerArgs, PlantArgs, ScenarioArgs, TransportKind};
pub use error::{exit_code, NodeError};
pub use mode::Mode;
