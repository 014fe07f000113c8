//! cosim's integration tests in one binary (one link, not six): `cosim
//! sim` and its pinned reference, the linear-PD scenario, `cosim mc`,
//! `cosim plot`, a run's folder and `cosim sweep`. `alloc.rs` is a
//! binary of its own: it counts this process's allocations.

#[path = "../common/mod.rs"]
mod common;
mod linear_pd;
mod mc;
mod plot;
mod reference;
mod run_folder;
mod sweep;
