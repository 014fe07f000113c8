//! The `hysteresis-proc` node: the actuator stage ([`crate::ActStage`])
//! served by the runtime's stage loop ([`shared_types::runtime::stage`])
//! over the transport of the flags.

pub use crate::ActStage;
use shared_types::runtime::process::{Context, Finish};
use shared_types::runtime::stage;
use shared_types::runtime::{CommonArgs, NodeError, PeerArgs};

/// The process: load the scenario, build the actuator, serve.
pub fn main(c: &CommonArgs, p: &PeerArgs, ctx: &Context) -> Result<Finish, NodeError> {
    let s = c.scenario.load()?;
    stage::serve(
        c,
        p,
        ctx,
        &s,
        ActStage::from_scenario(&s),
        "control samples",
    )
}
