//! The plant side of the co-simulation: the world every mode steps the same
//! way, and (feature `process`) the `plant-proc` node.
//!
//! Models (pure: no IPC, clocks or files): [`plant`] — the switched Itô
//! plant and its integrators; [`expr`] — its compiled expressions;
//! [`noise`] and [`switching`] — the seeded ΔW_k and σ_k streams (the
//! normal draws: `normal.rs`, the uniform ones: `uniform.rs`); [`latency`]
//! — when samples reach the plant.
//! Every transcendental function is the `libm` crate's (docs/MODEL.md,
//! "The math library"). [`world`] composes them into the one step of
//! docs/MODEL.md, and [`engine`] is the one loop around it that `cosim
//! sim`, lockstep and real time share (only the way the ring is closed and
//! the clock differ). [`node`] is the process: its ports, its lockstep and
//! real-time peers, the run's outcome.

pub mod engine;
pub mod expr;
pub mod latency;
pub mod noise;
mod normal;
pub mod plant;
pub mod switching;
mod uniform;
pub mod world;

#[cfg(feature = "process")]
pub mod node;

pub use expr::{CompiledExpr, MAX_SLOTS};
pub use latency::{LatencyModel, Skip};
pub use noise::{NoiseStream, LATENCY_STREAM, NOISE_STREAM, SEED_MIX, SWITCH_STREAM};
pub use plant::{Plant, PlantError};
pub use switching::{Switching, SWITCH_TOLERANCE};
pub use world::{Begun, Steps, World, WorldConfig, WorldError};
