//! The stochastic switched pure-feedback plant (SPEC §1) as a pure model,
//! with its seeded noise and switching streams.
//!
//! STUB: the API is fixed; the bodies are being written.

use shared_types::scenario::SwitchingSpec;
use shared_types::Scenario;

/// Errors of the plant model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// An expression that does not compile (field path, message).
    #[error("scenario field `{field}`: {message}")]
    Expression {
        /// e.g. `plant.modes[2].psi[1]`.
        field: String,
        /// What is wrong.
        message: String,
    },
}

/// The plant: compiled f, g, ψ (and ∂ψ/∂x for Milstein) of every mode.
#[derive(Debug)]
pub struct Plant {
    n: usize,
}

impl Plant {
    /// Compile the plant of a validated scenario (dt, noise scale and
    /// integrator come from `[sim]`).
    pub fn from_scenario(s: &Scenario) -> Result<Self, PlantError> {
        Ok(Plant { n: s.order() })
    }

    /// Order n.
    pub fn order(&self) -> usize {
        self.n
    }

    /// x ← x_{k+1} = EM/Milstein(x_k, u_k, σ_k, ΔW_k). `mode` is 1-based.
    pub fn step(&mut self, x: &mut [f64], u: f64, mode: u32, dw: f64) {
        let _ = (x, u, mode, dw);
        unimplemented!("Plant::step")
    }
}

/// The Brownian increments ΔW_k ~ N(0, dt), from their own seeded stream.
#[derive(Debug, Clone)]
pub struct NoiseStream {
    _dt: f64,
}

impl NoiseStream {
    /// Stream for (seed, dt).
    pub fn new(seed: u64, dt: f64) -> Self {
        let _ = seed;
        NoiseStream { _dt: dt }
    }

    /// Next ΔW_k.
    pub fn next_dw(&mut self) -> f64 {
        unimplemented!("NoiseStream::next_dw")
    }
}

/// The switching signal σ_k, from its own seeded stream.
#[derive(Debug, Clone)]
pub struct Switching {
    _m: usize,
}

impl Switching {
    /// Signal for a validated spec, m modes, seed and step dt.
    pub fn new(spec: &SwitchingSpec, m: usize, seed: u64, dt: f64) -> Self {
        let _ = (spec, seed, dt);
        Switching { _m: m }
    }

    /// σ_k (1-based); call with k = 0, 1, 2, … in order.
    pub fn mode(&mut self, k: u64) -> u32 {
        let _ = k;
        unimplemented!("Switching::mode")
    }
}
