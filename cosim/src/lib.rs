//! In-process work on the co-simulation: the reference run (`sim`).

pub mod mc;
pub mod plot;
pub mod sim;

pub use sim::{run_in_process, BuildError, RunOutcome, Simulation, StepEnd};

use shared_types::{Overrides, Scenario};

/// Load a scenario by built-in name or path, apply the command-line
/// overrides, and validate it: the one way every front end gets a scenario.
pub fn load_scenario(
    name_or_path: &str,
    o: &Overrides,
) -> Result<Scenario, shared_types::ScenarioError> {
    let mut s = Scenario::load(name_or_path)?.scenario;
    s.apply_overrides(o)?;
    s.validate()?;
    Ok(s)
}
