//! Adaptive fuzzy backstepping controller with a Nussbaum gain (SPEC §3) as a
//! pure model.
//!
//! STUB: the API is fixed; the bodies are being written.

use shared_types::{Scenario, MAX_ORDER};

/// Output of one controller sample (all values at step k).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlOut {
    /// y_d(t_k).
    pub yd: f64,
    /// z_{i,k}, i = 1..n (rest zero).
    pub z: [f64; MAX_ORDER],
    /// θ̂_{i,k}: the estimates used at step k (before the update).
    pub theta: [f64; MAX_ORDER],
    /// ι_k: the Nussbaum argument used at step k (before the update).
    pub iota: f64,
    /// v̄_k.
    pub vbar: f64,
    /// v_k = N(ι_k) v̄_k + v₀.
    pub v: f64,
}

/// Errors of the controller model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CtrlError {
    /// A parameter is out of range or of the wrong length.
    #[error("controller parameter {name}: {why}")]
    InvalidParam {
        /// Parameter name.
        name: &'static str,
        /// What is wrong.
        why: String,
    },
}

/// The controller.
#[derive(Debug, Clone)]
pub struct Controller {
    _n: usize,
}

impl Controller {
    /// Build from a validated scenario.
    pub fn from_scenario(s: &Scenario) -> Result<Self, CtrlError> {
        Ok(Controller { _n: s.order() })
    }

    /// One sample: from x_k at t_k compute v_k (and the record), then update
    /// θ̂ and ι to step k+1 (SPEC §3 per-sample order).
    pub fn step(&mut self, t: f64, x: &[f64]) -> ControlOut {
        let _ = (t, x);
        unimplemented!("Controller::step")
    }
}
