//! The `ctrl-proc` node: the controller stage ([`crate::CtrlStage`]) served
//! by the runtime's stage loop ([`shared_types::runtime::stage`]) over the
//! transport of the flags.

pub use crate::CtrlStage;
use shared_types::runtime::process::{Context, Finish};
use shared_types::runtime::stage;
use shared_types::runtime::{CommonArgs, NodeError, PeerArgs};

/// The process: load the scenario, build the controller, serve.
pub fn main(c: &CommonArgs, p: &PeerArgs, ctx: &Context) -> Result<Finish, NodeError> {
    let s = c.scenario.load()?;
    stage::serve(c, p, ctx, &s, CtrlStage::from_scenario(&s), "plant samples")
}
