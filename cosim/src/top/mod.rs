//! `cosim top`: a live view of a running run from outside it. Once a
//! second it prints one line: simulated time, steps per second, the
//! real-time factor, the misses and the loop latency p50/p99 of that
//! second, σ and the last x, v and u. It joins a run at any time (or
//! waits for one), leaves at any time (Ctrl-C, exit 0), and ends by itself
//! when the run does. It reads through the spare subscriber slot of each
//! data service and never publishes, so the run neither knows it is there
//! nor waits for it. Data path: the run's three data services →
//! [`shared_types::runtime::transport::tap::Tap`] → `Window` → a
//! `Figures` line on stdout.

mod window;

pub(crate) use window::Window;

use shared_types::runtime::transport::tap::{domains_in_use, Tap, Tapped};
use shared_types::runtime::NodeError;
use std::io::Write;
use std::time::{Duration, Instant};

/// Why `cosim top` could not watch.
#[derive(Debug, thiserror::Error)]
pub enum TopError {
    /// No `--domain` and no domain has iceoryx2 files.
    #[error("no run to watch: no domain has iceoryx2 files in {root} (start one with cosim launch, or give --domain)")]
    NoRun {
        /// The iceoryx2 root folder.
        root: String,
    },
    /// No `--domain` and several domains have files.
    #[error("several domains have iceoryx2 files: {}; give one with --domain", .0.join(", "))]
    Several(Vec<String>),
    /// The tap could not join or read.
    #[error(transparent)]
    Node(#[from] NodeError),
    /// stdout is gone.
    #[error("cannot write: {0}")]
    Write(#[from] std::io::Error),
}

/// The node name of the tap in the domain.
pub(crate) const TAP_NODE: &str = "cosim-top";

/// Which domain to watch: `given`, or the one domain in use.
pub fn pick_domain(given: Option<&str>) -> Result<String, TopError> {
    if let Some(d) = given {
        return Ok(d.to_string());
    }
    let mut all = domains_in_use();
    match all.len() {
        0 => Err(TopError::NoRun {
            root: shared_types::services::iceoryx2_root(),
        }),
        1 => Ok(all.remove(0)),
        _ => Err(TopError::Several(all)),
    }
}

/// Watch `domain`, one line per `every`, until the run ends or Ctrl-C.
pub fn watch(domain: &str, every: Duration, out: &mut impl Write) -> Result<u8, TopError> {
    use shared_types::runtime::signals::{install_signal_handlers, stop_requested};
    install_signal_handlers();
    let mut said_waiting = false;
    let tap = loop {
        if stop_requested().is_some() {
            return Ok(0);
        }
        match Tap::join(domain, TAP_NODE)? {
            Some(t) => break t,
            None => {
                if !said_waiting {
                    eprintln!("cosim top: waiting for a run in domain {domain}");
                    said_waiting = true;
                }
                std::thread::sleep(Duration::from_millis(100));
            }
        }
    };
    let lockstep = tap.lockstep();
    writeln!(
        out,
        "cosim top: watching domain {domain} ({})",
        if lockstep { "lockstep" } else { "real time" }
    )?;
    let mut w = Window::new(lockstep);
    let mut next = Instant::now() + every;
    loop {
        let mut ended = false;
        tap.drain(|s| match s {
            Tapped::Plant(p) => {
                ended |= p.header.is_end();
                w.plant(&p);
            }
            Tapped::Control(c) => w.control(&c),
            Tapped::Actuator(a) => w.actuator(&a),
        })?;
        let gone = ended || !tap.plant_is_there();
        if gone || Instant::now() >= next {
            if let Some(f) = w.close() {
                writeln!(out, "{f}")?;
                out.flush()?;
            }
            next += every;
        }
        if gone {
            writeln!(out, "cosim top: the run in domain {domain} ended")?;
            return Ok(0);
        }
        if stop_requested().is_some() {
            return Ok(0);
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}
