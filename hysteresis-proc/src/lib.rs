//! Bouc–Wen hysteresis actuator (SPEC §2) as a pure model.
//!
//! u = H(v) = μ1 v + μ2 ς,  dς = dv − β|ς|^{n−1}ς|dv| − χ|ς|^n dv,  ς(0) = 0.
//!
//! STUB: the API is fixed; the bodies are being written.

use shared_types::Scenario;

/// Parameters (symbols of SPEC §2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoucWenParams {
    /// μ1: linear gain on v.
    pub mu1: f64,
    /// μ2: gain on ς.
    pub mu2: f64,
    /// β: shape parameter of the |dv| term.
    pub beta: f64,
    /// χ: shape parameter of the dv term.
    pub chi: f64,
    /// n ≥ 1: exponent.
    pub n: f64,
    /// Cap on RK4 pieces per sample increment.
    pub max_pieces: u32,
    /// v_{−1}: the input before the first sample (= v₀ of the controller).
    pub v_init: f64,
}

impl BoucWenParams {
    /// From `[actuator]` (and `controller.v0` for v_{−1}).
    pub fn from_scenario(s: &Scenario) -> Self {
        let a = &s.actuator;
        BoucWenParams {
            mu1: a.mu1,
            mu2: a.mu2,
            beta: a.beta,
            chi: a.chi,
            n: a.n,
            max_pieces: a.max_pieces,
            v_init: s.controller.v0,
        }
    }
}

/// Output of one sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ActuatorOut {
    /// u_k = μ1 v_k + μ2 ς_k.
    pub u: f64,
    /// ς_k.
    pub varsigma: f64,
}

/// Errors of the actuator model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BoucWenError {
    /// A parameter is out of range.
    #[error("Bouc-Wen parameter {name} = {value}: {why}")]
    InvalidParam {
        /// Parameter name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is wrong.
        why: &'static str,
    },
    /// v_k (hence Δv) is NaN or infinite.
    #[error("Bouc-Wen input v = {v} is not finite")]
    NonFinite {
        /// The offending input.
        v: f64,
    },
}

/// The Bouc–Wen model state.
#[derive(Debug, Clone)]
pub struct BoucWen {
    p: BoucWenParams,
    varsigma: f64,
    v_prev: f64,
    bound: f64,
    cap_hits: u64,
}

impl BoucWen {
    /// New model with ς = 0 and v_{−1} = `p.v_init`.
    pub fn new(p: BoucWenParams) -> Result<Self, BoucWenError> {
        let bound = (1.0 / (p.beta + p.chi)).powf(1.0 / p.n);
        Ok(BoucWen {
            p,
            varsigma: 0.0,
            v_prev: p.v_init,
            bound,
            cap_hits: 0,
        })
    }

    /// One sample: integrate ς along Δv = v − v_prev, return u and ς.
    pub fn step(&mut self, v: f64) -> Result<ActuatorOut, BoucWenError> {
        let _ = v;
        unimplemented!("BoucWen::step")
    }

    /// The bound (1/(β+χ))^{1/n} on |ς|.
    pub fn bound(&self) -> f64 {
        self.bound
    }

    /// How many samples hit the piece cap.
    pub fn cap_hits(&self) -> u64 {
        self.cap_hits
    }

    /// Current ς.
    pub fn varsigma(&self) -> f64 {
        self.varsigma
    }
}
