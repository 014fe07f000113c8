//! The user's command line over the co-simulation: the in-process run
//! ([`sim`]), the supervisor of the three processes ([`launch`]), the
//! benchmark ([`bench`](mod@bench)), the Monte Carlo ([`mc`]) and the latency sweep
//! over it ([`sweep`]), the figures ([`plot`]), and the live tap on a
//! running run (`top`, with the `top` feature).

pub mod bench;
pub mod launch;
pub mod mc;
pub mod plot;
pub mod sim;
pub mod sweep;
#[cfg(feature = "top")]
pub mod top;

pub use sim::{run_in_process, Next, RunOutcome, Simulation};

use shared_types::{Overrides, ScenarioError, Valid};

/// Load a scenario by built-in name or path, apply the command-line
/// overrides, and validate it (shared_types' one way, re-exported).
pub fn load_scenario(name_or_path: &str, o: &Overrides) -> Result<Valid, ScenarioError> {
    shared_types::scenario::load(name_or_path, o)
}
