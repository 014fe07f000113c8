//! The ring's integration tests in one binary (one link, not ten): the
//! protocol over memory, lockstep and real time with the three
//! processes, faults, the live tap, zenoh, the Python client, and the
//! processes' imports of the C library's math, and the fuzz targets
//! (`fuzz/`, which `scripts/fuzz.sh` runs one by one as `fuzz::NAME`).

mod faults;
mod fuzz;
mod libc_math;
mod lockstep;
mod protocol;
mod python_client;
mod python_common;
mod python_launch;
mod python_tap;
mod realtime;
mod top;
mod zenoh;
