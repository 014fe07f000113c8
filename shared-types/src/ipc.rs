//! The small IPC layer shared by the three processes, so that their loops
//! look alike: command-line flags, the node and services opened the same
//! way, the start-up handshake, the wait strategy, timeouts that name the
//! silent peer, and SIGINT/SIGTERM handling.
//!
//! Two transports implement the same [`Transport`] trait:
//!
//! - [`Iox`]: iceoryx2 zero-copy publish/subscribe (the product).
//! - [`uds::Uds`]: Unix datagram sockets (the baseline of the benchmark).
//!
//! # Lockstep configuration (iceoryx2)
//!
//! Every data service has safe overflow **off**, no history, one publisher,
//! a subscriber buffer of 2 and a publisher that retries until delivered
//! (with a backpressure handler that gives up after the timeout, so a hung
//! peer cannot block a sender forever). The ring itself guarantees one
//! sample in flight per hop: the plant publishes x_{k+1} only after u_k came
//! back, which implies every peer consumed step k. The second buffer slot
//! only ever holds the END message behind an unread sample of a dead peer.
//!
//! # Real-time configuration (iceoryx2, `--mode realtime`)
//!
//! Safe overflow **on**, a subscriber buffer of [`RT_BUFFER`], and a
//! publisher that never waits (`DiscardData`): a slow or dead peer loses its
//! oldest samples and never blocks the plant's tick. Every sample carries its
//! step k, so a late sample of an old step is recognised and discarded by
//! the receiver, never taken for the current one.
//!
//! # Domains
//!
//! `--domain NAME` sets the iceoryx2 `global.prefix` to `cosim_NAME_`: the
//! files of two domains never collide, so concurrent runs never see each
//! other. Node creation removes the stale resources of dead nodes of the
//! same domain (`cleanup_dead_nodes_on_creation`, plus an explicit
//! `try_cleanup_dead_nodes`), so a run after `kill -9` starts cleanly.
//!
//! # Handshake
//!
//! Each process creates all its data ports first, then publishes one
//! [`Hello`] (protocol version, scenario fingerprint incl. seed, pid) on the
//! hello service (history 1) and collects the Hellos of both peers. Seeing a
//! peer's Hello therefore implies the peer's data ports exist. A protocol or
//! fingerprint difference is refused with one line naming both sides; the
//! refusing process keeps its Hello visible until both peers have it (or
//! the timeout passes), so a peer that starts after two mismatched ones
//! have already met reports the mismatch too, not a timeout. Then
//! every publisher waits until its subscribers are registered, and only
//! then does the plant send step 0: nothing is sent before all peers are
//! connected.
//!
//! # Allocation
//!
//! The loops allocate nothing per step, except inside iceoryx2 0.10 itself:
//! `Publisher::loan_uninit` creates the sample's shared state with
//! `ArcThreadSafetyPolicy::new`, i.e. one small `Arc` allocation per sent
//! sample (see `port/details/chunk_mut_shared_state.rs`). Error values
//! allocate, but only once, on the way out.

use crate::alloc_count::ipc_scope;
use crate::scenario::{Overrides, Scenario, ScenarioError};
use crate::services::{self, Link, Role, PROTOCOL_VERSION};
use crate::wire::{Hello, Pod, Zeroed};
use std::fmt::Debug;
use std::path::PathBuf;
use std::sync::atomic::{AtomicI32, Ordering};
use std::time::{Duration, Instant};

pub mod uds;

use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::{
    ipc, Config, FileName, NodeBuilder, NodeName, PortFactory as _, SemanticString as _,
    ServiceName, SignalHandlingMode, ZeroCopySend,
};

// ---------------------------------------------------------------------------
// Errors
// ---------------------------------------------------------------------------

/// Everything that can end a process's participation in a run. `Display` is
/// one line that names the peer involved.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IpcError {
    /// A bad `--domain`, `--wait`, `--timeout` or `--transport` value.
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

impl IpcError {
    /// Whether this error means the run was interrupted (SIGINT/SIGTERM
    /// here, or a peer that reported one): exit code 130, not 1.
    pub fn is_interrupt(&self) -> bool {
        matches!(
            self,
            IpcError::Interrupted(_)
                | IpcError::PeerAborted {
                    interrupted: true,
                    ..
                }
        ) || stop_requested().is_some()
    }

    /// The process at fault for this error, seen from `me`: the silent,
    /// dead or misbehaving peer, the origin of a forwarded abort, or `me`.
    pub fn fault(&self, me: Role) -> Role {
        match self {
            IpcError::Timeout { peer, .. }
            | IpcError::PeerDied { peer, .. }
            | IpcError::Sequence { peer, .. }
            | IpcError::ConnectTimeout { peer, .. } => *peer,
            IpcError::PeerAborted { peer, fault, .. } => fault.unwrap_or(*peer),
            _ => me,
        }
    }

    /// The END flags that tell the peers about this error.
    pub fn abort_flags(&self, me: Role) -> u32 {
        use crate::wire::flags;
        let mut fl = flags::END | flags::ABORT;
        if matches!(
            self,
            IpcError::Interrupted(_)
                | IpcError::PeerAborted {
                    interrupted: true,
                    ..
                }
        ) {
            fl |= flags::INTERRUPTED;
        }
        flags::with_fault(fl, self.fault(me))
    }

    /// Build the error for an END|ABORT received from `peer` at step `k`.
    pub fn from_abort(peer: Role, k: u64, fl: u32) -> IpcError {
        use crate::wire::flags;
        IpcError::PeerAborted {
            peer,
            k,
            interrupted: fl & flags::INTERRUPTED != 0,
            fault: flags::fault(fl),
        }
    }
}

// ---------------------------------------------------------------------------
// Signals
// ---------------------------------------------------------------------------

static STOP_SIGNAL: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_signal(sig: libc::c_int) {
    STOP_SIGNAL.store(sig, Ordering::Relaxed);
}

/// Install SIGINT and SIGTERM handlers that only set a flag (see
/// [`stop_requested`]); the loops check it and stop cleanly. iceoryx2's own
/// handler is disabled ([`SignalHandlingMode::Disabled`]) so there is one
/// owner of the signals.
pub fn install_signal_handlers() {
    for sig in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: sigaction with a zeroed struct, an empty mask and a handler
        // that only performs an atomic store (async-signal-safe).
        unsafe {
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = on_signal as *const () as libc::sighandler_t;
            libc::sigemptyset(&mut sa.sa_mask);
            sa.sa_flags = 0;
            libc::sigaction(sig, &sa, std::ptr::null_mut());
        }
    }
}

/// The signal that asked us to stop, if any.
#[inline]
pub fn stop_requested() -> Option<i32> {
    match STOP_SIGNAL.load(Ordering::Relaxed) {
        0 => None,
        s => Some(s),
    }
}

/// Whether process `pid` is still alive (not gone, not a zombie). Reads
/// `/proc/<pid>/stat` into stack buffers (no allocation: it may run inside
/// a real-time loop once a wait has stalled); used only on the slow path of
/// a wait.
pub fn process_alive(pid: u32) -> bool {
    use std::io::{Read, Write};
    use std::os::unix::ffi::OsStrExt;
    if pid == 0 {
        return true;
    }
    let mut path = [0u8; 32];
    let len = {
        let mut w = &mut path[..];
        if write!(w, "/proc/{pid}/stat").is_err() {
            return true;
        }
        32 - w.len()
    };
    let p = std::path::Path::new(std::ffi::OsStr::from_bytes(&path[..len]));
    let Ok(mut f) = std::fs::File::open(p) else {
        return false;
    };
    // "pid (comm) S ...": the state follows the last ')' of the first line;
    // the fields after it are numbers, so 512 bytes always contain it.
    let mut buf = [0u8; 512];
    let n = f.read(&mut buf).unwrap_or(0);
    let line = &buf[..n];
    let state = line
        .iter()
        .rposition(|&b| b == b')')
        .and_then(|i| line[i + 1..].iter().find(|b| !b.is_ascii_whitespace()));
    !matches!(state, Some(b'Z') | Some(b'X') | Some(b'x'))
}

// ---------------------------------------------------------------------------
// Flags
// ---------------------------------------------------------------------------

/// Which transport wires the three processes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TransportKind {
    /// iceoryx2 zero-copy publish/subscribe.
    #[default]
    Iceoryx2,
    /// Unix datagram sockets (benchmark baseline).
    Uds,
}

impl TransportKind {
    /// Name used in flags and summaries.
    pub fn name(self) -> &'static str {
        match self {
            TransportKind::Iceoryx2 => "iceoryx2",
            TransportKind::Uds => "uds",
        }
    }
}

impl std::str::FromStr for TransportKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "iceoryx2" | "iox2" | "iox" => Ok(TransportKind::Iceoryx2),
            "uds" | "unix" => Ok(TransportKind::Uds),
            _ => Err(format!(
                "unknown transport `{s}` (expected iceoryx2 or uds)"
            )),
        }
    }
}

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
/// Measured on the 2-core development machine (a Firecracker VM) with three
/// processes (example2, lockstep, steps/s):
///
/// | wait            | iceoryx2 | uds   |
/// |-----------------|---------:|------:|
/// | `yield`         | ~52-125k | ~35-105k |
/// | `spin:20,yield` | ~32-110k | ~23-70k |
/// | `spin:200,yield`| ~10k     | ~4k   |
/// | `spin:2000,yield`| ~1.2k   | ~0.6k |
/// | `block`         | ~12-27k  | ~12-43k |
///
/// (ranges: the machine is shared with builds). Busy polling collapses: a
/// spinning process holds the core its producer needs until the scheduler
/// preempts it (ms). Blocking costs a sleep and a wake-up per hop, and a
/// vCPU wake-up from idle is expensive in a VM. Yielding between polls keeps
/// both vCPUs busy and hands the core over at once: the default.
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

/// The default `--wait`.
pub const DEFAULT_WAIT: &str = "yield";

impl Default for WaitStrategy {
    fn default() -> Self {
        WaitStrategy {
            spins: 0,
            yields: u64::MAX,
            block: false,
            yield_phase: true,
        }
    }
}

impl WaitStrategy {
    /// Whether receivers will block on events (so senders must notify).
    pub fn needs_events(&self) -> bool {
        self.block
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

/// Check a `--domain` name: 1..=64 characters of `[A-Za-z0-9._-]`.
pub fn validate_domain(d: &str) -> Result<(), IpcError> {
    let ok = !d.is_empty()
        && d.len() <= 64
        && d.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-' || b == b'.');
    if ok {
        Ok(())
    } else {
        Err(IpcError::Flag {
            flag: "--domain",
            message: format!("`{d}` must be 1 to 64 characters of A-Z a-z 0-9 . _ -"),
        })
    }
}

/// The flags every process takes: the scenario flags of `cosim sim` plus the
/// IPC flags. `scripts/launch.sh` passes the same values to all three.
#[derive(clap::Args, Debug, Clone)]
pub struct ProcArgs {
    /// Built-in scenario name (example1, example2, ...) or path to a TOML file.
    #[arg(long, default_value = "example2")]
    pub scenario: String,
    /// Seed of the noise and switching streams (overrides sim.seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Run length in seconds (overrides sim.duration; a multiple of dt).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Noise scale s (overrides sim.noise_scale; 0 = deterministic).
    #[arg(long)]
    pub noise_scale: Option<f64>,
    /// periodic:P | random:MEAN[:MIN] | markov:RATE | schedule:FILE
    #[arg(long)]
    pub switching: Option<String>,
    /// Output folder of the record (plant-proc only; default
    /// runs/<scenario>-seed<seed>-lockstep).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Domain: runs in different domains never see each other. The three
    /// processes of one run must use the same domain.
    #[arg(long, default_value = "default")]
    pub domain: String,
    /// Co-simulation mode: `lockstep` (each step waits for the whole ring)
    /// or `realtime` (the plant ticks every dt of wall time; SPEC §4).
    #[arg(long, default_value = "lockstep")]
    pub mode: Mode,
    /// Wait strategy: spin[:N],yield[:N],block (see the README).
    #[arg(long, default_value = DEFAULT_WAIT)]
    pub wait: WaitStrategy,
    /// Seconds without an answer after which a peer counts as failed.
    #[arg(long, default_value_t = 3.0)]
    pub timeout: f64,
    /// iceoryx2 (default) or uds (Unix datagram sockets, the benchmark baseline).
    #[arg(long, default_value = "iceoryx2")]
    pub transport: TransportKind,
    /// Pin this process to these CPUs (comma-separated indices, e.g. `1` or
    /// `0,1`); default: no pinning.
    #[arg(long, value_delimiter = ',')]
    pub cpu: Vec<usize>,
    /// Real time: wall period = dt / rate-scale (1 = real time; 0.5 = half
    /// speed, an easy rate for tests).
    #[arg(long, default_value_t = 1.0)]
    pub rate_scale: f64,
    /// Real time (plant): sleep until this long before each tick, then spin
    /// (yielding) to the deadline [µs].
    #[arg(long, default_value_t = DEFAULT_SPIN_US)]
    pub spin_us: u64,
    /// Real time (plant): seconds without any ActuatorSample after which the
    /// silent peer is reported and the run stops (the plant holds u meanwhile).
    #[arg(long, default_value_t = 0.5)]
    pub grace: f64,
    /// Run SCHED_FIFO at this priority (1..=99); a warning and SCHED_OTHER
    /// where not permitted. Default: SCHED_OTHER.
    #[arg(long)]
    pub fifo: Option<i32>,
    /// Real time (controller, actuator): after each sample, sleep until this
    /// long before the next one is due (its plant stamp + one period), then
    /// wait with --wait. 0 = off (wait with --wait at once) [µs].
    #[arg(long, default_value_t = 0)]
    pub wake_ahead_us: u64,
    /// Do not lock memory (mlockall is on by default in real-time mode; a
    /// warning where not permitted).
    #[arg(long)]
    pub no_mlockall: bool,
    /// Create event notifiers on our publishers even if our own --wait does
    /// not block (needed when a peer waits with `block`; launch.sh sets it).
    #[arg(long)]
    pub events: bool,
    /// Real time (plant): the trace is buffered in memory during the run;
    /// refuse runs longer than this many steps.
    #[arg(long, default_value_t = 5_000_000)]
    pub max_trace_rows: u64,
}

/// Default `--spin-us`: 0, i.e. one absolute clock_nanosleep per tick.
/// Measured with `timer-floor --rate 10000` on the 2-core VM under
/// background load (p50 / p99 tick lateness): spin 0 ≈ 21 µs / 3.0 ms,
/// 10 ≈ 11-20 µs / 5-9 ms, 20 ≈ 30-130 µs / 3.2-3.6 ms, 50 ≈ 730-780 µs /
/// 3.8 ms: the spin phase yields, and a yield on a busy machine gives the
/// CPU away for milliseconds.
pub const DEFAULT_SPIN_US: u64 = 0;

/// The co-simulation mode (SPEC §4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    /// Each step waits for the whole ring: deterministic, as fast as possible.
    #[default]
    Lockstep,
    /// The plant ticks every dt of wall time; a late u_k is a deadline miss.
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

impl ProcArgs {
    /// The scenario overrides of the flags.
    pub fn overrides(&self) -> Overrides {
        Overrides {
            seed: self.seed,
            duration: self.duration,
            noise_scale: self.noise_scale,
            switching: self.switching.clone(),
        }
    }

    /// Load, override and validate the scenario.
    pub fn scenario(&self) -> Result<Scenario, ScenarioError> {
        let mut s = Scenario::load(&self.scenario)?.scenario;
        s.apply_overrides(&self.overrides())?;
        s.validate()?;
        Ok(s)
    }

    /// Check the IPC flags; returns the timeout.
    pub fn check(&self) -> Result<Duration, IpcError> {
        validate_domain(&self.domain)?;
        let flag = |flag: &'static str, message: String| IpcError::Flag { flag, message };
        if !(self.rate_scale.is_finite() && self.rate_scale > 0.0 && self.rate_scale <= 1e6) {
            return Err(flag(
                "--rate-scale",
                format!("{} must be a number in (0, 1e6]", self.rate_scale),
            ));
        }
        if !(self.grace.is_finite() && self.grace > 0.0 && self.grace <= 86_400.0) {
            return Err(flag(
                "--grace",
                format!("{} must be a number of seconds in (0, 86400]", self.grace),
            ));
        }
        if let Some(p) = self.fifo {
            if !(1..=99).contains(&p) {
                return Err(flag("--fifo", format!("{p} must be a priority in 1..=99")));
            }
        }
        if self.spin_us > 1_000_000 {
            return Err(flag(
                "--spin-us",
                format!("{} must be at most 1000000", self.spin_us),
            ));
        }
        if !(self.timeout.is_finite() && self.timeout > 0.0 && self.timeout <= 86_400.0) {
            return Err(IpcError::Flag {
                flag: "--timeout",
                message: format!("{} must be a number of seconds in (0, 86400]", self.timeout),
            });
        }
        Ok(Duration::from_secs_f64(self.timeout))
    }

    /// Apply `--cpu` (sched_setaffinity) if given.
    pub fn pin(&self) -> Result<(), IpcError> {
        pin_to_cpus(&self.cpu)
    }

    /// The IPC options of the flags.
    pub fn ipc_options(&self, role: Role) -> Result<IpcOptions, IpcError> {
        let timeout = self.check()?;
        Ok(IpcOptions {
            role,
            domain: self.domain.clone(),
            wait: self.wait,
            timeout,
            mode: self.mode,
            events: self.events || self.wait.needs_events(),
        })
    }

    /// The real-time hygiene of the flags (mlockall by default in real
    /// time; pinning is applied by [`Self::pin`]).
    pub fn rt_config(&self) -> crate::rt::RtConfig {
        crate::rt::RtConfig {
            cpu: None,
            fifo_priority: self.fifo,
            mlockall: self.mode == Mode::Realtime && !self.no_mlockall,
        }
    }

    /// The wall period of one step in real time: dt / rate-scale [ns].
    pub fn period_ns(&self, dt: f64) -> u64 {
        ((dt / self.rate_scale) * 1e9).round().max(1.0) as u64
    }
}

/// Pin the calling process to `cpus` (no-op if empty).
pub fn pin_to_cpus(cpus: &[usize]) -> Result<(), IpcError> {
    if cpus.is_empty() {
        return Ok(());
    }
    let bad = |m: String| IpcError::Flag {
        flag: "--cpu",
        message: m,
    };
    // SAFETY: cpu_set_t is plain data; CPU_ZERO/CPU_SET only write inside it;
    // sched_setaffinity reads it.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_ZERO(&mut set);
        for &c in cpus {
            if c >= libc::CPU_SETSIZE as usize {
                return Err(bad(format!("CPU {c} out of range")));
            }
            libc::CPU_SET(c, &mut set);
        }
        if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) != 0 {
            return Err(bad(format!(
                "cannot pin to CPUs {cpus:?}: {}",
                std::io::Error::last_os_error()
            )));
        }
    }
    Ok(())
}

/// What a transport needs to know to open ports and wait.
#[derive(Debug, Clone)]
pub struct IpcOptions {
    /// Who we are.
    pub role: Role,
    /// The domain.
    pub domain: String,
    /// The wait strategy.
    pub wait: WaitStrategy,
    /// Timeout for the handshake, connections and every sample.
    pub timeout: Duration,
    /// Lockstep or real time (the buffer and overflow settings differ).
    pub mode: Mode,
    /// Whether our publishers notify an event after each sample (a peer
    /// may block on it).
    pub events: bool,
}

/// Build our Hello for a validated scenario.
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

// ---------------------------------------------------------------------------
// Transport abstraction
// ---------------------------------------------------------------------------

/// A type that can travel on a data link.
pub trait Wire: Pod + ZeroCopySend + Debug {}
impl<T: Pod + ZeroCopySend + Debug> Wire for T {}

/// The sending end of a link.
pub trait Tx<T: Wire> {
    /// Fill a zeroed sample in place (in shared memory for iceoryx2) and
    /// deliver it to every subscriber.
    fn send_with<F: FnOnce(&mut T)>(&mut self, fill: F) -> Result<(), IpcError>;
    /// Wait until every subscriber of the link is connected.
    fn wait_connected(&mut self, timeout: Duration) -> Result<(), IpcError>;
}

/// The receiving end of a link.
pub trait Rx<T: Wire> {
    /// The next sample, if one is there (copied out).
    fn try_recv(&mut self) -> Result<Option<T>, IpcError>;
    /// Block until a sample may be there or `max` has passed (only called by
    /// strategies with a block phase).
    fn block(&mut self, max: Duration) -> Result<(), IpcError>;
    /// Wait until the publisher of the link is connected.
    fn wait_connected(&mut self, timeout: Duration) -> Result<(), IpcError>;
}

/// The two peers of a process, as announced in their Hellos.
#[derive(Debug, Clone, Copy)]
pub struct Peers {
    hellos: [Hello; 2],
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
    fn publisher<T: Wire>(&mut self, link: &'static Link) -> Result<Self::Tx<T>, IpcError>;
    /// Open our subscription to `link`.
    fn subscriber<T: Wire>(&mut self, link: &'static Link) -> Result<Self::Rx<T>, IpcError>;
    /// Exchange Hellos with both peers; call after opening every data port.
    fn handshake(&mut self, me: &Hello) -> Result<Peers, IpcError>;
    /// Transport name for the summary.
    fn name(&self) -> &'static str;
}

/// Check the Hellos of both peers against ours.
pub fn check_peers(me: &Hello, peers: &[Hello; 2]) -> Result<(), IpcError> {
    peers.iter().try_for_each(|p| check_peer(me, p))
}

/// Check one peer's Hello against ours: same protocol, same scenario.
pub fn check_peer(me: &Hello, p: &Hello) -> Result<(), IpcError> {
    let my_role = Role::from_u32(me.role).unwrap_or(Role::Plant);
    let peer = Role::from_u32(p.role).unwrap_or(Role::Plant);
    if p.protocol != me.protocol {
        return Err(IpcError::Protocol {
            me: my_role,
            peer,
            ours: me.protocol,
            theirs: p.protocol,
        });
    }
    if p.fingerprint != me.fingerprint {
        return Err(IpcError::ScenarioMismatch {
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

/// Collects peer Hellos during a handshake; shared by both transports.
#[derive(Debug)]
pub(crate) struct HelloCollector {
    me: Hello,
    my_role: Role,
    seen: [Option<Hello>; 2],
    /// A Hello of this peer arrived (matching or not): it has our Hello
    /// or can still read it, so a refusing process need not wait for it.
    heard: [bool; 2],
    domain: String,
}

impl HelloCollector {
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
    pub(crate) fn add(&mut self, h: &Hello) -> Result<(), IpcError> {
        if h.pid == self.me.pid && h.role == self.me.role {
            return Ok(()); // our own
        }
        let Some(role) = Role::from_u32(h.role) else {
            return Ok(()); // not ours to judge; ignore
        };
        if role == self.my_role {
            return Err(IpcError::DomainBusy {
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
                return Err(IpcError::DomainBusy {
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
    pub(crate) fn heard_all(&self) -> bool {
        self.heard == [true, true]
    }

    /// Peer `i` (index into `Role::peers`) has been heard from.
    pub(crate) fn heard(&self, i: usize) -> bool {
        self.heard[i]
    }

    pub(crate) fn done(&self) -> Option<[Hello; 2]> {
        match self.seen {
            [Some(a), Some(b)] => Some([a, b]),
            _ => None,
        }
    }

    /// Between two polls of a handshake: a stop request or the timeout
    /// (counted from `start`) ends it with its error, else pause 1 ms.
    pub(crate) fn pause(&self, start: Instant, timeout: Duration) -> Result<(), IpcError> {
        if let Some(sig) = stop_requested() {
            return Err(IpcError::Interrupted(sig));
        }
        if start.elapsed() >= timeout {
            return Err(IpcError::HandshakeTimeout {
                missing: self.missing(),
                domain: self.domain.clone(),
                timeout,
            });
        }
        std::thread::sleep(Duration::from_millis(1));
        Ok(())
    }

    fn missing(&self) -> String {
        let peers = self.my_role.peers();
        let names: Vec<&str> = (0..2)
            .filter(|i| self.seen[*i].is_none())
            .map(|i| peers[i].process_name())
            .collect();
        names.join(" and ")
    }
}

// ---------------------------------------------------------------------------
// Waiting
// ---------------------------------------------------------------------------

/// How long a process that refuses a peer keeps its Hello visible, so the
/// peers refuse it too rather than time out.
const HELLO_LINGER: Duration = Duration::from_millis(100);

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
    /// Its pid (0 = unknown: no liveness check).
    pub pid: u32,
    /// The message type, e.g. "ControlSample".
    pub what: &'static str,
    /// The step awaited.
    pub k: u64,
}

impl Waiter {
    /// From the options.
    pub fn new(o: &IpcOptions) -> Self {
        Waiter {
            strategy: o.wait,
            timeout: o.timeout,
        }
    }

    /// Wait for the next sample on `rx`. Fails with [`IpcError::Timeout`]
    /// after the timeout, [`IpcError::PeerDied`] when the peer process is
    /// gone, [`IpcError::Interrupted`] on SIGINT/SIGTERM.
    #[inline]
    pub fn recv<T: Wire, R: Rx<T>>(&self, rx: &mut R, e: Expect) -> Result<T, IpcError> {
        self.recv_within(rx, e, self.timeout)
    }

    /// As [`Self::recv`] with another timeout.
    #[inline]
    pub fn recv_within<T: Wire, R: Rx<T>>(
        &self,
        rx: &mut R,
        e: Expect,
        timeout: Duration,
    ) -> Result<T, IpcError> {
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
    ) -> Result<T, IpcError> {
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
                if let Some(sig) = stop_requested() {
                    return Err(IpcError::Interrupted(sig));
                }
                let now = Instant::now();
                if now.duration_since(last_liveness) >= LIVENESS_EVERY {
                    last_liveness = now;
                    if !process_alive(e.pid) {
                        // One last look: it may have sent before dying.
                        if let Some(v) = rx.try_recv()? {
                            return Ok(v);
                        }
                        return Err(IpcError::PeerDied {
                            peer: e.peer,
                            pid: e.pid,
                            what: e.what,
                            k: e.k,
                        });
                    }
                }
                if now.duration_since(start) >= timeout {
                    return Err(IpcError::Timeout {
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
pub(crate) fn poll_until<F: FnMut() -> Result<bool, IpcError>>(
    timeout: Duration,
    mut cond: F,
    on_timeout: impl FnOnce() -> IpcError,
) -> Result<(), IpcError> {
    let start = Instant::now();
    loop {
        if cond()? {
            return Ok(());
        }
        if let Some(sig) = stop_requested() {
            return Err(IpcError::Interrupted(sig));
        }
        if start.elapsed() >= timeout {
            return Err(on_timeout());
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}

// ---------------------------------------------------------------------------
// iceoryx2
// ---------------------------------------------------------------------------

type IoxService = ipc::Service;

/// Subscriber buffer of the data services: 2 in lockstep (one sample in
/// flight plus an END), [`RT_BUFFER`] in real time.
fn buffer_size(mode: Mode) -> usize {
    match mode {
        Mode::Lockstep => 2,
        Mode::Realtime => RT_BUFFER,
    }
}

/// Subscriber buffer in real time, with safe overflow: a slow peer loses its
/// oldest samples (they are stale anyway) and never blocks the sender.
pub const RT_BUFFER: usize = 4;
type PsFactory<T> =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<IoxService, T, ()>;
type EvFactory = iceoryx2::service::port_factory::event::PortFactory<IoxService>;

/// The iceoryx2 transport: one node per process in the domain's prefix.
#[derive(Debug)]
pub struct Iox {
    opts: IpcOptions,
    hello: Option<HelloPorts>,
    node: iceoryx2::node::Node<IoxService>,
}

/// The hello ports, kept open for the life of the transport.
#[derive(Debug)]
struct HelloPorts {
    _subscriber: iceoryx2::port::subscriber::Subscriber<IoxService, Hello, ()>,
    _publisher: iceoryx2::port::publisher::Publisher<IoxService, Hello, ()>,
    _service: PsFactory<Hello>,
}

fn service_name(s: &'static str, domain: &str) -> Result<ServiceName, IpcError> {
    ServiceName::new(s).map_err(|e| IpcError::Open {
        what: "service",
        service: s,
        domain: domain.to_string(),
        reason: format!("{e:?}"),
    })
}

impl Iox {
    /// Create the node of `opts.role` in `opts.domain`, after removing the
    /// stale resources of dead nodes of that domain.
    pub fn open(opts: &IpcOptions) -> Result<Self, IpcError> {
        validate_domain(&opts.domain)?;
        iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
        let node_err = |reason: String| IpcError::Node {
            domain: opts.domain.clone(),
            reason,
        };
        let mut config = Config::default();
        let prefix = format!("{}{}_", services::DOMAIN_PREFIX, opts.domain);
        config.global.prefix =
            FileName::new(prefix.as_bytes()).map_err(|e| node_err(format!("prefix: {e:?}")))?;
        config.global.node.cleanup_dead_nodes_on_creation = true;
        config.global.node.cleanup_dead_nodes_on_destruction = true;
        config.global.service.cleanup_dead_nodes_on_open = true;
        let name = NodeName::new(opts.role.process_name())
            .map_err(|e| node_err(format!("node name: {e:?}")))?;
        let node = NodeBuilder::new()
            .name(&name)
            .config(&config)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<IoxService>()
            .map_err(|e| node_err(format!("{e:?}")))?;
        // Explicit pass as well (creation already does one): a run after a
        // kill -9 must not trip over the dead node's services.
        let _ = node.try_cleanup_dead_nodes();
        Ok(Iox {
            opts: opts.clone(),
            hello: None,
            node,
        })
    }

    fn open_err(&self, what: &'static str, service: &'static str, reason: String) -> IpcError {
        IpcError::Open {
            what,
            service,
            domain: self.opts.domain.clone(),
            reason,
        }
    }

    fn data_service<T: Wire>(&self, link: &'static Link) -> Result<PsFactory<T>, IpcError> {
        let name = service_name(link.service, &self.opts.domain)?;
        let realtime = self.opts.mode == Mode::Realtime;
        self.node
            .service_builder(&name)
            .publish_subscribe::<T>()
            .enable_safe_overflow(realtime)
            .history_size(0)
            .subscriber_max_buffer_size(buffer_size(self.opts.mode))
            .subscriber_max_borrowed_samples(1)
            .max_publishers(1)
            .max_subscribers(link.subscribers.len())
            .max_nodes(8)
            .open_or_create()
            .map_err(|e| self.open_err("service", link.service, format!("{e:?}")))
    }

    fn event_service(&self, link: &'static Link) -> Result<EvFactory, IpcError> {
        let name = format!("{}/event", link.service);
        let sn = ServiceName::new(&name)
            .map_err(|e| self.open_err("event service", link.service, format!("{e:?}")))?;
        self.node
            .service_builder(&sn)
            .event()
            .max_notifiers(1)
            .max_listeners(link.subscribers.len())
            .max_nodes(8)
            .open_or_create()
            .map_err(|e| self.open_err("event service", link.service, format!("{e:?}")))
    }
}

/// iceoryx2 sending end.
#[derive(Debug)]
pub struct IoxTx<T: Wire> {
    service: PsFactory<T>,
    publisher: iceoryx2::port::publisher::Publisher<IoxService, T, ()>,
    notifier: Option<iceoryx2::port::notifier::Notifier<IoxService>>,
    _event: Option<EvFactory>,
    link: &'static Link,
}

/// iceoryx2 receiving end.
#[derive(Debug)]
pub struct IoxRx<T: Wire> {
    service: PsFactory<T>,
    subscriber: iceoryx2::port::subscriber::Subscriber<IoxService, T, ()>,
    listener: Option<iceoryx2::port::listener::Listener<IoxService>>,
    _event: Option<EvFactory>,
    link: &'static Link,
}

impl<T: Wire> Tx<T> for IoxTx<T> {
    #[inline]
    fn send_with<F: FnOnce(&mut T)>(&mut self, fill: F) -> Result<(), IpcError> {
        let service = self.link.service;
        let err = |op: &'static str, reason: String| IpcError::Transport {
            op,
            service,
            reason,
        };
        let publisher = &self.publisher;
        let mut sample = match ipc_scope(|| publisher.loan_uninit()) {
            Ok(s) => s,
            Err(e) => return Err(err("loan", format!("{e:?}"))),
        };
        let slot = sample.payload_mut().write(T::zeroed());
        fill(slot);
        // SAFETY: the payload was fully written by `write` above.
        let sample = unsafe { sample.assume_init() };
        if let Err(e) = ipc_scope(|| sample.send()) {
            return Err(err("send", format!("{e:?}")));
        }
        if let Some(n) = &self.notifier {
            if let Err(e) = ipc_scope(|| n.notify()) {
                return Err(err("notify", format!("{e:?}")));
            }
        }
        Ok(())
    }

    fn wait_connected(&mut self, timeout: Duration) -> Result<(), IpcError> {
        let want = self.link.subscribers.len();
        let service = &self.service;
        let link = self.link;
        poll_until(
            timeout,
            || Ok(service.dynamic_config().number_of_subscribers() >= want),
            || IpcError::ConnectTimeout {
                peer: link.subscribers[0],
                service: link.service,
                timeout,
            },
        )?;
        self.publisher
            .update_connections()
            .map_err(|e| IpcError::Transport {
                op: "connect",
                service: link.service,
                reason: format!("{e:?}"),
            })
    }
}

impl<T: Wire> Rx<T> for IoxRx<T> {
    #[inline]
    fn try_recv(&mut self) -> Result<Option<T>, IpcError> {
        let subscriber = &self.subscriber;
        match ipc_scope(|| subscriber.receive().map(|o| o.map(|s| *s.payload()))) {
            Ok(Some(v)) => Ok(Some(v)),
            Ok(None) => Ok(None),
            Err(e) => Err(IpcError::Transport {
                op: "receive",
                service: self.link.service,
                reason: format!("{e:?}"),
            }),
        }
    }

    fn block(&mut self, max: Duration) -> Result<(), IpcError> {
        match &self.listener {
            Some(l) => l
                .timed_wait(|_| {}, max)
                .map(|_| ())
                .map_err(|e| IpcError::Transport {
                    op: "wait",
                    service: self.link.service,
                    reason: format!("{e:?}"),
                }),
            None => {
                std::thread::sleep(max.min(Duration::from_micros(50)));
                Ok(())
            }
        }
    }

    fn wait_connected(&mut self, timeout: Duration) -> Result<(), IpcError> {
        let service = &self.service;
        let link = self.link;
        poll_until(
            timeout,
            || Ok(service.dynamic_config().number_of_publishers() >= 1),
            || IpcError::ConnectTimeout {
                peer: link.publisher,
                service: link.service,
                timeout,
            },
        )
    }
}

impl Transport for Iox {
    type Tx<T: Wire> = IoxTx<T>;
    type Rx<T: Wire> = IoxRx<T>;

    fn publisher<T: Wire>(&mut self, link: &'static Link) -> Result<IoxTx<T>, IpcError> {
        let service = self.data_service::<T>(link)?;
        let timeout = self.opts.timeout;
        let strategy = match self.opts.mode {
            Mode::Lockstep => iceoryx2::prelude::BackpressureStrategy::RetryUntilDelivered,
            // Never wait for a slow subscriber: safe overflow replaces its
            // oldest sample (the strategy only applies without overflow).
            Mode::Realtime => iceoryx2::prelude::BackpressureStrategy::DiscardData,
        };
        let publisher = service
            .publisher_builder()
            .max_loaned_samples(1)
            .backpressure_strategy(strategy)
            .set_backpressure_handler(move |info: &iceoryx2::port::BackpressureInfo| {
                if info.elapsed_time >= timeout {
                    iceoryx2::port::BackpressureAction::DiscardDataAndFail
                } else {
                    iceoryx2::port::BackpressureAction::Retry
                }
            })
            .create()
            .map_err(|e| match e {
                iceoryx2::port::publisher::PublisherCreateError::ExceedsMaxSupportedPublishers => {
                    IpcError::DomainBusy {
                        domain: self.opts.domain.clone(),
                        role: self.opts.role,
                        pid: 0,
                    }
                }
                e => self.open_err("publisher", link.service, format!("{e:?}")),
            })?;
        let (notifier, event) = if self.opts.events {
            let ev = self.event_service(link)?;
            let n = ev
                .notifier_builder()
                .create()
                .map_err(|e| self.open_err("notifier", link.service, format!("{e:?}")))?;
            (Some(n), Some(ev))
        } else {
            (None, None)
        };
        Ok(IoxTx {
            service,
            publisher,
            notifier,
            _event: event,
            link,
        })
    }

    fn subscriber<T: Wire>(&mut self, link: &'static Link) -> Result<IoxRx<T>, IpcError> {
        let service = self.data_service::<T>(link)?;
        let subscriber = service
            .subscriber_builder()
            .buffer_size(buffer_size(self.opts.mode))
            .create()
            .map_err(|e| match e {
                iceoryx2::port::subscriber::SubscriberCreateError::ExceedsMaxSupportedSubscribers => {
                    IpcError::DomainBusy {
                        domain: self.opts.domain.clone(),
                        role: self.opts.role,
                        pid: 0,
                    }
                }
                e => self.open_err("subscriber", link.service, format!("{e:?}")),
            })?;
        let (listener, event) = if self.opts.wait.needs_events() {
            let ev = self.event_service(link)?;
            let l = ev
                .listener_builder()
                .create()
                .map_err(|e| self.open_err("listener", link.service, format!("{e:?}")))?;
            (Some(l), Some(ev))
        } else {
            (None, None)
        };
        Ok(IoxRx {
            service,
            subscriber,
            listener,
            _event: event,
            link,
        })
    }

    fn handshake(&mut self, me: &Hello) -> Result<Peers, IpcError> {
        let name = service_name(services::HELLO, &self.opts.domain)?;
        let service = self
            .node
            .service_builder(&name)
            .publish_subscribe::<Hello>()
            .enable_safe_overflow(true)
            .history_size(1)
            .subscriber_max_buffer_size(4)
            .max_publishers(4)
            .max_subscribers(4)
            .max_nodes(8)
            .open_or_create()
            .map_err(|e| self.open_err("service", services::HELLO, format!("{e:?}")))?;
        let subscriber = service
            .subscriber_builder()
            .buffer_size(4)
            .history_request(1)
            .create()
            .map_err(|e| self.open_err("subscriber", services::HELLO, format!("{e:?}")))?;
        let publisher = service
            .publisher_builder()
            .create()
            .map_err(|e| self.open_err("publisher", services::HELLO, format!("{e:?}")))?;
        let tr = |op: &'static str, reason: String| IpcError::Transport {
            op,
            service: services::HELLO,
            reason,
        };
        publisher
            .send_copy(*me)
            .map_err(|e| tr("send", format!("{e:?}")))?;
        let mut col = HelloCollector::new(me, &self.opts.domain);
        let timeout = self.opts.timeout;
        let start = Instant::now();
        let peers = loop {
            // Deliver our Hello (history) to subscribers that joined since.
            publisher
                .update_connections()
                .map_err(|e| tr("connect", format!("{e:?}")))?;
            while let Some(s) = subscriber
                .receive()
                .map_err(|e| tr("receive", format!("{e:?}")))?
            {
                if let Err(e) = col.add(s.payload()) {
                    // Let the peers see our Hello too, so that every process
                    // reports the mismatch (not a timeout) -- including a
                    // peer that has not started yet: wait (up to the
                    // timeout) until both peers have been heard from, so
                    // their subscribers exist and get our Hello's history.
                    drop(s);
                    while !col.heard_all() && start.elapsed() < timeout {
                        if stop_requested().is_some() {
                            break;
                        }
                        let _ = publisher.update_connections();
                        while let Ok(Some(s)) = subscriber.receive() {
                            let _ = col.add(s.payload());
                        }
                        std::thread::sleep(Duration::from_millis(2));
                    }
                    let linger = Instant::now();
                    while linger.elapsed() < HELLO_LINGER {
                        let _ = publisher.update_connections();
                        std::thread::sleep(Duration::from_millis(2));
                    }
                    return Err(e);
                }
            }
            if let Some(p) = col.done() {
                break p;
            }
            col.pause(start, timeout)?;
        };
        check_peers(me, &peers)?;
        // Both peers' subscribers exist now (they are created before their
        // Hello is sent): make sure our Hello reaches them. The hello ports
        // stay open until this transport is dropped, so a slower peer can
        // still read our Hello.
        publisher
            .update_connections()
            .map_err(|e| tr("connect", format!("{e:?}")))?;
        self.hello = Some(HelloPorts {
            _subscriber: subscriber,
            _publisher: publisher,
            _service: service,
        });
        Ok(Peers { hellos: peers })
    }

    fn name(&self) -> &'static str {
        "iceoryx2"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn process_alive_sees_itself_and_not_a_missing_pid() {
        assert!(process_alive(std::process::id()));
        assert!(process_alive(0));
        // pid_max is at most 2^22 on Linux: this pid cannot exist
        assert!(!process_alive(4_194_304 + 17));
    }

    fn w(s: &str) -> WaitStrategy {
        s.parse().unwrap_or_else(|e| panic!("{s}: {e}"))
    }

    #[test]
    fn wait_strategy_syntax() {
        assert_eq!(w(DEFAULT_WAIT), WaitStrategy::default());
        let y = w("yield");
        assert_eq!((y.spins, y.yield_phase, y.block), (0, true, false));
        let sy = w("spin:20,yield");
        assert_eq!((sy.spins, sy.yields), (20, u64::MAX));
        let s = w("spin");
        assert_eq!((s.spins, s.yield_phase, s.block), (0, false, false));
        let b = w("spin:5,yield:7,block");
        assert_eq!((b.spins, b.yields, b.block), (5, 7, true));
        assert!(w("block").block);
        for bad in [
            "",
            "yield,spin",
            "spin:5",
            "wait",
            "block:3",
            "spin:x,yield",
        ] {
            assert!(bad.parse::<WaitStrategy>().is_err(), "{bad}");
        }
        for s in [
            "yield",
            "spin:20,yield",
            "spin",
            "block",
            "spin:5,yield:7,block",
        ] {
            assert_eq!(w(&w(s).to_string()), w(s), "{s}");
        }
    }

    #[test]
    fn domains() {
        assert!(validate_domain("run-1_a.b").is_ok());
        for bad in ["", "a/b", "a b", &"x".repeat(65)] {
            assert!(validate_domain(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn hello_collector_refuses_duplicates_and_mismatches() {
        let mut me = Hello::zeroed();
        me.protocol = PROTOCOL_VERSION;
        me.role = Role::Plant as u32;
        me.pid = 10;
        me.fingerprint = 42;
        let mut c = HelloCollector::new(&me, "d");
        assert!(c.add(&me).is_ok()); // our own
        let mut ctrl = me;
        ctrl.role = Role::Ctrl as u32;
        ctrl.pid = 11;
        assert!(c.add(&ctrl).is_ok());
        assert_eq!(c.missing(), "hysteresis-proc");
        let mut other_plant = me;
        other_plant.pid = 12;
        assert!(matches!(
            c.add(&other_plant),
            Err(IpcError::DomainBusy { .. })
        ));
        let mut act = me;
        act.role = Role::Actuator as u32;
        act.pid = 13;
        act.fingerprint = 43;
        let e = c.add(&act).expect_err("mismatch");
        assert!(e.to_string().starts_with("scenario mismatch"), "{e}");
    }

    #[test]
    fn abort_flags_carry_the_fault() {
        let e = IpcError::PeerDied {
            peer: Role::Actuator,
            pid: 1,
            what: "x",
            k: 3,
        };
        let fl = e.abort_flags(Role::Plant);
        let back = IpcError::from_abort(Role::Plant, 3, fl);
        assert_eq!(back.fault(Role::Ctrl), Role::Actuator);
        assert!(
            back.to_string().contains("hysteresis-proc failed"),
            "{back}"
        );
        let i = IpcError::Interrupted(2).abort_flags(Role::Ctrl);
        assert!(matches!(
            IpcError::from_abort(Role::Ctrl, 0, i),
            IpcError::PeerAborted {
                interrupted: true,
                fault: Some(Role::Ctrl),
                ..
            }
        ));
    }
}
