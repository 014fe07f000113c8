//! The fuzz targets, one module each: its input generator (`input`) and
//! the check of one input (`run`, which panics on a failure).

pub mod expr;
pub mod figures;
pub mod latency;
pub mod plot;
pub mod recover;
pub mod scenario;
pub mod switching;
