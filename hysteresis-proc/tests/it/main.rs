//! hysteresis-proc's integration tests in one binary: the Bouc–Wen
//! model's steps and its closed forms against a marched reference.

mod bouc_wen;
mod bouc_wen_exact;
#[path = "../common/mod.rs"]
mod common;
