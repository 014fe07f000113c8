//! `foreign-peer` (used by the fault tests): a process that is not one of
//! the three but opens the controller's data service of a domain, the way
//! a stale build or another program would, with a payload the three do not
//! use: `--payload size` declares a `ControlSample` of the same type name
//! and another size, `--payload name` one of the same layout under another
//! type name. It creates the service with the attributes the three use in
//! lockstep, prints `ready` once it exists, and holds it until its stdin
//! closes (so it never outlives the test that started it).
//!
//! Exit codes: 0 after stdin closed, 1 if the service cannot be created
//! (one line), 2 on a flag clap rejects.

use clap::{Parser, ValueEnum};
use iceoryx2::prelude::{
    ipc, FileName, NodeBuilder, NodeName, SemanticString as _, ServiceName, SignalHandlingMode,
};
use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;
use shared_types::services::{self, Link, CONTROL, LINKS};
use shared_types::wire::ControlSample;
use std::io::{Read, Write};
use std::process::ExitCode;

/// `ControlSample` under its own type name, one word longer.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("cosim::ControlSample.v3")]
struct Longer {
    sample: ControlSample,
    extra: f64,
}

/// `ControlSample`'s layout under another type name.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("foreign::ControlSample.v3")]
struct Renamed {
    sample: ControlSample,
}

/// How the payload differs from the three's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Payload {
    /// The same type name, another size.
    Size,
    /// The same size, another type name.
    Name,
}

/// A foreign process on the controller's data service of a domain.
#[derive(Parser, Debug)]
#[command(name = "foreign-peer")]
struct Args {
    /// The domain of the run.
    #[arg(long)]
    domain: String,
    /// How the payload differs.
    #[arg(long, value_enum)]
    payload: Payload,
}

fn control_link() -> &'static Link {
    LINKS
        .iter()
        .find(|l| l.service == CONTROL)
        .unwrap_or_else(|| unreachable!("CONTROL is a link"))
}

/// Create the service with payload `T` and hold it until stdin closes.
fn hold<T: ZeroCopySend + std::fmt::Debug>(domain: &str) -> Result<(), String> {
    let mut config = iceoryx2::prelude::Config::default();
    let prefix = format!("{}{domain}_", services::DOMAIN_PREFIX);
    config.global.prefix =
        FileName::new(prefix.as_bytes()).map_err(|e| format!("prefix `{prefix}`: {e:?}"))?;
    let root = services::iceoryx2_root();
    config.global.set_root_path(
        &iceoryx2::prelude::Path::new(root.as_bytes())
            .map_err(|e| format!("root path {root}: {e:?}"))?,
    );
    config.global.node.cleanup_dead_nodes_on_destruction = true;
    let name = NodeName::new("foreign-peer").map_err(|e| format!("node name: {e:?}"))?;
    let node = NodeBuilder::new()
        .name(&name)
        .config(&config)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| format!("node in domain `{domain}`: {e:?}"))?;
    let link = control_link();
    let service_name =
        ServiceName::new(link.service).map_err(|e| format!("service name: {e:?}"))?;
    // The attributes of the three in lockstep (`transport/iox.rs`), so
    // that only the payload differs.
    let _service = node
        .service_builder(&service_name)
        .publish_subscribe::<T>()
        .enable_safe_overflow(false)
        .history_size(0)
        .subscriber_max_buffer_size(2)
        .subscriber_max_borrowed_samples(1)
        .max_publishers(1)
        .max_subscribers(link.subscribers.len())
        .max_nodes(8)
        .create()
        .map_err(|e| format!("cannot create `{}`: {e:?}", link.service))?;
    let mut out = std::io::stdout().lock();
    writeln!(out, "ready").map_err(|e| format!("stdout: {e}"))?;
    out.flush().map_err(|e| format!("stdout: {e}"))?;
    let mut sink = Vec::new();
    let _ = std::io::stdin().read_to_end(&mut sink);
    Ok(())
}

fn main() -> ExitCode {
    let a = Args::parse();
    let held = match a.payload {
        Payload::Size => hold::<Longer>(&a.domain),
        Payload::Name => hold::<Renamed>(&a.domain),
    };
    match held {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("foreign-peer: {e}");
            ExitCode::FAILURE
        }
    }
}
