//! The plant side of the co-simulation: the world every mode steps the same
//! way, and (feature `process`) the `plant-proc` node.
//!
//! Models (pure: no IPC, clocks or files): [`plant`] — the switched Itô
//! plant and its integrators; [`expr`] — its compiled expressions;
//! [`noise`] and [`switching`] — the seeded ΔW_k and σ_k streams (the
//! normal draws: `normal.rs`); [`latency`] — when samples reach the plant.
//! Every transcendental function is the `libm` crate's (docs/MODEL.md,
//! "The math library"). [`world`] composes them into
//! the one step of docs/MODEL.md that `cosim sim`, the lockstep loop and
//! the real-time loop share. [`node`] is the process: ports, the two loops,
//! the record.

pub mod expr;
pub mod latency;
pub mod noise;
mod normal;
pub mod plant;
pub mod switching;
pub mod world;

#[cfg(feature = "process")]
pub mod node;

pub use expr::{CompiledExpr, MAX_SLOTS};
pub use latency::{LatencyModel, Skip};
pub use noise::{NoiseStream, LATENCY_STREAM, NOISE_STREAM, SEED_MIX, SWITCH_STREAM};
pub use plant::{Plant, PlantError};
pub use switching::{Switching, SWITCH_TOLERANCE};
pub use world::{Begun, World, WorldConfig, WorldError};
