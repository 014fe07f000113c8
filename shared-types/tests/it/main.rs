//! shared-types' integration tests in one binary (one link, not six):
//! the built-in scenarios, the controller kinds, the float formatting,
//! the record on a full disk, the scenario validation and the wire
//! layout against docs/WIRE.md. `record_memory.rs` is a binary of its
//! own: it measures this process's resident memory.

mod builtin;
#[path = "../common/mod.rs"]
mod common;
mod controller_kind;
mod float_format;
mod record_full_disk;
mod validation;
mod wire_doc;
