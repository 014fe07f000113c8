//! plant-proc's integration tests in one binary (one link, not five):
//! the integrators' convergence, the compiled expressions, the noise and
//! switching streams, and the world's step.

mod convergence;
mod expressions;
mod noise;
mod switching;
mod world;
