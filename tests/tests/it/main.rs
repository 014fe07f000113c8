//! The ring's integration tests in one binary (one link, not ten): the
//! protocol over memory, lockstep and real time with the three
//! processes, faults, the live tap, zenoh, the Python client, and the
//! processes' imports of the C library's math. The fuzz harness
//! (`fuzz/`) is a binary of its own.

mod faults;
mod libc_math;
mod lockstep;
mod protocol;
mod python_client;
#[path = "../python_common/mod.rs"]
mod python_common;
mod python_launch;
mod python_tap;
mod realtime;
mod top;
mod zenoh;
